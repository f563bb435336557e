// starsensor.detect_pulses on a realistic raw stream: 450 s at 50 kHz (22.5 M float32
// samples) of the 1978 sky to V 6.5 through the slit (SDK forward model), white noise 0.05,
// the wandering background and spikes, run on one core. Reported in samples/s beside a
// vectorised streaming sum over the same buffer in the same process, with the ratio of the
// two. Also: reading the 1.8 M-row truth_stars.csv of that stream through
// telemetry.flight_folder (the fast CSV path) against the SDK's general read_csv.

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "harness.hpp"
#include "larmor/csv.hpp"
#include "larmor/flight/stars.hpp"
#include "simulated_stream.hpp"

namespace {

using namespace larmor;
namespace fs = std::filesystem;

struct Fixture {
  std::shared_ptr<const DetectorStream> stream;
  std::shared_ptr<TruthStars> truth;
};

const Fixture& fixture() {
  static const Fixture made = [] {
    const auto catalogue = read_star_catalogue(debian_bsc5_path, 6.5);
    testing_stream::StreamScenario scenario{.t_begin_s = 70, .t_end_s = 520, .seed = 2026};
    auto simulated = testing_stream::make_stream(scenario, catalogue.get());
    Fixture f;
    f.truth = simulated.truth;
    f.stream = DetectorStream::from_samples(std::move(simulated.samples), 50000, 70);
    return f;
  }();
  return made;
}

// The reference: a sum of every sample, four vectors of four floats in flight.
float streaming_sum(std::span<const float> x) {
  using Vector4 = float __attribute__((vector_size(16)));
  Vector4 a{}, b{}, c{}, d{};
  std::size_t i = 0;
  for (; i + 16 <= x.size(); i += 16) {
    Vector4 v[4];
    std::memcpy(v, x.data() + i, sizeof v);
    a += v[0];
    b += v[1];
    c += v[2];
    d += v[3];
  }
  const Vector4 s = (a + b) + (c + d);
  float total = s[0] + s[1] + s[2] + s[3];
  for (; i < x.size(); ++i) total += x[i];
  return total;
}

double seconds_of_sum(std::span<const float> x) {
  double best = INFINITY;
  for (int repeat = 0; repeat < 5; ++repeat) {
    const auto start = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(streaming_sum(x));
    best = std::min(
        best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  return best;
}

void BM_StreamingSum(benchmark::State& state) {
  const auto x = fixture().stream->samples();
  for (auto _ : state) benchmark::DoNotOptimize(streaming_sum(x));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(x.size()));
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(x.size()) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StreamingSum)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_DetectPulses(benchmark::State& state) {
  const auto& f = fixture();
  const auto x = f.stream->samples();
  const auto flight = testing_stream::flight_1978(70);
  harness::Products products;
  double detect_s = 0;
  for (auto _ : state) {
    harness::RecordingContext context;
    const auto start = std::chrono::steady_clock::now();
    products = harness::run_stage("starsensor.detect_pulses", {},
                                  {{"detector", f.stream}, {"flight", flight}}, context);
    detect_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  detect_s /= static_cast<double>(state.iterations());
  const double sum_s = seconds_of_sum(x);
  const auto samples = static_cast<double>(x.size());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(x.size()));
  state.counters["samples_per_s"] = samples / detect_s;
  state.counters["sum_samples_per_s"] = samples / sum_s;
  state.counters["detect_time_over_sum_time"] = detect_s / sum_s;
  const auto& pulses = harness::product<TimedStarPulses>(products, "pulses");
  state.counters["pulses"] = static_cast<double>(pulses.rows());
}
BENCHMARK(BM_DetectPulses)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// truth_stars.csv of the stream (about 1.8 M rows), written once.
fs::path truth_folder() {
  static const fs::path folder = [] {
    const auto dir = fs::temp_directory_path() / "larmor-bench-truth-stars";
    fs::remove_all(dir);
    fs::create_directories(dir);
    const fs::path example = LARMOR_EXAMPLE_FLIGHT_DIR;
    for (const auto* file : {"flight.yaml", "trajectory.csv", "magnetometer_spins.csv"})
      fs::copy_file(example / file, dir / file);
    std::ofstream out(dir / "truth_stars.csv");
    fixture().truth->write(out);
    return dir;
  }();
  return folder;
}

void BM_ReadTruthStarsFastPath(benchmark::State& state) {
  const auto folder = truth_folder();
  std::size_t rows = 0;
  for (auto _ : state) {
    harness::RecordingContext context;
    const auto products =
        harness::run_stage("telemetry.flight_folder", {{"path", folder.string()}}, {}, context);
    rows = harness::product<TruthStars>(products, "truth_stars").rows();
  }
  state.counters["rows"] = static_cast<double>(rows);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(rows));
}
BENCHMARK(BM_ReadTruthStarsFastPath)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ReadTruthStarsGeneralCsv(benchmark::State& state) {
  const auto folder = truth_folder();
  std::size_t rows = 0;
  for (auto _ : state) {
    const auto doc = read_csv(folder / "truth_stars.csv");
    rows = doc.rows.size();
    benchmark::DoNotOptimize(rows);
  }
  state.counters["rows"] = static_cast<double>(rows);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(rows));
}
BENCHMARK(BM_ReadTruthStarsGeneralCsv)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
