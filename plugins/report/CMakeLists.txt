larmor_add_plugin(report SOURCES plugin.cpp summary.cpp LIBRARIES Larmor::physics)
install(TARGETS report LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
