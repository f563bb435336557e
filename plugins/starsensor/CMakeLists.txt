# The star-sensor family (physics.md sec. 5, 5.1): catalogue, light time of pulse lists, pulse
# detection on the raw stream, lost-in-space identification, the attitude fit, and the scores
# against a simulated flight's truth.
add_subdirectory(camera)
larmor_add_plugin(starsensor
  SOURCES plugin.cpp
          catalogue.cpp
          light_time.cpp
          detect_pulses.cpp
          detection_scores.cpp
          select_pulses.cpp
          identify.cpp
          identify_method.cpp
          identification_scores.cpp
          attitude.cpp
          attitude_fit.cpp
          camera_history.cpp
          camera_scores.cpp
          camera_attitude.cpp
  LIBRARIES Larmor::physics Ceres::ceres larmor_plugin_parameters larmor_star_camera)
install(TARGETS starsensor LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
