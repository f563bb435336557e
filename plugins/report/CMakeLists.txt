larmor_add_plugin(report
  SOURCES plugin.cpp summary.cpp references.cpp truth_quantities.cpp
          per_spin_scores.cpp
          html_report.cpp
          figures.cpp
          digits.cpp
  LIBRARIES Larmor::physics larmor_plugin_yaml larmor_plugin_parameters PkgConfig::PLPLOT)
install(TARGETS report LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
