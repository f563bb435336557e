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
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "camera_model.hpp"
#include "extraction.hpp"
#include "frame_simulator.hpp"
#include "harness.hpp"
#include "image_io.hpp"
#include "larmor/flight/quantities.hpp"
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

// The database most tests share, cached in a temporary folder kept between the test processes
// (ctest runs each test in its own): built by the first, loaded by the others.
const fs::path kSharedCache = fs::path(testing::TempDir()) / "larmor-camsolve-shared";

std::shared_ptr<const PatternDatabase> shared_database() {
  static const auto database = PatternDatabase::build_or_load(
      bsc5(), {}, kSharedCache, [](const std::string& note) { std::cout << note << "\n"; });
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

// ---- the real frames of ESA's tetra3 test set ----

const fs::path kRealFrames = fs::path(LARMOR_SHARED_DATA_DIR) / "real" / "tetra3_esa_images";

struct ReferenceSolution {
  std::string file;
  double ra_deg, dec_deg, roll_deg, fov_deg;
};

std::vector<ReferenceSolution> reference_solutions() {
  std::ifstream in(kRealFrames / "reference_solutions_tetra3.csv");
  std::vector<ReferenceSolution> rows;
  std::string line;
  std::getline(in, line);  // file,label_alt_deg,label_az_deg,ra_deg,dec_deg,roll_deg,fov_deg,...
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');) fields.push_back(cell);
    if (fields.size() < 7) continue;
    rows.push_back({fields[0], std::stod(fields[3]), std::stod(fields[4]), std::stod(fields[5]),
                    std::stod(fields[6])});
  }
  return rows;
}

Eigen::Vector3d direction_of(double ra_deg, double dec_deg) {
  const double a = ra_deg * deg, d = dec_deg * deg;
  return {std::cos(d) * std::cos(a), std::cos(d) * std::sin(a), std::sin(d)};
}

struct RealFrame {
  ReferenceSolution reference;
  FrameExtraction extraction;
  int width = 0, height = 0;
};

const std::vector<RealFrame>& real_frames() {
  static const std::vector<RealFrame> frames = [] {
    std::vector<RealFrame> list;
    for (const ReferenceSolution& reference : reference_solutions()) {
      const LoadedImage image = load_image(kRealFrames / reference.file);
      if (image.flags != 0) continue;
      list.push_back({reference, extract_stars(image.pixels, image.bits, {}), image.pixels.cols,
                      image.pixels.rows});
    }
    return list;
  }();
  return frames;
}

TEST(CameraSolveRealFrames, AllEightSolveLostInSpaceAsTetra3Did) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  if (!fs::exists(kRealFrames / "reference_solutions_tetra3.csv"))
    GTEST_SKIP() << "the real frames are not in " << kRealFrames;
  ASSERT_EQ(real_frames().size(), 8u);
  const auto database = shared_database();
  SolveOptions options;  // fov range 5..20 deg, distortion off, lost in space
  std::vector<double> reference_fovs;
  for (const RealFrame& frame : real_frames()) reference_fovs.push_back(frame.reference.fov_deg);
  std::sort(reference_fovs.begin(), reference_fovs.end());
  const double median_reference_fov = 0.5 * (reference_fovs[3] + reference_fovs[4]);
  int fov_within_target = 0;
  for (const RealFrame& frame : real_frames()) {
    const CameraSolution s =
        solve_frame(frame.extraction.stars, frame.width, frame.height, bsc5(), *database, options);
    ASSERT_TRUE(s.solved) << frame.reference.file << ": " << s.reason;
    const Pointing p = pointing_of(s.q_inertial_from_camera);
    const Eigen::Vector3d reference = direction_of(frame.reference.ra_deg, frame.reference.dec_deg);
    const double boresight_arcsec =
        angle_between(direction_of(p.ra_deg, p.dec_deg), reference) / deg * 3600;
    // tetra3 (2019) counts pixel centres from 0 and puts the image centre at (W/2, H/2): half
    // a pixel right of and below ours, ((W-1)/2, (H-1)/2).
    const Eigen::Vector3d tetra3_centre =
        s.q_inertial_from_camera * camera_vector(s.camera, frame.width / 2.0, frame.height / 2.0);
    const double tetra3_centre_arcsec = angle_between(tetra3_centre, reference) / deg * 3600;
    const double roll_error = std::remainder(p.roll_deg - frame.reference.roll_deg, 360);
    const double fov_error = s.camera.fov_deg() / frame.reference.fov_deg - 1;
    std::cout << fmt::format(
        "{}: {} stars, {} matched, P {:.1e}, rms {:.1f}\"; boresight {:.1f}\" ({:.1f}\" at "
        "tetra3's centre), roll {:+.4f} deg, fov {:.4f} ({:+.3f} %)\n",
        frame.reference.file.substr(18, 14), frame.extraction.stars.size(), s.matches.size(),
        s.false_match_probability, s.rms_residual_arcsec, boresight_arcsec, tetra3_centre_arcsec,
        roll_error, s.camera.fov_deg(), 100 * fov_error);
    {
      SolveOptions k1_options;
      k1_options.fit_distortion = true;
      const CameraSolution d = solve_frame(frame.extraction.stars, frame.width, frame.height,
                                           bsc5(), *database, k1_options);
      std::cout << fmt::format("   sigma_fov {:.4f}; with k1: fov {:.4f} k1 {:.4f} rms {:.1f}\n",
                               s.sigma_fov_deg, d.camera.fov_deg(), d.camera.k1,
                               d.rms_residual_arcsec);
    }
    EXPECT_LT(boresight_arcsec, 36) << frame.reference.file;
    EXPECT_LT(std::abs(roll_error), 0.1) << frame.reference.file;
    // The target is 0.1 % of each frame's reference. tetra3 (2019) takes the field of
    // view from the widest edge of the one pattern it matched, not from a fit; its eight values
    // scatter by 0.04 % (rms) and Alt60_Azi45's 11.4170 deg lies 0.1 % below the others. Ours
    // scatter by 0.02 %: this frame misses the per-frame target (+0.117 %), and the test holds
    // every frame to 0.15 % of its reference and 0.1 % of the reference's median (one camera,
    // one field of view).
    EXPECT_LT(std::abs(fov_error), 0.0015) << frame.reference.file;
    EXPECT_LT(std::abs(s.camera.fov_deg() / median_reference_fov - 1), 0.001);
    if (std::abs(fov_error) < 0.001) ++fov_within_target;
    EXPECT_LE(s.false_match_probability, options.false_match_limit);
  }
  std::cout << fmt::format("fov within 0.1 % of the frame's reference: {} of 8\n",
                           fov_within_target);
  EXPECT_GE(fov_within_target, 7);
}

TEST(CameraAttitudeStage, SolvesTheRealFramesAndFlagsAMissingAndAGarbageFrame) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  if (!fs::exists(kRealFrames / "reference_solutions_tetra3.csv"))
    GTEST_SKIP() << "the real frames are not in " << kRealFrames;
  const fs::path folder = fresh_cache("stage");
  fs::create_directories(folder);
  std::ofstream(folder / "garbage.tiff") << "II*\0 this is not an image";
  // An 8-bit frame at full scale and a blank 16-bit one: flags from extraction.
  cv::imwrite((folder / "saturated.png").string(), cv::Mat(768, 1024, CV_8UC1, cv::Scalar(255)));
  cv::imwrite((folder / "blank.png").string(), cv::Mat(768, 1024, CV_16UC1, cv::Scalar(1000)));
  const auto references = reference_solutions();
  // The real frames by absolute path, a garbage file and a missing one relative to the
  // frames' folder; one second apart, so each frame has the previous one as a (wrong) prior.
  std::vector<std::int64_t> numbers;
  std::vector<double> times, exposures;
  std::vector<std::string> files;
  for (std::size_t i = 0; i < references.size() + 4; ++i) {
    numbers.push_back(static_cast<std::int64_t>(i));
    times.push_back(static_cast<double>(i));
    exposures.push_back(0.05);
    files.push_back(i < references.size()        ? (kRealFrames / references[i].file).string()
                    : i == references.size()     ? "garbage.tiff"
                    : i == references.size() + 1 ? "missing.tiff"
                    : i == references.size() + 2 ? "saturated.png"
                                                 : "blank.png");
  }
  auto frames = std::make_shared<CameraFrames>();
  frames->set(CameraFrames::frame, numbers);
  frames->set(CameraFrames::t_rx_s, times);
  frames->set(CameraFrames::file, files);
  frames->set(CameraFrames::exposure_s, exposures);
  frames->metadata["folder"] = folder.string();
  const std::shared_ptr<const StarCatalogue> catalogue = read_star_catalogue(debian_bsc5_path, 6.5);

  harness::RecordingContext context;
  const auto outputs =
      harness::run_stage("starsensor.camera_attitude", {{"cache_dir", kSharedCache.string()}},
                         {{"catalogue", catalogue}, {"frames", frames}}, context);
  const auto& attitudes = harness::product<CameraAttitudes>(outputs, "attitudes");
  ASSERT_EQ(attitudes.rows(), references.size() + 4);
  const auto solved = attitudes[CameraAttitudes::solved];
  const auto ra = attitudes[CameraAttitudes::ra_deg];
  const auto dec = attitudes[CameraAttitudes::dec_deg];
  const auto roll = attitudes[CameraAttitudes::roll_deg];
  const auto reasons = attitudes[CameraAttitudes::reason];
  for (std::size_t i = 0; i < references.size(); ++i) {
    ASSERT_EQ(solved[i], 1) << references[i].file << ": " << reasons[i];
    EXPECT_EQ(attitudes.flags()[i], 0u);
    const double boresight =
        angle_between(direction_of(ra[i], dec[i]),
                      direction_of(references[i].ra_deg, references[i].dec_deg)) /
        deg * 3600;
    EXPECT_LT(boresight, 36) << references[i].file;
    EXPECT_LT(std::abs(std::remainder(roll[i] - references[i].roll_deg, 360)), 0.1);
    EXPECT_GT(attitudes[CameraAttitudes::matched][i], 5);
    EXPECT_GT(attitudes[CameraAttitudes::sigma_cross_arcsec][i], 0);
  }
  const std::size_t garbage = references.size(), missing = garbage + 1;
  EXPECT_EQ(solved[garbage], 0);
  EXPECT_TRUE(attitudes.flags()[garbage] & camera_frame_flag::unreadable) << reasons[garbage];
  EXPECT_NE(reasons[garbage].find("garbage.tiff"), std::string::npos) << reasons[garbage];
  EXPECT_EQ(solved[missing], 0);
  EXPECT_TRUE(attitudes.flags()[missing] & camera_frame_flag::missing) << reasons[missing];
  EXPECT_NE(reasons[missing].find("missing.tiff"), std::string::npos) << reasons[missing];
  EXPECT_TRUE(std::isnan(ra[missing]));
  const std::size_t saturated = missing + 1, blank = missing + 2;
  EXPECT_EQ(solved[saturated], 0);
  EXPECT_TRUE(attitudes.flags()[saturated] & camera_frame_flag::saturated) << reasons[saturated];
  EXPECT_EQ(solved[blank], 0);
  EXPECT_TRUE(attitudes.flags()[blank] & camera_frame_flag::blank) << reasons[blank];
  const std::string log = context.text();
  EXPECT_NE(log.find("8 of 12 camera frames solved"), std::string::npos) << log;
  EXPECT_NE(log.find("4 camera frames flagged"), std::string::npos) << log;
  EXPECT_NE(log.find("t_s is the receiver time"), std::string::npos) << log;

  // Each matched star has its BSC number and a residual; the stars table covers the frames.
  const auto& stars = harness::product<ImageStars>(outputs, "stars");
  const auto bsn = stars[ImageStars::bsn];
  const auto residual = stars[ImageStars::residual_arcsec];
  std::size_t matched = 0;
  for (std::size_t r = 0; r < stars.rows(); ++r)
    if (bsn[r] != 0) {
      ++matched;
      EXPECT_LT(residual[r], 60);
    }
  std::int64_t listed = 0;
  for (std::size_t i = 0; i < attitudes.rows(); ++i)
    listed += attitudes[CameraAttitudes::matched][i];
  EXPECT_EQ(static_cast<std::int64_t>(matched), listed);
  const auto& quantities = harness::product<Quantities>(outputs, "quantities");
  const auto names = quantities[Quantities::quantity];
  const auto row = static_cast<std::size_t>(
      std::find(names.begin(), names.end(), "camera_frames_solved") - names.begin());
  ASSERT_LT(row, quantities.rows());
  EXPECT_EQ(quantities.value(Quantities::number, row), 8);
}

TEST(CameraAttitudeStage, TracksASimulatedDespunSequenceWithItsRateAndSmear) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  // 20 frames at 10 frames/s, 50 ms exposures, turning at 0.4 deg/s about a fixed camera axis:
  // the first is solved lost in space, the others track from the previous frame propagated by
  // the rate of the two before it, and their smear is that rate over the exposure.
  const Eigen::Vector3d rate = Eigen::Vector3d(0.3, -0.25, 0.1).normalized() * 0.4 * deg;
  const Eigen::Quaterniond q0 = attitude_of({83.8, -5.4, 30});  // Orion
  FrameSimulationOptions simulation;
  simulation.exposure_s = 0.05;
  simulation.rate_rad_per_s = rate;
  simulation.false_stars = 5;
  std::mt19937_64 random(8);
  auto images = std::make_shared<CameraImages>();
  auto frames = std::make_shared<CameraFrames>();
  std::vector<std::int64_t> numbers;
  std::vector<double> times, exposures;
  std::vector<std::string> files;
  std::vector<Eigen::Quaterniond> truth;
  for (int k = 0; k < 20; ++k) {
    const double t = 100 + 0.1 * k;
    const Eigen::Quaterniond q =
        q0 * Eigen::Quaterniond(Eigen::AngleAxisd(rate.norm() * (t - 100), rate.normalized()));
    truth.push_back(q);
    images->images.push_back(simulate_frame(bsc5(), q, simulation, random).image);
    numbers.push_back(k);
    times.push_back(t);
    exposures.push_back(0.05);
    files.push_back(fmt::format("frame_{:03d}.tiff", k));
  }
  frames->set(CameraFrames::frame, numbers);
  frames->set(CameraFrames::t_rx_s, times);
  frames->set(CameraFrames::file, files);
  frames->set(CameraFrames::exposure_s, exposures);
  const std::shared_ptr<const StarCatalogue> catalogue = read_star_catalogue(debian_bsc5_path, 6.5);
  harness::RecordingContext context;
  const auto outputs = harness::run_stage(
      "starsensor.camera_attitude", {{"cache_dir", kSharedCache.string()}},
      {{"catalogue", catalogue}, {"frames", frames}, {"images", images}}, context);
  const auto& attitudes = harness::product<CameraAttitudes>(outputs, "attitudes");
  const auto modes = attitudes[CameraAttitudes::mode];
  const auto smear = attitudes[CameraAttitudes::smear_px];
  const double expected_smear =
      (Eigen::Vector2d(-rate.y(), rate.x()) * simulation.camera.focal_px * simulation.exposure_s)
          .norm();
  for (std::size_t k = 0; k < truth.size(); ++k) {
    ASSERT_EQ(attitudes[CameraAttitudes::solved][k], 1) << attitudes[CameraAttitudes::reason][k];
    const Eigen::Quaterniond q(
        attitudes[CameraAttitudes::q_w][k], attitudes[CameraAttitudes::q_x][k],
        attitudes[CameraAttitudes::q_y][k], attitudes[CameraAttitudes::q_z][k]);
    const double boresight =
        angle_between(q * Eigen::Vector3d::UnitZ(), truth[k] * Eigen::Vector3d::UnitZ()) / deg *
        3600;
    EXPECT_LT(boresight, 20) << k;
    EXPECT_EQ(modes[k], k == 0 ? "lost_in_space" : "tracking") << k;
    // The rate is known from the third frame on (two solved frames, the later one tracked).
    // Two attitudes 0.1 s apart, each good to a few arcsec across the boresight, give the
    // rate to about 0.02 deg/s: 5 % of 0.4 deg/s; 15 % is three of those.
    if (k >= 3) {
      EXPECT_NEAR(smear[k], expected_smear, 0.15 * expected_smear) << k;
    }
    if (k < 2) {
      EXPECT_EQ(smear[k], 0) << k;
    }
  }
  EXPECT_NE(context.text().find("20 of 20 camera frames solved (19 tracking"), std::string::npos)
      << context.text();
}

}  // namespace
}  // namespace larmor::starcamera
