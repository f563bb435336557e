# Tests of the current-sheet family; one executable per test file present.
foreach(name sheet_inversion vector_sheets currents_pipeline swarm_fac)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.cpp)
    add_executable(test_currents_${name} test_${name}.cpp)
    target_link_libraries(test_currents_${name} PRIVATE larmor_test_support Larmor::physics
                          Ceres::ceres GTest::gtest_main)
    target_include_directories(test_currents_${name} PRIVATE
                               ${PROJECT_SOURCE_DIR}/plugins/currents)
    target_compile_definitions(test_currents_${name} PRIVATE
                               LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    add_dependencies(test_currents_${name} currents magnetometer starsensor telemetry simulation
                     fieldmodels report)
    gtest_discover_tests(test_currents_${name} DISCOVERY_TIMEOUT 60)
  endif()
endforeach()
