#pragma once
// Test support: the build tree's plugins, a context that records what a stage logs, and a
// way to run one stage on given inputs exactly as the host does.

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "larmor/sdk.hpp"
#include "plugin_loader.hpp"
#include "runner.hpp"

namespace larmor::harness {

// The registry of the build tree's plugins (loaded once per test binary).
const host::StageRegistry& build_registry();

class RecordingContext final : public StageContext {
 public:
  std::vector<std::pair<LogLevel, std::string>> messages;
  std::vector<std::filesystem::path> files;
  [[nodiscard]] std::string_view stage_id() const override { return "test"; }
  void log(LogLevel level, std::string message) override { messages.emplace_back(level, message); }
  void progress(double) override {}
  void record_input_file(const std::filesystem::path& file) override { files.push_back(file); }
  // Every message joined by newlines.
  [[nodiscard]] std::string text() const;
};

using Products = std::map<std::string, std::shared_ptr<const Product>>;

// Creates a stage of `type`, assigns `params` (YAML scalar text) and binds `inputs`, runs it
// and returns its outputs by name. Throws on an unknown type, parameter or input.
Products run_stage(const std::string& type,
                   const std::map<std::string, std::string>& params,
                   const Products& inputs,
                   RecordingContext& context);

// The same for a stage with list inputs: each named input is bound to every product of its
// list, in order, with sources "input[0]", "input[1]", ...
using ProductLists = std::map<std::string, std::vector<std::shared_ptr<const Product>>>;
Products run_stage_with_lists(const std::string& type,
                              const std::map<std::string, std::string>& params,
                              const ProductLists& inputs,
                              RecordingContext& context);

// Runs a plugin command as `larmor ARGUMENTS...` would (arguments[0] is the command's name),
// through the host's own CommandLine and HostServices, with `input` as standard input.
struct CommandResult {
  int code = 0;
  std::string out, errors;
};
CommandResult run_command(const std::vector<std::string>& arguments, const std::string& input = {});

// Runs a pipeline file with `--set`-style overrides into a fresh folder
// temp_directory_path()/larmor-NAME-PID, as `larmor run` does (`jobs` stages at once). A
// pipeline that does not resolve throws std::runtime_error with every problem; a run that fails
// returns result.ok false with the stage and message.
struct PipelineRun {
  std::filesystem::path folder;
  host::RunResult result;
};
PipelineRun run_pipeline_file(const std::filesystem::path& pipeline,
                              const std::vector<std::string>& overrides,
                              const std::string& name,
                              std::size_t jobs = 1);

// The rows of a CSV file (a product in a run folder) as maps of column -> text.
std::vector<std::map<std::string, std::string>> csv_rows(const std::filesystem::path& file);

template <class T>
const T& product(const Products& products, const std::string& name) {
  return dynamic_cast<const T&>(*products.at(name));
}

}  // namespace larmor::harness
