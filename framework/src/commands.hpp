#pragma once
// Subcommands that plugins register (larmor/command.hpp), and what the host does for them:
// the command line of each (declared by the command as data, parsed with CLI11 beside the
// host's own subcommands), and the CommandHost services, which go through the same pipeline
// loading, parameter assignment and running as `larmor run`.

#include <CLI/CLI.hpp>
#include <iosfwd>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "diagnostics.hpp"
#include "larmor/command.hpp"
#include "plugin_loader.hpp"
#include "runner.hpp"

namespace larmor::host {

// Prints the problems of a pipeline that did not load, the plugin folders searched and the
// plugins that failed to load (they may explain an unknown stage type).
void print_load_problems(const std::string& file,
                         const Diagnostics& problems,
                         const StageRegistry& registry,
                         std::ostream& err);

// Prints what went wrong in a run, as `larmor run` does; true when products were written
// (the run succeeded, or it was partial with keep_going).
bool report_run(const RunResult& result, const RunOptions& options, std::ostream& err);

class HostServices final : public CommandHost {
 public:
  HostServices(std::string command_name,
               const StageRegistry& registry,
               bool verbose,
               std::istream& in,
               std::ostream& out,
               std::ostream& err);

  std::unique_ptr<Stage> configured_stage(const std::string& type,
                                          const std::vector<std::string>& settings) override;
  void run_stage(Stage& stage) override;
  int run_pipeline(const std::filesystem::path& file,
                   const std::vector<std::string>& overrides,
                   const std::filesystem::path& run_folder) override;
  [[nodiscard]] std::filesystem::path pipeline_folder() const override;
  std::istream& in() override { return in_; }
  std::ostream& out() override { return out_; }
  std::ostream& err() override { return err_; }

 private:
  std::string command_name_;
  const StageRegistry& registry_;
  bool verbose_;
  std::istream& in_;
  std::ostream& out_;
  std::ostream& err_;
};

// One plugin command as a CLI11 subcommand of `parent`, its options declared from the
// command's own list.
class CommandLine {
 public:
  CommandLine(CLI::App& parent, const LoadedCommand& loaded);
  [[nodiscard]] CLI::App& app() const { return *app_; }
  // After parsing: runs the command; a CommandError is printed as "error: ..." with exit code 2.
  int run(CommandHost& host);

 private:
  void declare_options();
  std::unique_ptr<Command> command_;
  std::vector<CommandOption> options_;
  CLI::App* app_ = nullptr;
  // Storage CLI11 parses into, by the option's key (its last name); map nodes do not move.
  std::map<std::string, std::string> values_;
  std::map<std::string, std::vector<std::string>> lists_;
  std::map<std::string, bool> flags_;
};

// Names a plugin command may not take: the host's own subcommands.
const std::vector<std::string>& builtin_command_names();

}  // namespace larmor::host
