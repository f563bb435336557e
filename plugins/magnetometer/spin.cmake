# magnetometer.spin_phase: spin phase, Euler spin rate and Delta phi_c (physics.md sec. 4.5).
list(APPEND MAGNETOMETER_SOURCES ${CMAKE_CURRENT_LIST_DIR}/spin_phase.cpp)
