# The simulation plugin: scenario reader, forward model, and the stages simulation.trajectory
# and simulation.flight.
larmor_add_plugin(simulation
  SOURCES plugin.cpp scenario.cpp simulator.cpp star_simulation.cpp camera_simulation.cpp stages.cpp simulate_command.cpp
  LIBRARIES Larmor::physics larmor_plugin_yaml larmor_plugin_parameters larmor_star_camera
            ${GeographicLib_LIBRARIES})
install(TARGETS simulation LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
