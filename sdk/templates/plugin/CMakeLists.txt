# An out-of-tree Larmor plugin. Copy this folder, rename the plugin and its stage family, and
# build it against an installed Larmor SDK (see README.md).
cmake_minimum_required(VERSION 3.25)
project(LarmorPluginTemplate VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Provides Larmor::core (linked by every plugin), the domain libraries Larmor::geo,
# Larmor::flight and Larmor::physics, and larmor_add_plugin(). Point CMAKE_PREFIX_PATH at the
# SDK's install prefix if it is not installed under a system prefix.
find_package(Larmor 0.1 REQUIRED)

# Builds plugins/larmor_template.so in the build folder; the plugin name "template" is what
# `larmor plugins` shows next to its stages.
# A plugin that uses flight products or physics adds LIBRARIES Larmor::flight Larmor::physics.
larmor_add_plugin(template SOURCES plugin.cpp scale_column.cpp)
target_compile_options(template PRIVATE -Wall -Wextra -Wpedantic)

# `cmake --install` puts the plugin where the installed larmor looks by default.
install(TARGETS template LIBRARY DESTINATION ${Larmor_PLUGIN_DIR})
