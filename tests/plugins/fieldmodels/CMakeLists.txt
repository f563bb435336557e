# Field-model plugin tests: the spherical-harmonic models and their readers; the dipole,
# perturbations and composition; the model comparison.
foreach(test_name test_models test_perturbations test_compare)
  add_executable(${test_name} ${test_name}.cpp)
  target_link_libraries(${test_name} PRIVATE larmor_test_support GTest::gtest_main)
  add_dependencies(${test_name} fieldmodels)
  gtest_discover_tests(${test_name})
endforeach()
target_compile_definitions(test_models PRIVATE LARMOR_SOURCE_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
# A field-model format only this test knows, registered from its own file.
target_sources(test_models PRIVATE toy_format_reader.cpp)
# The comparison's column keys.
target_include_directories(test_compare PRIVATE ${PROJECT_SOURCE_DIR}/plugins/fieldmodels)

# The comparison pipeline end to end on the 1978 trajectory.
add_test(NAME cli_runs_the_field_model_comparison
  COMMAND $<TARGET_FILE:larmor> run ${PROJECT_SOURCE_DIR}/pipelines/compare-field-models.yaml
          --out ${CMAKE_CURRENT_BINARY_DIR}/compare-run)
set_tests_properties(cli_runs_the_field_model_comparison PROPERTIES
  PASS_REGULAR_EXPRESSION "with_sheets.model \\(IGRF-12 \\(casacore\\) \\+ 2 perturbations\\).*run folder: .*compare-run")
