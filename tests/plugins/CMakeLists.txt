add_executable(test_telemetry test_telemetry.cpp)
target_link_libraries(test_telemetry PRIVATE larmor_test_support yaml-cpp GTest::gtest_main)
add_dependencies(test_telemetry telemetry)
gtest_discover_tests(test_telemetry)

add_executable(test_magnetometer test_magnetometer.cpp)
target_link_libraries(test_magnetometer PRIVATE larmor_test_support GTest::gtest_main)
add_dependencies(test_magnetometer telemetry magnetometer)
gtest_discover_tests(test_magnetometer)
add_subdirectory(fieldmodels)
add_subdirectory(magnetometer)
add_subdirectory(simulation)

add_executable(test_report test_report.cpp)
target_link_libraries(test_report PRIVATE larmor_test_support GTest::gtest_main)
add_dependencies(test_report telemetry report)
gtest_discover_tests(test_report)

# The 1978 flight end to end and the rho = 3 deg scenario, through the pipelines.
add_executable(test_poker_flat test_poker_flat.cpp)
target_link_libraries(test_poker_flat PRIVATE larmor_test_support GTest::gtest_main)
target_compile_definitions(test_poker_flat PRIVATE LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_poker_flat telemetry magnetometer fieldmodels simulation report)
gtest_discover_tests(test_poker_flat DISCOVERY_TIMEOUT 60)
