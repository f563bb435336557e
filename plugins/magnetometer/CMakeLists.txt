# Magnetometer stages. The reduction stages of issue 4 are listed in fragments while they are
# written concurrently (coning, spin, center and analysis .cmake); each appends to
# MAGNETOMETER_SOURCES and MAGNETOMETER_LIBRARIES.
set(MAGNETOMETER_SOURCES plugin.cpp light_time.cpp per_spin_elliptic.cpp)
set(MAGNETOMETER_LIBRARIES)
include(coning.cmake OPTIONAL)
include(spin.cmake OPTIONAL)
include(center.cmake OPTIONAL)
include(analysis.cmake OPTIONAL)
larmor_add_plugin(magnetometer SOURCES ${MAGNETOMETER_SOURCES} LIBRARIES ${MAGNETOMETER_LIBRARIES})
install(TARGETS magnetometer LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
