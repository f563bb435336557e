// The star camera of a despun payload (issue 11): starsensor.camera_history and
// starsensor.camera_scores on attitudes made here from an exact rotation model (independent of
// the simulator and the solver), then the despun 1978 flight simulated and reduced through
// pipelines/star-camera-1978.yaml, its flight folder reduced again, and the report's figure.

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <regex>
#include <sstream>

#include "flight_fixtures.hpp"
#include "harness.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/flight/stars.hpp"

namespace larmor {
namespace {

namespace fs = std::filesystem;
constexpr double deg = std::numbers::pi / 180;
constexpr double arcsec = deg / 3600;

// A camera 30 deg off the body's z axis, turned about it (any rotation would do).
Eigen::Quaterniond camera_to_body() {
  return Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(30 * deg, Eigen::Vector3d::UnitX()))
      .normalized();
}

std::shared_ptr<FlightMeta> flight_with_camera() {
  auto meta = test_fixtures::flight_1978();
  FlightMeta::StarCamera camera;
  const auto q = camera_to_body();
  camera.q_body_from_camera = {q.w(), q.x(), q.y(), q.z()};
  camera.fov_deg = 12;
  meta->star_camera = camera;
  return meta;
}

// A despun body: R_IB(t) = R0 Exp([omega_B] t), omega_B constant in body components.
struct RotatingBody {
  Eigen::Matrix3d R0 =
      (Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized())).toRotationMatrix();
  Eigen::Vector3d omega_B = Eigen::Vector3d(0.21, -0.33, 0.12) * deg;
  [[nodiscard]] Eigen::Matrix3d R_IB(double t) const {
    return R0 * Eigen::AngleAxisd(omega_B.norm() * t, omega_B.normalized()).toRotationMatrix();
  }
};

// CameraAttitudes of frames at 10 Hz from the rotating body, each turned by `error(k)` (small
// rotation in camera components), with the stated sigmas; frames in `unsolved` are not solved.
std::shared_ptr<CameraAttitudes> camera_attitudes(
    const RotatingBody& body,
    std::size_t frames,
    double sigma_cross_arcsec,
    double sigma_roll_arcsec,
    const std::function<Eigen::Vector3d(std::size_t)>& error,
    const std::vector<std::size_t>& unsolved = {}) {
  using A = CameraAttitudes;
  const Eigen::Matrix3d R_BC = camera_to_body().toRotationMatrix();
  std::vector<std::int64_t> frame, solved, stars, matched;
  std::vector<double> t, ra, dec, roll, sc, sr, qw, qx, qy, qz, fov, sfov, k1, fap, rms, smear;
  std::vector<std::string> mode, reason;
  std::vector<std::uint32_t> flags;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 0; k < frames; ++k) {
    const double tk = 400 + 0.1 * static_cast<double>(k);
    frame.push_back(static_cast<std::int64_t>(k));
    t.push_back(tk);
    const bool ok = std::find(unsolved.begin(), unsolved.end(), k) == unsolved.end();
    solved.push_back(ok ? 1 : 0);
    mode.push_back(ok ? "tracking" : "");
    reason.push_back(ok ? "" : "nothing credible matched");
    flags.push_back(ok ? 0u : camera_frame_flag::no_match);
    const Eigen::Vector3d e = error(k);
    Eigen::Matrix3d R_IC = body.R_IB(tk) * R_BC;
    if (e.norm() > 0) R_IC = R_IC * Eigen::AngleAxisd(e.norm(), e.normalized()).toRotationMatrix();
    const Eigen::Quaterniond q(R_IC);
    qw.push_back(ok ? q.w() : nan);
    qx.push_back(ok ? q.x() : nan);
    qy.push_back(ok ? q.y() : nan);
    qz.push_back(ok ? q.z() : nan);
    for (auto* c : {&ra, &dec, &roll}) c->push_back(nan);  // not read by the stages
    sc.push_back(ok ? sigma_cross_arcsec : nan);
    sr.push_back(ok ? sigma_roll_arcsec : nan);
    fov.push_back(12);
    sfov.push_back(0.001);
    k1.push_back(0);
    stars.push_back(30);
    matched.push_back(ok ? 20 : 0);
    fap.push_back(1e-20);
    rms.push_back(3);
    smear.push_back(1);
  }
  auto table = std::make_shared<A>();
  table->set(A::frame, frame);
  table->set(A::t_rx_s, t);
  table->set(A::t_s, t);
  table->set(A::solved, solved);
  table->set(A::mode, mode);
  table->set(A::reason, reason);
  table->set(A::ra_deg, ra);
  table->set(A::dec_deg, dec);
  table->set(A::roll_deg, roll);
  table->set(A::sigma_cross_arcsec, sc);
  table->set(A::sigma_roll_arcsec, sr);
  table->set(A::q_w, qw);
  table->set(A::q_x, qx);
  table->set(A::q_y, qy);
  table->set(A::q_z, qz);
  table->set(A::fov_deg, fov);
  table->set(A::sigma_fov_deg, sfov);
  table->set(A::k1, k1);
  table->set(A::stars, stars);
  table->set(A::matched, matched);
  table->set(A::false_match_probability, fap);
  table->set(A::rms_residual_arcsec, rms);
  table->set(A::smear_px, smear);
  table->set_flags(flags);
  return table;
}

// The truth of the same frames (TruthCamera with the body quaternion and rates).
std::shared_ptr<TruthCamera> truth_of(const RotatingBody& body, std::size_t frames) {
  using T = TruthCamera;
  const Eigen::Matrix3d R_BC = camera_to_body().toRotationMatrix();
  std::vector<std::int64_t> frame;
  std::vector<double> t, ra, dec, roll, qw, qx, qy, qz, rate, bw, bx, by, bz, wx, wy, wz;
  for (std::size_t k = 0; k < frames; ++k) {
    const double tk = 400 + 0.1 * static_cast<double>(k);
    frame.push_back(static_cast<std::int64_t>(k));
    t.push_back(tk);
    const Eigen::Quaterniond q(body.R_IB(tk) * R_BC), b(body.R_IB(tk));
    qw.push_back(q.w());
    qx.push_back(q.x());
    qy.push_back(q.y());
    qz.push_back(q.z());
    bw.push_back(b.w());
    bx.push_back(b.x());
    by.push_back(b.y());
    bz.push_back(b.z());
    ra.push_back(0);
    dec.push_back(0);
    roll.push_back(0);
    rate.push_back(body.omega_B.norm() / deg);
    wx.push_back(body.omega_B.x() / deg);
    wy.push_back(body.omega_B.y() / deg);
    wz.push_back(body.omega_B.z() / deg);
  }
  auto table = std::make_shared<T>();
  table->set(T::frame, frame);
  table->set(T::t_s, t);
  table->set(T::ra_deg, ra);
  table->set(T::dec_deg, dec);
  table->set(T::roll_deg, roll);
  table->set(T::q_w, qw);
  table->set(T::q_x, qx);
  table->set(T::q_y, qy);
  table->set(T::q_z, qz);
  table->set(T::rate_deg_per_s, rate);
  table->set(T::body_q_w, bw);
  table->set(T::body_q_x, bx);
  table->set(T::body_q_y, by);
  table->set(T::body_q_z, bz);
  table->set(T::omega_x_deg_per_s, wx);
  table->set(T::omega_y_deg_per_s, wy);
  table->set(T::omega_z_deg_per_s, wz);
  return table;
}

double quantity(const Quantities& q, const std::string& name) {
  const auto names = q[Quantities::quantity];
  const auto values = q[Quantities::number];
  for (std::size_t i = 0; i < q.rows(); ++i)
    if (names[i] == name) return values[i];
  ADD_FAILURE() << "no quantity " << name;
  return std::numeric_limits<double>::quiet_NaN();
}

// The body attitude of exact camera attitudes is the true body attitude, the rates of the local
// fit are the true rates (a constant body rate is a rotation about a fixed axis: the fit's model
// is exact), and the history table holds z_B's direction and CRA + SRA about it.
TEST(CameraHistory, ExactCameraAttitudesGiveTheTrueBodyAttitudeAndRates) {
  const RotatingBody body;
  const std::size_t n = 40;
  harness::RecordingContext context;
  const auto out = harness::run_stage(
      "starsensor.camera_history", {},
      {{"attitudes",
        camera_attitudes(body, n, 2, 20, [](std::size_t) { return Eigen::Vector3d::Zero(); }, {7})},
       {"flight", flight_with_camera()}},
      context);
  const auto& table = harness::product<CameraBodyAttitudes>(out, "body");
  using B = CameraBodyAttitudes;
  ASSERT_EQ(table.rows(), n);
  for (std::size_t k = 0; k < n; ++k) {
    if (k == 7) {
      EXPECT_EQ(table[B::solved][k], 0);
      EXPECT_TRUE(std::isnan(table[B::q_w][k]));
      EXPECT_EQ(table.flags()[k], camera_frame_flag::no_match);
      continue;
    }
    const Eigen::Matrix3d R_true = body.R_IB(400 + 0.1 * static_cast<double>(k));
    const Eigen::Quaterniond q(table[B::q_w][k], table[B::q_x][k], table[B::q_y][k],
                               table[B::q_z][k]);
    EXPECT_LT(Eigen::AngleAxisd(q.toRotationMatrix().transpose() * R_true).angle(), 1e-12) << k;
    const Eigen::Vector3d z = R_true.col(2);
    EXPECT_NEAR(table[B::dec_z_deg][k], std::asin(z.z()) / deg, 1e-9);
    EXPECT_NEAR(table[B::omega_x_deg_per_s][k], body.omega_B.x() / deg, 1e-9) << k;
    EXPECT_NEAR(table[B::omega_y_deg_per_s][k], body.omega_B.y() / deg, 1e-9) << k;
    EXPECT_NEAR(table[B::omega_z_deg_per_s][k], body.omega_B.z() / deg, 1e-9) << k;
    EXPECT_GE(table[B::rate_frames][k], 3);
  }
  // History: C = z_B, rho = 0, CRA + SRA the rotation about z_B (R_KB = Rz(CRA + SRA - 180)).
  const auto& history = harness::product<StarAttitudeHistory>(out, "history");
  using H = StarAttitudeHistory;
  ASSERT_EQ(history.rows(), n - 1);
  for (std::size_t r = 0; r < history.rows(); ++r) {
    const Eigen::Matrix3d R_IB = body.R_IB(history[H::t_s][r]);
    const double ra = history[H::RA_C_deg][r] * deg, de = history[H::DE_C_deg][r] * deg;
    const Eigen::Vector3d C(std::cos(de) * std::cos(ra), std::cos(de) * std::sin(ra), std::sin(de));
    EXPECT_LT((C - R_IB.col(2)).norm(), 1e-12);
    EXPECT_EQ(history[H::rho_deg][r], 0);
    EXPECT_TRUE(std::isnan(history[H::CRA_deg][r]));
    // Rebuild R_IB from the row: R_IK(C) Rz(CRA + SRA - 180).
    const Eigen::Vector3d y_K = (Eigen::Vector3d::UnitZ() - C.z() * C).normalized();
    Eigen::Matrix3d R_IK;
    R_IK << y_K.cross(C), y_K, C;
    const Eigen::Matrix3d rebuilt =
        R_IK *
        Eigen::AngleAxisd((history[H::CRA_plus_SRA_deg][r] - 180) * deg, Eigen::Vector3d::UnitZ())
            .toRotationMatrix();
    EXPECT_LT(Eigen::AngleAxisd(rebuilt.transpose() * R_IB).angle(), 1e-9);
    EXPECT_NEAR(history[H::omega_s_deg_per_s][r], body.omega_B.z() / deg, 1e-9);
  }
}

// The frame's rotation about z_B from the coning frame of C = z_B, computed here on its own.
double cra_plus_sra_deg(const Eigen::Matrix3d& R_IB) {
  const Eigen::Vector3d C = R_IB.col(2);
  const Eigen::Vector3d y_K = (Eigen::Vector3d::UnitZ() - C.z() * C).normalized();
  Eigen::Matrix3d R_IK;
  R_IK << y_K.cross(C), y_K, C;
  const Eigen::Matrix3d R_KB = R_IK.transpose() * R_IB;
  return std::atan2(R_KB(1, 0), R_KB(0, 0)) / deg + 180;
}

// sigma_CRA_plus_SRA against a Monte Carlo of the frame's stated errors (2 arcsec across the
// boresight, 20 about it, for a camera 30 deg off z_B).
TEST(CameraHistory, CraPlusSraSigmaMatchesAMonteCarloOfTheFrameErrors) {
  const RotatingBody body;
  harness::RecordingContext context;
  const auto out = harness::run_stage(
      "starsensor.camera_history", {},
      {{"attitudes",
        camera_attitudes(body, 5, 2, 20, [](std::size_t) { return Eigen::Vector3d::Zero(); })},
       {"flight", flight_with_camera()}},
      context);
  const auto& history = harness::product<StarAttitudeHistory>(out, "history");
  const Eigen::Matrix3d R_BC = camera_to_body().toRotationMatrix();
  const Eigen::Matrix3d R_IC = body.R_IB(history[StarAttitudeHistory::t_s][0]) * R_BC;
  const double centre = cra_plus_sra_deg(R_IC * R_BC.transpose());
  std::mt19937_64 random(5);
  std::normal_distribution<double> gauss;
  double sum2 = 0;
  const int samples = 20000;
  for (int i = 0; i < samples; ++i) {
    const Eigen::Vector3d e =
        Eigen::Vector3d(2 * gauss(random), 2 * gauss(random), 20 * gauss(random)) * arcsec;
    const Eigen::Matrix3d turned =
        R_IC * Eigen::AngleAxisd(e.norm(), e.normalized()).toRotationMatrix() * R_BC.transpose();
    sum2 += std::pow(std::remainder(cra_plus_sra_deg(turned) - centre, 360.0), 2);
  }
  const double monte_carlo = std::sqrt(sum2 / samples);
  EXPECT_NEAR(history.doubles("sigma_CRA_plus_SRA_deg")[0] / monte_carlo, 1.0, 0.03)
      << monte_carlo * 3600 << " arcsec";
}

// The rate sigmas of the local fit: frames with Gaussian errors of the stated sigmas give body
// rates whose errors over their sigmas have unit width.
TEST(CameraHistory, RateSigmasMatchTheScatter) {
  const RotatingBody body;
  std::mt19937_64 random(11);
  std::normal_distribution<double> gauss;
  const double sigma_cross = 3, sigma_roll = 30;
  const auto error = [&](std::size_t) -> Eigen::Vector3d {
    return Eigen::Vector3d(sigma_cross * gauss(random), sigma_cross * gauss(random),
                           sigma_roll * gauss(random)) *
           arcsec;
  };
  const std::size_t n = 2000;
  harness::RecordingContext context;
  const auto out =
      harness::run_stage("starsensor.camera_history", {{"rate_window_s", "1.0"}},
                         {{"attitudes", camera_attitudes(body, n, sigma_cross, sigma_roll, error)},
                          {"flight", flight_with_camera()}},
                         context);
  const auto& table = harness::product<CameraBodyAttitudes>(out, "body");
  using B = CameraBodyAttitudes;
  // Every 11th frame: windows of 11 frames do not overlap, so the pulls are independent.
  double sum2[3] = {0, 0, 0};
  std::size_t count = 0;
  for (std::size_t k = 5; k + 5 < n; k += 11) {
    const double pulls[3] = {(table[B::omega_x_deg_per_s][k] - body.omega_B.x() / deg) /
                                 table[B::sigma_omega_x_deg_per_s][k],
                             (table[B::omega_y_deg_per_s][k] - body.omega_B.y() / deg) /
                                 table[B::sigma_omega_y_deg_per_s][k],
                             (table[B::omega_z_deg_per_s][k] - body.omega_B.z() / deg) /
                                 table[B::sigma_omega_z_deg_per_s][k]};
    for (int a = 0; a < 3; ++a) sum2[a] += pulls[a] * pulls[a];
    ++count;
  }
  for (int a = 0; a < 3; ++a) {
    const double width = std::sqrt(sum2[a] / static_cast<double>(count));
    EXPECT_NEAR(width, 1.0, 0.15) << "axis " << a << " over " << count << " windows";
  }
}

// Scores: a known error in camera components comes back as the boresight and roll errors and
// the pulls; a frame off by more than the limit is wrong; unsolved frames count against the
// solved fraction.
TEST(CameraScores, KnownErrorsComeBack) {
  const RotatingBody body;
  const std::size_t n = 20;
  const auto error = [](std::size_t k) -> Eigen::Vector3d {
    if (k == 3) return Eigen::Vector3d(0.5 * deg, 0, 0);  // wrong
    return Eigen::Vector3d(6, -8, 40) * arcsec;           // 10 arcsec off the boresight
  };
  harness::RecordingContext context;
  const auto attitudes = camera_attitudes(body, n, 5, 20, error, {4, 9});
  const auto truth = truth_of(body, n);
  const auto history =
      harness::run_stage("starsensor.camera_history", {},
                         {{"attitudes", attitudes}, {"flight", flight_with_camera()}}, context);
  const auto out = harness::run_stage(
      "starsensor.camera_scores", {},
      {{"attitudes", attitudes}, {"truth_camera", truth}, {"body", history.at("body")}}, context);
  const auto& scores = harness::product<larmor::CameraScores>(out, "scores");
  using S = larmor::CameraScores;
  ASSERT_EQ(scores.rows(), n);
  for (std::size_t k = 0; k < n; ++k) {
    if (k == 4 || k == 9) {
      EXPECT_EQ(scores[S::solved][k], 0);
      continue;
    }
    if (k == 3) {
      EXPECT_EQ(scores[S::wrong][k], 1);
      EXPECT_NEAR(scores[S::boresight_error_arcsec][k], 1800, 1e-6);
      continue;
    }
    EXPECT_EQ(scores[S::wrong][k], 0);
    EXPECT_NEAR(scores[S::boresight_error_arcsec][k], 10, 1e-3);
    EXPECT_NEAR(scores[S::roll_error_arcsec][k], 40, 1e-3);
    EXPECT_NEAR(scores[S::pull_x][k], 6.0 / 5, 1e-4);
    EXPECT_NEAR(scores[S::pull_y][k], -8.0 / 5, 1e-4);
    EXPECT_NEAR(scores[S::pull_roll][k], 2, 1e-4);
  }
  const auto& q = harness::product<Quantities>(out, "quantities");
  EXPECT_NEAR(quantity(q, "camera_solved_fraction"), 18.0 / 20, 1e-12);
  EXPECT_NEAR(quantity(q, "camera_wrong_fraction"), 1.0 / 20, 1e-12);
  EXPECT_NEAR(quantity(q, "camera_boresight_error_median"), 10, 1e-3);
}

// --- The despun 1978 flight -------------------------------------------------------------------

const fs::path kPipelines = fs::path(LARMOR_SOURCE_DIR) / "pipelines";
const fs::path kDespunScenario = kPipelines / "scenarios" / "poker-flat-1978-despun.yaml";

// The flight folder the simulation writes (removed at the end of the test program).
const fs::path& despun_folder() {
  static const fs::path folder =
      fs::temp_directory_path() / ("larmor-despun-flight-" + std::to_string(::getpid()));
  return folder;
}
struct RemoveFolder : ::testing::Environment {
  void TearDown() override { fs::remove_all(despun_folder()); }
};
const auto* const remove_folder = ::testing::AddGlobalTestEnvironment(new RemoveFolder);

const harness::Products& catalogue() {
  static const harness::Products products = [] {
    harness::RecordingContext context;
    return harness::run_stage("starsensor.catalogue", {}, {}, context);
  }();
  return products;
}

// simulation.flight on the despun scenario (IGRF-12, no sheets), once per test program; it
// also writes the flight folder.
const harness::Products& despun_flight() {
  static const harness::Products products = [] {
    harness::RecordingContext context;
    const auto igrf = harness::run_stage("fieldmodels.igrf", {}, {}, context);
    return harness::run_stage(
        "simulation.flight",
        {{"scenario", kDespunScenario.string()}, {"output_folder", despun_folder().string()}},
        {{"field", igrf.at("model")}, {"catalogue", catalogue().at("catalogue")}}, context);
  }();
  return products;
}

// starsensor.camera_attitude on the simulated frames in memory, once per test program.
const harness::Products& camera_from_memory() {
  static const harness::Products products = [] {
    const auto& flight = despun_flight();
    harness::RecordingContext context;
    return harness::run_stage("starsensor.camera_attitude", {},
                              {{"catalogue", catalogue().at("catalogue")},
                               {"frames", flight.at("camera_frames")},
                               {"images", flight.at("camera_images")},
                               {"flight", flight.at("meta")},
                               {"trajectory", flight.at("trajectory")}},
                              context);
  }();
  return products;
}

// CameraAttitudes that a perfect solver would give: the truth's quaternions, stated sigmas.
std::shared_ptr<CameraAttitudes> attitudes_from_truth(const TruthCamera& truth) {
  using A = CameraAttitudes;
  using T = TruthCamera;
  const std::size_t n = truth.rows();
  auto table = std::make_shared<A>();
  const auto copy = [](auto span) { return std::vector(span.begin(), span.end()); };
  table->set(A::frame, copy(truth[T::frame]));
  table->set(A::t_rx_s, copy(truth[T::t_s]));
  table->set(A::t_s, copy(truth[T::t_s]));
  table->set(A::solved, std::vector<std::int64_t>(n, 1));
  table->set(A::mode, std::vector<std::string>(n, "tracking"));
  table->set(A::reason, std::vector<std::string>(n, ""));
  table->set(A::ra_deg, copy(truth[T::ra_deg]));
  table->set(A::dec_deg, copy(truth[T::dec_deg]));
  table->set(A::roll_deg, copy(truth[T::roll_deg]));
  table->set(A::sigma_cross_arcsec, std::vector<double>(n, 1.0));
  table->set(A::sigma_roll_arcsec, std::vector<double>(n, 10.0));
  table->set(A::q_w, copy(truth[T::q_w]));
  table->set(A::q_x, copy(truth[T::q_x]));
  table->set(A::q_y, copy(truth[T::q_y]));
  table->set(A::q_z, copy(truth[T::q_z]));
  table->set(A::fov_deg, std::vector<double>(n, 12.0));
  table->set(A::sigma_fov_deg, std::vector<double>(n, 0.0));
  table->set(A::k1, std::vector<double>(n, 0.0));
  table->set(A::stars, std::vector<std::int64_t>(n, 0));
  table->set(A::matched, std::vector<std::int64_t>(n, 0));
  table->set(A::false_match_probability, std::vector<double>(n, 0.0));
  table->set(A::rms_residual_arcsec, std::vector<double>(n, 0.0));
  table->set(A::smear_px, std::vector<double>(n, 0.0));
  table->set_flags(std::vector<std::uint32_t>(n, 0));
  return table;
}

// The simulated despun phase: frames at 10 Hz with 50 ms exposures, residual rates in
// 0.1-0.5 deg/s, flight.yaml's camera block; the history of truth-fed camera attitudes is the
// simulator's own body attitude (computed there from R_IB(t), here through flight.yaml's
// camera-to-body rotation) and its rates are the true body rates.
TEST(DespunFlight, TruthFedHistoryIsTheTrueBodyAttitude) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const auto& flight = despun_flight();
  const auto& frames = harness::product<CameraFrames>(flight, "camera_frames");
  const auto& images = harness::product<CameraImages>(flight, "camera_images");
  const auto& truth = harness::product<TruthCamera>(flight, "truth_camera");
  const auto& meta = harness::product<FlightMeta>(flight, "meta");
  ASSERT_EQ(frames.rows(), 240u);
  ASSERT_EQ(images.images.size(), frames.rows());
  ASSERT_EQ(truth.rows(), frames.rows());
  EXPECT_EQ(images.images.front().width, 1024);
  EXPECT_EQ(images.images.front().height, 768);
  ASSERT_TRUE(meta.star_camera.has_value());
  const auto t = truth[TruthCamera::t_s];
  const auto exposure = frames[CameraFrames::exposure_s];
  for (std::size_t k = 1; k < t.size(); ++k) {
    EXPECT_NEAR(t[k] - t[k - 1], 0.1, 1e-9);
    EXPECT_EQ(exposure[k], 0.05);
  }
  for (double rate : truth[TruthCamera::rate_deg_per_s]) {
    EXPECT_GE(rate, 0.1);
    EXPECT_LE(rate, 0.5);
  }
  // Receiver time is payload time plus the light time (about 1 ms at 300 km).
  const auto t_rx = frames[CameraFrames::t_rx_s];
  for (std::size_t k = 0; k < t.size(); ++k) {
    EXPECT_GT(t_rx[k] - t[k], 2e-4);
    EXPECT_LT(t_rx[k] - t[k], 3e-3);
  }

  harness::RecordingContext context;
  const auto out = harness::run_stage(
      "starsensor.camera_history", {},
      {{"attitudes", attitudes_from_truth(truth)}, {"flight", flight.at("meta")}}, context);
  const auto& body = harness::product<CameraBodyAttitudes>(out, "body");
  using B = CameraBodyAttitudes;
  using T = TruthCamera;
  ASSERT_EQ(body.rows(), truth.rows());
  double worst_angle = 0, worst_rate_centred = 0, worst_rate_edge = 0;
  for (std::size_t k = 0; k < body.rows(); ++k) {
    const Eigen::Quaterniond solved(body[B::q_w][k], body[B::q_x][k], body[B::q_y][k],
                                    body[B::q_z][k]);
    const Eigen::Quaterniond true_body(truth[T::body_q_w][k], truth[T::body_q_x][k],
                                       truth[T::body_q_y][k], truth[T::body_q_z][k]);
    worst_angle = std::max(worst_angle, solved.angularDistance(true_body));
    const double rate_error =
        std::max({std::abs(body[B::omega_x_deg_per_s][k] - truth[T::omega_x_deg_per_s][k]),
                  std::abs(body[B::omega_y_deg_per_s][k] - truth[T::omega_y_deg_per_s][k]),
                  std::abs(body[B::omega_z_deg_per_s][k] - truth[T::omega_z_deg_per_s][k])});
    const bool centred = k >= 2 && k + 2 < body.rows();
    (centred ? worst_rate_centred : worst_rate_edge) =
        std::max(centred ? worst_rate_centred : worst_rate_edge, rate_error);
  }
  EXPECT_LT(worst_angle, 1e-12);
  // The local fit takes the rate constant over its 0.5 s (5 frames). Centred on the frame, the
  // drift's linear change cancels; at the first and last two frames the window is one-sided
  // and the fit gives the rate up to 0.25 s away: 2e-3 deg/s^2 x 0.125 s ~ 2.5e-4 deg/s.
  EXPECT_LT(worst_rate_centred, 1e-5) << "deg/s";
  EXPECT_LT(worst_rate_edge, 3e-4) << "deg/s";
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? std::numeric_limits<double>::quiet_NaN() : v[v.size() / 2];
}

// The despun flight reduced from its frames: every frame solved (or unsolved with a reason),
// none wrong; the boresight errors against the frames' own sigmas (pulls of width near 1), the
// median and 95th percentile of the boresight error in arcsec; the history's body rates against
// the true rates within their sigmas.
TEST(DespunFlight, ReducedFramesMeetTheirSigmasAndTheRatesTheTruth) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const auto& flight = despun_flight();
  const auto& camera = camera_from_memory();
  const auto& attitudes = harness::product<CameraAttitudes>(camera, "attitudes");
  ASSERT_EQ(attitudes.rows(), 240u);
  for (std::size_t k = 0; k < attitudes.rows(); ++k) {
    if (attitudes[CameraAttitudes::solved][k] != 1) {
      EXPECT_FALSE(attitudes[CameraAttitudes::reason][k].empty()) << "frame " << k;
    }
  }

  harness::RecordingContext context;
  const auto history = harness::run_stage(
      "starsensor.camera_history", {},
      {{"attitudes", camera.at("attitudes")}, {"flight", flight.at("meta")}}, context);
  const auto scored = harness::run_stage("starsensor.camera_scores", {},
                                         {{"attitudes", camera.at("attitudes")},
                                          {"truth_camera", flight.at("truth_camera")},
                                          {"body", history.at("body")}},
                                         context);
  const auto& q = harness::product<Quantities>(scored, "quantities");
  const double solved = quantity(q, "camera_solved_fraction");
  const double wrong = quantity(q, "camera_wrong_fraction");
  const double bore_median = quantity(q, "camera_boresight_error_median");
  const double bore_p95 = quantity(q, "camera_boresight_error_p95");
  const double pull_cross = quantity(q, "camera_pull_width_cross");
  const double pull_roll = quantity(q, "camera_pull_width_roll");
  const double rate_pull = quantity(q, "camera_rate_pull_width");
  std::cout << "despun flight: solved " << solved << ", wrong " << wrong
            << ", boresight error median " << bore_median << " arcsec, 95% " << bore_p95
            << " arcsec, pull widths " << pull_cross << " (cross) " << pull_roll
            << " (roll), rate pull width " << rate_pull << ", rate error RMS "
            << quantity(q, "camera_rate_error_rms") << " deg/s\n";
  EXPECT_GE(solved, 0.99);
  EXPECT_EQ(wrong, 0);
  // The boresight error of a frame is the length of a 2-D error of sigma_cross per axis: its
  // median is 1.18 sigma and its 95th percentile 2.45 sigma when the sigmas are right.
  const auto sigma = attitudes[CameraAttitudes::sigma_cross_arcsec];
  const double sigma_median = median({sigma.begin(), sigma.end()});
  EXPECT_NEAR(bore_median / sigma_median, 1.18, 0.25);
  EXPECT_NEAR(bore_p95 / sigma_median, 2.45, 0.6);
  EXPECT_LT(bore_median, 10) << "arcsec";
  EXPECT_NEAR(pull_cross, 1.0, 0.25);
  EXPECT_NEAR(pull_roll, 1.0, 0.25);
  EXPECT_NEAR(rate_pull, 1.0, 0.3);

  // The history's rates against the true body rates.
  const auto& body = harness::product<CameraBodyAttitudes>(history, "body");
  const auto& truth = harness::product<TruthCamera>(flight, "truth_camera");
  using B = CameraBodyAttitudes;
  using T = TruthCamera;
  std::size_t within = 0, rated = 0;
  for (std::size_t k = 0; k < body.rows(); ++k) {
    if (!std::isfinite(body[B::omega_x_deg_per_s][k])) continue;
    ++rated;
    const bool ok = std::abs(body[B::omega_x_deg_per_s][k] - truth[T::omega_x_deg_per_s][k]) <
                        3 * body[B::sigma_omega_x_deg_per_s][k] &&
                    std::abs(body[B::omega_y_deg_per_s][k] - truth[T::omega_y_deg_per_s][k]) <
                        3 * body[B::sigma_omega_y_deg_per_s][k] &&
                    std::abs(body[B::omega_z_deg_per_s][k] - truth[T::omega_z_deg_per_s][k]) <
                        3 * body[B::sigma_omega_z_deg_per_s][k];
    within += ok ? 1 : 0;
  }
  EXPECT_GE(rated, 235u);
  EXPECT_GE(static_cast<double>(within) / static_cast<double>(rated), 0.97);
}

// The flight folder the simulation wrote (16-bit PNG frames, star_camera.csv, flight.yaml's
// star_camera block), read by telemetry.flight_folder and reduced from the files: the same
// attitudes as from the frames in memory.
TEST(DespunFlight, FlightFolderReducesToTheSameAttitudes) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  (void)despun_flight();
  ASSERT_TRUE(fs::exists(despun_folder() / "star_camera.csv"));
  ASSERT_TRUE(fs::exists(despun_folder() / "truth_camera.csv"));
  ASSERT_TRUE(fs::exists(despun_folder() / "frames" / "000239.png"));
  harness::RecordingContext context;
  const auto folder = harness::run_stage("telemetry.flight_folder",
                                         {{"path", despun_folder().string()}}, {}, context);
  const auto& meta = harness::product<FlightMeta>(folder, "meta");
  ASSERT_TRUE(meta.star_camera.has_value());
  const auto from_files = harness::run_stage("starsensor.camera_attitude", {},
                                             {{"catalogue", catalogue().at("catalogue")},
                                              {"frames", folder.at("camera_frames")},
                                              {"flight", folder.at("meta")},
                                              {"trajectory", folder.at("trajectory")}},
                                             context);
  const auto& a = harness::product<CameraAttitudes>(camera_from_memory(), "attitudes");
  const auto& b = harness::product<CameraAttitudes>(from_files, "attitudes");
  using A = CameraAttitudes;
  ASSERT_EQ(a.rows(), b.rows());
  double worst = 0;
  for (std::size_t k = 0; k < a.rows(); ++k) {
    ASSERT_EQ(a[A::solved][k], b[A::solved][k]) << k;
    if (a[A::solved][k] != 1) continue;
    const Eigen::Quaterniond qa(a[A::q_w][k], a[A::q_x][k], a[A::q_y][k], a[A::q_z][k]);
    const Eigen::Quaterniond qb(b[A::q_w][k], b[A::q_x][k], b[A::q_y][k], b[A::q_z][k]);
    worst = std::max(worst, qa.angularDistance(qb));
    EXPECT_NEAR(a[A::t_s][k], b[A::t_s][k], 1e-6);
  }
  EXPECT_LT(worst / arcsec, 0.01);
  // The folder's truth_camera.csv is the simulator's truth, to the digits CSV keeps.
  const auto& truth_read = harness::product<TruthCamera>(folder, "truth_camera");
  const auto& truth = harness::product<TruthCamera>(despun_flight(), "truth_camera");
  ASSERT_EQ(truth_read.rows(), truth.rows());
  for (std::size_t k = 0; k < truth.rows(); ++k) {
    EXPECT_EQ(truth_read[TruthCamera::q_w][k], truth[TruthCamera::q_w][k]);
    EXPECT_EQ(truth_read[TruthCamera::omega_z_deg_per_s][k],
              truth[TruthCamera::omega_z_deg_per_s][k]);
  }
}

// The pipeline star-camera-1978.yaml end to end: the report has the camera's figure (its files
// beside the page, the page names it and its axes) and the camera's table.
TEST(DespunFlight, PipelineReportHasTheCameraFigure) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const auto run =
      harness::run_pipeline_file(kPipelines / "star-camera-1978.yaml", {}, "star-camera-1978", 2);
  ASSERT_TRUE(run.result.ok) << run.result.failed_stage << ": " << run.result.message;
  EXPECT_TRUE(fs::exists(run.folder / "report.camera_errors.svg"));
  EXPECT_TRUE(fs::exists(run.folder / "report.camera_errors.pdf"));
  std::ifstream in(run.folder / "report.html");
  std::stringstream page;
  page << in.rdbuf();
  const std::string html = page.str();
  EXPECT_NE(html.find("id=\"fig-camera_errors\""), std::string::npos);
  EXPECT_NE(html.find("Star camera attitude against the simulator"), std::string::npos);
  EXPECT_NE(html.find("boresight error (arcsec)|roll error (arcsec)"), std::string::npos);
  EXPECT_NE(html.find("<section id=\"camera\">"), std::string::npos);
  EXPECT_NE(html.find("<table class=\"camera\">"), std::string::npos);
  EXPECT_NE(html.find("<a href=\"#camera\">Star camera</a>"), std::string::npos);
  EXPECT_TRUE(fs::exists(run.folder / "camera_history.history.csv"));
  fs::remove_all(run.folder);
}

// A scenario whose spin counts or slit sensor would run past the despin is refused, naming the
// line; so is a camera that takes frames before it.
TEST(DespunFlight, ScenarioKeepsTheSpinningInstrumentsBeforeTheDespin) {
  std::ifstream in(kDespunScenario);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  const auto with = [&](const std::string& from, const std::string& to) {
    std::string changed = text;
    const auto at = changed.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) changed.replace(at, from.size(), to);
    const auto file = fs::temp_directory_path() /
                      ("larmor-despun-scenario-" + std::to_string(::getpid()) + ".yaml");
    std::ofstream(file) << changed;
    return file;
  };
  const auto message = [](const fs::path& file) {
    harness::RecordingContext context;
    try {
      (void)harness::run_stage("simulation.trajectory", {{"scenario", file.string()}}, {}, context);
    } catch (const std::exception& e) {
      fs::remove(file);
      return std::string(e.what());
    }
    fs::remove(file);
    return std::string();
  };
  const auto late = message(with("data_window_rx_s: [70, 400]", "data_window_rx_s: [70, 450]"));
  EXPECT_NE(late.find("after the despin"), std::string::npos) << late;
  EXPECT_TRUE(std::regex_search(late, std::regex(R"(larmor-despun-scenario-\d+\.yaml:\d+:\d+: )")))
      << "file:line:column: " << late;
  const auto early = message(with("frames_s: [401, 424.9]", "frames_s: [399, 424.9]"));
  EXPECT_NE(early.find("before the despin"), std::string::npos) << early;
  const auto slow = message(with("frame_rate_Hz: 10", "frame_rate_Hz: 30"));
  EXPECT_NE(slow.find("longer than the frame interval"), std::string::npos) << slow;

  // flight.yaml states the exact field of view, or only a range when the scenario says so.
  harness::RecordingContext context;
  const auto exact = harness::run_stage("simulation.trajectory",
                                        {{"scenario", kDespunScenario.string()}}, {}, context);
  const auto& exact_camera = harness::product<FlightMeta>(exact, "meta").star_camera;
  ASSERT_TRUE(exact_camera.has_value());
  EXPECT_EQ(exact_camera->fov_deg, 12.0);
  const auto ranged = with("  fov_deg: 12\n", "  fov_deg: 12\n  stated_fov_range_deg: [10, 14]\n");
  const auto range_run =
      harness::run_stage("simulation.trajectory", {{"scenario", ranged.string()}}, {}, context);
  fs::remove(ranged);
  const auto& range_camera = harness::product<FlightMeta>(range_run, "meta").star_camera;
  ASSERT_TRUE(range_camera.has_value());
  EXPECT_FALSE(range_camera->fov_deg.has_value());
  EXPECT_EQ(range_camera->fov_min_deg, 10.0);
  EXPECT_EQ(range_camera->fov_max_deg, 14.0);
}

// Attitudes without flight.yaml's camera block are an error naming the flight; no frame at all
// gives empty tables and an undetermined rate, and the run goes on.
TEST(CameraHistory, NeedsTheCameraBlockAndCopesWithNoFrames) {
  const RotatingBody body;
  harness::RecordingContext context;
  const auto attitudes =
      camera_attitudes(body, 5, 2, 20, [](std::size_t) { return Eigen::Vector3d::Zero(); });
  try {
    (void)harness::run_stage("starsensor.camera_history", {},
                             {{"attitudes", attitudes}, {"flight", test_fixtures::flight_1978()}},
                             context);
    ADD_FAILURE() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("no star_camera block"), std::string::npos) << e.what();
  }
  const auto none =
      camera_attitudes(body, 0, 2, 20, [](std::size_t) { return Eigen::Vector3d::Zero(); });
  const auto out =
      harness::run_stage("starsensor.camera_history", {},
                         {{"attitudes", none}, {"flight", test_fixtures::flight_1978()}}, context);
  EXPECT_EQ(harness::product<CameraBodyAttitudes>(out, "body").rows(), 0u);
  EXPECT_EQ(harness::product<StarAttitudeHistory>(out, "history").rows(), 0u);
  const auto& q = harness::product<Quantities>(out, "quantities");
  const auto names = q[Quantities::quantity];
  const auto status = q[Quantities::status];
  for (std::size_t i = 0; i < q.rows(); ++i)
    if (names[i] == "camera_rate_median") {
      EXPECT_EQ(status[i], "undetermined");
    }
}

// The frames do not depend on the number of threads (each frame draws from its own stream).
TEST(DespunFlight, FramesDoNotDependOnTheThreads) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  std::ifstream in(kDespunScenario);
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string text = buffer.str();
  const std::string from = "frames_s: [401, 424.9]";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "frames_s: [401, 401.6]");
  const auto file =
      fs::temp_directory_path() / ("larmor-despun-short-" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(file) << text;
  harness::RecordingContext context;
  const auto igrf = harness::run_stage("fieldmodels.igrf", {}, {}, context);
  const auto simulate = [&](const std::string& threads) {
    return harness::run_stage(
        "simulation.flight", {{"scenario", file.string()}, {"threads", threads}},
        {{"field", igrf.at("model")}, {"catalogue", catalogue().at("catalogue")}}, context);
  };
  const auto one = simulate("1"), three = simulate("3");
  fs::remove(file);
  const auto& a = harness::product<CameraImages>(one, "camera_images");
  const auto& b = harness::product<CameraImages>(three, "camera_images");
  ASSERT_EQ(a.images.size(), 7u);
  ASSERT_EQ(b.images.size(), a.images.size());
  for (std::size_t k = 0; k < a.images.size(); ++k)
    EXPECT_TRUE(a.images[k].pixels == b.images[k].pixels) << k;
  // Frames differ from one another (their own noise), so the comparison above means something.
  EXPECT_FALSE(a.images[0].pixels == a.images[1].pixels);
}

}  // namespace
}  // namespace larmor
