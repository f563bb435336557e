// Field evaluations per second at degree 13 (IGRF-14 in 2020) along a rocket-like track:
// (a) the fieldmodels.iaga_table stage's product through the FieldModel interface,
// (b) GeographicLib's MagneticModel on the same table converted to its format,
// (c) GeographicLib's SphericalHarmonic + Geocentric directly, on coefficients combined
//     beforehand for one fixed year (a lower bound: no time law at all).
// Target: (a) no slower than 1.2x the faster of (b) and (c).

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/MagneticModel.hpp>
#include <GeographicLib/SphericalHarmonic.hpp>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "harness.hpp"
#include "iaga_to_geographiclib.hpp"
#include "larmor/geo/fieldmodel.hpp"

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::size_t kPoints = 10000;
const std::string kTable = std::string(LARMOR_SHARED_DATA_DIR) + "/fieldmodels/igrf14coeffs.txt";

struct Sample {
  double year, lat_deg, lon_deg, height_m;
};

// 600 s of flight from Poker Flat: up to 310 km and back, 469 m/s along azimuth 28 deg.
const std::vector<Sample>& track() {
  static const std::vector<Sample> samples = [] {
    std::vector<Sample> s;
    for (std::size_t i = 0; i < kPoints; ++i) {
      const double t = 600.0 * double(i) / kPoints;
      const double range_m = 469.0 * t;
      s.push_back({2020.5 + t / 3.15576e7, 65.12 + range_m * std::cos(28 * kDeg) / 111.2e3,
                   -147.48 + range_m * std::sin(28 * kDeg) / (111.2e3 * std::cos(65.12 * kDeg)),
                   310e3 * (1 - std::pow((t - 292.0) / 292.0, 2)) + 200.0});
    }
    return s;
  }();
  return samples;
}

std::filesystem::path converted_model() {
  static const auto folder = [] {
    const auto dir = std::filesystem::temp_directory_path() /
                     ("larmor-bench-fieldmodels-" + std::to_string(::getpid()));
    larmor::model_files::write_geographiclib_model(
        larmor::model_files::read_iaga_coefficients(kTable), dir, "igrf14b", "IGRF14BN");
    return dir;
  }();
  return folder;
}

void BM_StageFieldModel(benchmark::State& state) {
  larmor::harness::RecordingContext context;
  const auto out =
      larmor::harness::run_stage("fieldmodels.iaga_table", {{"path", kTable}}, {}, context);
  const auto& model = dynamic_cast<const larmor::FieldModel&>(*out.at("model"));
  for (auto _ : state)
    for (const auto& s : track()) {
      const auto b = model.field(s.year, {s.lat_deg * kDeg, s.lon_deg * kDeg, s.height_m});
      benchmark::DoNotOptimize(b);
    }
  state.SetItemsProcessed(state.iterations() * std::int64_t(kPoints));
}
BENCHMARK(BM_StageFieldModel)->Unit(benchmark::kMillisecond);

void BM_StageFieldWithRate(benchmark::State& state) {
  larmor::harness::RecordingContext context;
  const auto out =
      larmor::harness::run_stage("fieldmodels.iaga_table", {{"path", kTable}}, {}, context);
  const auto& model = dynamic_cast<const larmor::FieldModel&>(*out.at("model"));
  for (auto _ : state)
    for (const auto& s : track()) {
      const auto b =
          model.field_with_rate(s.year, {s.lat_deg * kDeg, s.lon_deg * kDeg, s.height_m});
      benchmark::DoNotOptimize(b);
    }
  state.SetItemsProcessed(state.iterations() * std::int64_t(kPoints));
}
BENCHMARK(BM_StageFieldWithRate)->Unit(benchmark::kMillisecond);

void BM_GeographicLibMagneticModel(benchmark::State& state) {
  const GeographicLib::MagneticModel model("igrf14b", converted_model().string());
  for (auto _ : state)
    for (const auto& s : track()) {
      double east, north, up;
      model(s.year, s.lat_deg, s.lon_deg, s.height_m, east, north, up);
      benchmark::DoNotOptimize(east);
      benchmark::DoNotOptimize(north);
      benchmark::DoNotOptimize(up);
    }
  state.SetItemsProcessed(state.iterations() * std::int64_t(kPoints));
}
BENCHMARK(BM_GeographicLibMagneticModel)->Unit(benchmark::kMillisecond);

void BM_SphericalHarmonicDirect(benchmark::State& state) {
  const auto table = larmor::model_files::read_iaga_coefficients(kTable);
  const std::size_t i2020 = table.epochs.size() - 1;  // 2020.0 is the one before the last
  const int N = 13;
  std::vector<double> C(GeographicLib::SphericalEngine::coeff::Csize(N, N)),
      S(GeographicLib::SphericalEngine::coeff::Ssize(N, N));
  const double w = 0.5 / 5.0;  // 2020.5 between 2020 and 2025
  for (int m = 0, k = 0; m <= N; ++m)
    for (int n = m; n <= N; ++n, ++k) {
      if (n == 0) continue;
      const auto &g0 = table.g[i2020 - 1], &g1 = table.g[i2020];
      const auto &h0 = table.h[i2020 - 1], &h1 = table.h[i2020];
      C[k] = (1 - w) * g0[n][m] + w * g1[n][m];
      if (m > 0) S[k - (N + 1)] = (1 - w) * h0[n][m] + w * h1[n][m];
    }
  const double a = 6371.2e3;
  const GeographicLib::SphericalHarmonic harmonic(C, S, N, a,
                                                  GeographicLib::SphericalHarmonic::SCHMIDT);
  const auto& earth = GeographicLib::Geocentric::WGS84();
  std::vector<double> M(9);
  for (auto _ : state)
    for (const auto& s : track()) {
      double X, Y, Z, gx, gy, gz;
      earth.Forward(s.lat_deg, s.lon_deg, s.height_m, X, Y, Z, M);
      harmonic(X, Y, Z, gx, gy, gz);
      const double bx = -a * gx, by = -a * gy, bz = -a * gz;  // ECEF; M maps ENU to ECEF
      const double east = M[0] * bx + M[3] * by + M[6] * bz;
      const double north = M[1] * bx + M[4] * by + M[7] * bz;
      const double up = M[2] * bx + M[5] * by + M[8] * bz;
      benchmark::DoNotOptimize(east);
      benchmark::DoNotOptimize(north);
      benchmark::DoNotOptimize(up);
    }
  state.SetItemsProcessed(state.iterations() * std::int64_t(kPoints));
}
BENCHMARK(BM_SphericalHarmonicDirect)->Unit(benchmark::kMillisecond);

}  // namespace
