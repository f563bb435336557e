# Magnetometer stages: light time, the per-spin inversion, coning parameters and theta_c,
# the coning center, spin phase, and the approximation-error and bias-sensitivity analyses.
larmor_add_plugin(magnetometer
  SOURCES
    plugin.cpp
    light_time.cpp
    per_spin_elliptic.cpp
    coning_model.cpp
    coning_extrema.cpp
    coning_fit.cpp
    theta_c.cpp
    coning_center.cpp
    spin_phase.cpp
    star_spin_phase.cpp
    approximation_error.cpp
    bias_sensitivity.cpp
    coned_spin.cpp
  LIBRARIES Larmor::physics Ceres::ceres larmor_plugin_parameters)
install(TARGETS magnetometer LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
