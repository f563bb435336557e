// The star simulation (physics.md sec. 5.1): physics::slit_transits for the 8,404 BSC stars to
// V 6.5 over the 1978 window (70-520 s, 1.85 M transits), beside the search it replaced (its
// algorithm copied below: three attitude evaluations per Newton step through matrices, a
// second Newton for a tilted slit, central-difference rates) in the same process; and
// simulation.flight on the 1978 scenario (magnetometer, all transits, pulse list and the
// 22.5 M-sample raw stream) on 1 and 2 threads. Target: transits and stream in about 1 s on
// 2 cores.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "harness.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/geo/celestial.hpp"
#include "larmor/physics/star_sensor.hpp"

namespace {

namespace fs = std::filesystem;
using namespace larmor;
using namespace larmor::physics;
constexpr double pi = std::numbers::pi;

const std::vector<Eigen::Vector3d>& stars() {
  static const auto directions = [] {
    const auto catalogue = read_star_catalogue(debian_bsc5_path, 6.5);
    std::vector<Eigen::Vector3d> out;
    for (std::size_t i = 0; i < catalogue->rows(); ++i)
      out.push_back(geo::unit_vector({(*catalogue)[StarCatalogue::ra_deg][i] * pi / 180,
                                      (*catalogue)[StarCatalogue::de_deg][i] * pi / 180}));
    return out;
  }();
  return directions;
}

// The previous search (untilted slit), for the comparison.
std::size_t reference_transits(const ConingAttitude& attitude,
                               const SlitSensor& sensor,
                               const Eigen::Vector3d& star,
                               double t_begin,
                               double t_end) {
  const double rho_max = std::max(std::abs(attitude.angles(t_begin).coning_angle),
                                  std::abs(attitude.angles(t_end).coning_angle));
  const double margin = rho_max + 0.5 * pi / 180;
  const double from_c = angle_between(star, attitude.coning_center(t_begin));
  if (from_c + margin < sensor.optical_axis_angle - 0.5 * sensor.field_of_view ||
      from_c - margin > sensor.optical_axis_angle + 0.5 * sensor.field_of_view)
    return 0;
  const auto phase = [&](double t) {
    const auto angles = attitude.angles(t);
    const Eigen::Vector3d q =
        (attitude.coning_to_inertial(t) * precessing_to_coning(angles)).transpose() * star;
    return std::atan2(q.y(), q.x()) - angles.spin_rotation - 0.5 * pi;
  };
  std::size_t found = 0;
  double t = t_begin, last = -1e300;
  while (t < t_end) {
    const double rate = std::abs(attitude.spin_rate(t));
    double crossing = t + std::fmod(std::fmod(phase(t), 2 * pi) + 2 * pi, 2 * pi) / rate;
    for (int iteration = 0; iteration < 8; ++iteration) {
      constexpr double dt = 1e-7;
      const double g = std::remainder(phase(crossing), 2 * pi);
      const double slope =
          std::remainder(phase(crossing + dt) - phase(crossing - dt), 2 * pi) / (2 * dt);
      const double step = g / slope;
      crossing -= step;
      if (std::abs(step) < 1e-11) break;
    }
    if (crossing >= t_end) break;
    if (crossing >= t_begin && crossing > last + 0.25 * 2 * pi / rate) {
      const Eigen::Vector3d body = attitude.body_to_inertial(crossing).transpose() * star;
      if (sensor.sees(body)) {
        constexpr double dt = 1e-6;
        const auto angle_at = [&](double time) {
          return sensor.cross_slit_angle(attitude.body_to_inertial(time).transpose() * star);
        };
        benchmark::DoNotOptimize((angle_at(crossing + dt) - angle_at(crossing - dt)) / (2 * dt));
        ++found;
        last = crossing;
      }
    }
    t = std::max(crossing, t) + 0.5 * 2 * pi / rate;
  }
  return found;
}

void BM_SlitTransits1978(benchmark::State& state) {
  const auto attitude = star_sensor_attitude_1978();
  const auto sensor = slit_sensor_1978();
  std::size_t transits = 0;
  for (auto _ : state)
    for (const auto& star : stars())
      transits += slit_transits(attitude, sensor, star, 70, 520).size();
  state.SetItemsProcessed(static_cast<std::int64_t>(transits));
  state.counters["transits"] = double(transits) / double(state.iterations());
}
BENCHMARK(BM_SlitTransits1978)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_ReferenceSlitTransits1978(benchmark::State& state) {
  const auto attitude = star_sensor_attitude_1978();
  const auto sensor = slit_sensor_1978();
  std::size_t transits = 0;
  for (auto _ : state)
    for (const auto& star : stars())
      transits += reference_transits(attitude, sensor, star, 70, 520);
  state.SetItemsProcessed(static_cast<std::int64_t>(transits));
  state.counters["transits"] = double(transits) / double(state.iterations());
}
BENCHMARK(BM_ReferenceSlitTransits1978)->Unit(benchmark::kMillisecond)->Iterations(1);

// simulation.flight on the 1978 scenario (IGRF-12 without sheets), threads = range(0).
void BM_SimulatedFlightWithStars1978(benchmark::State& state) {
  harness::RecordingContext context;
  const auto igrf = harness::run_stage("fieldmodels.igrf", {}, {}, context).at("model");
  const auto catalogue =
      harness::run_stage("starsensor.catalogue", {}, {}, context).at("catalogue");
  const auto scenario = fs::path(LARMOR_SOURCE_DIR) / "pipelines/scenarios/poker-flat-1978.yaml";
  std::size_t samples = 0;
  for (auto _ : state) {
    const auto out = harness::run_stage(
        "simulation.flight",
        {{"scenario", scenario.string()}, {"threads", std::to_string(state.range(0))}},
        {{"field", igrf}, {"catalogue", catalogue}}, context);
    samples += harness::product<DetectorStream>(out, "detector").samples().size();
  }
  state.counters["samples"] = double(samples) / double(state.iterations());
}
BENCHMARK(BM_SimulatedFlightWithStars1978)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2)
    ->UseRealTime();

}  // namespace
