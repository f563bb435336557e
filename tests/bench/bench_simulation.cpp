// The simulation plugin's exact-count generator: simulated spins per second of
// simulation.flight (attitude, field grid, exact RLCD crossings and integrals, light time,
// truth), on Debian's IGRF-12, for a 40 s window and for the whole 1978 flight with its two
// sheets (pipelines/simulate-1978.yaml; target: under 2 s).

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "harness.hpp"
#include "larmor/flight/flight.hpp"

namespace {

namespace fs = std::filesystem;
const fs::path k1978 = fs::path(LARMOR_SOURCE_DIR) / "pipelines/scenarios/poker-flat-1978.yaml";

fs::path short_scenario() {
  static const fs::path file = [] {
    std::ifstream in(k1978);
    std::ostringstream s;
    s << in.rdbuf();
    std::string text = s.str();
    const std::string from = "data_window_rx_s: [70, 520]";
    text.replace(text.find(from), from.size(), "data_window_rx_s: [200, 240]");
    const std::string dropout = "    - { start_rx_s: 419, duration_spins: 1.5 }\n";
    text.replace(text.find(dropout), dropout.size(), "");
    const auto path = fs::temp_directory_path() /
                      ("larmor-bench-simulation-" + std::to_string(::getpid()) + ".yaml");
    std::ofstream(path) << text;
    return path;
  }();
  return file;
}

void run(benchmark::State& state, const fs::path& scenario, bool sheets) {
  using namespace larmor;
  harness::RecordingContext context;
  const auto igrf = harness::run_stage("fieldmodels.igrf", {}, {}, context).at("model");
  const auto flight =
      harness::run_stage("simulation.trajectory", {{"scenario", scenario.string()}}, {}, context);
  auto field = igrf;
  if (sheets) {
    std::vector<std::shared_ptr<const Product>> parts;
    for (auto [enter, exit, J] : {std::tuple{"95", "170", "-5e-6"}, {"170", "220", "4e-6"}})
      parts.push_back(
          harness::run_stage("fieldmodels.sheet_current",
                             {{"t_enter_s", enter}, {"t_exit_s", exit}, {"J_A_per_m2", J}},
                             {{"main", igrf},
                              {"trajectory", flight.at("trajectory")},
                              {"flight", flight.at("meta")}},
                             context)
              .at("perturbation"));
    field = harness::run_stage_with_lists("fieldmodels.composite", {},
                                          {{"main", {igrf}}, {"perturbations", parts}}, context)
                .at("model");
  }
  std::int64_t spins = 0;
  for (auto _ : state) {
    const auto out = harness::run_stage("simulation.flight", {{"scenario", scenario.string()}},
                                        {{"field", field}}, context);
    spins += static_cast<std::int64_t>(harness::product<SpinCounts>(out, "spins").rows());
  }
  state.SetItemsProcessed(spins);
  state.counters["spins"] = double(spins) / double(state.iterations());
}

void BM_SimulatedSpins40s(benchmark::State& state) {
  run(state, short_scenario(), false);
}
BENCHMARK(BM_SimulatedSpins40s)->Unit(benchmark::kMillisecond);

void BM_Simulated1978Flight(benchmark::State& state) {
  run(state, k1978, true);
}
BENCHMARK(BM_Simulated1978Flight)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
