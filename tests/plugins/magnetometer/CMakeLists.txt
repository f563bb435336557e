# Magnetometer reduction stages against exact forward models and hand-derived geometry.
foreach(test_name test_coning test_center test_spin test_analysis)
  add_executable(${test_name} ${test_name}.cpp)
  target_link_libraries(${test_name} PRIVATE larmor_test_support GTest::gtest_main)
  add_dependencies(${test_name} magnetometer fieldmodels telemetry)
  gtest_discover_tests(${test_name})
endforeach()
target_include_directories(test_spin PRIVATE ${PROJECT_SOURCE_DIR}/plugins/magnetometer)
