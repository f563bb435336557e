# The current-sheet family (physics.md sec. 4.5, 6): field-aligned sheets from Delta phi_c of
# either instrument, and from the magnetometer as a vector instrument with the star sensor's
# attitude (sheets and the in-flight bias calibration fitted with Ceres).
larmor_add_plugin(currents
  SOURCES plugin.cpp
          sheet_inversion.cpp
          sheet_scores.cpp
          vector_field.cpp
          vector_sheets.cpp
          vector_fit.cpp
          single_satellite_fac.cpp
  LIBRARIES Larmor::physics Ceres::ceres larmor_plugin_parameters)
install(TARGETS currents LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
