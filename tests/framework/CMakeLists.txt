# Stages for the host's own tests, in a folder of their own so no run picks them up.
set(LARMOR_TEST_STAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/test_stage_plugins)
larmor_add_plugin(test_stages SOURCES test_stages/test_stages.cpp
                  OUTPUT_DIRECTORY ${LARMOR_TEST_STAGE_DIR})

add_executable(test_framework test_bad_pipelines.cpp test_run.cpp test_field_command.cpp
               test_documents.cpp test_faults.cpp)
target_link_libraries(test_framework PRIVATE larmor_test_support GTest::gtest_main)
target_compile_definitions(test_framework PRIVATE
  LARMOR_BAD_PIPELINE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/bad_pipelines"
  LARMOR_TEST_PIPELINE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/pipelines"
  LARMOR_TEST_STAGE_DIR="${LARMOR_TEST_STAGE_DIR}"
  LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_framework telemetry magnetometer fieldmodels simulation test_stages)
# The bad-pipeline cases are listed from the folder when ctest runs, so a new file counts.
gtest_discover_tests(test_framework DISCOVERY_MODE PRE_TEST)

# `larmor run --keep-going` through the command line: exit code 1, the run marked partial, the
# products of the stages that could run written, none of the failed stage's.
add_test(NAME cli_keep_going_writes_what_could_run
  COMMAND sh -c "rm -rf \"$4\"; \"$1\" run \"$2\" --keep-going --plugin-path \"$3\" --out \"$4\"; test $? -eq 1 && grep -q '\"status\": \"partial\"' \"$4/provenance.json\" && test -f \"$4/good.table.csv\" && test -f \"$4/after_good.copy.csv\" && test ! -e \"$4/broken.table.csv\""
          _ $<TARGET_FILE:larmor> ${CMAKE_CURRENT_SOURCE_DIR}/pipelines/keep-going.yaml
          ${LARMOR_TEST_STAGE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli-keep-going)
# Without it the same run writes nothing and exits with 1.
add_test(NAME cli_without_keep_going_writes_nothing
  COMMAND sh -c "rm -rf \"$4\"; \"$1\" run \"$2\" --plugin-path \"$3\" --out \"$4\"; test $? -eq 1 && grep -q '\"status\": \"failed\"' \"$4/provenance.json\" && test ! -e \"$4/good.table.csv\""
          _ $<TARGET_FILE:larmor> ${CMAKE_CURRENT_SOURCE_DIR}/pipelines/keep-going.yaml
          ${LARMOR_TEST_STAGE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli-no-keep-going)
# `larmor describe` prints a table output's columns with units and optional ones, and its
# flag bits.
add_test(NAME cli_describe_prints_columns_and_flags
  COMMAND $<TARGET_FILE:larmor> describe test.writer --plugin-path ${LARMOR_TEST_STAGE_DIR})
set_tests_properties(cli_describe_prints_columns_and_flags PROPERTIES PASS_REGULAR_EXPRESSION
  "schema TestTable\n +time_s +real, s +a time\n +length_m +real, m +a length, when known \\(optional\\)\n +flag 0x1 +bad +a bad row")
# Plugin commands show in `larmor --help`, apart from the host's own.
add_test(NAME cli_help_lists_plugin_commands COMMAND $<TARGET_FILE:larmor> --help)
set_tests_properties(cli_help_lists_plugin_commands PROPERTIES PASS_REGULAR_EXPRESSION
  "Subcommands of plugins:\n +field +evaluate a field model[^\n]*\n[^\n]*\n[^\n]*\n +simulate +simulate a flight")
# A plugin command cannot take the name of one of the host's own: a warning, and `run` stays
# the host's.
add_test(NAME cli_plugin_command_cannot_replace_run
  COMMAND $<TARGET_FILE:larmor> plugins --plugin-path ${LARMOR_TEST_STAGE_DIR})
set_tests_properties(cli_plugin_command_cannot_replace_run PROPERTIES PASS_REGULAR_EXPRESSION
  "warning: command 'run' of [^\n]*larmor_test_stages.so is ignored: larmor has its own")
# CommandHost::run_pipeline runs a pipeline as `larmor run` does: the failure on standard
# error, exit code 1, nothing written; --set overrides apply (a good run gives 0).
add_test(NAME cli_command_host_runs_pipelines
  COMMAND sh -c "rm -rf \"$4\"; \"$1\" test-run-through-host \"$2\" --out \"$4\" --plugin-path \"$3\" 2>\"$4.err\"; test $? -eq 1 && grep -q \"error: stage 'broken' failed: the writer was told to fail\" \"$4.err\" && test ! -e \"$4/good.table.csv\" && \"$1\" test-run-through-host \"$2\" --set broken.fail=false --out \"$4\" --plugin-path \"$3\" | grep -q 'run_pipeline returned 0' && test -f \"$4/after_broken.copy.csv\""
          _ $<TARGET_FILE:larmor> ${CMAKE_CURRENT_SOURCE_DIR}/pipelines/keep-going.yaml
          ${LARMOR_TEST_STAGE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli-command-host)

# A stage past --stage-timeout that ignores the request to stop: the watchdog ends the run after
# --stop-grace with exit code 3, the log and a failed provenance.json written, no product;
# with --keep-going the finished stages' products stay and provenance.json is partial and names
# the stages not finished.
add_test(NAME cli_watchdog_ends_a_stage_that_does_not_stop
  COMMAND sh -c "rm -rf \"$4\"; \"$1\" run \"$2\" --plugin-path \"$3\" --out \"$4\" --set sleep.cooperates=false --stage-timeout 0.2 --stop-grace 0.3 2>\"$4.err\"; test $? -eq 3 && grep -q '\"status\": \"failed\"' \"$4/provenance.json\" && grep -q \"stage 'sleep' ran past its time limit of 0.2 s and did not stop within the grace period of 0.3 s: larmor ended the run (exit code 3)\" \"$4.err\" \"$4/provenance.json\" && test -s \"$4/larmor.log\" && test ! -e \"$4/good.table.csv\""
          _ $<TARGET_FILE:larmor> ${CMAKE_CURRENT_SOURCE_DIR}/pipelines/sleeper.yaml
          ${LARMOR_TEST_STAGE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli-watchdog)
add_test(NAME cli_watchdog_keep_going_keeps_what_finished
  COMMAND sh -c "rm -rf \"$4\"; \"$1\" run \"$2\" --keep-going --jobs 1 --plugin-path \"$3\" --out \"$4\" --set sleep.cooperates=false --stage-timeout 0.2 --stop-grace 0.3 2>/dev/null; test $? -eq 3 && grep -q '\"status\": \"partial\"' \"$4/provenance.json\" && sed -n '/\"not_finished\"/,/]/p' \"$4/provenance.json\" | grep -q '\"after_sleep\"' && test -f \"$4/good.table.csv\" && test ! -e \"$4/sleep.table.csv\""
          _ $<TARGET_FILE:larmor> ${CMAKE_CURRENT_SOURCE_DIR}/pipelines/sleeper.yaml
          ${LARMOR_TEST_STAGE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli-watchdog-keep-going)
# SIGKILL while a --keep-going run's stage runs (kill_keep_going.sh says what it checks).
add_test(NAME faults_kill_keep_going_run
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kill_keep_going.sh $<TARGET_FILE:larmor>
          ${CMAKE_CURRENT_SOURCE_DIR}/pipelines/sleeper.yaml ${LARMOR_TEST_STAGE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/kill-keep-going)
# SIGKILL of the 1978 main job at random points (kill_run.sh): a few points here; the full
# measurement (50+ points) is the same script, e.g.
#   tests/framework/kill_run.sh build/bin/larmor pipelines/poker-flat-1978.yaml /tmp/kill 60 1978
add_test(NAME faults_kill_main_job
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kill_run.sh $<TARGET_FILE:larmor>
          ${PROJECT_SOURCE_DIR}/pipelines/poker-flat-1978.yaml ${CMAKE_CURRENT_BINARY_DIR}/kill-main
          4 13)
set_tests_properties(faults_kill_main_job PROPERTIES
  PASS_REGULAR_EXPRESSION "every folder held none or all of a run's products" TIMEOUT 600)
# The main job three times (--jobs 1 with the simulation's and the star attitude fit's threads
# at 1, twice --jobs 2 with them at 2): every product's SHA-256 is the same (determinism.sh).
add_test(NAME determinism_main_job
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/determinism.sh $<TARGET_FILE:larmor>
          ${PROJECT_SOURCE_DIR}/pipelines/poker-flat-1978.yaml
          ${CMAKE_CURRENT_BINARY_DIR}/determinism flight.threads attitude.threads)
set_tests_properties(determinism_main_job PROPERTIES
  PASS_REGULAR_EXPRESSION "[0-9]+ products byte-identical" TIMEOUT 900)
