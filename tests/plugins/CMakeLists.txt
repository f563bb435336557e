add_executable(test_telemetry test_telemetry.cpp)
target_link_libraries(test_telemetry PRIVATE larmor_test_support yaml-cpp GTest::gtest_main)
add_dependencies(test_telemetry telemetry)
gtest_discover_tests(test_telemetry)

add_executable(test_magnetometer test_magnetometer.cpp)
target_link_libraries(test_magnetometer PRIVATE larmor_test_support GTest::gtest_main)
target_include_directories(test_magnetometer PRIVATE ${PROJECT_SOURCE_DIR}/plugins/magnetometer)
add_dependencies(test_magnetometer telemetry magnetometer)
gtest_discover_tests(test_magnetometer)
add_subdirectory(fieldmodels)
add_subdirectory(magnetometer)
add_subdirectory(simulation)
add_subdirectory(starsensor)
add_subdirectory(currents)
add_subdirectory(report_html)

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

# The bad-input corpus (tests/data/bad): one test per input, listed from the folder when ctest
# runs. The object depends on the corpus, so a new or edited input rebuilds the test and ctest
# lists it.
file(GLOB_RECURSE LARMOR_BAD_INPUTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/data/bad/*)
add_executable(test_bad_inputs test_bad_inputs.cpp)
set_source_files_properties(test_bad_inputs.cpp PROPERTIES OBJECT_DEPENDS "${LARMOR_BAD_INPUTS}")
target_link_libraries(test_bad_inputs PRIVATE larmor_test_support larmor_star_camera
                      GTest::gtest_main)
target_compile_definitions(test_bad_inputs PRIVATE
  LARMOR_BAD_INPUT_DIR="${PROJECT_SOURCE_DIR}/tests/data/bad"
  LARMOR_BAD_INPUT_SCRATCH_DIR="${CMAKE_CURRENT_BINARY_DIR}/bad-inputs")
add_dependencies(test_bad_inputs telemetry fieldmodels starsensor simulation)
gtest_discover_tests(test_bad_inputs DISCOVERY_MODE PRE_TEST)
