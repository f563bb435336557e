# The ELFIN-style three-axis fluxgate: an instrument plugin built out of tree, against an
# installed Larmor SDK only (see README.md). Nothing here reaches into the Larmor source tree.
cmake_minimum_required(VERSION 3.25)
project(LarmorFluxgate VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Larmor::core, ::geo, ::flight, ::physics and larmor_add_plugin(). Set CMAKE_PREFIX_PATH to
# the SDK's install prefix when it is not installed under a system prefix.
find_package(Larmor 0.1 REQUIRED)
# The joint fit is a Ceres problem (Debian: libceres-dev).
find_package(Ceres REQUIRED)

larmor_add_plugin(fluxgate
  SOURCES
    src/plugin.cpp
    src/readers.cpp
    src/orbit.cpp
    src/gei_evidence.cpp
    src/orbit_field.cpp
    src/spin.cpp
    src/zones.cpp
    src/calibration.cpp
    src/calibration_fit.cpp
  LIBRARIES Larmor::physics Ceres::ceres)
target_compile_options(fluxgate PRIVATE -Wall -Wextra -Wpedantic -Werror)

install(TARGETS fluxgate LIBRARY DESTINATION ${Larmor_PLUGIN_DIR})
