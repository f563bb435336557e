// The acceptance of the star camera on simulated frames (issue 11): random pointings, uniform
// on the sky with a random roll, rendered by the frame simulator (12 deg across 1024x768, BSC
// to V 6.5, Gaussian PSF, shot and read noise, 20 hot pixels and 20 false stars as bright as
// V 3), extracted, and solved lost in space with a field-of-view range of 5-20 deg and with
// the exact field of view. Targets: at least 99 % solved, at most 0.1 % wrong (a boresight
// more than 0.1 deg from the known pointing); the median boresight, roll and field-of-view
// errors are printed. Then frames smeared by 0.5 deg/s (and 5 deg/s) over 50 ms, extracted
// with and without the smear.
//
// The number of pointings is LARMOR_CAMERA_MONTECARLO_FRAMES (default 1,000); each frame has
// its own engine seeded by its index, so a failing frame is reproduced from its index alone.

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "camera/extraction.hpp"
#include "camera/frame_simulator.hpp"
#include "camera/image_io.hpp"
#include "camera/pattern_solver.hpp"
#include "larmor/flight/stars.hpp"

namespace larmor::starcamera {
namespace {

constexpr double deg = std::numbers::pi / 180;
constexpr double wrong_boresight_deg = 0.1;

int frames_to_run(int fallback) {
  if (const char* text = std::getenv("LARMOR_CAMERA_MONTECARLO_FRAMES")) {
    const int n = std::atoi(text);
    if (n > 0) return n;
  }
  return fallback;
}

const StarCatalogue* catalogue() {
  static const std::shared_ptr<StarCatalogue> stars =
      std::filesystem::exists(debian_bsc5_path) ? read_star_catalogue(debian_bsc5_path, 6.5)
                                                : nullptr;
  return stars.get();
}

std::shared_ptr<const PatternDatabase> database() {
  static const auto built = PatternDatabase::build_or_load(
      *catalogue(), PatternDatabaseOptions{}, PatternDatabase::default_cache_dir(),
      [](const std::string& line) { std::printf("pattern database: %s\n", line.c_str()); });
  return built;
}

Pointing random_pointing(std::mt19937_64& random) {
  std::uniform_real_distribution<double> unit(0, 1);
  return {360 * unit(random), std::asin(2 * unit(random) - 1) / deg, 360 * unit(random)};
}

double median(std::vector<double> values) {
  if (values.empty()) return std::nan("");
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

double percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  return values[std::min(values.size() - 1, static_cast<std::size_t>(fraction * values.size()))];
}

// The scores of one way of solving over all frames.
struct Scores {
  std::string name;
  int frames = 0, solved = 0, wrong = 0;
  std::vector<double> boresight_arcsec, roll_arcsec, fov_ppm, seconds_extract, seconds_solve;
  std::vector<std::string> failures;  // the truth of the unsolved and wrong frames

  void print() const {
    std::printf(
        "%s: %d frames, %d solved (%.2f %%), %d wrong (%.2f %%); boresight error median %.2f "
        "arcsec (95 %%: %.2f), roll error median %.1f arcsec (95 %%: %.1f), fov error median "
        "%.0f ppm (95 %%: %.0f); per frame median extraction %.2f ms, solve %.2f ms\n",
        name.c_str(), frames, solved, 100.0 * solved / frames, wrong, 100.0 * wrong / frames,
        median(boresight_arcsec), percentile(boresight_arcsec, 0.95), median(roll_arcsec),
        percentile(roll_arcsec, 0.95), median(fov_ppm), percentile(fov_ppm, 0.95),
        1e3 * median(seconds_extract), 1e3 * median(seconds_solve));
    for (const auto& line : failures) std::printf("  %s: %s\n", name.c_str(), line.c_str());
  }
};

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Scores one solution of a frame against its truth.
void score(Scores& scores,
           int index,
           const Pointing& truth,
           const FrameSimulationOptions& options,
           std::size_t extracted,
           const CameraSolution& solution) {
  ++scores.frames;
  const Eigen::Quaterniond q_true = attitude_of(truth);
  const auto truth_text = [&] {
    char text[200];
    std::snprintf(text, sizeof text,
                  "frame %d (RA %.4f, Dec %.4f, roll %.3f deg; %zu stars extracted)", index,
                  truth.ra_deg, truth.dec_deg, truth.roll_deg, extracted);
    return std::string(text);
  };
  if (!solution.solved) {
    scores.failures.push_back(truth_text() + " unsolved: " + solution.reason);
    return;
  }
  ++scores.solved;
  const Eigen::Vector3d boresight_true = q_true * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d boresight = solution.q_inertial_from_camera * Eigen::Vector3d::UnitZ();
  const double boresight_deg =
      std::atan2(boresight_true.cross(boresight).norm(), boresight_true.dot(boresight)) / deg;
  if (boresight_deg > wrong_boresight_deg) {
    ++scores.wrong;
    char text[200];
    std::snprintf(text, sizeof text,
                  " WRONG by %.3f deg, %zu matched, false-match probability %.3g", boresight_deg,
                  solution.matches.size(), solution.false_match_probability);
    scores.failures.push_back(truth_text() + text);
    return;
  }
  const Pointing solved = pointing_of(solution.q_inertial_from_camera);
  const double roll_deg = std::remainder(solved.roll_deg - truth.roll_deg, 360.0);
  scores.boresight_arcsec.push_back(boresight_deg * 3600);
  scores.roll_arcsec.push_back(std::abs(roll_deg) * 3600);
  scores.fov_ppm.push_back(std::abs(solution.camera.fov_deg() / options.camera.fov_deg() - 1) *
                           1e6);
}

void expect_targets(const Scores& scores) {
  EXPECT_GE(scores.solved, 0.99 * scores.frames) << scores.name;
  EXPECT_LE(scores.wrong, 0.001 * scores.frames) << scores.name;
}

// Lost in space with the field-of-view range of 5-20 deg, the solver's defaults otherwise.
// Twenty false stars as bright as V 3 outnumber the real stars brighter than V 5 (about four in
// a 12 deg field) three to one: the patterns must come from the 30 brightest image stars or
// more (the solver's default since it met these frames; with 10, 15 % of them solve).
SolveOptions solve_options_for_false_stars() {
  SolveOptions options;
  options.fov_min_deg = 5;
  options.fov_max_deg = 20;
  return options;
}

#define REQUIRE_CATALOGUE()   \
  if (catalogue() == nullptr) \
  GTEST_SKIP() << "BSC5 (package xplanet) is not at " << debian_bsc5_path

TEST(CameraMonteCarlo, RandomPointingsWithFalseStarsSolveLostInSpace) {
  REQUIRE_CATALOGUE();
  const int frames = frames_to_run(1000);
  FrameSimulationOptions simulation;
  simulation.false_stars = 20;
  simulation.false_star_brightest_V = 3;
  ExtractionOptions extraction;
  extraction.gain_e_per_dn = simulation.gain_e_per_DN;  // a camera's known property
  const SolveOptions range = solve_options_for_false_stars();
  SolveOptions exact = range;
  exact.fov_deg = simulation.camera.fov_deg();
  const auto& db = *database();

  Scores with_range{"fov range 5-20 deg"}, with_exact{"exact fov 12 deg"};
  std::vector<double> seconds_render;
  for (int index = 0; index < frames; ++index) {
    std::mt19937_64 random(1000003ull * index + 7);
    const Pointing truth = random_pointing(random);
    auto start = std::chrono::steady_clock::now();
    const auto frame = simulate_frame(*catalogue(), attitude_of(truth), simulation, random);
    seconds_render.push_back(seconds_since(start));
    start = std::chrono::steady_clock::now();
    const auto stars = extract_stars(image_view(frame.image), frame.image.bits, extraction);
    const double extract_s = seconds_since(start);
    for (auto* way : {&with_range, &with_exact}) {
      start = std::chrono::steady_clock::now();
      const auto solution = solve_frame(stars.stars, frame.image.width, frame.image.height,
                                        *catalogue(), db, way == &with_range ? range : exact);
      way->seconds_solve.push_back(seconds_since(start));
      way->seconds_extract.push_back(extract_s);
      score(*way, index, truth, simulation, stars.stars.size(), solution);
    }
  }
  std::printf("rendering: median %.2f ms per frame\n", 1e3 * median(seconds_render));
  with_range.print();
  with_exact.print();
  expect_targets(with_range);
  expect_targets(with_exact);
  // The field of view found from the range: within 0.1 % in the median.
  EXPECT_LT(median(with_range.fov_ppm), 1000);
}

// Frames smeared by a residual rate of rate_deg_per_s about a random axis (after despin, under
// attitude control), extracted with the smear given (central_streak_px) and without it, and
// solved lost in space with the field-of-view range.
std::pair<Scores, Scores> smeared_frames(double rate_deg_per_s, int frames) {
  FrameSimulationOptions simulation;
  simulation.false_stars = 20;
  const SolveOptions range = solve_options_for_false_stars();
  const auto& db = *database();
  const std::string rate = fmt::format("smeared {} deg/s", rate_deg_per_s);
  Scores told{rate + ", smear given to extraction"}, untold{rate + ", smear not given"};
  std::vector<double> streak_px;
  for (int index = 0; index < frames; ++index) {
    std::mt19937_64 random(2000003ull * index + 11);
    const Pointing truth = random_pointing(random);
    std::normal_distribution<double> normal;
    const Eigen::Vector3d axis(normal(random), normal(random), normal(random));
    simulation.rate_rad_per_s = rate_deg_per_s * deg * axis.normalized();
    const auto frame = simulate_frame(*catalogue(), attitude_of(truth), simulation, random);
    ExtractionOptions without_smear;
    without_smear.gain_e_per_dn = simulation.gain_e_per_DN;
    ExtractionOptions with_smear = without_smear;
    with_smear.smear_px =
        central_streak_px(simulation.camera, simulation.rate_rad_per_s, simulation.exposure_s);
    streak_px.push_back(with_smear.smear_px.norm());
    for (auto* way : {&told, &untold}) {
      const auto start = std::chrono::steady_clock::now();
      const auto stars = extract_stars(image_view(frame.image), frame.image.bits,
                                       way == &told ? with_smear : without_smear);
      way->seconds_extract.push_back(seconds_since(start));
      const auto solve_start = std::chrono::steady_clock::now();
      const auto solution =
          solve_frame(stars.stars, frame.image.width, frame.image.height, *catalogue(), db, range);
      way->seconds_solve.push_back(seconds_since(solve_start));
      score(*way, index, truth, simulation, stars.stars.size(), solution);
    }
  }
  std::printf("%s: streak at the centre, median %.2f px\n", rate.c_str(), median(streak_px));
  told.print();
  untold.print();
  return {told, untold};
}

TEST(CameraMonteCarlo, FramesSmearedByHalfADegreePerSecondSolve) {
  REQUIRE_CATALOGUE();
  // 0.5 deg/s over 50 ms: a streak of 2 px at most, about the PSF's width.
  const auto [told, untold] = smeared_frames(0.5, std::max(1, frames_to_run(1000) / 10));
  expect_targets(told);
  expect_targets(untold);
}

TEST(CameraMonteCarlo, TheSmearGivenToExtractionRescuesFramesSmearedByFiveDegreesPerSecond) {
  REQUIRE_CATALOGUE();
  // 5 deg/s over 50 ms: streaks of up to 21 px, which extraction without the smear rejects as
  // too elongated or splits.
  const auto [told, untold] = smeared_frames(5, std::max(1, frames_to_run(1000) / 40));
  EXPECT_GT(told.solved, untold.solved);
  EXPECT_LE(told.wrong, 0.001 * told.frames);  // fewer solved, but never a wrong attitude
  EXPECT_LE(untold.wrong, 0.001 * untold.frames);
}

// Extraction on the same frames, against the simulator's truth: the fraction of isolated
// stars found per magnitude, their centroid errors against their sigmas, and the false stars'
// and hot pixels' share of the detections.
TEST(CameraMonteCarlo, ExtractionFindsTheRenderedStarsWithHonestSigmas) {
  REQUIRE_CATALOGUE();
  const int frames = std::max(1, frames_to_run(1000) / 20);
  FrameSimulationOptions simulation;
  simulation.false_stars = 20;
  ExtractionOptions extraction;
  extraction.gain_e_per_dn = simulation.gain_e_per_DN;
  extraction.max_stars = 1000;  // all of them
  constexpr double match_px = 1.5;
  std::vector<int> found(8, 0), present(8, 0);  // per magnitude V 0-1 ... 6-7
  std::vector<double> pulls, errors_px;
  int detections = 0, on_hot_pixels = 0, unmatched = 0;
  for (int index = 0; index < frames; ++index) {
    std::mt19937_64 random(3000017ull * index + 5);
    const auto frame =
        simulate_frame(*catalogue(), attitude_of(random_pointing(random)), simulation, random);
    const auto result = extract_stars(image_view(frame.image), frame.image.bits, extraction);
    detections += static_cast<int>(result.stars.size());
    std::vector<bool> used(result.stars.size(), false);
    for (const auto& truth : frame.stars) {
      // Isolated: no other source within 8 px (extraction rejects a blended pair 6-7 px apart
      // as too elongated), no hot pixel within 3, 6 px inside the edges.
      bool alone = inside(simulation.camera, {truth.x_px, truth.y_px}, 6);
      for (const auto& other : frame.stars)
        if (&other != &truth && std::hypot(other.x_px - truth.x_px, other.y_px - truth.y_px) < 8)
          alone = false;
      for (const auto& hot : frame.hot_pixels)
        if (std::hypot(hot.x() - truth.x_px, hot.y() - truth.y_px) < 3) alone = false;
      std::size_t nearest = result.stars.size();
      double nearest_px = match_px;
      for (std::size_t k = 0; k < result.stars.size(); ++k) {
        const double d =
            std::hypot(result.stars[k].x_px - truth.x_px, result.stars[k].y_px - truth.y_px);
        if (d < nearest_px) {
          nearest_px = d;
          nearest = k;
        }
      }
      if (nearest < result.stars.size()) used[nearest] = true;
      if (!alone) continue;
      const auto bin = static_cast<std::size_t>(std::clamp(std::floor(truth.V_mag), 0.0, 7.0));
      ++present[bin];
      if (nearest == result.stars.size()) {
        double closest = 1e9;
        for (const auto& star : result.stars)
          closest = std::min(closest, std::hypot(star.x_px - truth.x_px, star.y_px - truth.y_px));
        std::printf("frame %d: missed %s V %.2f at (%.1f, %.1f); nearest detection %.1f px\n",
                    index, truth.bsn == 0 ? "false star" : "star", truth.V_mag, truth.x_px,
                    truth.y_px, closest);
        continue;
      }
      ++found[bin];
      const auto& star = result.stars[nearest];
      errors_px.push_back(nearest_px);
      pulls.push_back((star.x_px - truth.x_px) / star.sigma_x_px);
      pulls.push_back((star.y_px - truth.y_px) / star.sigma_y_px);
    }
    for (std::size_t k = 0; k < result.stars.size(); ++k) {
      if (used[k]) continue;
      bool hot = false;
      for (const auto& h : frame.hot_pixels)
        if (std::hypot(h.x() - result.stars[k].x_px, h.y() - result.stars[k].y_px) < 2) hot = true;
      ++(hot ? on_hot_pixels : unmatched);
    }
  }
  for (std::size_t bin = 0; bin < found.size(); ++bin)
    if (present[bin] > 0)
      std::printf("V %zu-%zu: %d of %d isolated sources found (%.1f %%)\n", bin, bin + 1,
                  found[bin], present[bin], 100.0 * found[bin] / present[bin]);
  std::vector<double> abs_pulls;
  for (const double p : pulls) abs_pulls.push_back(std::abs(p));
  // For a Gaussian the median of |pull| is 0.674.
  std::printf(
      "%d detections in %d frames: %d on no source, %d on hot pixels; centroid error median "
      "%.3f px; median |pull| %.3f (0.674 for honest sigmas)\n",
      detections, frames, unmatched, on_hot_pixels, median(errors_px), median(abs_pulls));
  for (std::size_t bin = 0; bin <= 5; ++bin) {
    if (present[bin] > 0) {
      EXPECT_GE(found[bin], 0.99 * present[bin]) << "V " << bin;
    }
  }
  EXPECT_GE(found[6], 0.9 * present[6]);  // V 6-6.5: 7-9 sigma peaks
  EXPECT_EQ(on_hot_pixels, 0);
  EXPECT_LE(unmatched, 0.01 * detections);
  EXPECT_NEAR(median(abs_pulls), 0.674, 0.674 * 0.25);
}

}  // namespace
}  // namespace larmor::starcamera
