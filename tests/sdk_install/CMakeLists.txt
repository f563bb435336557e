# The out-of-tree plugin path. One fixture installs this build into a prefix (needs a full build
# first: larmor, the SDK and the in-tree plugins are installed from the build tree); the plugin
# template and the fluxgate example are then built against that prefix the way an outside user
# would, and run with the installed host.
set(LARMOR_TEST_PREFIX ${CMAKE_CURRENT_BINARY_DIR}/installed/prefix)
add_test(NAME sdk_install_prefix
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_sdk.sh
                 ${CMAKE_BINARY_DIR} ${LARMOR_TEST_PREFIX} ${CMAKE_COMMAND})
set_tests_properties(sdk_install_prefix PROPERTIES
  TIMEOUT 180 RUN_SERIAL TRUE FIXTURES_SETUP larmor_installed)

add_test(NAME sdk_install_template
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_and_build_template.sh
                 ${LARMOR_TEST_PREFIX}
                 ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/template
                 ${CMAKE_CXX_COMPILER}
                 ${CMAKE_COMMAND})
set_tests_properties(sdk_install_template PROPERTIES
  TIMEOUT 180 RUN_SERIAL TRUE FIXTURES_REQUIRED larmor_installed)

# The fluxgate example on the real ELFIN-A day (sdk/examples/fluxgate/README.md); its run folder
# is what test_fluxgate_elfin checks. Skipped (77) without ../shared/data.
set(LARMOR_FLUXGATE_WORK ${CMAKE_CURRENT_BINARY_DIR}/fluxgate)
add_test(NAME sdk_install_fluxgate
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/build_and_run_fluxgate.sh
                 ${LARMOR_TEST_PREFIX}
                 ${PROJECT_SOURCE_DIR}
                 ${LARMOR_FLUXGATE_WORK}
                 ${CMAKE_CXX_COMPILER}
                 ${CMAKE_COMMAND}
                 ${PROJECT_SOURCE_DIR}/../shared/data
                 "${CMAKE_CXX_COMPILER_LAUNCHER}")
set_tests_properties(sdk_install_fluxgate PROPERTIES
  TIMEOUT 300 RUN_SERIAL TRUE SKIP_RETURN_CODE 77
  FIXTURES_REQUIRED larmor_installed FIXTURES_SETUP fluxgate_elfin_run)

# The acceptance on ELFIN-A (issue 12): reads the run folder above and the ELFIN files.
add_executable(test_fluxgate_elfin test_fluxgate_elfin.cpp)
target_link_libraries(test_fluxgate_elfin PRIVATE larmor_test_support larmor_geo GTest::gtest_main)
target_compile_definitions(test_fluxgate_elfin PRIVATE
  LARMOR_FLUXGATE_RUN_DIR="${LARMOR_FLUXGATE_WORK}/run")
gtest_discover_tests(test_fluxgate_elfin PROPERTIES FIXTURES_REQUIRED fluxgate_elfin_run)

# fgfit: the fluxgate example's calibration + spin-axis fit, compiled from its source against the
# in-tree SDK targets (a round trip through its exact forward model; no plugin, no install).
add_executable(test_fluxgate_fit test_fluxgate_fit.cpp
               ${PROJECT_SOURCE_DIR}/sdk/examples/fluxgate/src/calibration_fit.cpp)
target_include_directories(test_fluxgate_fit PRIVATE ${PROJECT_SOURCE_DIR}/sdk/examples/fluxgate/src)
target_link_libraries(test_fluxgate_fit PRIVATE larmor_physics Ceres::ceres GTest::gtest_main)
gtest_discover_tests(test_fluxgate_fit DISCOVERY_TIMEOUT 60)
