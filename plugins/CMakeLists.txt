add_subdirectory(telemetry)
add_subdirectory(magnetometer)
add_subdirectory(fieldmodels)
add_subdirectory(simulation)
