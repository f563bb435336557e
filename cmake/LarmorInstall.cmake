# Installs the SDK as a CMake package, so an out-of-tree plugin needs only
#   find_package(Larmor REQUIRED)
#   larmor_add_plugin(myplugin SOURCES ...)
# The package lives in <prefix>/<libdir>/cmake/Larmor. The SDK target, its headers, the host
# and the in-tree plugins carry their own install rules beside their targets.
include_guard(GLOBAL)
include(CMakePackageConfigHelpers)

set(LARMOR_INSTALL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/Larmor)

# The four SDK libraries are exported; their private dependencies (ERFA, GeographicLib, Boost
# headers) stay out of the link interface of a shared library, so users never need them.
install(EXPORT LarmorTargets
        NAMESPACE Larmor::
        FILE LarmorTargets.cmake
        DESTINATION ${LARMOR_INSTALL_CMAKE_DIR})

configure_package_config_file(
  ${PROJECT_SOURCE_DIR}/cmake/LarmorConfig.cmake.in
  ${PROJECT_BINARY_DIR}/LarmorConfig.cmake
  INSTALL_DESTINATION ${LARMOR_INSTALL_CMAKE_DIR}
  PATH_VARS LARMOR_INSTALL_PLUGIN_DIR)

# Before 1.0 a minor release may change the SDK's API, so only the same major.minor matches.
# (The host checks the ABI tag, LARMOR_SDK_ABI_TAG, again when it loads a plugin.)
write_basic_package_version_file(
  ${PROJECT_BINARY_DIR}/LarmorConfigVersion.cmake
  VERSION ${PROJECT_VERSION}
  COMPATIBILITY SameMinorVersion)

install(FILES ${PROJECT_BINARY_DIR}/LarmorConfig.cmake
              ${PROJECT_BINARY_DIR}/LarmorConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/LarmorPlugin.cmake
        DESTINATION ${LARMOR_INSTALL_CMAKE_DIR})
