// The star-camera frame simulator (frame_simulator.hpp): one 1024x768 16-bit frame of a random
// pointing with the defaults (BSC to V 6.5, 12 deg field, 50 ms, noise, 20 hot pixels), with
// 20 false stars, smeared by 0.5 deg/s, and smeared by 30 deg/s (a streak of 127 px per star).
// Target: a frame well under 50 ms on one core.

#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>

#include "camera/frame_simulator.hpp"
#include "larmor/flight/stars.hpp"

namespace {

using namespace larmor;
using namespace larmor::starcamera;
constexpr double deg = std::numbers::pi / 180;

const StarCatalogue& catalogue() {
  static const auto stars = read_star_catalogue(debian_bsc5_path, 6.5);
  return *stars;
}

Eigen::Quaterniond random_attitude(std::mt19937_64& random) {
  std::uniform_real_distribution<double> unit(0, 1);
  return attitude_of(
      {360 * unit(random), std::asin(2 * unit(random) - 1) / deg, 360 * unit(random)});
}

void render(benchmark::State& state, const FrameSimulationOptions& options) {
  if (!std::filesystem::exists(debian_bsc5_path)) {
    state.SkipWithError("BSC5 (package xplanet) is not installed");
    return;
  }
  std::mt19937_64 random(1);
  std::size_t stars = 0;
  for (auto _ : state) {
    const auto frame = simulate_frame(catalogue(), random_attitude(random), options, random);
    stars += frame.stars.size();
    benchmark::DoNotOptimize(frame.image.pixels.data());
  }
  state.counters["stars_per_frame"] =
      benchmark::Counter(static_cast<double>(stars) / static_cast<double>(state.iterations()));
}

void BM_Frame(benchmark::State& state) {
  render(state, {});
}

void BM_FrameWith20FalseStars(benchmark::State& state) {
  FrameSimulationOptions options;
  options.false_stars = 20;
  render(state, options);
}

void BM_FrameSmeared(benchmark::State& state) {
  FrameSimulationOptions options;
  options.false_stars = 20;
  options.rate_rad_per_s =
      Eigen::Vector3d(0.3, -0.4, 0.1).normalized() * state.range(0) / 10.0 * deg;
  render(state, options);
}

}  // namespace

// Medians over repetitions: --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
BENCHMARK(BM_Frame)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FrameWith20FalseStars)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FrameSmeared)->Arg(5)->Arg(300)->Unit(benchmark::kMillisecond);  // 0.5 and 30 deg/s
