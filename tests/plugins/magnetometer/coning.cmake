# Coning stages against synthetic theta(t) from the exact attitude geometry.
add_executable(test_coning ${CMAKE_CURRENT_LIST_DIR}/test_coning.cpp)
target_link_libraries(test_coning PRIVATE larmor_test_support GTest::gtest_main)
add_dependencies(test_coning magnetometer)
gtest_discover_tests(test_coning)
