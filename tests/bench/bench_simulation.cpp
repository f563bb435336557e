// The simulation plugin's exact-count generator: simulated spins per second of
// simulation.flight (attitude, field grid, exact RLCD crossings and integrals, light time,
// truth), on Debian's IGRF-12, for a 40 s window and for the whole 1978 flight with its two
// sheets (pipelines/simulate-1978.yaml; target: under 2 s). And the trajectory lookup every
// stage makes per spin: Trajectory::at (the columns looked up at every call, as every call
// did before the cursor) against Trajectory::Cursor (looked up once), in the same process,
// with their ratio.

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <chrono>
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
    const auto out = harness::run_stage("simulation.flight",
                                        {{"scenario", scenario.string()}, {"star_sensor", "false"}},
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

// The 1978 trajectory (1 Hz rows, 60-530 s) at every spin time of the flight (~2.5 per s).
const larmor::Trajectory& trajectory_1978() {
  static const auto products = [] {
    larmor::harness::RecordingContext context;
    return larmor::harness::run_stage("simulation.trajectory", {{"scenario", k1978.string()}}, {},
                                      context);
  }();
  return larmor::harness::product<larmor::Trajectory>(products, "trajectory");
}

std::vector<double> spin_times() {
  std::vector<double> times;
  for (double t = 70; t <= 520; t += 1 / 2.48) times.push_back(t);
  return times;
}

template <class Lookup>
double seconds_per_call(const std::vector<double>& times, Lookup&& lookup, double& sink) {
  const auto start = std::chrono::steady_clock::now();
  for (double t : times) sink += lookup(t).height_m;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() /
         double(times.size());
}

void BM_TrajectoryAtPerCall(benchmark::State& state) {
  const auto& track = trajectory_1978();
  const auto times = spin_times();
  double sink = 0;
  for (auto _ : state)
    for (double t : times) sink += track.at(t).height_m;
  benchmark::DoNotOptimize(sink);
  state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(times.size()));
}
BENCHMARK(BM_TrajectoryAtPerCall)->Unit(benchmark::kMicrosecond);

void BM_TrajectoryCursor(benchmark::State& state) {
  const auto& track = trajectory_1978();
  const auto times = spin_times();
  double sink = 0;
  for (auto _ : state) {
    const auto cursor = track.cursor();
    for (double t : times) sink += cursor.at(t).height_m;
  }
  benchmark::DoNotOptimize(sink);
  state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(times.size()));
}
BENCHMARK(BM_TrajectoryCursor)->Unit(benchmark::kMicrosecond);

// Both in each iteration: ns per call of each and the ratio old / new.
void BM_TrajectoryLookupRatio(benchmark::State& state) {
  const auto& track = trajectory_1978();
  const auto times = spin_times();
  double sink = 0, old_s = 0, new_s = 0;
  for (auto _ : state) {
    old_s += seconds_per_call(
        times, [&](double t) { return track.at(t); }, sink);
    const auto cursor = track.cursor();
    new_s += seconds_per_call(
        times, [&](double t) { return cursor.at(t); }, sink);
  }
  benchmark::DoNotOptimize(sink);
  const auto n = double(state.iterations());
  state.counters["at_ns"] = 1e9 * old_s / n;
  state.counters["cursor_ns"] = 1e9 * new_s / n;
  state.counters["ratio"] = old_s / new_s;
}
BENCHMARK(BM_TrajectoryLookupRatio)->Unit(benchmark::kMillisecond);

}  // namespace
