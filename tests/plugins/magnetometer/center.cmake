# magnetometer.coning_center against hand-made cone geometry and a 1978-like flight in IGRF.
add_executable(test_center ${CMAKE_CURRENT_LIST_DIR}/test_center.cpp)
target_link_libraries(test_center PRIVATE larmor_test_support GTest::gtest_main)
add_dependencies(test_center magnetometer fieldmodels)
gtest_discover_tests(test_center)
