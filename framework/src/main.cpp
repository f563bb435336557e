// The larmor command: runs, validates and describes pipelines of plugin stages. Other
// subcommands (`larmor field`, `larmor simulate`) come from plugins (larmor/command.hpp): the
// host knows no physics.

#include <fmt/chrono.h>
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <csignal>
#include <fstream>
#include <iostream>
#include <thread>

#include "commands.hpp"
#include "describe.hpp"
#include "larmor/csv.hpp"
#include "larmor/version.hpp"
#include "pipeline.hpp"
#include "plugin_loader.hpp"
#include "runner.hpp"
#include "sanitizer_suppressions.hpp"

namespace fs = std::filesystem;
using namespace larmor::host;

namespace {

std::string version_text() {
  return fmt::format("larmor {} (SDK core {}, ABI {})", LARMOR_HOST_VERSION, larmor::sdk_version(),
                     LARMOR_SDK_ABI_TAG);
}

struct CommonOptions {
  std::vector<std::string> plugin_paths;
  bool verbose = false;
};

void add_common(CLI::App& command, CommonOptions& options) {
  command.set_version_flag("--version", version_text());
  command.add_option("--plugin-path", options.plugin_paths,
                     "extra plugin folder, searched after LARMOR_PLUGIN_PATH (repeatable)");
  command.add_flag("-v,--verbose", options.verbose, "print debug messages and plugin warnings");
}

// Plugins are loaded before the command line is parsed, since they add subcommands; the
// --plugin-path options are read ahead for that (CLI11 then parses them again).
std::vector<fs::path> plugin_paths_of(int argc, char** argv) {
  std::vector<fs::path> extra;
  const std::string option = "--plugin-path";
  for (int i = 1; i < argc; ++i) {
    const std::string argument = argv[i];
    if (argument == option && i + 1 < argc)
      extra.emplace_back(argv[++i]);
    else if (argument.starts_with(option + "="))
      extra.emplace_back(argument.substr(option.size() + 1));
  }
  return extra;
}

// Prints a CSV table of a run folder with aligned columns; false when the file is missing.
bool print_table(const fs::path& file, std::ostream& out) {
  std::ifstream in(file);
  if (!in) return false;
  std::vector<std::vector<std::string>> rows;
  std::vector<std::size_t> widths;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    rows.push_back(larmor::split_csv_fields(line));
    widths.resize(std::max(widths.size(), rows.back().size()));
    for (std::size_t c = 0; c < rows.back().size(); ++c)
      widths[c] = std::max(widths[c], rows.back()[c].size());
  }
  out << file.filename().string() << ":\n";
  for (const auto& row : rows) {
    std::string text;
    for (std::size_t c = 0; c < row.size(); ++c)
      text += fmt::format("{:<{}}{}", row[c], widths[c], c + 1 < row.size() ? "  " : "");
    out << "  " << text << '\n';
  }
  return true;
}

fs::path default_run_folder(const std::string& name) {
  const auto now = std::chrono::floor<std::chrono::seconds>(std::chrono::system_clock::now());
  return fs::path("runs") / fmt::format("{}-{:%Y%m%dT%H%M%S}", name, now);
}

}  // namespace

int main(int argc, char** argv) {
  // A file size limit (RLIMIT_FSIZE) must fail the write that passes it, naming the file, not
  // kill the process halfway through writing the run folder.
  std::signal(SIGXFSZ, SIG_IGN);
  CLI::App app{
      "larmor: data reduction for spinning sounding-rocket payloads.\n"
      "Runs pipelines of plugin stages declared in YAML files. The subcommands run, validate,\n"
      "graph, plugins and describe are the host's; the others (such as field and simulate)\n"
      "are registered by plugins on the plugin path (LARMOR_COMMAND, larmor/command.hpp)."};
  app.set_version_flag("--version", version_text());
  app.require_subcommand(1);

  CommonOptions common;
  std::string pipeline_file;
  std::vector<std::string> overrides;

  auto* run = app.add_subcommand(
      "run",
      "validate a pipeline, then run it into a run folder. Exit codes: 0 the run succeeded; 1 a "
      "stage failed (with --keep-going: the run is partial) or the run folder could not be "
      "written; 2 the pipeline or the command line is invalid; 3 a stage ran past --stage-timeout "
      "and did not stop within --stop-grace");
  std::string out_dir;
  run->add_option("pipeline", pipeline_file, "pipeline YAML file")
      ->required()
      ->check(CLI::ExistingFile);
  run->add_option("--set", overrides,
                  "override STAGE.PARAM=VALUE or swap STAGE.use=TYPE (repeatable)");
  run->add_option("--out", out_dir, "run folder (default: runs/NAME-YYYYMMDDTHHMMSS)");
  std::vector<std::string> printed;
  bool keep_going = false;
  run->add_flag("--keep-going", keep_going,
                "after a stage fails, still run every stage whose inputs exist and write their "
                "products; the run is marked partial and larmor exits with 1");
  std::size_t jobs = std::max(1u, std::thread::hardware_concurrency());
  run->add_option("--jobs,-j", jobs,
                  "stages run at once (a stage starts when the stages it reads from have "
                  "finished; 1: one after another in pipeline order)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  double stage_timeout_s = 0;
  run->add_option("--stage-timeout", stage_timeout_s,
                  "time limit of each stage, in s (0: none): a stage running longer is asked to "
                  "stop and fails with its id and the limit in the message")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  double stop_grace_s = 10;
  run->add_option("--stop-grace", stop_grace_s,
                  "s a stage past its time limit has to stop; one that has not stopped by then "
                  "ends the run: the log and provenance.json are written, no product of the "
                  "unfinished stages, and larmor exits with 3")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  bool timings = false;
  run->add_flag("--timings", timings,
                "print each stage's wall time (s), the time spent writing products and the "
                "total, after the run");
  run->add_option("--print", printed,
                  "print an output table after the run, as STAGE.OUTPUT (e.g. summary.summary)");
  add_common(*run, common);

  auto* validate = app.add_subcommand("validate", "check a pipeline without running anything");
  bool resolved_flag = false;
  validate->add_option("pipeline", pipeline_file, "pipeline YAML file")
      ->required()
      ->check(CLI::ExistingFile);
  validate->add_option("--set", overrides, "override STAGE.PARAM=VALUE or swap STAGE.use=TYPE");
  validate->add_flag("--resolved", resolved_flag,
                     "print the final configuration and where each value came from");
  add_common(*validate, common);

  auto* graph = app.add_subcommand("graph", "print a pipeline's stage graph as Graphviz DOT");
  graph->add_option("pipeline", pipeline_file, "pipeline YAML file")
      ->required()
      ->check(CLI::ExistingFile);
  graph->add_option("--set", overrides, "override STAGE.PARAM=VALUE or swap STAGE.use=TYPE");
  add_common(*graph, common);

  auto* plugins =
      app.add_subcommand("plugins", "list every stage type with its ports and parameters");
  add_common(*plugins, common);

  auto* describe = app.add_subcommand("describe", "describe one stage type");
  std::string stage_type;
  describe->add_option("stage", stage_type, "stage type, e.g. telemetry.flight_folder")->required();
  add_common(*describe, common);

  StageRegistry registry;
  const auto read_ahead = plugin_paths_of(argc, argv);
  registry.load_path(plugin_path(read_ahead));
  std::vector<std::string> refused;
  std::vector<std::unique_ptr<CommandLine>> plugin_commands;
  for (const auto& [name, loaded] : registry.commands()) {
    const auto& builtin = builtin_command_names();
    if (std::find(builtin.begin(), builtin.end(), name) != builtin.end()) {
      refused.push_back(fmt::format("command '{}' of {} is ignored: larmor has its own", name,
                                    loaded.plugin_file.string()));
      continue;
    }
    try {
      plugin_commands.push_back(std::make_unique<CommandLine>(app, loaded));
    } catch (const std::exception& e) {  // a command whose options cannot be declared
      refused.push_back(fmt::format("command '{}' of {} is ignored: {}", name,
                                    loaded.plugin_file.string(), e.what()));
      continue;
    }
    plugin_commands.back()->app().group("Subcommands of plugins");
    add_common(plugin_commands.back()->app(), common);
  }

  CLI11_PARSE(app, argc, argv);
  // Folders the read-ahead missed (`--plugin-path A B`) still give their stages.
  std::vector<fs::path> missed;
  for (const auto& folder : common.plugin_paths)
    if (std::find(read_ahead.begin(), read_ahead.end(), fs::path(folder)) == read_ahead.end())
      missed.emplace_back(folder);
  registry.load_path(missed);

  const auto show_warnings = [&](bool always) {
    if (!always && !common.verbose) return;
    for (const auto& warning : registry.warnings()) std::cerr << "warning: " << warning << '\n';
    for (const auto& warning : refused) std::cerr << "warning: " << warning << '\n';
  };
  try {
    if (plugins->parsed()) {
      show_warnings(true);
      print_stage_list(registry, std::cout);
      return 0;
    }
    show_warnings(false);
    if (describe->parsed()) {
      if (const auto* stage = registry.find(stage_type)) {
        print_stage(*stage, std::cout);
        return 0;
      }
      std::cerr << fmt::format("error: unknown stage type '{}'{}\n", stage_type,
                               closest_hint(stage_type, registry.type_names()));
      return 2;
    }
    for (auto& command : plugin_commands)
      if (command->app().parsed()) {
        HostServices host(command->app().get_name(), registry, common.verbose, std::cin, std::cout,
                          std::cerr);
        return command->run(host);
      }
    Diagnostics problems;
    auto pipeline = load_pipeline(pipeline_file, overrides, registry, problems);
    if (!pipeline) {
      print_load_problems(pipeline_file, problems, registry, std::cerr);
      return 2;
    }
    if (validate->parsed()) {
      if (resolved_flag)
        print_resolved(*pipeline, std::cout);
      else
        std::cout << fmt::format("{}: ok ({} stages, {} outputs)\n", pipeline_file,
                                 pipeline->stages.size(), pipeline->outputs.size());
      return 0;
    }
    if (graph->parsed()) {
      print_graph(*pipeline, std::cout);
      return 0;
    }
    RunOptions options;
    options.run_folder =
        out_dir.empty() ? default_run_folder(pipeline->spec.name) : fs::path(out_dir);
    options.overrides = overrides;
    options.verbose = common.verbose;
    options.keep_going = keep_going;
    options.jobs = jobs;
    options.command_line.assign(argv, argv + argc);
    options.stage_timeout_s = stage_timeout_s;
    options.stop_grace_s = stop_grace_s;
    const auto result = run_pipeline(*pipeline, options);
    if (!report_run(result, options, std::cerr)) return 1;
    std::cout << fmt::format("run folder: {}\n",
                             fs::absolute(options.run_folder).lexically_normal().string());
    if (timings) print_timings(result, std::cout);
    for (const auto& product : printed)
      if (!print_table(options.run_folder / (product + ".csv"), std::cout)) {
        std::cerr << fmt::format("error: --print {}: the run wrote no table {}.csv\n", product,
                                 product);
        return result.ok ? 2 : 1;
      }
    // A document (a report page) is what a person opens next: its path is the last line.
    for (const auto& document : result.documents)
      std::cout << fmt::format("report: {}\n", fs::absolute(document).lexically_normal().string());
    return result.ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 1;
  }
}
