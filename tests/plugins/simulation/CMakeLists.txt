add_executable(test_simulation test_simulation.cpp)
target_link_libraries(test_simulation PRIVATE
  larmor_test_support yaml-cpp ${GeographicLib_LIBRARIES} GTest::gtest_main)
target_compile_definitions(test_simulation PRIVATE LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_simulation simulation fieldmodels telemetry magnetometer)
gtest_discover_tests(test_simulation DISCOVERY_TIMEOUT 60)

add_executable(test_star_simulation test_star_simulation.cpp)
target_link_libraries(test_star_simulation PRIVATE
  larmor_test_support yaml-cpp ${GeographicLib_LIBRARIES} GTest::gtest_main)
target_compile_definitions(test_star_simulation PRIVATE LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_star_simulation simulation fieldmodels starsensor)
gtest_discover_tests(test_star_simulation DISCOVERY_TIMEOUT 60)
