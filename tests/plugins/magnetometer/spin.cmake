# magnetometer.spin_phase against the exact forward model of the 1978 attitude.
add_executable(test_spin ${CMAKE_CURRENT_LIST_DIR}/test_spin.cpp)
# The stage's header-only geometry (spin_phase.hpp) is checked against hand-derived cases.
target_include_directories(test_spin PRIVATE ${PROJECT_SOURCE_DIR}/plugins/magnetometer)
target_link_libraries(test_spin PRIVATE larmor_test_support GTest::gtest_main)
add_dependencies(test_spin magnetometer fieldmodels telemetry)
gtest_discover_tests(test_spin)
