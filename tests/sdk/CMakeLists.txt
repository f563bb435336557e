# SDK physics tests
add_executable(test_physics
  test_elliptic.cpp
  test_attitude.cpp
  test_magnetometer.cpp
  test_inversion.cpp
  test_rlcd.cpp
  test_round_trip.cpp
  test_polynomial.cpp
  test_star_sensor.cpp)
target_link_libraries(test_physics PRIVATE larmor_physics GTest::gtest_main)
target_compile_definitions(test_physics PRIVATE
  LARMOR_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
gtest_discover_tests(test_physics DISCOVERY_TIMEOUT 60)

# SDK core (tables, CSV)
add_executable(test_core test_core.cpp test_schema.cpp)
target_link_libraries(test_core PRIVATE larmor_flight GTest::gtest_main)
gtest_discover_tests(test_core)

# The examples of sdk/README.md (the stage author's page)
add_subdirectory(examples)
