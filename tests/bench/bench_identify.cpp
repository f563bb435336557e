// starsensor.identify lost in space: each of 20 windows of 10 s of star pulses, one core (the
// stage is single-threaded). Windows spread over the 1978 flight (70-520 s) and over the
// second flight of the issue (rho 3 deg, another sky, spin and coning rate); pulses from the
// SDK's forward model (identification_generator.hpp): the 1978 pulse list (every transit to
// V 5, 2e-5 s jitter) and raw-stream detections of the second flight (SNR-limited, twice the
// noise, 0.1 false pulses per second). The stage runs exactly as in a pipeline: the lost-in-
// space search, then the track and blends over the window. Target: median under 1 s.
// `median_cpu_s` and `max_cpu_s` are the stage's CPU time per window (one thread), over the 20
// windows of one pass; `median_wall_s` its wall time (longer on a shared machine).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <vector>

#include "harness.hpp"
#include "identification_generator.hpp"
#include "larmor/flight/star_attitude.hpp"

namespace {

using namespace larmor;

constexpr int windows = 20;

struct Window {
  std::shared_ptr<const TimedStarPulses> pulses;
};

const std::shared_ptr<StarCatalogue>& catalogue() {
  static const auto stars = testing_stars::catalogue_to_6_5();
  return stars;
}

std::vector<Window> make_windows(bool second_flight) {
  std::vector<Window> out;
  for (int k = 0; k < windows; ++k) {
    testing_stars::GeneratorOptions o;
    o.t_begin = 70 + 22.0 * k;
    o.t_end = o.t_begin + 10;
    o.seed = 100 + static_cast<unsigned>(k);
    if (second_flight) {
      o.attitude = testing_stars::second_flight_attitude();
      o.raw = true;
      o.noise_sigma = 0.1;
      o.false_per_s = 0.1;
    }
    out.push_back({testing_stars::generate_pulses(*catalogue(), o).pulses});
  }
  return out;
}

const std::vector<Window>& windows_1978() {
  static const auto w = make_windows(false);
  return w;
}
const std::vector<Window>& windows_second() {
  static const auto w = make_windows(true);
  return w;
}

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// CPU seconds of this thread (the stage runs on it alone); the wall time in *wall.
double identify_once(const Window& w, bool* identified, double* wall) {
  harness::RecordingContext context;
  const auto flight = testing_stars::flight_with_star_sensor(physics::slit_sensor_1978());
  const double cpu_start = thread_cpu_seconds();
  const auto start = std::chrono::steady_clock::now();
  const auto out = harness::run_stage(
      "starsensor.identify", {},
      {{"pulses", w.pulses}, {"catalogue", catalogue()}, {"flight", flight}}, context);
  *wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double cpu = thread_cpu_seconds() - cpu_start;
  const auto& id = harness::product<StarIdentification>(out, "identification");
  *identified = id.metadata.at("status") == star_status::identified;
  return cpu;
}

void lost_in_space(benchmark::State& state, const std::vector<Window>& all) {
  std::vector<double> cpu, wall;
  int identified_count = 0;
  for (auto _ : state) {
    cpu.clear();
    wall.clear();
    identified_count = 0;
    for (const auto& w : all) {
      bool identified = false;
      double w_s = 0;
      cpu.push_back(identify_once(w, &identified, &w_s));
      wall.push_back(w_s);
      identified_count += identified ? 1 : 0;
    }
  }
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return 0.5 * (v[windows / 2 - 1] + v[windows / 2]);
  };
  state.counters["median_cpu_s"] = median(cpu);
  state.counters["max_cpu_s"] = *std::max_element(cpu.begin(), cpu.end());
  state.counters["median_wall_s"] = median(wall);
  state.counters["identified_windows"] = identified_count;
  state.counters["pulses_per_window"] = static_cast<double>(all.front().pulses->rows());
}

void BM_LostInSpace1978PulseList(benchmark::State& state) {
  lost_in_space(state, windows_1978());
}
void BM_LostInSpaceSecondFlightRaw(benchmark::State& state) {
  lost_in_space(state, windows_second());
}

BENCHMARK(BM_LostInSpace1978PulseList)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_LostInSpaceSecondFlightRaw)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
