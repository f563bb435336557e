include(GoogleTest)

# Shared test support: the build tree's plugins and a stage harness.
add_library(larmor_test_support STATIC support/harness.cpp)
target_include_directories(larmor_test_support PUBLIC support)
target_link_libraries(larmor_test_support PUBLIC larmor_host GTest::gtest)
target_compile_definitions(larmor_test_support PUBLIC
  LARMOR_TEST_PLUGIN_DIR="${LARMOR_BUILD_PLUGIN_DIR}"
  LARMOR_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
  LARMOR_EXAMPLE_FLIGHT_DIR="${PROJECT_SOURCE_DIR}/tests/data/example-flight")

add_subdirectory(framework)
add_subdirectory(plugins)
add_subdirectory(sdk)
add_subdirectory(geo)
add_subdirectory(bench)
add_subdirectory(sdk_install)
add_subdirectory(plugin_abi)
