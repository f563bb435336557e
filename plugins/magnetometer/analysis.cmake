# Analysis stages of the magnetometer plugin (issue items 2 and 3): the no-coning
# approximation error (Sandel's method) and the sensitivity to bias-field errors.
list(APPEND MAGNETOMETER_SOURCES ${CMAKE_CURRENT_LIST_DIR}/approximation_error.cpp
     ${CMAKE_CURRENT_LIST_DIR}/bias_sensitivity.cpp)
