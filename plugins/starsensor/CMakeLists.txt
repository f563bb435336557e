# The star-sensor family (physics.md sec. 5, 5.1): catalogue, light time of pulse lists, pulse
# detection on the raw stream, lost-in-space identification, and the attitude fit.
larmor_add_plugin(starsensor
  SOURCES plugin.cpp catalogue.cpp light_time.cpp detect_pulses.cpp identify.cpp attitude.cpp attitude_fit.cpp
  LIBRARIES Larmor::physics Ceres::ceres)
install(TARGETS starsensor LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
