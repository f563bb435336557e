// Field evaluations per second at degree 13 (IGRF-14 in 2020) along a rocket-like track:
// (a) the fieldmodels.iaga_table stage's product through the FieldModel interface,
// (b) GeographicLib's MagneticModel on the same table converted to its format,
// (c) GeographicLib's SphericalHarmonic + Geocentric directly, on coefficients combined
//     beforehand for one fixed year (a lower bound: no time law at all).
// Target: (a) no slower than 1.2x the faster of (b) and (c).
// Then, old path against new path in the same process (counter old_over_new): a composite
// model's evaluation (the position converted once, not twice per perturbation) and
// EarthRotation::ecef_to_inertial (no ERFA call per query).

#include <benchmark/benchmark.h>
#include <erfa.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/MagneticModel.hpp>
#include <GeographicLib/SphericalHarmonic.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "harness.hpp"
#include "iaga_to_geographiclib.hpp"
#include "larmor/geo/earth_rotation.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"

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

// --- Work done once instead of twice: old path vs new path in the same process ------------
//
// Each benchmark below times the path the SDK took before and the one it takes now on the
// same inputs, and reports old_over_new (how many times faster the new path is) and the
// largest difference between the two results.

namespace legacy {

// The composite's former per-evaluation work for a perturbation given in NED: the position to
// ECEF, then each perturbation back from ECEF to geodetic for its local basis, then the local
// basis again for the sum.
larmor::FieldVector composite_field(const larmor::FieldModel& main,
                                    const std::vector<Eigen::Vector3d>& uniform_ned_nT,
                                    double year,
                                    const larmor::geo::Geodetic& position) {
  auto field = main.field(year, position);
  const Eigen::Vector3d position_ecef_m = larmor::geo::geodetic_to_ecef(position);
  Eigen::Vector3d sum_ecef_nT = Eigen::Vector3d::Zero();
  for (const auto& ned : uniform_ned_nT)
    sum_ecef_nT += larmor::geo::ned_to_ecef(larmor::geo::ecef_to_geodetic(position_ecef_m)) * ned;
  field.ecef_nT += sum_ecef_nT;
  field.ned_nT += larmor::geo::ned_to_ecef(position).transpose() * sum_ecef_nT;
  return field;
}

// EarthRotation::ecef_to_inertial as it was: C2I on a grid, interpolated along the rotation
// (a geodesic), but the time scales, ERA and s' from ERFA on every call.
class EarthRotation {
 public:
  EarthRotation(const larmor::geo::FlightClock& clock, double t_begin, double t_end, double step)
      : clock_(clock), t_begin_(t_begin) {
    intervals_ = static_cast<std::size_t>(std::ceil((t_end - t_begin) / step));
    step_ = (t_end - t_begin) / static_cast<double>(intervals_);
    for (std::size_t k = 0; k <= intervals_; ++k) {
      const auto tt = clock_.tt(t_begin + static_cast<double>(k) * step_);
      double m[3][3];
      eraC2i06a(tt.jd1, tt.jd2, m);
      Eigen::Matrix3d c2i;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) c2i(i, j) = m[i][j];
      nodes_.push_back(c2i);
    }
    for (std::size_t k = 0; k < intervals_; ++k) {
      const Eigen::AngleAxisd delta(Eigen::Matrix3d(nodes_[k].transpose() * nodes_[k + 1]));
      steps_.push_back(delta.axis() * delta.angle());
    }
  }
  [[nodiscard]] Eigen::Matrix3d ecef_to_inertial(double t) const {
    const double x = (t - t_begin_) / step_;
    const std::size_t k = std::min(static_cast<std::size_t>(x), intervals_ - 1);
    const double s = x - static_cast<double>(k);
    const Eigen::Vector3d& w = steps_[k];
    const double angle = w.norm();
    const Eigen::Matrix3d c2i =
        angle == 0.0 ? nodes_[k]
                     : Eigen::Matrix3d(nodes_[k] *
                                       Eigen::AngleAxisd(s * angle, w / angle).toRotationMatrix());
    const auto tt = clock_.tt(t);
    const double era = clock_.earth_rotation_angle(t) + eraSp00(tt.jd1, tt.jd2);
    const double c = std::cos(era), sn = std::sin(era);
    Eigen::Matrix3d rz;
    rz << c, -sn, 0.0, sn, c, 0.0, 0.0, 0.0, 1.0;
    return c2i.transpose() * rz;
  }

 private:
  larmor::geo::FlightClock clock_;
  double t_begin_, step_ = 0;
  std::size_t intervals_ = 1;
  std::vector<Eigen::Matrix3d> nodes_;
  std::vector<Eigen::Vector3d> steps_;
};

}  // namespace legacy

// Runs `old_path` and `new_path` over the same inputs once per iteration, each timed on its
// own, and reports their ratio.
template <class Old, class New>
void time_old_and_new(benchmark::State& state, Old old_path, New new_path) {
  double old_s = 0, new_s = 0, largest_difference = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto old_result = old_path();
    const auto t1 = std::chrono::steady_clock::now();
    const auto new_result = new_path();
    const auto t2 = std::chrono::steady_clock::now();
    old_s += std::chrono::duration<double>(t1 - t0).count();
    new_s += std::chrono::duration<double>(t2 - t1).count();
    for (std::size_t i = 0; i < old_result.size(); ++i)
      largest_difference = std::max(largest_difference, (old_result[i] - new_result[i]).norm());
  }
  const double calls = static_cast<double>(state.iterations()) * static_cast<double>(kPoints);
  state.counters["old_ns"] = 1e9 * old_s / calls;
  state.counters["new_ns"] = 1e9 * new_s / calls;
  state.counters["old_over_new"] = old_s / new_s;
  state.counters["largest_difference"] = largest_difference;
}

void BM_CompositeOldVsNew(benchmark::State& state) {
  // IGRF-14 plus two uniform offsets (one evaluation of the main field, so the ratio shows
  // what the shared position saves in a realistic composite).
  larmor::harness::RecordingContext context;
  const auto main =
      larmor::harness::run_stage("fieldmodels.iaga_table", {{"path", kTable}}, {}, context)
          .at("model");
  const std::vector<Eigen::Vector3d> offsets{{10, -20, 30}, {-5, 7, 1}};
  larmor::harness::ProductLists parts{{"main", {main}}, {"perturbations", {}}};
  for (const auto& ned : offsets)
    parts["perturbations"].push_back(
        larmor::harness::run_stage("fieldmodels.uniform_perturbation",
                                   {{"north_nT", std::to_string(ned.x())},
                                    {"east_nT", std::to_string(ned.y())},
                                    {"down_nT", std::to_string(ned.z())}},
                                   {}, context)
            .at("perturbation"));
  const auto composite =
      larmor::harness::run_stage_with_lists("fieldmodels.composite", {}, parts, context)
          .at("model");
  const auto& main_model = dynamic_cast<const larmor::FieldModel&>(*main);
  const auto& composite_model = dynamic_cast<const larmor::FieldModel&>(*composite);
  const auto evaluate = [&](auto&& field_at) {
    std::vector<Eigen::Vector3d> out;
    out.reserve(kPoints);
    for (const auto& s : track())
      out.push_back(
          field_at(s.year, larmor::geo::Geodetic{s.lat_deg * kDeg, s.lon_deg * kDeg, s.height_m})
              .ned_nT);
    return out;
  };
  time_old_and_new(
      state,
      [&] {
        return evaluate([&](double year, const larmor::geo::Geodetic& p) {
          return legacy::composite_field(main_model, offsets, year, p);
        });
      },
      [&] {
        return evaluate([&](double year, const larmor::geo::Geodetic& p) {
          return composite_model.field(year, p);
        });
      });
}
BENCHMARK(BM_CompositeOldVsNew)->Unit(benchmark::kMillisecond);

void BM_EcefToInertialOldVsNew(benchmark::State& state) {
  const larmor::geo::FlightClock clock("1978-03-09T08:13:10Z");
  const legacy::EarthRotation old_rotation(clock, 0.0, 600.0, 10.0);
  const larmor::geo::EarthRotation new_rotation(clock, 0.0, 600.0, 10.0);
  const Eigen::Vector3d east(0.0, 1.0, 0.0);
  const auto evaluate = [&](const auto& rotation) {
    std::vector<Eigen::Vector3d> out;
    out.reserve(kPoints);
    for (std::size_t i = 0; i < kPoints; ++i)
      out.push_back(rotation.ecef_to_inertial(600.0 * double(i) / kPoints) * east);
    return out;
  };
  time_old_and_new(
      state, [&] { return evaluate(old_rotation); }, [&] { return evaluate(new_rotation); });
}
BENCHMARK(BM_EcefToInertialOldVsNew)->Unit(benchmark::kMillisecond);

}  // namespace
