# Tests of the star-sensor family; one executable per test file present.
foreach(name catalogue light_time detection identification attitude starsensor_pipeline
             camera_model
             camera_extraction
             camera_solve
             camera_simulator
             camera_montecarlo
             camera_flight
             camera_pipeline)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.cpp)
    add_executable(test_star_${name} test_${name}.cpp)
    target_link_libraries(test_star_${name} PRIVATE larmor_test_support Larmor::physics
                          larmor_star_camera GTest::gtest_main)
    target_include_directories(test_star_${name} PRIVATE ${PROJECT_SOURCE_DIR}/plugins/starsensor)
    target_compile_definitions(test_star_${name} PRIVATE
                               LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    add_dependencies(test_star_${name} starsensor telemetry simulation fieldmodels report)
    # The camera stage caches its pattern database in the user's cache folder by default;
    # the tests keep theirs in the build tree.
    gtest_discover_tests(test_star_${name} DISCOVERY_TIMEOUT 60
                         PROPERTIES ENVIRONMENT "XDG_CACHE_HOME=${CMAKE_BINARY_DIR}/test-cache")
  endif()
endforeach()
