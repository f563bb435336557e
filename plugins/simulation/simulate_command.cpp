// `larmor simulate`: runs the simulation pipeline (simulate-1978.yaml: field model,
// trajectory, current sheets, magnetometer counts) on a scenario and writes the flight folder
// (formats.md) with its truth files. The pipeline's stages `flight` (simulation.trajectory)
// and `sim` (simulation.flight) read the scenario; the run folder is FOLDER.run beside it.

#include <fmt/format.h>

#include <filesystem>
#include <ostream>

#include "larmor/command.hpp"
#include "larmor/plugin.hpp"

namespace larmor::simulation {

namespace fs = std::filesystem;

class SimulateCommand final : public Command {
 public:
  [[nodiscard]] std::vector<CommandOption> options() const override {
    return {
        {.name = "scenario",
         .doc = "scenario YAML (relative names are looked up in the pipeline folder too)",
         .default_value = "scenarios/poker-flat-1978.yaml"},
        {.name = "--out", .doc = "flight folder to write", .required = true},
        {.name = "--pipeline",
         .doc = "simulation pipeline; its stages 'flight' and 'sim' read the scenario",
         .default_value = "simulate-1978.yaml"},
        {.name = "--set",
         .doc = "override STAGE.PARAM=VALUE of the pipeline",
         .kind = OptionKind::list},
    };
  }

  int run(const CommandArguments& arguments, CommandHost& host) override {
    // Names are tried as given, then in the project's pipeline folder.
    const auto locate = [&](const std::string& name) {
      const auto in_folder = host.pipeline_folder() / name;
      return fs::exists(name) || !fs::exists(in_folder) ? fs::absolute(name) : in_folder;
    };
    const auto pipeline = locate(arguments.value("--pipeline"));
    const auto scenario = locate(arguments.value("scenario"));
    if (!fs::exists(pipeline) || !fs::exists(scenario))
      throw CommandError(
          fmt::format("{} does not exist", (fs::exists(pipeline) ? scenario : pipeline).string()));
    const auto flight_folder = fs::absolute(arguments.value("--out"));
    std::vector<std::string> overrides{"flight.scenario=" + scenario.string(),
                                       "sim.scenario=" + scenario.string(),
                                       "sim.output_folder=" + flight_folder.string()};
    const auto& extra = arguments.list("--set");
    overrides.insert(overrides.end(), extra.begin(), extra.end());
    const auto run_folder = flight_folder.parent_path() /
                            (fs::path(arguments.value("--out")).filename().string() + ".run");
    if (const int code = host.run_pipeline(pipeline, overrides, run_folder); code != 0) return code;
    host.out() << fmt::format("flight folder: {}\nrun folder: {}\n",
                              flight_folder.lexically_normal().string(),
                              fs::absolute(run_folder).lexically_normal().string());
    return 0;
  }
};

LARMOR_COMMAND(SimulateCommand,
               "simulate",
               "simulate a flight: runs the simulation pipeline (simulate-1978.yaml: field "
               "model,\ntrajectory, current sheets, magnetometer counts) on a scenario and writes "
               "the flight\nfolder (formats.md) with its truth files")

}  // namespace larmor::simulation
