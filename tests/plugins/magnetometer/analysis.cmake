# Tests of magnetometer.approximation_error and magnetometer.bias_sensitivity.
add_executable(test_analysis ${CMAKE_CURRENT_LIST_DIR}/test_analysis.cpp)
target_link_libraries(test_analysis PRIVATE larmor_test_support GTest::gtest_main)
add_dependencies(test_analysis magnetometer)
gtest_discover_tests(test_analysis)
