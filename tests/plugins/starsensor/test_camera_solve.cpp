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

}  // namespace
}  // namespace larmor::starcamera
