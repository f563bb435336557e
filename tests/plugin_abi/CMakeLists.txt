# The host refuses a plugin built against another SDK ABI version with a message naming the
# plugin and both versions, and still runs pipelines that do not need it.

# Written as LARMOR_PLUGIN would, but reporting the next ABI version. It is built into a
# folder of its own so no other test or run picks it up.
set(WRONG_ABI_PLUGIN_DIR ${CMAKE_CURRENT_BINARY_DIR}/wrong_abi_plugins)
add_library(larmor_wrong_abi MODULE wrong_abi_plugin.cpp)
target_link_libraries(larmor_wrong_abi PRIVATE larmor_sdk)
set_target_properties(larmor_wrong_abi PROPERTIES
  PREFIX "" OUTPUT_NAME larmor_wrong_abi
  LIBRARY_OUTPUT_DIRECTORY ${WRONG_ABI_PLUGIN_DIR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# The expected versions come from the header, so the test follows ABI bumps.
file(STRINGS ${PROJECT_SOURCE_DIR}/sdk/include/larmor/version.hpp abi_version_line
     REGEX "^#define LARMOR_SDK_ABI_VERSION [0-9]+")
string(REGEX REPLACE ".* ([0-9]+)$" "\\1" host_abi_version "${abi_version_line}")
math(EXPR plugin_abi_version "${host_abi_version} + 1")

add_test(NAME plugin_abi_refused
         COMMAND larmor plugins --plugin-path ${WRONG_ABI_PLUGIN_DIR} -v)
set_tests_properties(plugin_abi_refused PROPERTIES PASS_REGULAR_EXPRESSION
  "plugin [^\n]*wrong_abi_plugins/larmor_wrong_abi\\.so was built against Larmor SDK ABI version ${plugin_abi_version}, but this larmor uses ABI version ${host_abi_version}: rebuild")

add_test(NAME plugin_abi_other_pipelines_validate
         COMMAND larmor validate ${PROJECT_SOURCE_DIR}/pipelines/per-spin-field.yaml
                 --plugin-path ${WRONG_ABI_PLUGIN_DIR})
