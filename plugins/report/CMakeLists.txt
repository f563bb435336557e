larmor_add_plugin(report
  SOURCES plugin.cpp summary.cpp references.cpp truth_quantities.cpp
          per_spin_scores.cpp
  LIBRARIES Larmor::physics larmor_plugin_yaml larmor_plugin_parameters)
install(TARGETS report LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
