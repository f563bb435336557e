# Developer tools.
add_executable(larmor-make-example-flight make_example_flight.cpp)
target_link_libraries(larmor-make-example-flight PRIVATE larmor_physics CLI11::CLI11)
set_target_properties(larmor-make-example-flight PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
