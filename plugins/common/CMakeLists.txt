# Support shared by the in-tree plugins (not a plugin, not part of the SDK): reading YAML files
# with file:line:column messages. Header-only; a plugin that reads YAML links it.
add_library(larmor_plugin_yaml INTERFACE)
target_include_directories(larmor_plugin_yaml INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(larmor_plugin_yaml INTERFACE larmor_core yaml-cpp)

# Parsing parameters that several plugins share (number lists). Header-only.
add_library(larmor_plugin_parameters INTERFACE)
target_include_directories(larmor_plugin_parameters INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(larmor_plugin_parameters INTERFACE larmor_core)
