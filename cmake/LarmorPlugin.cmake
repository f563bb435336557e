# larmor_add_plugin(<name> SOURCES <files...> [LIBRARIES <targets...>] [OUTPUT_DIRECTORY <dir>])
# Builds a Larmor plugin: a shared library larmor_<name>.so loaded by the host with dlopen.
# Used in tree and, installed with the SDK, by out-of-tree plugins after find_package(Larmor).
#
# The plugin lands in OUTPUT_DIRECTORY if given, else in LARMOR_BUILD_PLUGIN_DIR (set in tree
# to the host's default plugin folder), else in <build dir>/plugins, so an out-of-tree build
# keeps every plugin in one folder to hand to `larmor --plugin-path`.
include_guard(GLOBAL)
function(larmor_add_plugin name)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "OUTPUT_DIRECTORY" "SOURCES;LIBRARIES")
  add_library(${name} MODULE ${ARG_SOURCES})
  if(TARGET Larmor::sdk)
    target_link_libraries(${name} PRIVATE Larmor::sdk ${ARG_LIBRARIES})
  else()
    target_link_libraries(${name} PRIVATE larmor_sdk ${ARG_LIBRARIES})
  endif()
  # Hidden visibility keeps each plugin's stage list its own; only the C entry point is exported.
  set_target_properties(${name} PROPERTIES
    PREFIX "" OUTPUT_NAME "larmor_${name}"
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_compile_definitions(${name} PRIVATE LARMOR_PLUGIN_NAME="${name}")
  if(ARG_OUTPUT_DIRECTORY)
    set(output_directory ${ARG_OUTPUT_DIRECTORY})
  elseif(DEFINED LARMOR_BUILD_PLUGIN_DIR)
    set(output_directory ${LARMOR_BUILD_PLUGIN_DIR})
  else()
    set(output_directory ${CMAKE_BINARY_DIR}/plugins)
  endif()
  set_target_properties(${name} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${output_directory})
endfunction()
