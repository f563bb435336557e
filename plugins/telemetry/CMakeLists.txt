larmor_add_plugin(telemetry
  SOURCES plugin.cpp flight_folder.cpp readers.cpp star_readers.cpp camera_truth_reader.cpp camera_frames.cpp
          swarm_reader.cpp
  LIBRARIES Larmor::flight larmor_plugin_yaml)
target_include_directories(telemetry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
install(TARGETS telemetry LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
