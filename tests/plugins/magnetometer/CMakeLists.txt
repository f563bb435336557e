# Magnetometer reduction stages against exact forward models and hand-derived geometry.
foreach(test_name test_coning test_center test_spin test_analysis)
  add_executable(${test_name} ${test_name}.cpp)
  target_link_libraries(${test_name} PRIVATE larmor_test_support GTest::gtest_main)
  add_dependencies(${test_name} magnetometer fieldmodels telemetry)
  gtest_discover_tests(${test_name})
endforeach()
target_include_directories(test_spin PRIVATE ${PROJECT_SOURCE_DIR}/plugins/magnetometer)

# magnetometer.star_spin_phase on the simulated 1978 flight (the scenario of poker-flat-1978.yaml).
add_executable(test_star_spin_phase test_star_spin_phase.cpp)
target_link_libraries(test_star_spin_phase PRIVATE larmor_test_support yaml-cpp GTest::gtest_main)
target_compile_definitions(test_star_spin_phase PRIVATE LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_star_spin_phase magnetometer fieldmodels simulation)
gtest_discover_tests(test_star_spin_phase DISCOVERY_TIMEOUT 60)
