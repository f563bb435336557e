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

# The committed example flight is exactly what the generator makes from the forward model.
add_test(NAME example_flight_is_reproducible
  COMMAND sh -c "rm -rf \"$1\" && \"$2\" \"$1\" >/dev/null && diff -r \"$1\" \"$3\""
          _ ${CMAKE_CURRENT_BINARY_DIR}/example-flight-regenerated
          $<TARGET_FILE:larmor-make-example-flight> ${CMAKE_CURRENT_SOURCE_DIR}/data/example-flight)

# The command line end to end: the main job runs and says where its run folder is.
add_test(NAME cli_runs_the_per_spin_pipeline
  COMMAND $<TARGET_FILE:larmor> run ${PROJECT_SOURCE_DIR}/pipelines/per-spin-field.yaml
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli-run)
set_tests_properties(cli_runs_the_per_spin_pipeline PROPERTIES
  PASS_REGULAR_EXPRESSION "run folder: .*cli-run")
add_test(NAME cli_validate_resolved_names_sources
  COMMAND $<TARGET_FILE:larmor> validate --resolved ${PROJECT_SOURCE_DIR}/pipelines/per-spin-field.yaml
          --set field.B0_nT=9900)
set_tests_properties(cli_validate_resolved_names_sources PROPERTIES
  PASS_REGULAR_EXPRESSION "B0_nT: 9900 +# --set field.B0_nT=9900")
add_test(NAME cli_graph_is_dot
  COMMAND $<TARGET_FILE:larmor> graph ${PROJECT_SOURCE_DIR}/pipelines/per-spin-field.yaml)
set_tests_properties(cli_graph_is_dot PROPERTIES
  PASS_REGULAR_EXPRESSION "\"timing\" -> \"field\" \\[label=\"spins -> spins\"\\]")
# `larmor simulate` writes a complete flight folder that the reduction pipeline then reads.
add_test(NAME cli_simulates_and_reduces_a_flight_folder
  COMMAND sh -c "rm -rf \"$2\" && \"$1\" simulate --out \"$2\" >/dev/null && \"$1\" run \"$3\" --set flight.path=\"$2\" --out \"$2.reduced\" --print summary.summary"
          _ $<TARGET_FILE:larmor> ${CMAKE_CURRENT_BINARY_DIR}/simulated-flight
          ${PROJECT_SOURCE_DIR}/pipelines/reduce-flight.yaml)
set_tests_properties(cli_simulates_and_reduces_a_flight_folder PROPERTIES
  PASS_REGULAR_EXPRESSION "Bg_rms_vs_truth +nT +report\\.per_spin_scores +measured +0\\.[0-9]+ +0 +0\\.[0-9]")
# A flight without coning (rho = 0) reduces completely, without --keep-going: both coning
# stages report rho as an upper limit and their rates as undetermined, theta_c runs, and the
# spin phase gives CRA + SRA and omega_s + omega_c while CRA, SRA, omega_s are undetermined.
add_test(NAME cli_reduces_a_flight_without_coning
  COMMAND sh -c "rm -rf \"$2\" \"$2.reduced\" && \"$1\" simulate \"$3\" --out \"$2\" >/dev/null && { \"$1\" run \"$4\" --set flight.path=\"$2\" --out \"$2.reduced\" >/dev/null 2>&1 && cd \"$2.reduced\" && cat extrema.quantities.csv coning.quantities.csv theta_c.quantities.csv spin.quantities.csv; }"
          _ $<TARGET_FILE:larmor> ${CMAKE_CURRENT_BINARY_DIR}/no-coning-flight
          ${PROJECT_SOURCE_DIR}/pipelines/scenarios/no-coning.yaml
          ${PROJECT_SOURCE_DIR}/pipelines/reduce-flight.yaml)
set_tests_properties(cli_reduces_a_flight_without_coning PROPERTIES
  PASS_REGULAR_EXPRESSION "rho_0,,deg,,,upper_limit,0\\.0[0-9]+,magnetometer\\.coning_extrema.*omega_c,,deg/s,,,undetermined,,magnetometer\\.coning_extrema.*rho_0,,deg,,,upper_limit,0\\.0[0-9]+,magnetometer\\.coning_fit.*omega_theta,,deg/s,,,undetermined,,magnetometer\\.coning_fit.*theta_c_0,,deg,45\\.[0-9]+,[0-9.e-]+,measured,,magnetometer\\.theta_c.*CRA,200,deg,,,undetermined,,magnetometer\\.spin_phase.*CRA_plus_SRA,200,deg,[0-9.]+,,measured.*omega_s_plus_omega_c,200,deg/s,89[0-9.]+,,measured")
# `larmor run --timings` reports every stage's time and the run's total.
add_test(NAME cli_run_prints_stage_timings
  COMMAND $<TARGET_FILE:larmor> run ${PROJECT_SOURCE_DIR}/pipelines/per-spin-field.yaml
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli-timings --timings)
set_tests_properties(cli_run_prints_stage_timings PROPERTIES
  PASS_REGULAR_EXPRESSION "field +magnetometer\\.per_spin_elliptic +[0-9]+\\.[0-9][0-9][0-9]\n.*\\(run\\) +[0-9]+\\.[0-9][0-9][0-9]")
