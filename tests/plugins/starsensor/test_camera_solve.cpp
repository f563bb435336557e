// The star camera's pattern database, lost-in-space identification and attitude
// (plugins/starsensor/README.md, "Star camera: identification and attitude"): synthetic star
// lists made through the camera model, random dot fields, the cache, tracking, and the real
// frames of ESA's tetra3 test set against their reference solutions.

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include "camera_model.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/flight/stars.hpp"
#include "pattern_solver.hpp"

namespace larmor::starcamera {
namespace {

namespace fs = std::filesystem;
constexpr double deg = std::numbers::pi / 180;

const StarCatalogue& bsc5() {
  static const auto catalogue = read_star_catalogue(debian_bsc5_path, 6.5);
  return *catalogue;
}

fs::path fresh_cache(const std::string& name) {
  const fs::path folder = fs::path(testing::TempDir()) / ("larmor-camsolve-" + name);
  fs::remove_all(folder);
  return folder;
}

std::shared_ptr<const PatternDatabase> shared_database() {
  static const auto database =
      PatternDatabase::build_or_load(bsc5(), {}, fresh_cache("shared"),
                                     [](const std::string& note) { std::cout << note << "\n"; });
  return database;
}

Eigen::Quaterniond random_attitude(std::mt19937_64& random) {
  std::normal_distribution<double> normal;
  Eigen::Quaterniond q(normal(random), normal(random), normal(random), normal(random));
  return q.normalized();
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// The catalogue's stars to faintest_V through the camera at q, with Gaussian centroid noise,
// plus false stars at random places, brightest first (flux from V; the false stars' V uniform
// over 3..6).
std::vector<ExtractedStar> synthetic_stars(const Eigen::Quaterniond& q,
                                           const CameraIntrinsics& camera,
                                           double faintest_V,
                                           double noise_px,
                                           int false_stars,
                                           std::mt19937_64& random) {
  const auto ra = bsc5()[StarCatalogue::ra_deg];
  const auto de = bsc5()[StarCatalogue::de_deg];
  const auto V = bsc5()[StarCatalogue::V_mag];
  const Eigen::Matrix3d R = q.toRotationMatrix();
  std::normal_distribution<double> noise(0, noise_px);
  std::vector<ExtractedStar> stars;
  for (std::size_t row = 0; row < bsc5().rows(); ++row) {
    if (V[row] > faintest_V) continue;
    const double a = ra[row] * deg, d = de[row] * deg;
    const Eigen::Vector3d v(std::cos(d) * std::cos(a), std::cos(d) * std::sin(a), std::sin(d));
    const auto pixel = pixel_of(camera, R.transpose() * v);
    if (!pixel || !inside(camera, *pixel, 1)) continue;
    ExtractedStar s;
    s.x_px = pixel->x() + noise(random);
    s.y_px = pixel->y() + noise(random);
    s.sigma_x_px = s.sigma_y_px = noise_px;
    s.flux = std::pow(10, -0.4 * V[row]);
    stars.push_back(s);
  }
  std::uniform_real_distribution<double> x(0, camera.width - 1), y(0, camera.height - 1), mag(3, 6);
  for (int i = 0; i < false_stars; ++i) {
    ExtractedStar s;
    s.x_px = x(random);
    s.y_px = y(random);
    s.sigma_x_px = s.sigma_y_px = noise_px;
    s.flux = std::pow(10, -0.4 * mag(random));
    stars.push_back(s);
  }
  std::sort(stars.begin(), stars.end(),
            [](const ExtractedStar& a, const ExtractedStar& b) { return a.flux > b.flux; });
  if (stars.size() > 50) stars.resize(50);
  return stars;
}

TEST(CameraSolve, SyntheticStarListsSolveLostInSpaceOverTheFieldOfViewRange) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const auto database = shared_database();
  std::mt19937_64 random(11);
  std::uniform_real_distribution<double> fov(8, 20);
  int solved = 0, wrong = 0, frames = 0;
  std::vector<double> errors;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Quaterniond q = random_attitude(random);
    const CameraIntrinsics camera = CameraIntrinsics::from_fov(1024, 768, fov(random));
    const auto stars = synthetic_stars(q, camera, 6.0, 0.2, 3, random);
    if (stars.size() < 10) continue;  // a field the catalogue leaves nearly empty
    ++frames;
    const CameraSolution solution = solve_frame(stars, 1024, 768, bsc5(), *database, {});
    if (!solution.solved) {
      std::cout << fmt::format("trial {} unsolved ({} stars, fov {:.2f}): {}\n", trial,
                               stars.size(), camera.fov_deg(), solution.reason);
      continue;
    }
    ++solved;
    const Eigen::Matrix3d R = q.toRotationMatrix(),
                          S = solution.q_inertial_from_camera.toRotationMatrix();
    const double error = angle_between(R.col(2), S.col(2)) / deg * 3600;
    errors.push_back(error);
    if (error > 360) ++wrong;
    EXPECT_NEAR(solution.camera.fov_deg(), camera.fov_deg(), 0.002 * camera.fov_deg());
    const double roll_error = std::remainder(
        pointing_of(solution.q_inertial_from_camera).roll_deg - pointing_of(q).roll_deg, 360);
    EXPECT_LT(std::abs(roll_error), 0.05) << trial;
  }
  std::sort(errors.begin(), errors.end());
  std::cout << fmt::format(
      "synthetic: {} of {} solved, {} wrong, median boresight error {:.2f}\"\n", solved, frames,
      wrong, errors.empty() ? 0.0 : errors[errors.size() / 2]);
  EXPECT_EQ(wrong, 0);
  EXPECT_GE(solved, 0.99 * frames);
}

// A pointing whose field holds at least `minimum` catalogue stars to V 6.
struct SyntheticFrame {
  Eigen::Quaterniond q;
  CameraIntrinsics camera;
  std::vector<ExtractedStar> stars;
};
SyntheticFrame rich_frame(std::mt19937_64& random, double fov_deg, std::size_t minimum = 15) {
  for (;;) {
    SyntheticFrame frame{
        random_attitude(random), CameraIntrinsics::from_fov(1024, 768, fov_deg), {}};
    frame.stars = synthetic_stars(frame.q, frame.camera, 6.0, 0.2, 3, random);
    if (frame.stars.size() >= minimum) return frame;
  }
}

TEST(CameraSolve, RandomDotFieldsThatAreNotTheSkyNeverSolve) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const auto database = shared_database();
  std::mt19937_64 random(5);
  std::uniform_real_distribution<double> x(0, 1023), y(0, 767), flux(0.01, 1);
  std::uniform_int_distribution<int> count(8, 50);
  int solved = 0;
  for (int trial = 0; trial < 100; ++trial) {
    std::vector<ExtractedStar> dots(static_cast<std::size_t>(count(random)));
    for (auto& dot : dots) {
      dot.x_px = x(random);
      dot.y_px = y(random);
      dot.sigma_x_px = dot.sigma_y_px = 0.2;
      dot.flux = flux(random);
    }
    const CameraSolution solution = solve_frame(dots, 1024, 768, bsc5(), *database, {});
    if (solution.solved) ++solved;
    EXPECT_TRUE(solution.flags & camera_frame_flag::no_match) << solution.reason;
    EXPECT_NE(solution.reason.find("no credible match"), std::string::npos) << solution.reason;
  }
  EXPECT_EQ(solved, 0);
}

TEST(CameraSolve, TooFewStarsIsAReasonNotAnAttitude) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  std::vector<ExtractedStar> three(3);
  for (int i = 0; i < 3; ++i) three[i].x_px = three[i].y_px = 100.0 * (i + 1);
  const CameraSolution solution = solve_frame(three, 1024, 768, bsc5(), *shared_database(), {});
  EXPECT_FALSE(solution.solved);
  EXPECT_EQ(solution.flags, camera_frame_flag::too_few_stars);
  EXPECT_EQ(solution.reason, "too few stars: 3 extracted, a pattern needs 4");
}

TEST(CameraSolve, TrackingWithAPriorGivesTheLostInSpaceAttitude) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const auto database = shared_database();
  std::mt19937_64 random(23);
  for (int trial = 0; trial < 20; ++trial) {
    const SyntheticFrame frame = rich_frame(random, 12);
    const CameraSolution lost = solve_frame(frame.stars, 1024, 768, bsc5(), *database, {});
    ASSERT_TRUE(lost.solved) << lost.reason;
    EXPECT_EQ(lost.mode, "lost_in_space");
    // The prior 0.3 deg off about a random axis, its focal length 0.5 % off.
    std::normal_distribution<double> normal;
    const Eigen::Vector3d axis =
        Eigen::Vector3d(normal(random), normal(random), normal(random)).normalized();
    SolveOptions options;
    options.prior = AttitudePrior{frame.q * Eigen::AngleAxisd(0.3 * deg, axis), 0.5,
                                  frame.camera.focal_px * 1.005};
    const CameraSolution tracked = solve_frame(frame.stars, 1024, 768, bsc5(), *database, options);
    ASSERT_TRUE(tracked.solved) << tracked.reason;
    EXPECT_EQ(tracked.mode, "tracking");
    EXPECT_EQ(tracked.matches.size(), lost.matches.size());
    EXPECT_LT(
        lost.q_inertial_from_camera.angularDistance(tracked.q_inertial_from_camera) / deg * 3600,
        0.01);
    EXPECT_NEAR(tracked.camera.focal_px, lost.camera.focal_px, 1e-6 * lost.camera.focal_px);
    // A prior 20 deg off does not track: the frame is solved lost in space.
    options.prior->q_inertial_from_camera = frame.q * Eigen::AngleAxisd(20 * deg, axis);
    const CameraSolution fallback = solve_frame(frame.stars, 1024, 768, bsc5(), *database, options);
    ASSERT_TRUE(fallback.solved) << fallback.reason;
    EXPECT_EQ(fallback.mode, "lost_in_space");
  }
}

TEST(CameraSolve, CovarianceMatchesTheScatterOfTheAttitude) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const auto database = shared_database();
  std::mt19937_64 random(31);
  const SyntheticFrame frame = rich_frame(random, 12, 25);
  // Many noise draws on the same field: the attitude errors about x_C, y_C, z_C against the
  // covariance each solution states (chi-square of three degrees of freedom per draw).
  double chi_square = 0;
  int draws = 0;
  for (int draw = 0; draw < 40; ++draw) {
    auto stars = synthetic_stars(frame.q, frame.camera, 6.0, 0.2, 0, random);
    const CameraSolution s = solve_frame(stars, 1024, 768, bsc5(), *database, {});
    ASSERT_TRUE(s.solved) << s.reason;
    const Eigen::AngleAxisd error(frame.q.conjugate() * s.q_inertial_from_camera);
    const Eigen::Vector3d delta = error.axis() * error.angle();
    chi_square += delta.dot(s.covariance_rad2.inverse() * delta);
    ++draws;
  }
  // The mean of chi-square(3) is 3; 40 draws put the mean within about +-0.8 (3 sigma).
  EXPECT_NEAR(chi_square / draws, 3, 1.0);
}

TEST(CameraSolve, SecondBuildIsLoadedFromCacheAndACorruptCacheIsRebuilt) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const fs::path folder = fresh_cache("cache");
  std::vector<std::string> notes;
  const auto note = [&notes](const std::string& text) { notes.push_back(text); };
  const auto built = PatternDatabase::build_or_load(bsc5(), {}, folder, note);
  EXPECT_FALSE(built->loaded_from_cache());
  ASSERT_EQ(std::distance(fs::directory_iterator(folder), fs::directory_iterator()), 1);
  const fs::path file = fs::directory_iterator(folder)->path();
  const auto loaded = PatternDatabase::build_or_load(bsc5(), {}, folder, note);
  EXPECT_TRUE(loaded->loaded_from_cache());
  EXPECT_EQ(loaded->patterns(), built->patterns());
  std::mt19937_64 random(3);
  for (int trial = 0; trial < 5; ++trial) {
    const SyntheticFrame frame = rich_frame(random, 15);
    const CameraSolution a = solve_frame(frame.stars, 1024, 768, bsc5(), *built, {});
    const CameraSolution b = solve_frame(frame.stars, 1024, 768, bsc5(), *loaded, {});
    ASSERT_TRUE(a.solved && b.solved);
    EXPECT_EQ(a.q_inertial_from_camera.coeffs(), b.q_inertial_from_camera.coeffs());
    EXPECT_EQ(a.camera.focal_px, b.camera.focal_px);
  }
  // A flipped byte in the payload: noticed, rebuilt, and the rebuilt file loads again.
  {
    std::fstream io(file, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(static_cast<std::streamoff>(fs::file_size(file) / 2));
    io.put('\x5a');
  }
  notes.clear();
  const auto rebuilt = PatternDatabase::build_or_load(bsc5(), {}, folder, note);
  EXPECT_FALSE(rebuilt->loaded_from_cache());
  ASSERT_FALSE(notes.empty());
  EXPECT_NE(notes.front().find("corrupt"), std::string::npos) << notes.front();
  EXPECT_EQ(rebuilt->patterns(), built->patterns());
  EXPECT_TRUE(PatternDatabase::build_or_load(bsc5(), {}, folder, note)->loaded_from_cache());
  // A truncated file, and one whose header names another catalogue.
  fs::resize_file(file, fs::file_size(file) - 100);
  notes.clear();
  EXPECT_FALSE(PatternDatabase::build_or_load(bsc5(), {}, folder, note)->loaded_from_cache());
  EXPECT_NE(notes.front().find("truncated"), std::string::npos) << notes.front();
  {
    std::fstream io(file, std::ios::in | std::ios::out | std::ios::binary);
    std::string header;
    std::getline(io, header);
    io.seekp(
        static_cast<std::streamoff>(header.size() + 1 + std::string("catalogue_sha256 ").size()));
    io.put('x');
  }
  notes.clear();
  EXPECT_FALSE(PatternDatabase::build_or_load(bsc5(), {}, folder, note)->loaded_from_cache());
  EXPECT_NE(notes.front().find("another catalogue"), std::string::npos) << notes.front();
}

}  // namespace
}  // namespace larmor::starcamera
