# libFuzzer targets (LARMOR_FUZZ, clang): one executable per parser or reader. Filled in by
# the fuzzing work of issue 13.
