# The SDK: a small core that every plugin links, and domain libraries that a plugin links when
# it needs them. Each is a shared library with its own version:
#   Larmor::core     libLarmorCore     the plugin ABI: stages, ports, parameters, products,
#                                      tables with schemas, registration, logging, CSV, files
#   Larmor::geo      libLarmorGeo      geodesy (GeographicLib), time scales and Earth rotation
#                                      (ERFA), equatorial directions, field models as products
#   Larmor::flight   libLarmorFlight   flight products (metadata, trajectory, spin counts,
#                                      per-spin field, truth) and the quantities table
#   Larmor::physics  libLarmorPhysics  attitude frames, magnetometer forward model, RLCD
#                                      counting, inversion, cone geometry, sheet currents
# Dependencies run one way: physics -> flight -> geo -> core.

set(LARMOR_CORE_VERSION 2.1.0)
set(LARMOR_GEO_VERSION 1.0.0)
set(LARMOR_FLIGHT_VERSION 1.0.0)
set(LARMOR_PHYSICS_VERSION 1.0.0)

include(src/core/sources.cmake)
include(src/geo/sources.cmake)
include(src/flight/sources.cmake)
include(src/physics/sources.cmake)

# The ABI tag: a hash of every public header plus, at each compile, the compiler's C++ ABI.
# A change to any type that crosses the plugin boundary changes it, so it cannot lie; the host
# refuses a plugin whose tag differs from its own. Any header edit re-runs this.
# The hashing is cmake/LarmorAbiTag.cmake's (a test hashes an edited copy with it).
include(LarmorAbiTag)
larmor_headers_hash(${CMAKE_CURRENT_SOURCE_DIR}/include LARMOR_SDK_HEADERS_HASH
                    HEADERS larmor_public_headers)
# A header added or removed re-runs the configure step, as an edited one does.
file(GLOB_RECURSE larmor_header_glob CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/include/larmor/*.hpp)
foreach(header IN LISTS larmor_public_headers)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
               ${CMAKE_CURRENT_SOURCE_DIR}/include/${header})
endforeach()
set(LARMOR_SDK_HEADERS_HASH ${LARMOR_SDK_HEADERS_HASH} PARENT_SCOPE)
set(LARMOR_GENERATED_INCLUDE ${CMAKE_CURRENT_BINARY_DIR}/include)
configure_file(abi_tag.hpp.in ${LARMOR_GENERATED_INCLUDE}/larmor/abi_tag.hpp @ONLY)

set(LARMOR_SDK_INCLUDE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                       $<BUILD_INTERFACE:${LARMOR_GENERATED_INCLUDE}>
                       $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

# larmor_sdk_library(<target> <OutputName> <version> <version macro> SOURCES ... PUBLIC ...
#                    PRIVATE ...)
function(larmor_sdk_library target output_name version version_macro)
  cmake_parse_arguments(PARSE_ARGV 4 ARG "" "" "SOURCES;PUBLIC;PRIVATE")
  add_library(${target} SHARED ${ARG_SOURCES})
  string(REPLACE "larmor_" "" export_name ${target})
  add_library(Larmor::${export_name} ALIAS ${target})
  target_include_directories(${target} PUBLIC ${LARMOR_SDK_INCLUDE})
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
  target_compile_definitions(${target} PRIVATE ${version_macro}="${version}")
  set_target_properties(${target} PROPERTIES
    OUTPUT_NAME ${output_name} EXPORT_NAME ${export_name}
    VERSION ${version} SOVERSION ${version})
  install(TARGETS ${target} EXPORT LarmorTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()

larmor_sdk_library(larmor_core LarmorCore ${LARMOR_CORE_VERSION} LARMOR_CORE_VERSION_STRING
  SOURCES ${LARMOR_SDK_CORE_SOURCES}
  PUBLIC fmt::fmt)
# Stage parameters are declared with designated initializers that leave fields out.
target_compile_options(larmor_core INTERFACE -Wno-missing-field-initializers)

larmor_sdk_library(larmor_geo LarmorGeo ${LARMOR_GEO_VERSION} LARMOR_GEO_VERSION_STRING
  SOURCES ${LARMOR_SDK_GEO_SOURCES}
  PUBLIC larmor_core Eigen3::Eigen
  PRIVATE PkgConfig::ERFA Boost::headers ${GeographicLib_LIBRARIES})
target_include_directories(larmor_geo PRIVATE ${GeographicLib_INCLUDE_DIRS})

larmor_sdk_library(larmor_flight LarmorFlight ${LARMOR_FLIGHT_VERSION}
  LARMOR_FLIGHT_VERSION_STRING
  SOURCES ${LARMOR_SDK_FLIGHT_SOURCES}
  PUBLIC larmor_geo)

larmor_sdk_library(larmor_physics LarmorPhysics ${LARMOR_PHYSICS_VERSION}
  LARMOR_PHYSICS_VERSION_STRING
  SOURCES ${LARMOR_SDK_PHYSICS_SOURCES}
  PUBLIC larmor_flight
  PRIVATE Boost::headers Ceres::ceres)

# The installed include folder reaches users through LARMOR_SDK_INCLUDE's INSTALL_INTERFACE.
# The package files for this export are written by cmake/LarmorInstall.cmake.
install(DIRECTORY include/larmor ${LARMOR_GENERATED_INCLUDE}/larmor
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
