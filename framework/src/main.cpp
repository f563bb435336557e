// The larmor command: runs, validates and describes pipelines of plugin stages.

#include <fmt/chrono.h>
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>

#include "describe.hpp"
#include "field_command.hpp"
#include "larmor/csv.hpp"
#include "larmor/version.hpp"
#include "pipeline.hpp"
#include "plugin_loader.hpp"
#include "runner.hpp"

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

StageRegistry load_registry(const CommonOptions& options, bool show_warnings) {
  StageRegistry registry;
  std::vector<fs::path> extra(options.plugin_paths.begin(), options.plugin_paths.end());
  registry.load_path(plugin_path(extra));
  if (show_warnings || options.verbose)
    for (const auto& warning : registry.warnings()) std::cerr << "warning: " << warning << '\n';
  return registry;
}

// Parses, overrides and validates; prints every problem. Empty when there were problems.
std::optional<ResolvedPipeline> load_pipeline(const std::string& file,
                                              const std::vector<std::string>& overrides,
                                              const StageRegistry& registry) {
  Diagnostics problems;
  auto spec = parse_pipeline(file, problems);
  if (problems.empty()) apply_overrides(spec, overrides, problems);
  std::optional<ResolvedPipeline> resolved;
  if (problems.empty()) resolved = resolve_pipeline(std::move(spec), registry, problems);
  for (const auto& problem : problems) std::cerr << problem.text() << '\n';
  if (!problems.empty()) {
    std::cerr << fmt::format("{}: {} problem{} found; nothing was run\n", file, problems.size(),
                             problems.size() == 1 ? "" : "s");
    std::vector<std::string> searched;
    for (const auto& folder : registry.searched()) searched.push_back(folder.string());
    std::cerr << fmt::format(
        "note: plugin folders searched: {}\n",
        searched.empty() ? std::string("none") : fmt::format("{}", fmt::join(searched, ", ")));
    // Plugins that failed to load may explain an unknown stage type.
    for (const auto& warning : registry.warnings())
      if (warning.find("does not exist") == std::string::npos)
        std::cerr << "note: " << warning << '\n';
  }
  return resolved;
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
  CLI::App app{
      "larmor: data reduction for spinning sounding-rocket payloads.\n"
      "Runs pipelines of plugin stages declared in YAML files."};
  app.set_version_flag("--version", version_text());
  app.require_subcommand(1);

  CommonOptions common;
  std::string pipeline_file;
  std::vector<std::string> overrides;

  auto* run = app.add_subcommand("run", "validate a pipeline, then run it into a run folder");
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

  auto* simulate = app.add_subcommand(
      "simulate",
      "simulate a flight: runs the simulation pipeline (simulate-1978.yaml: field model,\n"
      "trajectory, current sheets, magnetometer counts) on a scenario and writes the flight\n"
      "folder (formats.md) with its truth files");
  std::string scenario_file = "scenarios/poker-flat-1978.yaml";
  std::string simulation_pipeline = "simulate-1978.yaml";
  std::string flight_folder;
  simulate
      ->add_option("scenario", scenario_file,
                   "scenario YAML (relative names are looked up in the pipeline folder too)")
      ->capture_default_str();
  simulate->add_option("--out", flight_folder, "flight folder to write")->required();
  simulate
      ->add_option("--pipeline", simulation_pipeline,
                   "simulation pipeline; its stages 'flight' and 'sim' read the scenario")
      ->capture_default_str();
  simulate->add_option("--set", overrides, "override STAGE.PARAM=VALUE of the pipeline");
  add_common(*simulate, common);

  auto* field = app.add_subcommand(
      "field",
      "evaluate a field model at points: reads year,lat_deg,lon_deg,height_m rows (decimal\n"
      "year UTC; WGS84 geodetic degrees; metres above the ellipsoid), writes\n"
      "X_nT,Y_nT,Z_nT,H_nT,F_nT,I_deg,D_deg (north, east, down; dip; declination)");
  FieldCommandOptions field_options;
  field->add_option("input", field_options.input, "CSV file of points, or - for standard input")
      ->capture_default_str();
  field
      ->add_option("--model", field_options.model_type,
                   "field-model stage type (see `larmor plugins`)")
      ->capture_default_str();
  field->add_option("--set", field_options.settings,
                    "set a parameter of the model stage, PARAM=VALUE (repeatable)");
  field->add_flag("--rates", field_options.rates,
                  "add the secular variation: nT/yr and deg/yr of each element");
  add_common(*field, common);

  CLI11_PARSE(app, argc, argv);

  try {
    if (plugins->parsed()) {
      auto registry = load_registry(common, true);
      print_stage_list(registry, std::cout);
      return 0;
    }
    if (describe->parsed()) {
      auto registry = load_registry(common, false);
      if (const auto* stage = registry.find(stage_type)) {
        print_stage(*stage, std::cout);
        return 0;
      }
      std::cerr << fmt::format("error: unknown stage type '{}'{}\n", stage_type,
                               closest_hint(stage_type, registry.type_names()));
      return 2;
    }
    if (field->parsed()) {
      auto registry = load_registry(common, false);
      return run_field_command(field_options, registry, std::cout, std::cerr);
    }
    if (simulate->parsed()) {
      // Names are tried as given, then in the project's pipeline folder.
      const auto locate = [](const std::string& name) {
        const auto in_folder = pipeline_folder() / name;
        return fs::exists(name) || !fs::exists(in_folder) ? fs::absolute(name) : in_folder;
      };
      pipeline_file = locate(simulation_pipeline).string();
      const auto scenario = locate(scenario_file).string();
      if (!fs::exists(pipeline_file) || !fs::exists(scenario)) {
        std::cerr << fmt::format("error: {} does not exist\n",
                                 fs::exists(pipeline_file) ? scenario : pipeline_file);
        return 2;
      }
      overrides.insert(overrides.begin(),
                       {"flight.scenario=" + scenario, "sim.scenario=" + scenario,
                        "sim.output_folder=" + fs::absolute(flight_folder).string()});
      out_dir = (fs::absolute(flight_folder).parent_path() /
                 (fs::path(flight_folder).filename().string() + ".run"))
                    .string();
    }
    auto registry = load_registry(common, false);
    auto pipeline = load_pipeline(pipeline_file, overrides, registry);
    if (!pipeline) return 2;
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
    const auto result = run_pipeline(*pipeline, options);
    if (!result.ok && !keep_going) {
      std::cerr << fmt::format("error: stage '{}' failed: {}\nrun folder (log only): {}\n",
                               result.failed_stage, result.message, options.run_folder.string());
      return 1;
    }
    if (!result.ok) {
      for (const auto& failure : result.failures)
        std::cerr << fmt::format("error: stage '{}' failed: {}\n", failure.stage, failure.message);
      for (const auto& skipped : result.skipped)
        std::cerr << fmt::format("note: stage '{}' {}\n", skipped.stage, skipped.message);
      std::cerr << fmt::format("partial run: {} products written to {}\n", result.written.size(),
                               options.run_folder.string());
    }
    if (simulate->parsed())
      std::cout << fmt::format("flight folder: {}\n",
                               fs::absolute(flight_folder).lexically_normal().string());
    std::cout << fmt::format("run folder: {}\n",
                             fs::absolute(options.run_folder).lexically_normal().string());
    for (const auto& product : printed)
      if (!print_table(options.run_folder / (product + ".csv"), std::cout)) {
        std::cerr << fmt::format("error: --print {}: the run wrote no table {}.csv\n", product,
                                 product);
        return result.ok ? 2 : 1;
      }
    return result.ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 1;
  }
}
