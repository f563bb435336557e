// The star-camera frame simulator (frame_simulator.hpp) against independent computations: the
// flux of isolated stars summed from the pixels against their magnitudes, their
// intensity-weighted centroids against the camera model's pixel_of of the catalogue direction,
// the statistics of a blank frame against Poisson shot noise plus Gaussian read noise, the
// length and direction of a smeared star's streak against rate x exposure x focal length,
// hot pixels and false stars counted, and the 8-bit range clipping at 255.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <stdexcept>

#include "camera/frame_simulator.hpp"
#include "larmor/flight/stars.hpp"

namespace larmor::starcamera {
namespace {

constexpr double deg = std::numbers::pi / 180;

const StarCatalogue* catalogue() {
  static const std::shared_ptr<StarCatalogue> stars =
      std::filesystem::exists(debian_bsc5_path) ? read_star_catalogue(debian_bsc5_path, 6.5)
                                                : nullptr;
  return stars.get();
}

#define REQUIRE_CATALOGUE()   \
  if (catalogue() == nullptr) \
  GTEST_SKIP() << "BSC5 (package xplanet) is not at " << debian_bsc5_path

Eigen::Vector3d direction_of(double ra_deg, double de_deg) {
  return {std::cos(de_deg * deg) * std::cos(ra_deg * deg),
          std::cos(de_deg * deg) * std::sin(ra_deg * deg), std::sin(de_deg * deg)};
}

Eigen::Quaterniond random_attitude(std::mt19937_64& random) {
  std::uniform_real_distribution<double> unit(0, 1);
  Pointing p;
  p.ra_deg = 360 * unit(random);
  p.dec_deg = std::asin(2 * unit(random) - 1) / deg;  // uniform on the sphere
  p.roll_deg = 360 * unit(random);
  return attitude_of(p);
}

// Aperture photometry and the first and second moments of a source, from the pixels alone:
// the known background level (bias + background / gain) subtracted, in electrons.
struct Aperture {
  double electrons = 0, variance = 0;  // sum and its variance from the pixels' noise
  double cx = 0, cy = 0;               // intensity-weighted centroid
  double sigma_cx = 0, sigma_cy = 0;
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();  // second central moments, px^2
  bool saturated = false;
};

Aperture measure(const SimulatedFrame& frame,
                 const FrameSimulationOptions& o,
                 double x,
                 double y,
                 double half_x,
                 double half_y) {
  const auto& image = frame.image;
  const double full_scale = std::ldexp(1.0, o.bits) - 1;
  const double background_e = o.background_e_per_s * o.exposure_s;
  const double pixel_noise_e2 =
      background_e + o.read_noise_e * o.read_noise_e + o.gain_e_per_DN * o.gain_e_per_DN / 12;
  struct Sample {
    int i, j;
    double s;
  };
  std::vector<Sample> samples;
  Aperture a;
  const int i0 = std::max(0, static_cast<int>(std::lround(x - half_x)));
  const int i1 = std::min(image.width - 1, static_cast<int>(std::lround(x + half_x)));
  const int j0 = std::max(0, static_cast<int>(std::lround(y - half_y)));
  const int j1 = std::min(image.height - 1, static_cast<int>(std::lround(y + half_y)));
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const double dn = image.pixels[static_cast<std::size_t>(j) * image.width + i];
      if (dn >= full_scale) a.saturated = true;
      const double s = (dn - o.bias_DN) * o.gain_e_per_DN - background_e;
      samples.push_back({i, j, s});
      a.electrons += s;
      a.variance += pixel_noise_e2 + std::max(s, 0.0);
    }
  for (const auto& p : samples) {
    a.cx += p.i * p.s / a.electrons;
    a.cy += p.j * p.s / a.electrons;
  }
  double var_cx = 0, var_cy = 0;
  for (const auto& p : samples) {
    const double dx = p.i - a.cx, dy = p.j - a.cy;
    const double var = pixel_noise_e2 + std::max(p.s, 0.0);
    var_cx += dx * dx * var;
    var_cy += dy * dy * var;
    a.covariance +=
        p.s / a.electrons * Eigen::Vector2d(dx, dy) * Eigen::Vector2d(dx, dy).transpose();
  }
  a.sigma_cx = std::sqrt(var_cx) / a.electrons;
  a.sigma_cy = std::sqrt(var_cy) / a.electrons;
  return a;
}

// The stars of the frame with no other source within `clearance` px and at least `margin` px
// inside the edges.
std::vector<SimulatedStar> isolated_stars(const SimulatedFrame& frame,
                                          const CameraIntrinsics& camera,
                                          double clearance,
                                          double margin) {
  std::vector<SimulatedStar> out;
  for (const auto& s : frame.stars) {
    if (!inside(camera, {s.x_px, s.y_px}, margin)) continue;
    bool alone = true;
    for (const auto& t : frame.stars)
      if (&t != &s && std::hypot(t.x_px - s.x_px, t.y_px - s.y_px) < clearance) alone = false;
    for (const auto& h : frame.hot_pixels)
      if (std::hypot(h.x() - s.x_px, h.y() - s.y_px) < clearance) alone = false;
    if (alone) out.push_back(s);
  }
  return out;
}

double electrons_expected(const FrameSimulationOptions& o, double V) {
  return o.electrons_per_s_at_V0 * std::pow(10.0, -0.4 * V) * o.exposure_s;
}

TEST(FrameSimulator, FluxOfIsolatedStarsFollowsTheirMagnitudes) {
  REQUIRE_CATALOGUE();
  FrameSimulationOptions o;
  std::mt19937_64 random(11);
  std::vector<double> pulls;
  std::map<int, std::vector<double>> snr_by_magnitude;
  for (int frame_index = 0; frame_index < 30; ++frame_index) {
    const auto frame = simulate_frame(*catalogue(), random_attitude(random), o, random);
    for (const auto& s : isolated_stars(frame, o.camera, 12, 10)) {
      const auto a = measure(frame, o, s.x_px, s.y_px, 5, 5);
      if (a.saturated) continue;
      // The signal from the magnitude alone, not from the simulator's list.
      const double expected = electrons_expected(o, s.V_mag);
      pulls.push_back((a.electrons - expected) / std::sqrt(a.variance));
      EXPECT_LT(std::abs(pulls.back()), 5.5)
          << "V " << s.V_mag << " at " << s.x_px << ", " << s.y_px << ": " << a.electrons
          << " e against " << expected;
      snr_by_magnitude[static_cast<int>(std::floor(s.V_mag))].push_back(expected /
                                                                        std::sqrt(a.variance));
    }
  }
  ASSERT_GT(pulls.size(), 300u);
  double mean = 0, square = 0;
  for (const double p : pulls) mean += p / pulls.size();
  for (const double p : pulls) square += (p - mean) * (p - mean) / pulls.size();
  // Unbiased to a tenth of the noise, and the noise is what shot + read noise predict.
  EXPECT_NEAR(mean, 0, 0.1);
  EXPECT_NEAR(std::sqrt(square), 1, 0.12);
  for (auto& [magnitude, snr] : snr_by_magnitude) {
    std::sort(snr.begin(), snr.end());
    std::printf("V %d-%d: %zu stars, median SNR of the 11x11 sum %.1f\n", magnitude, magnitude + 1,
                snr.size(), snr[snr.size() / 2]);
  }
}

TEST(FrameSimulator, CentroidsOfIsolatedStarsAreTheCameraModelsPixels) {
  REQUIRE_CATALOGUE();
  FrameSimulationOptions o;
  o.camera =
      CameraIntrinsics::from_fov(1024, 768, 12, -0.1);  // barrel distortion, ~1 px at the corners
  std::map<std::int64_t, std::size_t> row_of;
  const auto bsn = (*catalogue())[StarCatalogue::bsn];
  for (std::size_t i = 0; i < catalogue()->rows(); ++i) row_of[bsn[i]] = i;
  const auto ra = (*catalogue())[StarCatalogue::ra_deg];
  const auto de = (*catalogue())[StarCatalogue::de_deg];

  std::mt19937_64 random(12);
  std::vector<double> pulls;
  for (int frame_index = 0; frame_index < 40; ++frame_index) {
    const auto q = random_attitude(random);
    const auto frame = simulate_frame(*catalogue(), q, o, random);
    for (const auto& s : isolated_stars(frame, o.camera, 12, 10)) {
      const auto a = measure(frame, o, s.x_px, s.y_px, 5, 5);
      if (a.saturated || a.electrons / std::sqrt(a.variance) < 20) continue;
      const std::size_t row = row_of.at(s.bsn);
      const auto truth = pixel_of(o.camera, q.inverse() * direction_of(ra[row], de[row]));
      ASSERT_TRUE(truth);
      EXPECT_NEAR(truth->x(), s.x_px, 1e-9);  // the list gives the model's pixel
      EXPECT_NEAR(truth->y(), s.y_px, 1e-9);
      pulls.push_back((a.cx - truth->x()) / a.sigma_cx);
      pulls.push_back((a.cy - truth->y()) / a.sigma_cy);
      EXPECT_LT(std::abs(pulls.end()[-2]), 5.5) << "x of HR " << s.bsn;
      EXPECT_LT(std::abs(pulls.back()), 5.5) << "y of HR " << s.bsn;
    }
  }
  ASSERT_GT(pulls.size(), 200u);
  double mean = 0, square = 0;
  for (const double p : pulls) mean += p / pulls.size();
  for (const double p : pulls) square += (p - mean) * (p - mean) / pulls.size();
  EXPECT_NEAR(mean, 0, 0.12);
  EXPECT_NEAR(std::sqrt(square), 1, 0.15);
}

TEST(FrameSimulator, ListsExactlyTheCatalogueStarsOnTheSensorAndTheFalseStars) {
  REQUIRE_CATALOGUE();
  FrameSimulationOptions o;
  o.camera = CameraIntrinsics::from_fov(1024, 768, 12, 0.08);
  o.false_stars = 20;
  const auto ra = (*catalogue())[StarCatalogue::ra_deg];
  const auto de = (*catalogue())[StarCatalogue::de_deg];
  const auto V = (*catalogue())[StarCatalogue::V_mag];
  const auto bsn = (*catalogue())[StarCatalogue::bsn];
  std::mt19937_64 random(13);
  for (int frame_index = 0; frame_index < 20; ++frame_index) {
    const auto q = random_attitude(random);
    const auto frame = simulate_frame(*catalogue(), q, o, random);
    std::set<std::int64_t> expected, listed;
    for (std::size_t i = 0; i < catalogue()->rows(); ++i) {
      if (V[i] > o.faintest_V_mag) continue;
      const auto p = pixel_of(o.camera, q.inverse() * direction_of(ra[i], de[i]));
      if (p && inside(o.camera, *p)) expected.insert(bsn[i]);
    }
    int false_stars = 0;
    for (const auto& s : frame.stars) {
      if (s.bsn == 0) {
        ++false_stars;
        EXPECT_GE(s.V_mag, o.false_star_brightest_V);
        EXPECT_LE(s.V_mag, o.faintest_V_mag);
        EXPECT_TRUE(inside(o.camera, {s.x_px, s.y_px}));
      } else {
        listed.insert(s.bsn);
      }
    }
    EXPECT_EQ(false_stars, 20);
    EXPECT_EQ(listed, expected);
  }
}

TEST(FrameSimulator, BlankFrameHasPoissonShotNoiseAndGaussianReadNoise) {
  REQUIRE_CATALOGUE();
  FrameSimulationOptions o;
  o.faintest_V_mag = -5;  // no catalogue star is this bright
  o.hot_pixels = 0;
  o.gain_e_per_DN = 2;
  o.background_e_per_s = 2000;  // 100 e per pixel in 50 ms
  o.read_noise_e = 10;
  std::mt19937_64 random(14);
  const auto frame = simulate_frame(*catalogue(), Eigen::Quaterniond::Identity(), o, random);
  ASSERT_TRUE(frame.stars.empty());
  const double n = static_cast<double>(frame.image.pixels.size());
  double mean = 0;
  for (const auto dn : frame.image.pixels) mean += dn / n;
  double m2 = 0, m3 = 0;
  for (const auto dn : frame.image.pixels) {
    m2 += (dn - mean) * (dn - mean) / n;
    m3 += (dn - mean) * (dn - mean) * (dn - mean) / n;
  }
  const double lambda = 100, g = o.gain_e_per_DN;
  // In DN: mean bias + lambda / g; variance (lambda + read^2) / g^2 plus the rounding's 1/12;
  // third central moment lambda / g^3 (Poisson's; Gaussian read noise and rounding add none).
  const double variance = (lambda + o.read_noise_e * o.read_noise_e) / (g * g) + 1.0 / 12;
  EXPECT_NEAR(mean, o.bias_DN + lambda / g, 5 * std::sqrt(variance / n));
  EXPECT_NEAR(m2, variance, 5 * variance * std::sqrt(2 / n));
  EXPECT_NEAR(m3, lambda / (g * g * g), 5 * std::sqrt(15 * variance * variance * variance / n));

  // Pure shot noise at a low mean: the counts are Poisson(2) exactly.
  o.read_noise_e = 0;
  o.gain_e_per_DN = 1;
  o.bias_DN = 0;
  o.background_e_per_s = 40;
  const auto counts = simulate_frame(*catalogue(), Eigen::Quaterniond::Identity(), o, random);
  std::vector<double> histogram(6, 0);
  for (const auto dn : counts.image.pixels)
    if (dn < histogram.size()) histogram[dn] += 1 / n;
  for (std::size_t k = 0; k < histogram.size(); ++k) {
    const double p = std::exp(k * std::log(2.0) - 2 - std::lgamma(k + 1.0));
    EXPECT_NEAR(histogram[k], p, 5 * std::sqrt(p * (1 - p) / n)) << "P(" << k << ")";
  }
}

const SimulatedStar& listed(const SimulatedFrame& frame, std::int64_t bsn) {
  const auto it = std::find_if(frame.stars.begin(), frame.stars.end(),
                               [&](const SimulatedStar& s) { return s.bsn == bsn; });
  if (it == frame.stars.end()) throw std::logic_error("star not on the sensor");
  return *it;
}

// The catalogue's star in [V_min, V_max] farthest from any other star to V 6.5.
std::size_t isolated_bright_star(double V_min, double V_max) {
  const auto ra = (*catalogue())[StarCatalogue::ra_deg];
  const auto de = (*catalogue())[StarCatalogue::de_deg];
  const auto V = (*catalogue())[StarCatalogue::V_mag];
  std::vector<Eigen::Vector3d> directions;
  for (std::size_t i = 0; i < catalogue()->rows(); ++i)
    directions.push_back(direction_of(ra[i], de[i]));
  std::size_t best = 0;
  double best_cos = 1;
  // Alone within 1 deg (85 px) at least: nothing else in a streak's box.
  for (std::size_t i = 0; i < directions.size(); ++i) {
    if (V[i] < V_min || V[i] > V_max) continue;
    double nearest_cos = -1;
    for (std::size_t j = 0; j < directions.size(); ++j)
      if (j != i) nearest_cos = std::max(nearest_cos, directions[i].dot(directions[j]));
    if (nearest_cos < best_cos) {
      best_cos = nearest_cos;
      best = i;
    }
  }
  if (best_cos > std::cos(1 * deg)) throw std::logic_error("no isolated star");
  return best;
}

TEST(FrameSimulator, SmearedStarDrawsAStreakOfRateTimesExposureTimesFocalLength) {
  REQUIRE_CATALOGUE();
  const std::size_t star = isolated_bright_star(1.5, 2.5);
  const auto bsn = (*catalogue())[StarCatalogue::bsn];
  const auto ra = (*catalogue())[StarCatalogue::ra_deg];
  const auto de = (*catalogue())[StarCatalogue::de_deg];
  FrameSimulationOptions o;
  o.background_e_per_s = 0;  // the geometry alone: shot noise of the star only
  o.read_noise_e = 0;
  o.hot_pixels = 0;
  const Eigen::Quaterniond on_star = attitude_of({ra[star], de[star], 30});
  const double sigma2 = o.psf_sigma_px * o.psf_sigma_px + 1.0 / 12;  // PSF integrated on pixels
  std::mt19937_64 random(15);

  // A cross-boresight rate moves the central star along f T (-rate_y, rate_x).
  for (const Eigen::Vector3d& rate :
       {Eigen::Vector3d(5 * deg, 0, 0), Eigen::Vector3d(0, -3 * deg, 0),
        Eigen::Vector3d(2 * deg, 4 * deg, 1 * deg)}) {
    o.rate_rad_per_s = rate;
    const auto frame = simulate_frame(*catalogue(), on_star, o, random);
    const auto& s = listed(frame, bsn[star]);
    const Eigen::Vector2d streak = central_streak_px(o.camera, rate, o.exposure_s);
    // Independently: the boresight's track is f * (angle turned about the image plane's axes).
    const double length = o.camera.focal_px * std::hypot(rate.x(), rate.y()) * o.exposure_s;
    EXPECT_NEAR(streak.norm(), length, 1e-9 * length);
    const auto a = measure(frame, o, s.x_px, s.y_px, std::abs(streak.x()) / 2 + 6,
                           std::abs(streak.y()) / 2 + 6);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> axes(a.covariance);
    // A uniform streak of length L has the variance L^2 / 12 along it.
    const double measured_length = std::sqrt(12 * (axes.eigenvalues()(1) - sigma2));
    EXPECT_NEAR(measured_length, length, 0.01 * length) << "rate " << rate.transpose() / deg;
    EXPECT_NEAR(axes.eigenvalues()(0), sigma2, 0.02);  // no wider than the PSF across
    EXPECT_GT(std::abs(axes.eigenvectors().col(1).dot(streak.normalized())), 0.9999);
    // The streak's centroid is the mid-exposure position.
    EXPECT_NEAR(a.cx, s.x_px, 4 * a.sigma_cx);
    EXPECT_NEAR(a.cy, s.y_px, 4 * a.sigma_cy);
  }

  // A roll rate turns a star at radius r from the optical centre along an arc of r rate T.
  const double offset = 300;
  const Eigen::Quaterniond off_centre =
      on_star * Eigen::Quaterniond(Eigen::AngleAxisd(-std::atan(offset / o.camera.focal_px),
                                                     Eigen::Vector3d::UnitY()));
  o.rate_rad_per_s = {0, 0, 40 * deg};
  const auto frame = simulate_frame(*catalogue(), off_centre, o, random);
  const auto& s = listed(frame, bsn[star]);
  EXPECT_NEAR(s.x_px - o.camera.cx, offset, 1e-6);
  const double length = offset * 40 * deg * o.exposure_s;  // 10.5 px
  const auto a = measure(frame, o, s.x_px, s.y_px, 8, length / 2 + 6);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> axes(a.covariance);
  EXPECT_NEAR(std::sqrt(12 * (axes.eigenvalues()(1) - sigma2)), length, 0.01 * length);
  EXPECT_GT(std::abs(axes.eigenvectors()(1, 1)), 0.999);  // along y, perpendicular to the radius
}

TEST(FrameSimulator, HotPixelsAndFalseStarsAreThereAndCounted) {
  REQUIRE_CATALOGUE();
  FrameSimulationOptions o;
  o.hot_pixels = 37;
  o.false_stars = 20;
  const double full_scale = 65535;
  std::mt19937_64 random(16);
  std::vector<double> false_star_pulls;
  std::set<std::pair<int, int>> first_frame_hot;
  for (int frame_index = 0; frame_index < 10; ++frame_index) {
    const auto frame = simulate_frame(*catalogue(), random_attitude(random), o, random);
    const auto& im = frame.image;
    // A hot pixel, found from the pixels alone: far over the background while all eight
    // neighbours are near it (a star bright enough peaks with its neighbours at 60 %).
    const auto at = [&](int x, int y) {
      return static_cast<double>(im.pixels[static_cast<std::size_t>(y) * im.width + x]);
    };
    std::set<std::pair<int, int>> found;
    for (int y = 1; y + 1 < im.height; ++y)
      for (int x = 1; x + 1 < im.width; ++x) {
        if (at(x, y) < o.bias_DN + 0.19 * full_scale) continue;
        double brightest_neighbour = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx)
            if (dx != 0 || dy != 0)
              brightest_neighbour = std::max(brightest_neighbour, at(x + dx, y + dy));
        if (brightest_neighbour < o.bias_DN + 0.05 * full_scale) found.insert({x, y});
      }
    std::set<std::pair<int, int>> listed;
    for (const auto& h : frame.hot_pixels) listed.insert({h.x(), h.y()});
    EXPECT_EQ(listed.size(), 37u);
    // Those on the outermost rows and columns are outside the search above.
    std::set<std::pair<int, int>> listed_inner;
    for (const auto& [x, y] : listed)
      if (x > 0 && y > 0 && x + 1 < im.width && y + 1 < im.height) listed_inner.insert({x, y});
    EXPECT_EQ(found, listed_inner);
    // They are the sensor's: the same in every frame.
    if (frame_index == 0) first_frame_hot = listed;
    EXPECT_EQ(listed, first_frame_hot);

    int false_stars = 0;
    for (const auto& s : frame.stars) false_stars += s.bsn == 0;
    EXPECT_EQ(false_stars, 20);
    for (const auto& s : isolated_stars(frame, o.camera, 12, 10)) {
      if (s.bsn != 0) continue;
      const auto a = measure(frame, o, s.x_px, s.y_px, 5, 5);
      false_star_pulls.push_back((a.electrons - electrons_expected(o, s.V_mag)) /
                                 std::sqrt(a.variance));
    }
  }
  // The false stars shine as their magnitudes say.
  ASSERT_GT(false_star_pulls.size(), 100u);
  for (const double pull : false_star_pulls) EXPECT_LT(std::abs(pull), 5.5);
}

TEST(FrameSimulator, EightBitFramesClipAt255) {
  REQUIRE_CATALOGUE();
  FrameSimulationOptions o;
  o.bits = 8;
  o.gain_e_per_DN = 20;
  o.bias_DN = 10;
  o.false_stars = 20;
  const std::size_t star = isolated_bright_star(0, 1);  // peaks about 1,800 DN unclipped
  const auto ra = (*catalogue())[StarCatalogue::ra_deg];
  const auto de = (*catalogue())[StarCatalogue::de_deg];
  std::mt19937_64 random(17);
  const auto frame = simulate_frame(*catalogue(), attitude_of({ra[star], de[star], 0}), o, random);
  EXPECT_EQ(frame.image.bits, 8);
  const auto brightest = *std::max_element(frame.image.pixels.begin(), frame.image.pixels.end());
  EXPECT_EQ(brightest, 255);
  const auto centre = static_cast<std::size_t>(std::lround(o.camera.cy)) * frame.image.width +
                      static_cast<std::size_t>(std::lround(o.camera.cx));
  EXPECT_EQ(frame.image.pixels[centre], 255);  // the bright star's peak, clipped
  double mean = 0;
  for (const auto dn : frame.image.pixels)
    mean += dn / static_cast<double>(frame.image.pixels.size());
  EXPECT_NEAR(mean, o.bias_DN + o.background_e_per_s * o.exposure_s / o.gain_e_per_DN, 0.2);

  // A sky far over the range: every pixel at full scale.
  o.background_e_per_s = 1e6;
  const auto flooded =
      simulate_frame(*catalogue(), attitude_of({ra[star], de[star], 0}), o, random);
  EXPECT_TRUE(std::all_of(flooded.image.pixels.begin(), flooded.image.pixels.end(),
                          [](std::uint16_t dn) { return dn == 255; }));
}

TEST(FrameSimulator, IsDeterministicForAGivenEngine) {
  REQUIRE_CATALOGUE();
  FrameSimulationOptions o;
  o.false_stars = 20;
  o.rate_rad_per_s = {0.3 * deg, -0.2 * deg, 0.1 * deg};
  const auto q = attitude_of({83.8, -5.4, 10});  // Orion
  std::mt19937_64 a(18), b(18), c(19);
  const auto first = simulate_frame(*catalogue(), q, o, a);
  const auto again = simulate_frame(*catalogue(), q, o, b);
  const auto other = simulate_frame(*catalogue(), q, o, c);
  EXPECT_EQ(first.image.pixels, again.image.pixels);
  EXPECT_NE(first.image.pixels, other.image.pixels);
  EXPECT_EQ(first.stars.size(), again.stars.size());
}

TEST(FrameSimulator, RefusesImpossibleOptionsNamingThem) {
  REQUIRE_CATALOGUE();
  std::mt19937_64 random(20);
  const auto fails_naming = [&](FrameSimulationOptions o, const std::string& field) {
    try {
      simulate_frame(*catalogue(), Eigen::Quaterniond::Identity(), o, random);
      ADD_FAILURE() << field << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  FrameSimulationOptions o;
  o.psf_sigma_px = 0;
  fails_naming(o, "psf_sigma_px");
  o = {};
  o.bits = 12;
  fails_naming(o, "bits");
  o = {};
  o.exposure_s = std::nan("");
  fails_naming(o, "exposure_s");
  o = {};
  o.false_stars = 5;
  o.false_star_brightest_V = 8;
  fails_naming(o, "false_star_brightest_V");
  o = {};
  o.gain_e_per_DN = -1;
  fails_naming(o, "gain_e_per_DN");
}

}  // namespace
}  // namespace larmor::starcamera
