# Benchmarks (Google Benchmark); not part of ctest
