// magnetometer.spin_phase with t_max_model: none, which needs no field rate. The old stage
// evaluated the model field twice more per spin for that rate whatever the timing model; the
// stage now evaluates it only for the timing models that use it. The old path is the stage
// plus those evaluations (the same FlightField, cursor and margin the old code used), timed in
// the same process as the stage alone; the ratio is the time saved.

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "harness.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/geo/fieldmodel.hpp"

namespace {

namespace fs = std::filesystem;
using namespace larmor;

struct Reduced {
  harness::Products flight, spins, per_spin, coning, theta_c, center;
  std::shared_ptr<const Product> model;
};

// The 1978 scenario over 200-240 s, reduced up to the coning center.
const Reduced& reduced() {
  static const Reduced r = [] {
    std::ifstream in(fs::path(LARMOR_SOURCE_DIR) / "pipelines/scenarios/poker-flat-1978.yaml");
    std::ostringstream text;
    text << in.rdbuf();
    std::string scenario = text.str();
    const std::string window = "data_window_rx_s: [70, 520]";
    scenario.replace(scenario.find(window), window.size(), "data_window_rx_s: [200, 240]");
    const std::string dropout = "    - { start_rx_s: 419, duration_spins: 1.5 }\n";
    scenario.replace(scenario.find(dropout), dropout.size(), "");
    const auto file =
        fs::temp_directory_path() / ("larmor-bench-spin-" + std::to_string(::getpid()) + ".yaml");
    std::ofstream(file) << scenario;

    harness::RecordingContext context;
    Reduced out;
    out.model = harness::run_stage("fieldmodels.igrf", {}, {}, context).at("model");
    out.flight = harness::run_stage("simulation.flight",
                                    {{"scenario", file.string()}, {"star_sensor", "false"}},
                                    {{"field", out.model}}, context);
    fs::remove(file);
    const auto meta = out.flight.at("meta"), track = out.flight.at("trajectory");
    out.spins = harness::run_stage(
        "magnetometer.light_time", {},
        {{"spins", out.flight.at("spins")}, {"flight", meta}, {"trajectory", track}}, context);
    out.per_spin =
        harness::run_stage("magnetometer.per_spin_elliptic", {},
                           {{"spins", out.spins.at("spins")}, {"flight", meta}}, context);
    out.coning = harness::run_stage("magnetometer.coning_fit", {},
                                    {{"per_spin", out.per_spin.at("per_spin")}}, context);
    out.theta_c = harness::run_stage(
        "magnetometer.theta_c", {},
        {{"per_spin", out.per_spin.at("per_spin")}, {"parameters", out.coning.at("parameters")}},
        context);
    out.center = harness::run_stage("magnetometer.coning_center", {},
                                    {{"theta_c", out.theta_c.at("theta_c")},
                                     {"fit", out.theta_c.at("fit")},
                                     {"coning", out.coning.at("parameters")},
                                     {"model", out.model},
                                     {"trajectory", track},
                                     {"flight", meta}},
                                    context);
    return out;
  }();
  return r;
}

void run_spin_phase(const Reduced& r, harness::RecordingContext& context) {
  (void)harness::run_stage("magnetometer.spin_phase", {{"t_max_model", "none"}},
                           {{"per_spin", r.per_spin.at("per_spin")},
                            {"coning", r.coning.at("parameters")},
                            {"center", r.center.at("center")},
                            {"model", r.model},
                            {"trajectory", r.flight.at("trajectory")},
                            {"flight", r.flight.at("meta")}},
                           context);
}

// What the old stage did besides: the field's rate at every spin's peak, by a central
// difference over +-0.05 s, on the stage's own FlightField (built once, outside the timing).
double old_field_rates(const Reduced& r, const FlightField& field) {
  const auto& track = harness::product<Trajectory>(r.flight, "trajectory");
  const auto peaks = harness::product<PerSpinField>(r.per_spin, "per_spin")[PerSpinField::t_max_s];
  const double margin_s = 0.05;
  const auto position = track.cursor();
  double sum = 0;
  for (const double t : peaks) {
    if (t - margin_s < track.first_time_s() || t + margin_s > track.last_time_s()) continue;
    const auto after = field.at(t + margin_s, position.geodetic_at(t + margin_s)).inertial_nT;
    const auto before = field.at(t - margin_s, position.geodetic_at(t - margin_s)).inertial_nT;
    sum += ((after - before) / (2 * margin_s)).norm();
  }
  return sum;
}

void BM_SpinPhaseWithoutTimingModelOldVsNew(benchmark::State& state) {
  const auto& r = reduced();
  harness::RecordingContext context;
  const auto& track = harness::product<Trajectory>(r.flight, "trajectory");
  const FlightField field(dynamic_cast<const FieldModel&>(*r.model),
                          harness::product<FlightMeta>(r.flight, "meta").clock(),
                          track.first_time_s(), track.last_time_s(), context);
  double old_s = 0, new_s = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    run_spin_phase(r, context);
    benchmark::DoNotOptimize(old_field_rates(r, field));
    const auto t1 = std::chrono::steady_clock::now();
    run_spin_phase(r, context);
    const auto t2 = std::chrono::steady_clock::now();
    old_s += std::chrono::duration<double>(t1 - t0).count();
    new_s += std::chrono::duration<double>(t2 - t1).count();
  }
  const double runs = static_cast<double>(state.iterations());
  state.counters["old_ms"] = 1e3 * old_s / runs;
  state.counters["new_ms"] = 1e3 * new_s / runs;
  state.counters["old_over_new"] = old_s / new_s;
  state.counters["spins"] = double(harness::product<PerSpinField>(r.per_spin, "per_spin").rows());
}
BENCHMARK(BM_SpinPhaseWithoutTimingModelOldVsNew)->Unit(benchmark::kMillisecond);

}  // namespace
