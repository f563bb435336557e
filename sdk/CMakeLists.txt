# The SDK: one shared library, libLarmorSDK, that the host and every plugin link.
# It is assembled from three object libraries so each part can be tested alone:
#   core    - stages, ports, parameters, products, registration, logging, CSV
#   physics - attitude frames, magnetometer forward model, RLCD counting, inversion
#   geo     - geodesy (GeographicLib) and time scales and Earth rotation (ERFA)

include(src/core/sources.cmake)
include(src/physics/sources.cmake)
include(src/geo/sources.cmake)

set(LARMOR_SDK_INCLUDE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                       $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

add_library(larmor_sdk_physics OBJECT ${LARMOR_SDK_PHYSICS_SOURCES})
target_include_directories(larmor_sdk_physics PUBLIC ${LARMOR_SDK_INCLUDE})
target_link_libraries(larmor_sdk_physics PUBLIC Eigen3::Eigen Boost::headers)

add_library(larmor_sdk_geo OBJECT ${LARMOR_SDK_GEO_SOURCES})
target_include_directories(larmor_sdk_geo PUBLIC ${LARMOR_SDK_INCLUDE})
target_include_directories(larmor_sdk_geo PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(larmor_sdk_geo PUBLIC Eigen3::Eigen fmt::fmt PRIVATE PkgConfig::ERFA)

add_library(larmor_sdk_core OBJECT ${LARMOR_SDK_CORE_SOURCES})
target_include_directories(larmor_sdk_core PUBLIC ${LARMOR_SDK_INCLUDE})
target_link_libraries(larmor_sdk_core PUBLIC fmt::fmt)
target_compile_definitions(larmor_sdk_core PRIVATE LARMOR_VERSION_STRING="${PROJECT_VERSION}")
target_include_directories(larmor_sdk_core PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(larmor_sdk_core PRIVATE PkgConfig::ERFA Boost::headers Eigen3::Eigen)

add_library(larmor_sdk SHARED)
add_library(Larmor::sdk ALIAS larmor_sdk)
target_sources(larmor_sdk PRIVATE $<TARGET_OBJECTS:larmor_sdk_core>
                                  $<TARGET_OBJECTS:larmor_sdk_physics>
                                  $<TARGET_OBJECTS:larmor_sdk_geo>)
target_include_directories(larmor_sdk PUBLIC ${LARMOR_SDK_INCLUDE})
target_compile_features(larmor_sdk PUBLIC cxx_std_20)
# Stage parameters are declared with designated initializers that leave fields out.
target_compile_options(larmor_sdk INTERFACE -Wno-missing-field-initializers)
target_link_libraries(larmor_sdk
  PUBLIC Eigen3::Eigen fmt::fmt
  PRIVATE Boost::headers PkgConfig::ERFA ${GeographicLib_LIBRARIES})
set_target_properties(larmor_sdk PROPERTIES
  OUTPUT_NAME LarmorSDK EXPORT_NAME sdk
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})

# The installed include folder reaches users through LARMOR_SDK_INCLUDE's INSTALL_INTERFACE.
# The package files for this export are written by cmake/LarmorInstall.cmake.
install(TARGETS larmor_sdk EXPORT LarmorTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/larmor DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
