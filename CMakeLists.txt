cmake_minimum_required(VERSION 3.25)
project(Larmor VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Plugin-based data reduction for spinning sounding-rocket payloads")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# Line tables only (-g1) in place of CMake's full -g: backtraces and sanitizer reports keep
# file:line, and compiling is cheaper (sdk/src/physics/cone.cpp: 9.1 s of CPU against 13.9 s
# with -g; the whole build was not timed both ways). Pass
# -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g -DNDEBUG" for a debugger's view of locals.
if(CMAKE_CXX_FLAGS_RELWITHDEBINFO STREQUAL "-O2 -g -DNDEBUG")
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g1 -DNDEBUG" CACHE STRING
      "Flags of the RelWithDebInfo build" FORCE)
endif()

option(LARMOR_BUILD_TESTS "Build the test suite and benchmarks" ON)
option(LARMOR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LARMOR_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only; every file is \
compiled with coverage for the fuzzer)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(LarmorDependencies)

add_compile_options(-Wall -Wextra -Wpedantic -Werror)
if(LARMOR_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  # GCC 12 reports uninitialised members inside libstdc++'s std::regex and std::function under
  # the sanitizers' instrumentation (false positives); the normal build keeps the warning.
  add_compile_options($<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
  add_link_options(-fsanitize=address,undefined)
endif()
if(LARMOR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LARMOR_FUZZ needs clang (libFuzzer): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++, or use scripts/build-sanitize.sh")
  endif()
  # Coverage for the fuzzer in every library and plugin the targets reach; only the fuzz
  # targets link libFuzzer itself (-fsanitize=fuzzer).
  add_compile_options(-fsanitize=fuzzer-no-link)
  add_link_options(-fsanitize=fuzzer-no-link)
endif()

# Built plugins land in one folder: the host's default plugin path.
set(LARMOR_BUILD_PLUGIN_DIR ${CMAKE_BINARY_DIR}/plugins)
set(LARMOR_INSTALL_PLUGIN_DIR ${CMAKE_INSTALL_LIBDIR}/larmor/plugins)
include(LarmorPlugin)

add_subdirectory(sdk)
add_subdirectory(framework)
add_subdirectory(plugins)
add_subdirectory(tools)

if(LARMOR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LARMOR_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
include(LarmorInstall)
