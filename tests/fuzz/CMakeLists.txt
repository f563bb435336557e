# libFuzzer targets (LARMOR_FUZZ, clang): one executable per parser or reader of issue 13, each
# feeding its input to the real entry point (fuzz_support.hpp says what counts as a finding).
# Each is a ctest test labelled `fuzz`: it replays its seed corpus (corpus/<target>/, with the
# regression-* files of earlier findings) and then fuzzes for LARMOR_FUZZ_SMOKE_SECONDS into a
# working corpus under the build folder (smoke.sh). scripts/fuzz.sh runs them for longer.

set(LARMOR_FUZZ_SMOKE_SECONDS 20 CACHE STRING "Seconds each fuzz target fuzzes in its ctest smoke")

# Every fuzz target, for scripts/test-sanitize.sh (cmake --build ... --target larmor_fuzz_targets).
add_custom_target(larmor_fuzz_targets)

add_library(larmor_fuzz_support STATIC fuzz_support.cpp)
target_include_directories(larmor_fuzz_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(larmor_fuzz_support PUBLIC larmor_core fmt::fmt)

# larmor_add_fuzz_target(<name> LIBRARIES <targets...> [DEPENDS <targets...>]) builds
# fuzz_<name> from fuzz_<name>.cpp and adds its smoke test, with dictionaries/<name>.dict when
# there is one (scripts/fuzz.sh finds the same files by the same names).
function(larmor_add_fuzz_target name)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "" "LIBRARIES;DEPENDS")
  set(target fuzz_${name})
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE larmor_fuzz_support ${ARG_LIBRARIES})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  add_dependencies(larmor_fuzz_targets ${target})
  if(ARG_DEPENDS)
    add_dependencies(${target} ${ARG_DEPENDS})
  endif()
  set(dictionary "")
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dictionaries/${name}.dict)
    set(dictionary ${CMAKE_CURRENT_SOURCE_DIR}/dictionaries/${name}.dict)
  endif()
  add_test(NAME ${target}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/smoke.sh $<TARGET_FILE:${target}>
            ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${CMAKE_BINARY_DIR}/fuzz-work/${name}
            ${LARMOR_FUZZ_SMOKE_SECONDS} "${dictionary}")
  set_tests_properties(${target} PROPERTIES LABELS fuzz TIMEOUT 240)
endfunction()

# The host's pipeline loading against the build tree's plugins (the test harness's registry).
larmor_add_fuzz_target(pipeline LIBRARIES larmor_test_support
  DEPENDS telemetry magnetometer fieldmodels simulation report starsensor currents)
larmor_add_fuzz_target(set_overrides LIBRARIES larmor_test_support
  DEPENDS telemetry magnetometer fieldmodels simulation report starsensor currents)
target_compile_definitions(fuzz_set_overrides PRIVATE
  LARMOR_FUZZ_SET_PIPELINE="${PROJECT_SOURCE_DIR}/pipelines/per-spin-field.yaml")

# The flight folder's readers (plugins/telemetry's telemetry_readers library).
larmor_add_fuzz_target(flight_yaml LIBRARIES telemetry_readers)
larmor_add_fuzz_target(trajectory LIBRARIES telemetry_readers larmor_test_support)
larmor_add_fuzz_target(magnetometer_spins LIBRARIES telemetry_readers larmor_test_support)
larmor_add_fuzz_target(star_pulses LIBRARIES telemetry_readers larmor_test_support)
larmor_add_fuzz_target(star_camera_list LIBRARIES telemetry_readers larmor_test_support)
larmor_add_fuzz_target(star_detector LIBRARIES telemetry_readers larmor_test_support)

# Every coefficient-file format fieldmodels.file recognises, through the stage.
larmor_add_fuzz_target(field_model_file LIBRARIES larmor_test_support DEPENDS fieldmodels)

# The star catalogue (the SDK's reader) and the star camera's image loader.
larmor_add_fuzz_target(star_catalogue LIBRARIES Larmor::flight)
larmor_add_fuzz_target(camera_image LIBRARIES larmor_star_camera)
