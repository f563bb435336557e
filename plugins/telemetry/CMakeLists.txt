# The readers of the flight folder's files are a static library of their own, so the plugin
# and the fuzz targets (tests/fuzz) link the same code; hidden, as the rest of the plugin.
add_library(telemetry_readers STATIC readers.cpp star_readers.cpp)
set_target_properties(telemetry_readers PROPERTIES
  POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(telemetry_readers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(telemetry_readers PUBLIC Larmor::flight larmor_plugin_yaml)

larmor_add_plugin(telemetry
  SOURCES plugin.cpp flight_folder.cpp camera_truth_reader.cpp camera_frames.cpp swarm_reader.cpp
  LIBRARIES Larmor::flight larmor_plugin_yaml telemetry_readers)
target_include_directories(telemetry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
install(TARGETS telemetry LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
