# SDK geodesy and time tests
add_executable(test_geo
  test_time.cpp
  test_geodesy.cpp
  test_earth_rotation.cpp
  test_fieldmodel.cpp
  test_sun.cpp)
target_include_directories(test_geo PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(test_geo PRIVATE
  larmor_flight PkgConfig::ERFA ${GeographicLib_LIBRARIES} GTest::gtest_main)
gtest_discover_tests(test_geo)
