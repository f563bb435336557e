# larmor_add_plugin(<name> SOURCES <files...> [LIBRARIES <targets...>] [OUTPUT_DIRECTORY <dir>])
# LIBRARIES: the SDK's domain libraries the plugin uses (Larmor::geo, Larmor::flight,
# Larmor::physics) and any other.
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
  # Every plugin links the SDK core; domain libraries (Larmor::geo, Larmor::flight,
  # Larmor::physics) come in LIBRARIES when the plugin uses them.
  target_link_libraries(${name} PRIVATE Larmor::core ${ARG_LIBRARIES})
  # A symbol from a library the plugin does not link is an error here, not at dlopen time.
  # Not in clang's sanitizer and fuzzer builds: clang puts the sanitizer and coverage runtimes
  # in the executable only, so a plugin's references to them stay undefined until dlopen.
  if(NOT (CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND (LARMOR_SANITIZE OR LARMOR_FUZZ)))
    target_link_options(${name} PRIVATE -Wl,--no-undefined)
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
