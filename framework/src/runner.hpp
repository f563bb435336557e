#pragma once
// Running a resolved pipeline: stages in dependency order (up to RunOptions::jobs at once, each
// as soon as the stages it reads from have finished), products owned by the store, then the
// run folder (products, provenance.json, larmor.log), written into a staging folder beside it
// and published in one atomic step (runner.cpp says how), so a killed run leaves the previous
// run folder or the complete new one. A stage that throws stops the run and no product is
// written; with keep_going every stage whose inputs exist still runs, its products are written
// as it finishes, and provenance.json, rewritten after each stage, says the run is partial
// and lists each failure and the stages not finished.

#include <filesystem>
#include <string>
#include <string_view>

#include "pipeline.hpp"

namespace larmor::host {

struct RunOptions {
  std::filesystem::path run_folder;
  std::vector<std::string> overrides;  // for provenance
  bool verbose = false;
  bool keep_going = false;
  // Stages run at once: a stage starts when every stage it reads from has finished.
  // 1 runs them one after another in pipeline order.
  std::size_t jobs = 1;
  std::vector<std::string> command_line;  // the arguments as given, for provenance
  // A stage running longer than this (s) is asked to stop (StageContext::stop_requested); 0:
  // no limit. One that has not returned stop_grace_s later ends the process with
  // kExitStageDidNotStop, after the run folder is written as for a failed run.
  double stage_timeout_s = 0;
  double stop_grace_s = 10;
};

// The exit code of a run that a stage did not let stop (RunOptions::stage_timeout_s).
inline constexpr int kExitStageDidNotStop = 3;

struct StageProblem {
  std::string stage;
  std::string message;
};

// Wall time of one stage's run() and the check of its outputs.
struct StageTiming {
  std::string stage, type;
  double seconds = 0;
};

struct RunResult {
  bool ok = false;
  std::string failed_stage;  // the first failure
  std::string message;
  std::vector<StageProblem> failures;
  std::vector<StageProblem> skipped;  // not run: an input came from a failed stage
  std::vector<std::filesystem::path> written;
  // The documents among them (document.hpp, e.g. a report page), for the command line to
  // name last.
  std::vector<std::filesystem::path> documents;
  std::vector<StageTiming> timings;  // every stage that ran, in run order
  double write_seconds = 0;          // writing the products into the run folder
  double total_seconds = 0;          // the whole run, from the first stage to provenance.json
};

// A table of the run's stage times (stage, type, s) with the write time and the total.
void print_timings(const RunResult& result, std::ostream& out);

RunResult run_pipeline(ResolvedPipeline& pipeline, const RunOptions& options);

// A table a stage wrote must follow the schema its output declares (names, types, units, flag
// bits); throws std::logic_error naming the stage type, the output and every departure.
void check_output_schema(std::string_view stage_type,
                         const OutputBase& output,
                         const Product& product);

// SHA-256 of a file as lowercase hex; empty when the file cannot be read.
std::string sha256_of_file(const std::filesystem::path& file);

}  // namespace larmor::host
