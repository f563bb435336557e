# The host refuses a plugin built against another SDK (another ABI tag) with a message naming
# the plugin and both tags, and still runs pipelines that do not need it.

# Written as LARMOR_PLUGIN would, but with another header hash. It is built into a folder of
# its own so no other test or run picks it up.
set(WRONG_ABI_PLUGIN_DIR ${CMAKE_CURRENT_BINARY_DIR}/wrong_abi_plugins)
add_library(larmor_wrong_abi MODULE wrong_abi_plugin.cpp)
target_link_libraries(larmor_wrong_abi PRIVATE larmor_core)
set_target_properties(larmor_wrong_abi PROPERTIES
  PREFIX "" OUTPUT_NAME larmor_wrong_abi
  LIBRARY_OUTPUT_DIRECTORY ${WRONG_ABI_PLUGIN_DIR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# And one of an older entry layout, refused by its first field alone.
add_library(larmor_old_layout MODULE old_layout_plugin.cpp)
set_target_properties(larmor_old_layout PROPERTIES
  PREFIX "" OUTPUT_NAME larmor_old_layout
  LIBRARY_OUTPUT_DIRECTORY ${WRONG_ABI_PLUGIN_DIR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_test(NAME plugin_abi_old_layout_refused
         COMMAND larmor plugins --plugin-path ${WRONG_ABI_PLUGIN_DIR} -v)
set_tests_properties(plugin_abi_old_layout_refused PROPERTIES PASS_REGULAR_EXPRESSION
  "plugin [^\n]*wrong_abi_plugins/larmor_old_layout\\.so has plugin entry layout 2, but this larmor reads layout 3")

add_test(NAME plugin_abi_refused
         COMMAND larmor plugins --plugin-path ${WRONG_ABI_PLUGIN_DIR} -v)
set_tests_properties(plugin_abi_refused PROPERTIES PASS_REGULAR_EXPRESSION
  "plugin [^\n]*wrong_abi_plugins/larmor_wrong_abi\\.so was built against Larmor SDK ABI sdk-0000000000000000/gxx-abi-[0-9]+/[^,]*, but this larmor uses ABI sdk-${LARMOR_SDK_HEADERS_HASH}/gxx-abi-[0-9]+/[^:]*: rebuild")

add_test(NAME plugin_abi_other_pipelines_validate
         COMMAND larmor validate ${PROJECT_SOURCE_DIR}/pipelines/per-spin-field.yaml
                 --plugin-path ${WRONG_ABI_PLUGIN_DIR})

# The tag changes with any public header: the build's own hashing over an edited copy.
add_test(NAME plugin_abi_tag_follows_the_headers
         COMMAND ${CMAKE_COMMAND} -DMODULE=${PROJECT_SOURCE_DIR}/cmake/LarmorAbiTag.cmake
                 -DSOURCE_INCLUDE=${PROJECT_SOURCE_DIR}/sdk/include
                 -DGENERATED_TAG=${PROJECT_BINARY_DIR}/sdk/include/larmor/abi_tag.hpp
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/abi_tag_copy
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/abi_tag_changes.cmake)
