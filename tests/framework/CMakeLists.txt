add_executable(test_framework test_bad_pipelines.cpp test_run.cpp test_field_command.cpp)
target_link_libraries(test_framework PRIVATE larmor_test_support GTest::gtest_main)
target_compile_definitions(test_framework PRIVATE
  LARMOR_BAD_PIPELINE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/bad_pipelines"
  LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_framework telemetry magnetometer fieldmodels)
# The bad-pipeline cases are listed from the folder when ctest runs, so a new file counts.
gtest_discover_tests(test_framework DISCOVERY_MODE PRE_TEST)
