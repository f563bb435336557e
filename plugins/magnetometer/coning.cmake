# Coning parameters from theta(t) and theta_c(t) (physics.md sec. 4.3): the extremum-polynomial
# method, the Ceres fit (Ceres headers stay in coning_fit.cpp) and the theta_c inversion.
list(APPEND MAGNETOMETER_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/coning_extrema.cpp
  ${CMAKE_CURRENT_LIST_DIR}/coning_fit.cpp
  ${CMAKE_CURRENT_LIST_DIR}/theta_c.cpp)
list(APPEND MAGNETOMETER_LIBRARIES Ceres::ceres)
