# Installs this build, builds sdk/templates/plugin against the installed package the way an
# outside user would, and runs the template's pipeline with the installed host. Needs a full
# build first (larmor, larmor_sdk and the in-tree plugins are installed from the build tree).
add_test(NAME sdk_install_template
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_and_build_template.sh
                 ${CMAKE_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/work
                 ${CMAKE_CXX_COMPILER}
                 ${CMAKE_COMMAND})
set_tests_properties(sdk_install_template PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE)

# fgfit: the fluxgate example's calibration + spin-axis fit, compiled from its source against the
# in-tree SDK targets (a round trip through its exact forward model; no plugin, no install).
add_executable(test_fluxgate_fit test_fluxgate_fit.cpp
               ${PROJECT_SOURCE_DIR}/sdk/examples/fluxgate/src/calibration_fit.cpp)
target_include_directories(test_fluxgate_fit PRIVATE ${PROJECT_SOURCE_DIR}/sdk/examples/fluxgate/src)
target_link_libraries(test_fluxgate_fit PRIVATE larmor_physics Ceres::ceres GTest::gtest_main)
gtest_discover_tests(test_fluxgate_fit DISCOVERY_TIMEOUT 60)
