#include "commands.hpp"

#include <fmt/format.h>

#include <iostream>

#include "pipeline.hpp"

namespace larmor::host {

namespace fs = std::filesystem;

void print_load_problems(const std::string& file,
                         const Diagnostics& problems,
                         const StageRegistry& registry,
                         std::ostream& err) {
  for (const auto& problem : problems) err << problem.text() << '\n';
  err << fmt::format("{}: {} problem{} found; nothing was run\n", file, problems.size(),
                     problems.size() == 1 ? "" : "s");
  std::vector<std::string> searched;
  for (const auto& folder : registry.searched()) searched.push_back(folder.string());
  err << fmt::format(
      "note: plugin folders searched: {}\n",
      searched.empty() ? std::string("none") : fmt::format("{}", fmt::join(searched, ", ")));
  for (const auto& warning : registry.warnings())
    if (warning.find("does not exist") == std::string::npos) err << "note: " << warning << '\n';
}

bool report_run(const RunResult& result, const RunOptions& options, std::ostream& err) {
  if (result.ok) return true;
  if (!options.keep_going) {
    if (result.failed_stage.starts_with('('))  // not a stage: the run folder could not be written
      err << fmt::format("error: {}\n", result.message);
    else
      err << fmt::format("error: stage '{}' failed: {}\nrun folder (log only): {}\n",
                         result.failed_stage, result.message, options.run_folder.string());
    return false;
  }
  for (const auto& failure : result.failures)
    err << fmt::format("error: stage '{}' failed: {}\n", failure.stage, failure.message);
  for (const auto& skipped : result.skipped)
    err << fmt::format("note: stage '{}' {}\n", skipped.stage, skipped.message);
  err << fmt::format("partial run: {} products written to {}\n", result.written.size(),
                     options.run_folder.string());
  return true;
}

namespace {

// A stage run by a command: its messages go to standard error, as standard output is the
// command's data.
class CommandContext final : public StageContext {
 public:
  CommandContext(std::string id, bool verbose, std::ostream& err)
      : id_(std::move(id)), verbose_(verbose), err_(err) {}
  [[nodiscard]] std::string_view stage_id() const override { return id_; }
  void log(LogLevel level, std::string message) override {
    if (level == LogLevel::debug && !verbose_) return;
    const char* prefix = level == LogLevel::warning ? "warning: "
                         : level == LogLevel::error ? "error: "
                                                    : "";
    err_ << prefix << message << '\n';
  }
  void progress(double) override {}
  void record_input_file(const fs::path&) override {}

 private:
  std::string id_;
  bool verbose_;
  std::ostream& err_;
};

}  // namespace

HostServices::HostServices(std::string command_name,
                           const StageRegistry& registry,
                           bool verbose,
                           std::istream& in,
                           std::ostream& out,
                           std::ostream& err)
    : command_name_(std::move(command_name)),
      registry_(registry),
      verbose_(verbose),
      in_(in),
      out_(out),
      err_(err) {}

std::unique_ptr<Stage> HostServices::configured_stage(const std::string& type,
                                                      const std::vector<std::string>& settings) {
  const auto* loaded = registry_.find(type);
  if (loaded == nullptr)
    throw CommandError(
        fmt::format("unknown stage type '{}'{}", type, closest_hint(type, registry_.type_names())));
  std::vector<ParamSetting> parsed;
  for (const auto& setting : settings) {
    const auto equals = setting.find('=');
    if (equals == std::string::npos || equals == 0)
      throw CommandError(fmt::format("--set '{}': expected PARAM=VALUE", setting));
    // Located as `larmor run`'s overrides are, so a relative path is relative to the
    // current folder.
    const Location where{"--set " + setting, 0, 0};
    parsed.push_back({setting.substr(0, equals), {setting.substr(equals + 1), where}, where});
  }
  Diagnostics problems;
  auto stage = configure_stage(*loaded, "larmor " + command_name_, parsed, Location{},
                               fs::current_path(), problems);
  if (!problems.empty()) {
    std::vector<std::string> lines;
    for (const auto& problem : problems)
      lines.push_back(problem.where.file.empty()
                          ? problem.message
                          : fmt::format("{}: {}", problem.where.text(), problem.message));
    throw CommandError(fmt::format("{}", fmt::join(lines, "\nerror: ")));
  }
  return std::move(stage.instance);
}

void HostServices::run_stage(Stage& stage) {
  CommandContext context(command_name_, verbose_, err_);
  stage.run(context);
}

int HostServices::run_pipeline(const fs::path& file,
                               const std::vector<std::string>& overrides,
                               const fs::path& run_folder) {
  Diagnostics problems;
  auto pipeline = load_pipeline(file, overrides, registry_, problems);
  if (!pipeline) {
    print_load_problems(file.string(), problems, registry_, err_);
    return 2;
  }
  RunOptions options;
  options.run_folder = run_folder;
  options.overrides = overrides;
  options.verbose = verbose_;
  return report_run(host::run_pipeline(*pipeline, options), options, err_) ? 0 : 1;
}

fs::path HostServices::pipeline_folder() const {
  return host::pipeline_folder();
}

const std::vector<std::string>& builtin_command_names() {
  static const std::vector<std::string> names{"run", "validate", "graph", "plugins", "describe"};
  return names;
}

namespace {
// "-r,--rates" is looked up as "--rates"; "input" as "input".
std::string key_of(const std::string& name) {
  const auto comma = name.rfind(',');
  return comma == std::string::npos ? name : name.substr(comma + 1);
}
}  // namespace

CommandLine::CommandLine(CLI::App& parent, const LoadedCommand& loaded)
    : command_(loaded.info.create()), options_(command_->options()) {
  app_ = parent.add_subcommand(loaded.info.name, loaded.info.doc);
  try {
    declare_options();
  } catch (...) {  // e.g. a malformed option name: the command is not offered at all
    parent.remove_subcommand(app_);
    throw;
  }
}

void CommandLine::declare_options() {
  for (const auto& option : options_) {
    const auto key = key_of(option.name);
    CLI::Option* added = nullptr;
    switch (option.kind) {
      case OptionKind::value:
        values_[key] = option.default_value.value_or("");
        added = app_->add_option(option.name, values_[key], option.doc);
        if (option.default_value) added->capture_default_str();
        break;
      case OptionKind::list:
        added = app_->add_option(option.name, lists_[key], option.doc);
        break;
      case OptionKind::flag:
        flags_[key] = false;
        added = app_->add_flag(option.name, flags_[key], option.doc);
        break;
    }
    if (option.required) added->required();
  }
}

int CommandLine::run(CommandHost& host) {
  CommandArguments arguments;
  for (const auto& option : options_) {
    const auto key = key_of(option.name);
    const bool given = app_->count(option.name.starts_with("-") ? key : option.name) > 0;
    switch (option.kind) {
      case OptionKind::value:
        arguments.set_value(key, values_.at(key), given);
        break;
      case OptionKind::list:
        arguments.set_list(key, lists_.at(key));
        break;
      case OptionKind::flag:
        arguments.set_flag(key, flags_.at(key));
        break;
    }
  }
  try {
    return command_->run(arguments, host);
  } catch (const CommandError& e) {
    host.err() << "error: " << e.what() << '\n';
    return 2;
  }
}

}  // namespace larmor::host
