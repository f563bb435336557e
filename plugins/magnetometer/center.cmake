# magnetometer.coning_center (physics.md sec. 4.6): Eigen only, which the SDK already provides.
list(APPEND MAGNETOMETER_SOURCES ${CMAKE_CURRENT_LIST_DIR}/coning_center.cpp)
