# The examples of sdk/README.md, compiled as stages into a test that runs each of them and
# checks that the page shows exactly the marked region of each file.
add_executable(test_sdk_examples
  table_schema.cpp optional_input.cpp param_group.cpp reader_registry.cpp quantities_output.cpp
  document_output.cpp test_examples.cpp)
target_link_libraries(test_sdk_examples PRIVATE larmor_test_support GTest::gtest_main)
target_compile_definitions(test_sdk_examples PRIVATE LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_sdk_examples report)
gtest_discover_tests(test_sdk_examples)
