#include "frame_simulator.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/core.hpp>
#include <set>
#include <stdexcept>
#include <utility>

namespace larmor::starcamera {

namespace {

constexpr double deg = std::numbers::pi / 180;
// The point-spread function is cut where the Gaussian has fallen to exp(-8): the flux beyond
// 4 sigma (1e-4 of the total in 2-D) is below any frame's noise.
constexpr double psf_cut_sigmas = 4;
// A streak is rendered as point sources this far apart (in PSF sigmas): closer than the PSF's
// width, so the sum is a smooth streak whose centroid and length are those of the track.
constexpr double streak_step_sigmas = 0.25;

void check(bool ok, const char* field, double value, const char* expected) {
  if (!ok)
    throw std::invalid_argument(
        fmt::format("frame simulator: option {} is {}, expected {}", field, value, expected));
}

void check_options(const FrameSimulationOptions& o) {
  check(o.camera.width > 0 && o.camera.height > 0, "camera.width/height",
        std::min(o.camera.width, o.camera.height), "positive");
  check(std::isfinite(o.camera.focal_px) && o.camera.focal_px > 0, "camera.focal_px",
        o.camera.focal_px, "positive");
  check(std::isfinite(o.camera.k1), "camera.k1", o.camera.k1, "finite");
  check(std::isfinite(o.psf_sigma_px) && o.psf_sigma_px > 0, "psf_sigma_px", o.psf_sigma_px,
        "positive");
  check(std::isfinite(o.exposure_s) && o.exposure_s > 0, "exposure_s", o.exposure_s, "positive");
  check(std::isfinite(o.electrons_per_s_at_V0) && o.electrons_per_s_at_V0 >= 0,
        "electrons_per_s_at_V0", o.electrons_per_s_at_V0, "non-negative");
  check(std::isfinite(o.background_e_per_s) && o.background_e_per_s >= 0, "background_e_per_s",
        o.background_e_per_s, "non-negative");
  check(std::isfinite(o.read_noise_e) && o.read_noise_e >= 0, "read_noise_e", o.read_noise_e,
        "non-negative");
  check(std::isfinite(o.gain_e_per_DN) && o.gain_e_per_DN > 0, "gain_e_per_DN", o.gain_e_per_DN,
        "positive");
  check(std::isfinite(o.bias_DN), "bias_DN", o.bias_DN, "finite");
  check(o.bits == 8 || o.bits == 16, "bits", o.bits, "8 or 16");
  check(o.hot_pixels >= 0 && static_cast<double>(o.hot_pixels) <=
                                 0.5 * o.camera.width * static_cast<double>(o.camera.height),
        "hot_pixels", o.hot_pixels, "between 0 and half the pixels");
  check(o.hot_pixel_min_fraction >= 0 && o.hot_pixel_min_fraction <= 1, "hot_pixel_min_fraction",
        o.hot_pixel_min_fraction, "in [0, 1]");
  check(o.false_stars >= 0, "false_stars", o.false_stars, "non-negative");
  check(o.false_stars == 0 || (std::isfinite(o.false_star_brightest_V) &&
                               o.false_star_brightest_V <= o.faintest_V_mag),
        "false_star_brightest_V", o.false_star_brightest_V, "not fainter than faintest_V_mag");
  check(o.rate_rad_per_s.allFinite(), "rate_rad_per_s", o.rate_rad_per_s.norm(), "finite");
}

// Poisson variates of one fixed mean by Walker's alias method: the background of every pixel
// without a star has the same mean, and a table drawn once makes a variate two integer
// operations on one 64-bit draw (std::poisson_distribution costs ten times more, and the
// frame has 786,432 pixels). The draws come from OpenCV's multiply-with-carry generator,
// seeded from the frame's engine: four times cheaper than the Mersenne twister.
class PoissonTable {
 public:
  explicit PoissonTable(double mean) {
    // Beyond mean + 12 sqrt(mean) + 25 the probability is below 1e-20 for every mean.
    const auto n = static_cast<std::size_t>(mean + 12 * std::sqrt(mean) + 25);
    std::vector<double> p(n);
    double total = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const double kd = static_cast<double>(k);
      p[k] = mean > 0 ? std::exp(kd * std::log(mean) - mean - std::lgamma(kd + 1))
                      : (k == 0 ? 1.0 : 0.0);
      total += p[k];
    }
    // Vose's construction: scaled probabilities split into those below and above one.
    threshold_.assign(n, 0);
    alias_.assign(n, 0);
    std::vector<double> scaled(n);
    std::vector<std::uint32_t> small, large;
    for (std::size_t k = 0; k < n; ++k) {
      scaled[k] = p[k] / total * static_cast<double>(n);
      (scaled[k] < 1 ? small : large).push_back(static_cast<std::uint32_t>(k));
    }
    std::vector<double> accept(n, 1.0);
    while (!small.empty() && !large.empty()) {
      const auto s = small.back(), l = large.back();
      small.pop_back();
      accept[s] = scaled[s];
      alias_[s] = l;
      scaled[l] -= 1 - scaled[s];
      if (scaled[l] < 1) {
        large.pop_back();
        small.push_back(l);
      }
    }
    for (const auto k : small) accept[k] = 1;  // rounding leftovers
    for (const auto k : large) accept[k] = 1;
    for (std::size_t k = 0; k < n; ++k) {
      alias_[k] = accept[k] >= 1 ? static_cast<std::uint32_t>(k) : alias_[k];
      threshold_[k] = static_cast<std::uint64_t>(std::ldexp(std::min(accept[k], 1.0), 32));
    }
  }

  // u: 64 uniform random bits.
  [[nodiscard]] std::uint32_t operator()(std::uint64_t u) const {
    const auto column = static_cast<std::uint32_t>(((u >> 32) * threshold_.size()) >> 32);
    return (u & 0xffffffffu) < threshold_[column] ? column : alias_[column];
  }

 private:
  std::vector<std::uint64_t> threshold_;  // acceptance of each column, scaled to 2^32
  std::vector<std::uint32_t> alias_;
};

// The expected photo-electrons of the stars, per pixel, with the Gaussian PSF integrated over
// each pixel (a product of erf differences, the PSF being separable).
class SignalImage {
 public:
  SignalImage(int width, int height, double psf_sigma_px)
      : width_(width),
        height_(height),
        sigma_(psf_sigma_px),
        pixels_(static_cast<std::size_t>(width) * height, 0.0) {}

  void add_point(double x, double y, double electrons) {
    const double reach = psf_cut_sigmas * sigma_;
    const int i0 = std::max(0, static_cast<int>(std::ceil(x - reach - 0.5)));
    const int i1 = std::min(width_ - 1, static_cast<int>(std::floor(x + reach + 0.5)));
    const int j0 = std::max(0, static_cast<int>(std::ceil(y - reach - 0.5)));
    const int j1 = std::min(height_ - 1, static_cast<int>(std::floor(y + reach + 0.5)));
    if (i0 > i1 || j0 > j1) return;
    fx_.resize(static_cast<std::size_t>(i1 - i0 + 1));
    fy_.resize(static_cast<std::size_t>(j1 - j0 + 1));
    fill_fractions(x, i0, fx_);
    fill_fractions(y, j0, fy_);
    for (int j = j0; j <= j1; ++j) {
      const double row = electrons * fy_[static_cast<std::size_t>(j - j0)];
      double* out = &pixels_[static_cast<std::size_t>(j) * width_ + i0];
      for (std::size_t i = 0; i < fx_.size(); ++i) out[i] += row * fx_[i];
    }
  }

  [[nodiscard]] const std::vector<double>& pixels() const { return pixels_; }

 private:
  // The fraction of a 1-D Gaussian centred at c that falls in pixels first, first + 1, ...
  void fill_fractions(double c, int first, std::vector<double>& out) const {
    const double scale = 1 / (std::numbers::sqrt2 * sigma_);
    double lower = 0.5 * std::erfc(-(first - 0.5 - c) * scale);
    for (std::size_t k = 0; k < out.size(); ++k) {
      const double upper = 0.5 * std::erfc(-(first + static_cast<double>(k) + 0.5 - c) * scale);
      out[k] = upper - lower;
      lower = upper;
    }
  }

  int width_, height_;
  double sigma_;
  std::vector<double> pixels_;
  std::vector<double> fx_, fy_;
};

// The largest angle from the boresight of any point of the sensor.
double half_diagonal_rad(const CameraIntrinsics& camera) {
  double widest = 0;
  for (const double x : {-0.5, camera.width - 0.5})
    for (const double y : {-0.5, camera.height - 0.5})
      widest = std::max(widest, std::acos(std::clamp(camera_vector(camera, x, y).z(), -1.0, 1.0)));
  return widest;
}

// Renders one point source fixed on the sky, given by its camera-frame direction at
// mid-exposure, along its track over the exposure.
void render_source(const Eigen::Vector3d& v_mid,
                   double electrons,
                   const FrameSimulationOptions& options,
                   SignalImage& signal) {
  const CameraIntrinsics& camera = options.camera;
  const double rate = options.rate_rad_per_s.norm();
  const double T = options.exposure_s;
  // The camera turns by exp(rate tau), so a fixed direction turns by its inverse in the frame.
  const auto direction_at = [&](double tau) -> Eigen::Vector3d {
    if (rate == 0) return v_mid;
    return Eigen::AngleAxisd(-rate * tau, options.rate_rad_per_s / rate) * v_mid;
  };
  const auto mid = pixel_of(camera, v_mid);
  if (!mid) return;
  if (rate == 0) {
    signal.add_point(mid->x(), mid->y(), electrons);
    return;
  }
  const auto first = pixel_of(camera, direction_at(-T / 2));
  const auto last = pixel_of(camera, direction_at(T / 2));
  if (!first || !last) return;
  // Chords through the mid point bound the arc from below, the bend between them is far
  // below a step for any streak a star camera can centroid.
  const double track_px = (*first - *mid).norm() + (*last - *mid).norm();
  const int steps = std::max(
      1, static_cast<int>(std::ceil(track_px / (streak_step_sigmas * options.psf_sigma_px))));
  const double share = electrons / steps;
  for (int k = 0; k < steps; ++k) {
    const double tau = T * (-0.5 + (k + 0.5) / steps);  // the middle of each sub-interval
    if (const auto p = pixel_of(camera, direction_at(tau))) signal.add_point(p->x(), p->y(), share);
  }
}

}  // namespace

SimulatedFrame simulate_frame(const StarCatalogue& catalogue,
                              const Eigen::Quaterniond& q_inertial_from_camera,
                              const FrameSimulationOptions& options,
                              std::mt19937_64& random) {
  check_options(options);
  const CameraIntrinsics& camera = options.camera;
  const int width = camera.width, height = camera.height;
  const Eigen::Matrix3d camera_from_inertial =
      q_inertial_from_camera.normalized().toRotationMatrix().transpose();
  const double T = options.exposure_s;
  const auto electrons_of = [&](double V) {
    return options.electrons_per_s_at_V0 * std::pow(10.0, -0.4 * V) * T;
  };

  SimulatedFrame frame;
  SignalImage signal(width, height, options.psf_sigma_px);

  // Catalogue stars: those within the sensor's half diagonal, widened by the PSF's reach and
  // half the track, so that a star just off the edge still spills its light onto it.
  const double reach_rad = half_diagonal_rad(camera) +
                           (psf_cut_sigmas * options.psf_sigma_px + 1) / camera.focal_px +
                           options.rate_rad_per_s.norm() * T / 2;
  const double min_z = std::cos(std::min(reach_rad, std::numbers::pi / 2));
  const auto bsn = catalogue[StarCatalogue::bsn];
  const auto V = catalogue[StarCatalogue::V_mag];
  const auto ra = catalogue[StarCatalogue::ra_deg];
  const auto de = catalogue[StarCatalogue::de_deg];
  for (std::size_t i = 0; i < catalogue.rows(); ++i) {
    if (!(V[i] <= options.faintest_V_mag)) continue;
    const double a = ra[i] * deg, d = de[i] * deg;
    const Eigen::Vector3d v_inertial(std::cos(d) * std::cos(a), std::cos(d) * std::sin(a),
                                     std::sin(d));
    const Eigen::Vector3d v = camera_from_inertial * v_inertial;
    if (v.z() < min_z) continue;
    const double electrons = electrons_of(V[i]);
    render_source(v, electrons, options, signal);
    const auto p = pixel_of(camera, v);
    if (p && inside(camera, *p)) frame.stars.push_back({bsn[i], V[i], p->x(), p->y(), electrons});
  }

  // False stars: point sources at random places on the sensor, fixed on the sky over the
  // exposure (a glint or debris far from the camera smears like a star).
  std::uniform_real_distribution<double> along_x(-0.5, width - 0.5), along_y(-0.5, height - 0.5);
  std::uniform_real_distribution<double> magnitude(
      std::min(options.false_star_brightest_V, options.faintest_V_mag), options.faintest_V_mag);
  for (int k = 0; k < options.false_stars; ++k) {
    const double x = along_x(random), y = along_y(random), V_false = magnitude(random);
    const double electrons = electrons_of(V_false);
    render_source(camera_vector(camera, x, y), electrons, options, signal);
    frame.stars.push_back({0, V_false, x, y, electrons});
  }

  // Noise: Poisson photo-electrons (signal and background), Gaussian read noise, then gain,
  // bias, quantisation and the sensor's range.
  const double background_e = options.background_e_per_s * T;
  const PoissonTable background_counts(background_e);
  cv::Mat read_noise(height, width, CV_32F);
  cv::RNG opencv_random(random());
  cv::RNG background_random(random());
  opencv_random.fill(read_noise, cv::RNG::NORMAL, 0.0, options.read_noise_e);
  const double full_scale = std::ldexp(1.0, options.bits) - 1;
  const auto& expected = signal.pixels();
  auto& image = frame.image;
  image.width = width;
  image.height = height;
  image.bits = options.bits;
  image.pixels.resize(expected.size());
  const auto* noise = read_noise.ptr<float>();
  const double per_DN = 1 / options.gain_e_per_DN;
  for (std::size_t p = 0; p < expected.size(); ++p) {
    double electrons;
    if (expected[p] > 0) {
      std::poisson_distribution<std::int64_t> counts(background_e + expected[p]);
      electrons = static_cast<double>(counts(random));
    } else {
      const std::uint64_t high = background_random.next();
      const std::uint64_t bits = high << 32 | background_random.next();
      electrons = background_counts(bits);
    }
    const double dn =
        std::clamp((electrons + noise[p]) * per_DN + options.bias_DN, 0.0, full_scale);
    image.pixels[p] = static_cast<std::uint16_t>(dn + 0.5);  // rounded (std::round is a call)
  }

  // Hot pixels: the sensor's own, from their fixed seed.
  std::mt19937_64 defects(options.hot_pixel_seed);
  std::uniform_int_distribution<int> column(0, width - 1), row(0, height - 1);
  std::uniform_real_distribution<double> level(options.hot_pixel_min_fraction, 1.0);
  std::set<std::pair<int, int>> taken;
  while (static_cast<int>(frame.hot_pixels.size()) < options.hot_pixels) {
    const int x = column(defects), y = row(defects);
    const double hot_DN = level(defects) * full_scale;
    if (!taken.insert({x, y}).second) continue;
    frame.hot_pixels.emplace_back(x, y);
    auto& pixel = image.pixels[static_cast<std::size_t>(y) * width + x];
    pixel = static_cast<std::uint16_t>(std::clamp(std::round(pixel + hot_DN), 0.0, full_scale));
  }
  return frame;
}

Eigen::Vector2d central_streak_px(const CameraIntrinsics& camera,
                                  const Eigen::Vector3d& rate_rad_per_s,
                                  double exposure_s) {
  // A fixed direction on the boresight moves as d v / dt = -rate x z_C = (-rate_y, rate_x, 0).
  return camera.focal_px * exposure_s * Eigen::Vector2d(-rate_rad_per_s.y(), rate_rad_per_s.x());
}

}  // namespace larmor::starcamera
