larmor_add_plugin(magnetometer SOURCES plugin.cpp light_time.cpp per_spin_elliptic.cpp)
install(TARGETS magnetometer LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
