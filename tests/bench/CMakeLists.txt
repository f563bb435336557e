# Benchmarks (Google Benchmark); not part of ctest
add_executable(bench_inversion bench_inversion.cpp)
target_link_libraries(bench_inversion PRIVATE
  larmor_sdk_physics benchmark::benchmark benchmark::benchmark_main)
