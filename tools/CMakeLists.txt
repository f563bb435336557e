# Developer tools.
add_executable(larmor-make-example-flight make_example_flight.cpp)
target_link_libraries(larmor-make-example-flight PRIVATE larmor_physics CLI11::CLI11)
set_target_properties(larmor-make-example-flight PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Issue 9: are the star sensor's attitude sigmas honest? N simulated flights, a table of
# error / sigma per quantity (the attitude fit's code compiled in; see the file's header).
add_executable(larmor-star-sigma-check star_sigma_check.cpp
               ${PROJECT_SOURCE_DIR}/plugins/starsensor/attitude_fit.cpp)
target_include_directories(larmor-star-sigma-check PRIVATE ${PROJECT_SOURCE_DIR}/plugins/starsensor)
target_link_libraries(larmor-star-sigma-check PRIVATE larmor_physics Ceres::ceres CLI11::CLI11
                      larmor_plugin_parameters)
set_target_properties(larmor-star-sigma-check PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
