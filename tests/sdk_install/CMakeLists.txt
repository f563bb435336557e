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
