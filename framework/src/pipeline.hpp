#pragma once
// Pipeline files: parsing, overrides and validation against the loaded stage types.
//
//   larmor: 1                       # format version
//   name: per-spin-field
//   stages:
//     flight: { use: telemetry.flight_folder, with: { path: ../tests/data/example-flight } }
//     field:  { use: magnetometer.per_spin_elliptic, in: { spins: timing.spins } }
//   outputs: [field.per_spin]       # optional; default: every output of every stage
//
// Validation checks the whole pipeline before any stage runs and reports every problem.

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "diagnostics.hpp"
#include "larmor/stage.hpp"
#include "plugin_loader.hpp"

namespace larmor::host {

inline constexpr int pipeline_format_version = 1;

struct Sourced {
  std::string value;
  Location where;
};

struct StageSpec {
  std::string id;
  Location where;  // of the id
  std::optional<Sourced> use;
  std::vector<std::pair<std::string, Sourced>> params;  // name -> value, in file order
  std::map<std::string, Location> param_name_where;
  std::vector<std::pair<std::string, Sourced>> inputs;  // port -> "stage.output"
  std::map<std::string, Location> input_name_where;
  std::set<std::string> listed_inputs;  // inputs written as a YAML list
};

struct PipelineSpec {
  std::filesystem::path file;
  std::string name;
  std::vector<StageSpec> stages;
  std::optional<std::vector<Sourced>> outputs;
  [[nodiscard]] StageSpec* find(const std::string& id);
  [[nodiscard]] std::filesystem::path folder() const { return file.parent_path(); }
};

// Reads a pipeline file; structural problems go to `problems`.
PipelineSpec parse_pipeline(const std::filesystem::path& file, Diagnostics& problems);

// Applies `--set STAGE.PARAM=VALUE` and `--set STAGE.use=TYPE` overrides.
void apply_overrides(PipelineSpec& spec,
                     const std::vector<std::string>& overrides,
                     Diagnostics& problems);

struct ResolvedParam {
  std::string name;
  std::string value;
  std::string source;  // "file:line:column", "--set", or "default"
};

struct Connection {
  std::string input;  // port name of this stage
  std::string from_stage;
  std::string from_output;
};

struct ResolvedStage {
  std::string id;
  std::string type;
  std::string type_source;
  const LoadedStage* loaded = nullptr;
  std::unique_ptr<Stage> instance;
  std::vector<ResolvedParam> params;
  std::vector<Connection> connections;
};

struct ResolvedPipeline {
  PipelineSpec spec;
  std::vector<ResolvedStage> stages;                         // in dependency order
  std::vector<std::pair<std::string, std::string>> outputs;  // stage id, output name
};

// Validates everything; returns the resolved pipeline when there is no problem.
std::optional<ResolvedPipeline> resolve_pipeline(PipelineSpec spec,
                                                 const StageRegistry& registry,
                                                 Diagnostics& problems);

// The one way a pipeline file is loaded (`larmor run`, `validate`, `graph`, plugin commands,
// tests): parse, apply the overrides, resolve. Every problem goes to `problems`; the pipeline
// comes back only when there is none.
std::optional<ResolvedPipeline> load_pipeline(const std::filesystem::path& file,
                                              const std::vector<std::string>& overrides,
                                              const StageRegistry& registry,
                                              Diagnostics& problems);

// One parameter's text for a stage, and where it came from.
struct ParamSetting {
  std::string name;
  Sourced value;
  Location name_where;
};

struct ConfiguredStage {
  std::unique_ptr<Stage> instance;
  std::vector<ResolvedParam> params;  // given ones in order, then the defaults
};

// The one way the host gives a new stage its parameters (pipeline files and --set, plugin
// commands, the test harness). A path parameter's relative value is relative to the current
// folder when it came from `--set ...`, else to `relative_to` (the pipeline file's folder); a
// bad value says what was expected and what was given; a required parameter left unset is a
// problem at `stage_where`. Messages start with `subject` ("stage 'flight'").
ConfiguredStage configure_stage(const LoadedStage& loaded,
                                const std::string& subject,
                                const std::vector<ParamSetting>& settings,
                                const Location& stage_where,
                                const std::filesystem::path& relative_to,
                                Diagnostics& problems);

}  // namespace larmor::host
