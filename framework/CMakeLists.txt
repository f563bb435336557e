# The host: pipeline parsing and validation, plugin loading, scheduling, run folders, the
# larmor command. It knows no physics.

add_library(larmor_host STATIC
  src/commands.cpp
  src/describe.cpp
  src/diagnostics.cpp
  src/pipeline.cpp
  src/plugin_loader.cpp
  src/runner.cpp)
target_include_directories(larmor_host PUBLIC src)
# Only the core and the libraries whose versions provenance.json records; no field model, no
# physics type is used here.
target_link_libraries(larmor_host PUBLIC larmor_core larmor_geo larmor_flight larmor_physics yaml-cpp
                                         nlohmann_json::nlohmann_json CLI11::CLI11
                                         OpenSSL::Crypto ${CMAKE_DL_LIBS})
file(RELATIVE_PATH LARMOR_INSTALL_PLUGIN_RELDIR ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}
     ${CMAKE_INSTALL_PREFIX}/${LARMOR_INSTALL_PLUGIN_DIR})
file(RELATIVE_PATH LARMOR_INSTALL_PIPELINE_RELDIR ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}
     ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/larmor/pipelines)
target_compile_definitions(larmor_host PUBLIC LARMOR_HOST_VERSION="${PROJECT_VERSION}")
target_compile_definitions(larmor_host PRIVATE
  LARMOR_INSTALL_PLUGIN_RELDIR="${LARMOR_INSTALL_PLUGIN_RELDIR}"
  LARMOR_INSTALL_PIPELINE_RELDIR="${LARMOR_INSTALL_PIPELINE_RELDIR}"
  LARMOR_SOURCE_PIPELINE_DIR="${PROJECT_SOURCE_DIR}/pipelines")

add_executable(larmor src/main.cpp)
target_link_libraries(larmor PRIVATE larmor_host)
set_target_properties(larmor PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS larmor RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/pipelines/
        DESTINATION ${CMAKE_INSTALL_DATADIR}/larmor/pipelines)
