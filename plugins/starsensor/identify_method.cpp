// Star identification for a single-slit star scanner: the method of README.md,
// "Identification" (physics.md sec. 5.1), in the order it runs:
//   1. the spin period from the pulse train's autocorrelation;
//   2. the spin axis: a search of the sphere (or of the prior's cap) for the catalogue pattern
//      that matches one spin, by votes in (azimuth offset, magnitude offset), coarse to fine;
//   3. the local attitude of that spin by least squares on the matched transits, and the
//      probability that the match is chance;
//   4. spin by spin across the window, the circle the spin axis draws (the coning), and the
//      sec. 3 attitude fitted to the window;
//   5. the track along the flight: windowed fits, each started from its neighbour's;
//   6. blends (another catalogue transit within the pulse widths) and the zero point A0.

#include "identify_method.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <exception>
#include <limits>
#include <numbers>
#include <numeric>
#include <thread>

#include "larmor/physics/attitude.hpp"

namespace larmor::starsensor::identification {

namespace {

constexpr double pi = std::numbers::pi;
constexpr double two_pi = 2 * std::numbers::pi;
constexpr double deg = pi / 180.0;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

double wrap_pi(double a) {
  return std::remainder(a, two_pi);
}
double wrap_two_pi(double a) {
  const double r = std::fmod(a, two_pi);
  return r < 0 ? r + two_pi : r;
}

// K frame of an axis (physics.md sec. 3: y towards the celestial pole's projection). Within
// 1e-9 rad of a pole any perpendicular pair will do (the search never depends on which).
Eigen::Matrix3d frame_of(const Eigen::Vector3d& axis) {
  const Eigen::Vector3d z = axis.normalized();
  Eigen::Vector3d y = Eigen::Vector3d::UnitZ() - z.z() * z;
  if (y.norm() < 1e-9) y = Eigen::Vector3d::UnitY() - z.y() * z;
  y.normalize();
  Eigen::Matrix3d r;
  r.col(0) = y.cross(z);
  r.col(1) = y;
  r.col(2) = z;
  return r;
}

// ---------------------------------------------------------------------------------------------
// The transit condition (as physics::slit_transits): the star's azimuth about z_B in the
// precessing frame P minus SRA is 90 deg. With s^K the star in K (polar sigma, azimuth beta),
// s^P = Rx(-rho) Rz(pi - CRA) s^K.

struct StarInFrame {
  double sin_polar, cos_polar, azimuth;  // of s^K
};

StarInFrame in_frame(const Eigen::Matrix3d& frame, const Eigen::Vector3d& star) {
  const Eigen::Vector3d k = frame.transpose() * star;
  const double horizontal = std::hypot(k.x(), k.y());
  return {horizontal, k.z(), std::atan2(k.y(), k.x())};
}

struct Phase {
  double value;      // wrapped transit phase: 0 at a transit
  double rate;       // its time derivative
  double cos_polar;  // cosine of the star's polar angle from z_B
};

// The cached parts of a LocalAttitude that every evaluation needs.
struct Evaluator {
  explicit Evaluator(const LocalAttitude& a)
      : attitude(a),
        rho(a.coning_angle()),
        cos_rho(std::cos(rho)),
        sin_rho(std::sin(rho)),
        cra_ref(rho > 0 ? std::atan2(a.tilt_y, a.tilt_x) : 0.0),
        frame(a.coning_frame()) {}
  const LocalAttitude& attitude;
  double rho, cos_rho, sin_rho, cra_ref;
  Eigen::Matrix3d frame;

  [[nodiscard]] Phase phase(const StarInFrame& s, double t) const {
    const double dt = t - attitude.t_ref;
    const double cra = cra_ref + attitude.coning_rate * dt;
    const double sra = attitude.phase - cra_ref + (attitude.rate - attitude.coning_rate) * dt +
                       0.5 * attitude.rate_derivative * dt * dt;
    const double spin_rate = attitude.rate - attitude.coning_rate + attitude.rate_derivative * dt;
    const double b = s.azimuth + pi - cra;
    const double cb = std::cos(b), sb = std::sin(b);
    const double qx = s.sin_polar * cb;
    const double qy = cos_rho * s.sin_polar * sb + sin_rho * s.cos_polar;
    const double qz = -sin_rho * s.sin_polar * sb + cos_rho * s.cos_polar;
    const double qx_dot = s.sin_polar * sb * attitude.coning_rate;
    const double qy_dot = -cos_rho * s.sin_polar * cb * attitude.coning_rate;
    const double horizontal2 = qx * qx + qy * qy;
    const double azimuth_rate = horizontal2 > 0 ? (qx * qy_dot - qy * qx_dot) / horizontal2 : 0;
    return {wrap_pi(std::atan2(qy, qx) - sra - 0.5 * pi), azimuth_rate - spin_rate, qz};
  }

  // Observed minus predicted transit time of star s seen at t (s), and the polar angle.
  [[nodiscard]] double time_residual(const StarInFrame& s, double t) const {
    const Phase p = phase(s, t);
    return p.rate != 0 ? p.value / p.rate : 0.0;
  }
};

}  // namespace

double LocalAttitude::coning_angle() const {
  return std::hypot(tilt_x, tilt_y);
}
double LocalAttitude::coning_rotation(double t) const {
  return (coning_angle() > 0 ? std::atan2(tilt_y, tilt_x) : 0.0) + coning_rate * (t - t_ref);
}
double LocalAttitude::spin_rotation(double t) const {
  const double dt = t - t_ref;
  return phase + rate * dt + 0.5 * rate_derivative * dt * dt - coning_rotation(t);
}
Eigen::Matrix3d LocalAttitude::coning_frame() const {
  return frame_of(center);
}
Eigen::Vector3d LocalAttitude::spin_axis(double t) const {
  return coning_frame() * physics::spin_axis_in_coning_frame(coning_angle(), coning_rotation(t));
}

namespace {

// Moves C keeping the spin phase: CRA + SRA is measured from x_K, which turns about C as C
// moves (by tan DE times the move near the poles), so the phase takes the turn back.
// Azimuth, in the K frame of `to`, of the x axis of the K frame of `from`.
double frame_turn(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  const Eigen::Vector3d x_from = frame_of(from).col(0);
  const Eigen::Matrix3d to_frame = frame_of(to);
  return std::atan2(x_from.dot(to_frame.col(1)), x_from.dot(to_frame.col(0)));
}

void move_center(LocalAttitude& a, const Eigen::Vector3d& center) {
  a.phase += frame_turn(a.center, center);
  a.center = center.normalized();
}

// A LocalAttitude with its reference moved to t (same motion).
LocalAttitude rereferenced(const LocalAttitude& a, double t) {
  LocalAttitude b = a;
  const double dt = t - a.t_ref;
  const double turn = a.coning_rate * dt;
  b.tilt_x = a.tilt_x * std::cos(turn) - a.tilt_y * std::sin(turn);
  b.tilt_y = a.tilt_x * std::sin(turn) + a.tilt_y * std::cos(turn);
  b.phase = wrap_two_pi(a.phase + a.rate * dt + 0.5 * a.rate_derivative * dt * dt);
  b.rate = a.rate + a.rate_derivative * dt;
  b.t_ref = t;
  return b;
}

}  // namespace

std::vector<PredictedTransit> predict_transits(const LocalAttitude& attitude,
                                               const SlitGeometry& slit,
                                               const std::vector<Star>& catalogue,
                                               double faintest,
                                               double t_begin,
                                               double t_end) {
  std::vector<PredictedTransit> found;
  if (!(t_end > t_begin) || attitude.rate == 0) return found;
  const Evaluator evaluator(attitude);
  const double margin = evaluator.rho + 0.5 * deg;
  const double cos_polar_min = std::cos(slit.polar_min), cos_polar_max = std::cos(slit.polar_max);
  const double total_begin = attitude.phase + attitude.rate * (t_begin - attitude.t_ref) +
                             0.5 * attitude.rate_derivative * std::pow(t_begin - attitude.t_ref, 2);
  const double total_end = attitude.phase + attitude.rate * (t_end - attitude.t_ref) +
                           0.5 * attitude.rate_derivative * std::pow(t_end - attitude.t_ref, 2);
  const double total_low = std::min(total_begin, total_end) - two_pi;
  const double total_high = std::max(total_begin, total_end) + two_pi;
  for (std::size_t j = 0; j < catalogue.size(); ++j) {
    if (catalogue[j].V_mag > faintest) break;  // sorted by V
    const StarInFrame s = in_frame(evaluator.frame, catalogue[j].direction);
    const double from_center = std::atan2(s.sin_polar, s.cos_polar);
    if (from_center < slit.polar_min - margin || from_center > slit.polar_max + margin) continue;
    const double flux = std::pow(10.0, -0.4 * catalogue[j].V_mag);
    // rho = 0 guess: CRA + SRA = beta + 90 deg + 2 pi k.
    const double base = s.azimuth + 0.5 * pi;
    const auto k_first = static_cast<long>(std::ceil((total_low - base) / two_pi));
    const auto k_last = static_cast<long>(std::floor((total_high - base) / two_pi));
    for (long k = k_first; k <= k_last; ++k) {
      const double target = base + two_pi * static_cast<double>(k);
      double t = attitude.t_ref + (target - attitude.phase) / attitude.rate;
      Phase p{};
      bool converged = false;
      // 1e-8 s is a thousandth of the best timing sigma; the last step's phase is kept.
      for (int iteration = 0; iteration < 8; ++iteration) {
        p = evaluator.phase(s, t);
        if (p.rate == 0) break;
        const double step = p.value / p.rate;
        t -= step;
        if (std::abs(step) < 1e-8) {
          converged = true;
          break;
        }
      }
      if (!converged || t < t_begin || t >= t_end) continue;
      if (p.cos_polar > cos_polar_min || p.cos_polar < cos_polar_max) continue;
      const double cross_rate =
          std::abs(p.rate) * std::sqrt(std::max(0.0, 1 - p.cos_polar * p.cos_polar));
      found.push_back({t, j, cross_rate > 0 ? slit.width / cross_rate : 0.0, flux, 0.0});
    }
  }
  std::sort(found.begin(), found.end(),
            [](const PredictedTransit& a, const PredictedTransit& b) { return a.t_s < b.t_s; });
  // Newton from neighbouring guesses can land on one crossing twice.
  found.erase(std::unique(found.begin(), found.end(),
                          [](const PredictedTransit& a, const PredictedTransit& b) {
                            return a.star == b.star && std::abs(a.t_s - b.t_s) < 1e-6;
                          }),
              found.end());
  double widest = 0;
  for (const auto& x : found) widest = std::max(widest, x.width_s);
  for (std::size_t k = 0; k < found.size(); ++k)
    for (std::size_t j = k + 1; j < found.size() && found[j].t_s - found[k].t_s < widest; ++j)
      if (found[j].t_s - found[k].t_s < 0.5 * (found[j].width_s + found[k].width_s)) {
        found[k].blend_flux += found[j].flux;
        found[j].blend_flux += found[k].flux;
      }
  return found;
}

// ---------------------------------------------------------------------------------------------
// 1. Spin period.

std::optional<SpinPeriod> estimate_spin_period(const std::vector<Pulse>& pulses,
                                               double t_begin,
                                               double t_end,
                                               const Settings& settings) {
  std::vector<Pulse> use;
  for (const auto& p : pulses)
    if (p.t_s >= t_begin && p.t_s < t_end) use.push_back(p);
  constexpr std::size_t most = 1500;
  if (use.size() > most) {
    std::nth_element(use.begin(), use.begin() + most, use.end(),
                     [](const Pulse& a, const Pulse& b) { return a.amplitude > b.amplitude; });
    use.resize(most);
    std::sort(use.begin(), use.end(), [](const Pulse& a, const Pulse& b) { return a.t_s < b.t_s; });
  }
  const double span = t_end - t_begin;
  const double lag_max = std::min(settings.spin_period_max_s, 0.5 * span);
  const double lag_min = settings.spin_period_min_s;
  if (use.size() < 8 || !(lag_max > lag_min)) return std::nullopt;
  constexpr double bin = 2.5e-4;
  const auto bins = static_cast<std::size_t>(lag_max / bin) + 1;
  std::vector<double> counts(bins, 0.0);
  for (std::size_t i = 0; i < use.size(); ++i)
    for (std::size_t k = i + 1; k < use.size(); ++k) {
      const double lag = use[k].t_s - use[i].t_s;
      if (lag >= lag_max) break;
      counts[static_cast<std::size_t>(lag / bin)] += 1;
    }
  // Random pulses at rate r give N r b (T - lag) / T pairs per bin; the coning smears a
  // star's repeat over about a millisecond, so the test sums 5 bins.
  const auto n = static_cast<double>(use.size());
  const double rate = n / span;
  constexpr int half = 2;
  std::vector<double> z(bins, 0.0);
  double z_max = 0;
  for (std::size_t b = half; b + half < bins; ++b) {
    const double lag = (static_cast<double>(b) + 0.5) * bin;
    if (lag < lag_min) continue;
    double c = 0;
    for (std::size_t d = b - half; d <= b + half; ++d) c += counts[d];
    const double expected = n * rate * bin * (2 * half + 1) * (span - lag) / span;
    z[b] = (c - expected) / std::sqrt(std::max(expected, 1.0));
    z_max = std::max(z_max, z[b]);
  }
  if (z_max < 8) return std::nullopt;
  // The fundamental: the shortest lag whose peak reaches half the highest (multiples of the
  // period repeat the pattern too).
  std::size_t best = 0;
  for (std::size_t b = 1; b + 1 < bins; ++b)
    if (z[b] >= 0.5 * z_max && z[b] >= z[b - 1] && z[b] >= z[b + 1]) {
      best = b;
      break;
    }
  if (best == 0) return std::nullopt;
  // Refine: the median pair difference around the peak, then around twice it.
  double period = (static_cast<double>(best) + 0.5) * bin;
  for (int multiple : {1, 2}) {
    const double target = multiple * period;
    const double tolerance = 1.5e-3 * multiple;
    std::vector<double> differences;
    for (std::size_t i = 0; i < use.size(); ++i)
      for (std::size_t k = i + 1; k < use.size(); ++k) {
        const double lag = use[k].t_s - use[i].t_s;
        if (lag > target + tolerance) break;
        if (lag >= target - tolerance) differences.push_back(lag / multiple);
      }
    if (differences.size() < 5) break;
    std::nth_element(differences.begin(), differences.begin() + differences.size() / 2,
                     differences.end());
    period = differences[differences.size() / 2];
  }
  return SpinPeriod{period, z_max};
}

namespace {

// ---------------------------------------------------------------------------------------------
// 2. The axis search.

struct PatternPulse {
  double phase;       // 2 pi (t - t_ref) / P, in [0, 2 pi)
  double magnitude;   // -2.5 log10(amplitude)
  std::size_t index;  // into the pulse vector
};

struct Vote {
  double score = -1;
  Eigen::Vector3d axis;
  int sign = 1;                 // +1: the stars' azimuths increase with time
  double offset = 0;            // phase - azimuth of the matched pairs, rad
  double magnitude_offset = 0;  // V + 2.5 log10(amplitude) = 2.5 log10(A0)
};

// Where a finer level looks: around the offsets a coarser level found.
struct VoteWindow {
  double offset = 0, offset_half = 0;        // rad
  double magnitude = 0, magnitude_half = 0;  // mag
};

class PatternSearch {
 public:
  PatternSearch(const std::vector<Star>& catalogue, const SlitGeometry& slit)
      : catalogue_(catalogue), slit_(slit) {}

  // Votes of one axis: the best (azimuth offset, magnitude offset) cell. bins_azimuth cells
  // around the circle, magnitude cells of 0.5 mag; blocks of 2 x 2 cells so that no pair is
  // lost on a cell edge.
  // Votes of one axis: the best (azimuth offset, magnitude offset) cell. bins_azimuth cells
  // around the circle, magnitude cells of 0.5 mag; blocks of 2 x 2 cells so that no pair is
  // lost on a cell edge. With a window (the offsets a coarser level found), only pairs within it
  // vote, so the cells stay few and in cache.
  Vote vote(const std::vector<PatternPulse>& pattern,
            const Eigen::Vector3d& axis,
            std::size_t stars_wanted,
            double band_margin,
            int bins_azimuth,
            int only_sign = 0,
            const VoteWindow* window = nullptr) {
    const Eigen::Matrix3d frame = frame_of(axis);
    const double cos_low = std::cos(std::min(pi, slit_.polar_max + band_margin));
    const double cos_high = std::cos(std::max(0.0, slit_.polar_min - band_margin));
    stars_.clear();
    for (const auto& star : catalogue_) {
      const double c = star.direction.dot(frame.col(2));
      if (c < cos_low || c > cos_high) continue;
      stars_.push_back(
          {std::atan2(star.direction.dot(frame.col(1)), star.direction.dot(frame.col(0))),
           star.V_mag});
      if (stars_.size() >= stars_wanted) break;
    }
    Vote best;
    best.axis = axis;
    if (stars_.empty() || pattern.empty()) return best;
    // Phases and azimuths in cells, magnitudes in half magnitudes: the inner loop is additions.
    const double per_radian = bins_azimuth / two_pi;
    const auto B = static_cast<double>(bins_azimuth);
    int azimuth_cells = bins_azimuth, magnitude_cells = magnitude_bins();
    double azimuth_origin = 0, magnitude_origin = magnitude_low_;
    const bool circular = window == nullptr;
    if (window) {
      const int half = static_cast<int>(std::ceil(window->offset_half * per_radian));
      azimuth_cells = 2 * half + 2;
      azimuth_origin = wrap_two_pi(window->offset) * per_radian - half;
      magnitude_origin = window->magnitude - window->magnitude_half;
      magnitude_cells = static_cast<int>(std::ceil(2 * window->magnitude_half / 0.5)) + 2;
    }
    // Cells stay zero between calls: only the touched ones are reset.
    const auto cells = static_cast<std::size_t>(azimuth_cells * magnitude_cells);
    if (cells_.size() < cells) cells_.assign(cells, 0);
    pattern_cells_.clear();
    for (const auto& p : pattern)
      pattern_cells_.push_back({p.phase * per_radian, p.magnitude / 0.5});
    star_cells_.clear();
    for (const auto& st : stars_)
      star_cells_.push_back({wrap_two_pi(st.azimuth) * per_radian + azimuth_origin,
                             (st.V_mag - magnitude_origin) / 0.5});
    const double last_azimuth = circular ? B : azimuth_cells - 1;
    const double last_magnitude = magnitude_cells - 1;
    for (int sign : {1, -1}) {
      if (only_sign != 0 && sign != only_sign) continue;
      touched_.clear();
      for (const auto& p : pattern_cells_) {
        const double phase = sign > 0 ? p.first : B - p.first;
        for (const auto& st : star_cells_) {
          double offset = phase - st.first;
          if (offset < 0) offset += B;
          if (offset < 0) offset += B;
          if (offset >= B) offset -= B;
          if (offset >= last_azimuth) continue;
          double magnitude = st.second - p.second;
          if (circular) {
            magnitude = std::clamp(magnitude, 0.0, last_magnitude);
          } else if (magnitude < 0 || magnitude >= last_magnitude) {
            continue;
          }
          const auto cell = static_cast<std::size_t>(static_cast<int>(offset) * magnitude_cells +
                                                     static_cast<int>(magnitude));
          if (cells_[cell]++ == 0) touched_.push_back(cell);
        }
      }
      for (const std::size_t cell : touched_) {
        const int a = static_cast<int>(cell) / magnitude_cells;
        const int m = static_cast<int>(cell) % magnitude_cells;
        const int a1 = (a + 1) % azimuth_cells;
        const int m1 = std::min(m + 1, magnitude_cells - 1);
        const auto at = [&](int aa, int mm) {
          return cells_[static_cast<std::size_t>(aa * magnitude_cells + mm)];
        };
        double score = at(a, m) + at(a1, m);
        if (m1 != m) score += at(a, m1) + at(a1, m1);
        if (score > best.score) {
          best.score = score;
          best.sign = sign;
          best.offset = wrap_two_pi((a + 1 + azimuth_origin) / per_radian);
          best.magnitude_offset = magnitude_origin + (m + 1) * 0.5;
        }
      }
      for (const std::size_t cell : touched_) cells_[cell] = 0;
    }
    return best;
  }

  void set_magnitude_range(double low, double high) {
    magnitude_low_ = low - 1.0;
    magnitude_high_ = high + 1.0;
  }
  [[nodiscard]] int magnitude_bins() const {
    return static_cast<int>((magnitude_high_ - magnitude_low_) / 0.5) + 2;
  }

  // The pairs that voted for the best cell of `vote` (for the first least-squares fit).
  std::vector<std::pair<std::size_t, std::size_t>> pairs(const std::vector<PatternPulse>& pattern,
                                                         const Vote& vote,
                                                         std::size_t stars_wanted,
                                                         double band_margin,
                                                         double azimuth_tolerance) const {
    const Eigen::Matrix3d frame = frame_of(vote.axis);
    const double cos_low = std::cos(std::min(pi, slit_.polar_max + band_margin));
    const double cos_high = std::cos(std::max(0.0, slit_.polar_min - band_margin));
    std::vector<std::pair<std::size_t, std::size_t>> found;
    std::vector<std::pair<std::size_t, double>> stars;
    for (std::size_t j = 0; j < catalogue_.size(); ++j) {
      const auto& star = catalogue_[j];
      const double c = star.direction.dot(frame.col(2));
      if (c < cos_low || c > cos_high) continue;
      stars.emplace_back(
          j, std::atan2(star.direction.dot(frame.col(1)), star.direction.dot(frame.col(0))));
      if (stars.size() >= stars_wanted) break;
    }
    for (std::size_t i = 0; i < pattern.size(); ++i) {
      double best = azimuth_tolerance;
      std::size_t chosen = catalogue_.size();
      for (const auto& [j, azimuth] : stars) {
        const double d = std::abs(wrap_pi(vote.sign * pattern[i].phase - azimuth - vote.offset));
        const double dm = catalogue_[j].V_mag - pattern[i].magnitude - vote.magnitude_offset;
        if (d < best && std::abs(dm) < 1.0) {
          best = d;
          chosen = j;
        }
      }
      if (chosen < catalogue_.size()) found.emplace_back(pattern[i].index, chosen);
    }
    return found;
  }

 private:
  struct InBand {
    double azimuth, V_mag;
  };
  const std::vector<Star>& catalogue_;
  SlitGeometry slit_;
  std::vector<InBand> stars_;
  std::vector<int> cells_;
  std::vector<std::size_t> touched_;
  std::vector<std::pair<double, double>> pattern_cells_, star_cells_;
  double magnitude_low_ = -20, magnitude_high_ = 20;
};

// Points on the sphere, about `step` apart (a Fibonacci lattice), or within `radius` of
// `center` (a square grid in its tangent plane).
std::vector<Eigen::Vector3d> sphere_grid(double step) {
  const auto n = static_cast<std::size_t>(std::ceil(4 * pi / (step * step)));
  std::vector<Eigen::Vector3d> points;
  points.reserve(n);
  const double golden = pi * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * static_cast<double>(i) + 1.0) / static_cast<double>(n);
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * static_cast<double>(i);
    points.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
  }
  return points;
}

std::vector<Eigen::Vector3d> cap_grid(const Eigen::Vector3d& center, double radius, double step) {
  const Eigen::Matrix3d frame = frame_of(center);
  const int half = static_cast<int>(std::ceil(radius / step));
  std::vector<Eigen::Vector3d> points;
  for (int i = -half; i <= half; ++i)
    for (int k = -half; k <= half; ++k) {
      const double x = i * step, y = k * step;
      if (std::hypot(x, y) > radius + 0.5 * step) continue;
      points.push_back((frame.col(2) + x * frame.col(0) + y * frame.col(1)).normalized());
    }
  return points;
}

// ---------------------------------------------------------------------------------------------
// 3. Least squares of a LocalAttitude to matched transits (Levenberg-Marquardt, numerical
// Jacobian, residuals in seconds weighted by the pulse's sigma, Huber-like down-weighting).

enum Parameter { center_x, center_y, tilt_x, tilt_y, coning_rate, phase, rate, rate_derivative };
constexpr int parameter_count = 8;
using Mask = std::array<bool, parameter_count>;
constexpr Mask fit_spin_axis{true, true, false, false, false, true, true, false};
constexpr Mask fit_all{true, true, true, true, true, true, true, true};

struct Match {
  std::size_t pulse;       // index into the pulse vector
  std::size_t star;        // index into the catalogue
  double blend_share = 0;  // flux of the overlapping transits over the star's own
};

LocalAttitude with_step(const LocalAttitude& a,
                        const Eigen::Matrix3d& frame,
                        const Eigen::Matrix<double, parameter_count, 1>& step) {
  LocalAttitude b = a;
  move_center(b, frame.col(2) + step[center_x] * frame.col(0) + step[center_y] * frame.col(1));
  b.tilt_x += step[tilt_x];
  b.tilt_y += step[tilt_y];
  b.coning_rate += step[coning_rate];
  b.phase += step[phase];
  b.rate += step[rate];
  b.rate_derivative += step[rate_derivative];
  return b;
}

struct FitResult {
  LocalAttitude attitude;
  double rms_s = nan;  // weighted RMS of the residuals (in seconds)
  std::size_t used = 0;
};

FitResult fit_attitude(LocalAttitude start,
                       const std::vector<Match>& matches,
                       const std::vector<Pulse>& pulses,
                       const std::vector<Star>& catalogue,
                       const Mask& mask,
                       int iterations,
                       std::size_t most = 2000) {
  FitResult result{start, nan, 0};
  if (matches.size() < 4) return result;
  // Spread over the matches, at most `most` residuals (a window holds thousands).
  std::vector<Match> use;
  const std::size_t stride = (matches.size() + most - 1) / most;
  for (std::size_t i = 0; i < matches.size(); i += stride) use.push_back(matches[i]);
  const std::size_t n = use.size();
  std::vector<double> weight(n);
  for (std::size_t i = 0; i < n; ++i)
    weight[i] = 1.0 / std::hypot(std::max(pulses[use[i].pulse].sigma_t_s, 1e-7), 2e-6);
  std::vector<double> robust(n, 1.0);

  const auto residuals = [&](const LocalAttitude& a, Eigen::VectorXd& r) {
    const Evaluator e(a);
    r.resize(static_cast<Eigen::Index>(n));
    for (std::size_t i = 0; i < n; ++i) {
      const StarInFrame s = in_frame(e.frame, catalogue[use[i].star].direction);
      r[static_cast<Eigen::Index>(i)] = e.time_residual(s, pulses[use[i].pulse].t_s) * weight[i];
    }
  };
  constexpr std::array<double, parameter_count> delta{1e-7, 1e-7, 1e-7, 1e-7,
                                                      1e-7, 1e-7, 1e-8, 1e-9};
  // Weak priors keep unobservable parameters (the tilt and the coning rate of a payload that
  // hardly cones, the rate drift over one spin) where they are.
  constexpr std::array<double, parameter_count> prior_sigma{1.0, 1.0,  0.2,  0.2,
                                                            2.0, 10.0, 10.0, 1.0};
  LocalAttitude current = start;
  Eigen::VectorXd r, r_trial, r_step;
  double lambda = 1e-3;
  for (int iteration = 0; iteration < iterations; ++iteration) {
    residuals(current, r);
    for (std::size_t i = 0; i < n; ++i) {
      const double a = std::abs(r[static_cast<Eigen::Index>(i)]);
      robust[i] = a > 3.0 ? std::sqrt(3.0 / a) : 1.0;
    }
    const Eigen::Matrix3d frame = frame_of(current.center);
    Eigen::MatrixXd jacobian(static_cast<Eigen::Index>(n), parameter_count);
    jacobian.setZero();
    for (int k = 0; k < parameter_count; ++k) {
      if (!mask[static_cast<std::size_t>(k)]) continue;
      Eigen::Matrix<double, parameter_count, 1> step;
      step.setZero();
      step[k] = delta[static_cast<std::size_t>(k)];
      residuals(with_step(current, frame, step), r_step);
      for (std::size_t i = 0; i < n; ++i) {
        const auto row = static_cast<Eigen::Index>(i);
        // The wrapped phase may jump by a spin between the two evaluations; such a pair says
        // nothing about the derivative.
        double d = (r_step[row] - r[row]) / step[k];
        if (!std::isfinite(d)) d = 0;
        jacobian(row, k) = d;
      }
    }
    Eigen::VectorXd w(static_cast<Eigen::Index>(n));
    for (std::size_t i = 0; i < n; ++i) w[static_cast<Eigen::Index>(i)] = robust[i];
    const Eigen::MatrixXd weighted = w.asDiagonal() * jacobian;
    Eigen::Matrix<double, parameter_count, parameter_count> normal =
        weighted.transpose() * weighted;
    Eigen::Matrix<double, parameter_count, 1> gradient =
        weighted.transpose() * (w.asDiagonal() * r);
    for (int k = 0; k < parameter_count; ++k) {
      if (!mask[static_cast<std::size_t>(k)]) {
        normal.row(k).setZero();
        normal.col(k).setZero();
        normal(k, k) = 1;
        gradient[k] = 0;
      } else {
        normal(k, k) += 1.0 / std::pow(prior_sigma[static_cast<std::size_t>(k)], 2);
      }
    }
    const auto cost_of = [&](const Eigen::VectorXd& v) {
      double c = 0;
      for (std::size_t i = 0; i < n; ++i)
        c += std::pow(robust[i] * v[static_cast<Eigen::Index>(i)], 2);
      return c;
    };
    const double cost = cost_of(r);
    bool improved = false;
    for (int tries = 0; tries < 6; ++tries) {
      Eigen::Matrix<double, parameter_count, parameter_count> damped = normal;
      for (int k = 0; k < parameter_count; ++k) damped(k, k) *= 1 + lambda;
      const Eigen::Matrix<double, parameter_count, 1> step = -damped.ldlt().solve(gradient);
      const LocalAttitude trial = with_step(current, frame, step);
      residuals(trial, r_trial);
      if (cost_of(r_trial) <= cost) {
        current = trial;
        lambda = std::max(1e-6, lambda * 0.3);
        improved = true;
        break;
      }
      lambda *= 10;
    }
    if (!improved) break;
  }
  // The model's own error: what the residuals hold beyond the pulses' sigmas (residuals past
  // 5 sigma, the odd wrong match, left out).
  residuals(current, r);
  double excess = 0, counted = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double normalized = r[static_cast<Eigen::Index>(i)];
    if (std::abs(normalized) > 5) continue;
    const double sigma2 = 1.0 / (weight[i] * weight[i]);
    excess += (normalized * normalized - 1.0) * sigma2;
    counted += 1;
  }
  result.attitude = current;
  result.rms_s = counted > 0 ? std::sqrt(std::max(excess / counted, 0.0)) : nan;
  result.used = n;
  return result;
}

// ---------------------------------------------------------------------------------------------
// Assignment of pulses to predicted transits: within the timing tolerance, the star whose
// brightness fits best (a blend's pulse goes to its brighter star); one pulse per transit.

struct AssignOptions {
  double zero_point = nan;  // A0; NaN: no photometric test
  double timing_sigmas = 5;
  double model_sigma_s = 0;      // added in quadrature to each pulse's sigma
  double extra_tolerance_s = 0;  // added to the tolerance (a model still far off)
};

// The area a pulse may have for a star of expected area `own` with `blended` more from the
// transits that overlap it (a merged pulse holds them, a pulse list does not): within three
// sigmas of the pulse's area (its own sigma, or 30 % when not given, and 10 % of the star's
// for the zero point and the flat field).
bool area_fits(const Pulse& p, double own, double blended) {
  const double given = p.sigma_amplitude;
  const double sigma_pulse = std::isfinite(given) && given > 0 ? given : 0.3 * p.amplitude;
  const double sigma = std::hypot(sigma_pulse, 0.1 * own);
  return p.amplitude >= own - 3 * sigma && p.amplitude <= own + blended + 3 * sigma;
}

std::vector<Match> assign(const std::vector<Pulse>& pulses,
                          std::size_t first,
                          std::size_t last,
                          const std::vector<PredictedTransit>& predicted,
                          const std::vector<Star>& catalogue,
                          const AssignOptions& options,
                          double phase_shift_s = 0) {
  struct Candidate {
    double cost;
    std::size_t pulse, transit;
  };
  std::vector<char> taken(predicted.size(), 0);
  std::vector<char> assigned(last > first ? last - first : 0, 0);
  std::vector<Match> matches;
  // Two rounds: a pulse that lost its transit to a closer pulse tries the others.
  for (int round = 0; round < 2; ++round) {
    std::vector<Candidate> candidates;
    std::size_t lower = 0;
    for (std::size_t i = first; i < last; ++i) {
      if (assigned[i - first]) continue;
      const Pulse& p = pulses[i];
      const double sigma = std::hypot(p.sigma_t_s, options.model_sigma_s);
      const double tolerance = options.timing_sigmas * sigma + options.extra_tolerance_s;
      const double t = p.t_s + phase_shift_s;
      while (lower < predicted.size() && predicted[lower].t_s < t - tolerance) ++lower;
      const double A0 = options.zero_point;
      const auto compatible = [&](std::size_t k) {
        if (taken[k]) return false;
        if (!std::isfinite(A0)) return true;
        return area_fits(p, A0 * predicted[k].flux, A0 * predicted[k].blend_flux);
      };
      // The closest transit in time, then the brightest transit that overlaps it (a blend's
      // pulse is its brighter star's).
      std::size_t closest = predicted.size();
      double closest_cost = std::numeric_limits<double>::infinity();
      std::size_t k_end = lower;
      for (; k_end < predicted.size() && predicted[k_end].t_s <= t + tolerance; ++k_end) {
        if (!compatible(k_end)) continue;
        const double cost = std::pow((predicted[k_end].t_s - t) / sigma, 2);
        if (cost < closest_cost) {
          closest_cost = cost;
          closest = k_end;
        }
      }
      if (closest == predicted.size()) continue;
      std::size_t chosen = closest;
      for (std::size_t k = lower; k < k_end; ++k)
        if (k != closest && compatible(k) &&
            std::abs(predicted[k].t_s - predicted[closest].t_s) <
                0.5 * (predicted[k].width_s + predicted[closest].width_s) &&
            catalogue[predicted[k].star].V_mag < catalogue[predicted[chosen].star].V_mag)
          chosen = k;
      candidates.push_back({std::pow((predicted[chosen].t_s - t) / sigma, 2), i, chosen});
    }
    if (candidates.empty()) break;
    std::sort(candidates.begin(), candidates.end(),
              [](const Candidate& a, const Candidate& b) { return a.cost < b.cost; });
    for (const auto& c : candidates) {
      if (taken[c.transit]) continue;
      taken[c.transit] = 1;
      assigned[c.pulse - first] = 1;
      matches.push_back({c.pulse, predicted[c.transit].star,
                         predicted[c.transit].blend_flux / predicted[c.transit].flux});
    }
  }
  std::sort(matches.begin(), matches.end(),
            [](const Match& a, const Match& b) { return a.pulse < b.pulse; });
  return matches;
}

// Zero point from matched pulses: the median of amplitude / 10^(-0.4 V).
double fit_zero_point(const std::vector<Match>& matches,
                      const std::vector<Pulse>& pulses,
                      const std::vector<Star>& catalogue) {
  // Unblended matches, the brighter half of the stars: faint pulses near a detection threshold
  // are the ones that noise lifted over it.
  std::vector<const Match*> clean;
  for (const auto& m : matches)
    if (m.blend_share < 0.05) clean.push_back(&m);
  if (clean.size() < 10)
    for (const auto& m : matches) clean.push_back(&m);
  // Ranked by the catalogue's magnitude, not the pulse's area: a cut on the areas would pick
  // the pulses that noise made brighter.
  std::sort(clean.begin(), clean.end(), [&](const Match* a, const Match* b) {
    return catalogue[a->star].V_mag < catalogue[b->star].V_mag;
  });
  clean.resize(std::max<std::size_t>(std::min<std::size_t>(clean.size(), 10), clean.size() / 2));
  std::vector<double> offsets;
  for (const Match* m : clean)
    offsets.push_back(catalogue[m->star].V_mag + 2.5 * std::log10(pulses[m->pulse].amplitude));
  if (offsets.empty()) return nan;
  std::nth_element(offsets.begin(), offsets.begin() + offsets.size() / 2, offsets.end());
  return std::pow(10.0, offsets[offsets.size() / 2] / 2.5);
}

// The range of pulse indices with t in [t_begin, t_end).
std::pair<std::size_t, std::size_t> index_range(const std::vector<Pulse>& pulses,
                                                double t_begin,
                                                double t_end) {
  const auto lo = std::lower_bound(pulses.begin(), pulses.end(), t_begin,
                                   [](const Pulse& p, double t) { return p.t_s < t; });
  const auto hi = std::lower_bound(pulses.begin(), pulses.end(), t_end,
                                   [](const Pulse& p, double t) { return p.t_s < t; });
  return {static_cast<std::size_t>(lo - pulses.begin()),
          static_cast<std::size_t>(hi - pulses.begin())};
}

// log of the binomial upper tail P(X >= k), X ~ Bin(n, p), by the Chernoff bound (an upper
// bound, so a false-alarm probability from it is conservative).
double log_binomial_tail(double n, double k, double p) {
  if (n <= 0 || k <= n * p) return 0.0;
  p = std::clamp(p, 1e-12, 1 - 1e-12);
  const double q = std::min(k / n, 1.0);
  const double kl =
      (q > 0 ? q * std::log(q / p) : 0) + (q < 1 ? (1 - q) * std::log((1 - q) / (1 - p)) : 0);
  return -n * kl;
}

// How well a model explains the pulses of a span: matches, and the chance rate measured by
// shifting the pulses by fractions of a spin (the same tolerances, the same density of stars).
struct Verification {
  std::size_t pulses = 0, matched = 0;
  double chance_fraction = 1;
  double log_false_alarm = 0;  // natural log, before the trials factor
};

Verification verify(const std::vector<Pulse>& pulses,
                    std::size_t first,
                    std::size_t last,
                    const std::vector<PredictedTransit>& predicted,
                    const std::vector<Star>& catalogue,
                    const AssignOptions& options,
                    double spin_period,
                    int shifts = 8) {
  Verification v;
  v.pulses = last - first;
  v.matched = assign(pulses, first, last, predicted, catalogue, options).size();
  double chance = 0;
  for (int k = 1; k <= shifts; ++k) {
    const double shift = spin_period * (0.1 + 0.8 * k / (shifts + 1.0)) / 7.0;
    chance += static_cast<double>(
        assign(pulses, first, last, predicted, catalogue, options, shift).size());
  }
  // One chance match in (shifts x pulses) tries at the least, so the bound stays honest.
  const double tries =
      static_cast<double>(shifts) * static_cast<double>(std::max<std::size_t>(v.pulses, 1));
  v.chance_fraction = std::max(chance, 1.0) / tries;
  v.log_false_alarm = log_binomial_tail(static_cast<double>(v.pulses),
                                        static_cast<double>(v.matched), v.chance_fraction);
  return v;
}

// ---------------------------------------------------------------------------------------------
// 4. The circle the spin axis draws over a window: in the tangent plane of the mean axis,
// x(t) + i y(t) = c + A exp(i omega_c t), linear in (c, A) for each omega_c on a grid.

struct AxisSample {
  double t;
  Eigen::Vector3d axis;
};

LocalAttitude coning_from_axes(const std::vector<AxisSample>& samples,
                               const LocalAttitude& spin_model,
                               double t_ref) {
  LocalAttitude a = rereferenced(spin_model, t_ref);
  if (samples.size() < 6) return a;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& s : samples) mean += s.axis;
  mean.normalize();
  const Eigen::Matrix3d frame = frame_of(mean);
  std::vector<std::complex<double>> z;
  for (const auto& s : samples) {
    const Eigen::Vector3d k = frame.transpose() * s.axis;
    z.emplace_back(k.x() / k.z(), k.y() / k.z());
  }
  const double span = samples.back().t - samples.front().t;
  double best_cost = std::numeric_limits<double>::infinity();
  double best_omega = 0;
  std::complex<double> best_c, best_A;
  // |omega_c| up to 4 rev/s; steps of a tenth of a turn over the window.
  const double step = 0.1 * two_pi / std::max(span, 1.0);
  // Axes sampled once a spin alias coning rates beyond half the spin rate.
  const double nyquist = 0.9 * pi / std::max(samples[1].t - samples[0].t, 1e-3);
  for (double omega = -nyquist; omega <= nyquist; omega += step) {
    Eigen::Matrix2cd normal = Eigen::Matrix2cd::Zero();
    Eigen::Vector2cd rhs = Eigen::Vector2cd::Zero();
    std::vector<std::complex<double>> basis(samples.size());
    for (std::size_t i = 0; i < samples.size(); ++i) {
      basis[i] = std::polar(1.0, omega * (samples[i].t - t_ref));
      Eigen::Vector2cd row(1.0, basis[i]);
      normal += row.conjugate() * row.transpose();
      rhs += row.conjugate() * z[i];
    }
    if (std::abs(normal.determinant()) < 1e-9 * static_cast<double>(samples.size())) continue;
    const Eigen::Vector2cd x = normal.fullPivLu().solve(rhs);
    double cost = 0;
    for (std::size_t i = 0; i < samples.size(); ++i)
      cost += std::norm(z[i] - x[0] - x[1] * basis[i]);
    if (cost < best_cost) {
      best_cost = cost;
      best_omega = omega;
      best_c = x[0];
      best_A = x[1];
    }
  }
  // The spin axis in K of C is rho (-sin CRA, cos CRA): its angle is CRA + 90 deg.
  move_center(a, frame.col(2) + best_c.real() * frame.col(0) + best_c.imag() * frame.col(1));
  const double rho = std::abs(best_A);
  const double cra = std::arg(best_A) - 0.5 * pi;
  a.tilt_x = rho * std::cos(cra);
  a.tilt_y = rho * std::sin(cra);
  a.coning_rate = best_omega;
  return a;
}

// Phase (CRA + SRA at t_ref) that fits the matches best for an otherwise fixed model: the
// circular mean of the matches' phase residuals.
void fit_phase_only(LocalAttitude& a,
                    const std::vector<Match>& matches,
                    const std::vector<Pulse>& pulses,
                    const std::vector<Star>& catalogue) {
  const Evaluator e(a);
  std::complex<double> sum = 0;
  for (const auto& m : matches) {
    const Phase p = e.phase(in_frame(e.frame, catalogue[m.star].direction), pulses[m.pulse].t_s);
    sum += std::polar(1.0, p.value);
  }
  if (std::abs(sum) > 0) a.phase = wrap_two_pi(a.phase + std::arg(sum));
}

// ---------------------------------------------------------------------------------------------
// The lost-in-space solution of one window.

struct WindowSolution {
  bool credible = false;
  double log10_false_alarm = 0;
  LocalAttitude attitude;
  double zero_point = nan;
  double model_sigma_s = 0;
  std::string message;
};

class Identifier {
 public:
  Identifier(const std::vector<Pulse>& pulses,
             const std::vector<Star>& catalogue,
             const SlitGeometry& slit,
             const Settings& settings)
      : pulses_(pulses), catalogue_(catalogue), slit_(slit), settings_(settings) {
    for (const auto& s : catalogue_) faintest_ = std::max(faintest_, s.V_mag);
    for (const auto& s : catalogue_)
      if (bright_.size() < 3000) bright_.push_back(s);
  }

  // The pulses of one spin centred on t, brightest first, as phases of the spin.
  struct SpinPattern {
    double t_centre = 0, period = 0;
    std::size_t first = 0, last = 0;
    std::vector<PatternPulse> pulses;  // brightest first
    [[nodiscard]] std::vector<PatternPulse> brightest(std::size_t n) const {
      return {pulses.begin(), pulses.begin() + static_cast<long>(std::min(n, pulses.size()))};
    }
  };
  SpinPattern spin_pattern(double t_centre, double P) const {
    SpinPattern spin;
    spin.t_centre = t_centre;
    spin.period = P;
    std::tie(spin.first, spin.last) = index_range(pulses_, t_centre - 0.5 * P, t_centre + 0.5 * P);
    for (std::size_t i = spin.first; i < spin.last; ++i)
      spin.pulses.push_back({wrap_two_pi(two_pi * (pulses_[i].t_s - t_centre) / P),
                             -2.5 * std::log10(pulses_[i].amplitude), i});
    std::sort(
        spin.pulses.begin(), spin.pulses.end(),
        [](const PatternPulse& a, const PatternPulse& b) { return a.magnitude < b.magnitude; });
    return spin;
  }
  PatternSearch search_for(const SpinPattern& spin) const {
    PatternSearch search(bright_, slit_);
    double low = std::numeric_limits<double>::infinity(), high = -low;
    for (const auto& p : spin.pulses) {
      low = std::min(low, p.magnitude);
      high = std::max(high, p.magnitude);
    }
    search.set_magnitude_range(bright_.front().V_mag - high, faintest_ - low);
    return search;
  }

  // Fine search from a vote: levels of 9 x 9 axes a quarter of the previous step apart, down
  // to about 0.1 deg; then the least-squares refinement and its chance probability, with the
  // look-elsewhere factor of `trials` searches.
  WindowSolution solve_spin(const SpinPattern& spin,
                            PatternSearch& search,
                            Vote v,
                            double radius,
                            double offset_uncertainty,
                            double trials,
                            int only_sign) {
    const auto n_pattern = static_cast<std::size_t>(settings_.pattern_pulses);
    double level_step = radius;
    int level = 0;
    while (level_step > 0.12 * deg || level == 0) {
      const double fine_step = level_step / 4;
      const auto fine_pattern = spin.brightest(n_pattern * static_cast<std::size_t>(level + 2));
      const int fine_bins = static_cast<int>(std::round(two_pi / (2.5 * fine_step)));
      // The offsets move with the axis: its K frame turns (by tan DE times the move), and the
      // stars' azimuths shift by up to cot(polar) times it.
      VoteWindow window{.offset = 0,
                        .offset_half = offset_uncertainty + 3 * level_step + 0.3 * deg,
                        .magnitude = v.magnitude_offset,
                        .magnitude_half = 1.25};
      Vote best_fine = v;
      best_fine.score = -1;
      for (const auto& axis : cap_grid(v.axis, level_step, fine_step)) {
        window.offset = v.offset - frame_turn(v.axis, axis);
        const Vote f = search.vote(fine_pattern, axis, fine_pattern.size(), fine_step, fine_bins,
                                   only_sign != 0 ? only_sign : v.sign, &window);
        if (f.score > best_fine.score) best_fine = f;
      }
      v = best_fine;
      offset_uncertainty = 2 * two_pi / fine_bins;
      level_step = fine_step;
      ++level;
    }
    WindowSolution s = refine(v, spin.t_centre, spin.period, spin.brightest(4 * n_pattern),
                              level_step, spin.first, spin.last);
    s.log10_false_alarm = std::min(s.log10_false_alarm + std::log10(trials), 0.0);
    s.credible = s.log10_false_alarm < std::log10(settings_.false_alarm_limit);
    return s;
  }

  WindowSolution lost_in_space(double t_begin, double t_end) {
    WindowSolution solution;
    const auto period = estimate_spin_period(pulses_, t_begin, t_end, settings_);
    if (!period) {
      solution.message = "no spin period in the pulse train";
      return solution;
    }
    const double P = period->period_s;
    // The reference spin: in the middle of the window.
    const SpinPattern spin = spin_pattern(0.5 * (t_begin + t_end), P);
    if (spin.pulses.size() < 5) {
      solution.message = "too few pulses in the reference spin";
      return solution;
    }
    PatternSearch search = search_for(spin);

    // Coarse: every axis of the grid (or of the prior's cap).
    const double step = settings_.coarse_axis_step;
    const auto coarse_pattern = spin.brightest(static_cast<std::size_t>(settings_.pattern_pulses));
    const std::vector<Eigen::Vector3d> axes =
        settings_.prior_axis ? cap_grid(*settings_.prior_axis, settings_.prior_radius, step)
                             : sphere_grid(step);
    const int coarse_bins = static_cast<int>(std::round(two_pi / (1.6 * step)));
    std::vector<Vote> votes;
    votes.reserve(axes.size());
    for (const auto& axis : axes)
      votes.push_back(search.vote(coarse_pattern, axis, coarse_pattern.size(), step, coarse_bins));
    std::sort(votes.begin(), votes.end(),
              [](const Vote& a, const Vote& b) { return a.score > b.score; });
    std::vector<Vote> candidates;
    for (const auto& v : votes) {
      if (candidates.size() >= 8) break;
      bool distinct = true;
      for (const auto& c : candidates)
        if (physics::angle_between(c.axis, v.axis) < 3 * step) distinct = false;
      if (distinct) candidates.push_back(v);
    }
    // Trials for the look-elsewhere factor: axes x cells x signs.
    const double trials =
        static_cast<double>(axes.size()) * coarse_bins * search.magnitude_bins() * 2;

    WindowSolution best;
    best.log10_false_alarm = 0;
    for (const auto& candidate : candidates) {
      WindowSolution s = solve_spin(spin, search, candidate, step, 2 * two_pi / coarse_bins, trials,
                                    candidate.sign);
      if (s.log10_false_alarm < best.log10_false_alarm) best = s;
    }
    if (best.message.empty())
      best.message = best.credible ? "identified" : "no credible match of the catalogue";
    if (!best.credible) return best;
    extend_over_window(best, t_begin, t_end, P);
    return best;
  }

  // From a vote to a fitted spin: least squares on the vote's pairs, then on predicted
  // transits with tightening tolerances; verified on the reference spin.
  WindowSolution refine(const Vote& v,
                        double t_ref,
                        double P,
                        const std::vector<PatternPulse>& pattern,
                        double axis_step,
                        std::size_t first,
                        std::size_t last) {
    WindowSolution s;
    PatternSearch search(bright_, slit_);
    const double azimuth_tolerance = 2.0 * axis_step + 0.5 * deg;
    const auto pairs = search.pairs(pattern, v, pattern.size(), axis_step, azimuth_tolerance);
    if (pairs.size() < 5) {
      s.message = "too few pairs";
      return s;
    }
    // The vote's indices are into bright_, the first entries of the catalogue (same order).
    std::vector<Match> matches;
    for (const auto& [pulse, star] : pairs) matches.push_back({pulse, star});
    LocalAttitude a;
    a.t_ref = t_ref;
    a.center = v.axis;
    a.rate = v.sign * two_pi / P;
    a.phase = wrap_two_pi(0.5 * pi - v.offset);
    fit_phase_only(a, matches, pulses_, catalogue_);
    const FitResult fit = fit_attitude(a, matches, pulses_, catalogue_, fit_spin_axis, 10);
    return fit_spin(fit.attitude, std::pow(10.0, v.magnitude_offset / 2.5),
                    std::isfinite(fit.rms_s) ? std::max(fit.rms_s, 5e-5) : 1e-3, first, last, P, 4);
  }

  // Least squares of one spin's attitude (a fixed axis) to the transits it predicts, with
  // tolerances that tighten as the fit improves, and the chance probability of the result.
  WindowSolution fit_spin(const LocalAttitude& start,
                          double zero_point,
                          double model_sigma,
                          std::size_t first,
                          std::size_t last,
                          double P,
                          int passes) {
    WindowSolution s;
    FitResult fit{start, model_sigma, 0};
    const double t_begin = pulses_[first].t_s - 1e-3, t_end = pulses_[last - 1].t_s + 1e-3;
    std::vector<PredictedTransit> predicted;
    AssignOptions options;
    options.timing_sigmas = settings_.timing_sigmas;
    for (int pass = 0; pass < passes; ++pass) {
      predicted = predict_transits(fit.attitude, slit_, catalogue_, faintest_, t_begin, t_end);
      options.zero_point = zero_point;
      options.model_sigma_s = model_sigma;
      const auto matches = assign(pulses_, first, last, predicted, catalogue_, options);
      if (matches.size() < 5) break;
      zero_point = fit_zero_point(matches, pulses_, catalogue_);
      fit = fit_attitude(fit.attitude, matches, pulses_, catalogue_, fit_spin_axis, 6);
      model_sigma = std::isfinite(fit.rms_s) ? std::max(fit.rms_s, 5e-6) : model_sigma;
    }
    options.zero_point = zero_point;
    options.model_sigma_s = model_sigma;
    predicted = predict_transits(fit.attitude, slit_, catalogue_, faintest_, t_begin, t_end);
    const Verification check = verify(pulses_, first, last, predicted, catalogue_, options, P);
    s.attitude = fit.attitude;
    s.zero_point = zero_point;
    s.model_sigma_s = model_sigma;
    s.log10_false_alarm = check.log_false_alarm / std::log(10.0);
    s.credible = s.log10_false_alarm < std::log10(settings_.false_alarm_limit);
    return s;
  }

  // Spin by spin across the window: each spin's axis by the fine search around the axis
  // carried on from the last two spins (the coning moves it by up to rho omega_c P a spin), then
  // the sec. 3 attitude of the window from the circle the axes draw, fitted to every match.
  void extend_over_window(WindowSolution& s, double t_begin, double t_end, double P) {
    std::vector<AxisSample> axes;
    std::vector<Match> all;
    AssignOptions options;
    options.timing_sigmas = settings_.timing_sigmas;
    const LocalAttitude reference = s.attitude;
    const int sign = reference.rate > 0 ? 1 : -1;
    for (int direction : {1, -1}) {
      LocalAttitude current = reference, previous = reference;
      double zero_point = s.zero_point, model_sigma = s.model_sigma_s;
      bool have_previous = false;
      for (int k = (direction > 0 ? 0 : 1);; ++k) {
        const double centre = reference.t_ref + direction * k * P;
        if (centre - 0.5 * P < t_begin - 1e-9 || centre + 0.5 * P > t_end + 1e-9) break;
        WindowSolution spin_solution;
        if (k == 0) {
          spin_solution = s;
        } else {
          Eigen::Vector3d guess = current.center;
          double radius = 0.5 * deg;
          if (have_previous) {
            guess = (2 * current.center - previous.center).normalized();
            radius = std::max(radius, 2 * physics::angle_between(current.center, previous.center));
          } else {
            radius = std::max(radius, 2 * settings_.coarse_axis_step);
          }
          const SpinPattern spin = spin_pattern(centre, P);
          if (spin.pulses.size() < 5) continue;
          LocalAttitude predicted = rereferenced(current, centre);
          move_center(predicted, guess);
          // The attitude carried on usually predicts the spin well enough to fit it directly;
          // the pattern search around it is the fallback.
          spin_solution = fit_spin(predicted, zero_point, std::max(model_sigma, 3e-5), spin.first,
                                   spin.last, P, 2);
          spin_solution.log10_false_alarm = std::min(spin_solution.log10_false_alarm + 3.0, 0.0);
          spin_solution.credible =
              spin_solution.log10_false_alarm < std::log10(settings_.false_alarm_limit);
        }
        if (k != 0 && !spin_solution.credible) {
          const SpinPattern spin = spin_pattern(centre, P);
          PatternSearch search = search_for(spin);
          Eigen::Vector3d guess = current.center;
          double radius = 0.5 * deg;
          if (have_previous) {
            guess = (2 * current.center - previous.center).normalized();
            radius = std::max(radius, 2 * physics::angle_between(current.center, previous.center));
          } else {
            radius = std::max(radius, 2 * settings_.coarse_axis_step);
          }
          // The offsets the current attitude predicts for this spin (phase = 90 deg - offset).
          LocalAttitude predicted = rereferenced(current, centre);
          move_center(predicted, guess);
          Vote v;
          v.axis = guess;
          v.sign = sign;
          v.offset = wrap_two_pi(0.5 * pi - predicted.phase);
          v.magnitude_offset = 2.5 * std::log10(zero_point);
          spin_solution = solve_spin(spin, search, v, radius, 1.0 * deg, 1e3, sign);
          if (!spin_solution.credible) continue;
        }
        // The spin's matches with its own fit, for the window fit.
        const auto [first, last] = index_range(pulses_, centre - 0.5 * P, centre + 0.5 * P);
        options.zero_point =
            std::isfinite(spin_solution.zero_point) ? spin_solution.zero_point : zero_point;
        options.model_sigma_s = spin_solution.model_sigma_s;
        const auto predicted =
            predict_transits(spin_solution.attitude, slit_, catalogue_, faintest_,
                             centre - 0.5 * P - 1e-3, centre + 0.5 * P + 1e-3);
        const auto matches = assign(pulses_, first, last, predicted, catalogue_, options);
        previous = current;
        have_previous = k > 0 || direction < 0;
        current = spin_solution.attitude;
        zero_point = options.zero_point;
        model_sigma = spin_solution.model_sigma_s;
        axes.push_back({centre, current.center});
        all.insert(all.end(), matches.begin(), matches.end());
      }
    }
    std::sort(axes.begin(), axes.end(),
              [](const AxisSample& a, const AxisSample& b) { return a.t < b.t; });
    std::sort(all.begin(), all.end(),
              [](const Match& a, const Match& b) { return a.pulse < b.pulse; });
    all.erase(std::unique(all.begin(), all.end(),
                          [](const Match& a, const Match& b) { return a.pulse == b.pulse; }),
              all.end());
    LocalAttitude a = coning_from_axes(axes, reference, reference.t_ref);
    fit_phase_only(a, all, pulses_, catalogue_);
    FitResult fit = fit_attitude(a, all, pulses_, catalogue_, fit_all, 15);
    s.attitude = fit.attitude;
    s.model_sigma_s = std::isfinite(fit.rms_s) ? std::max(fit.rms_s, 2e-6) : s.model_sigma_s;
    s.zero_point = fit_zero_point(all, pulses_, catalogue_);
  }

  // One track window: predict, assign, fit; twice, the first time with a wider tolerance.
  struct TrackStep {
    LocalAttitude attitude;
    double model_sigma_s;
    double zero_point;
    std::size_t pulses = 0, matched = 0;
    bool credible = false;
  };
  TrackStep track_window(const LocalAttitude& start,
                         double model_sigma,
                         double zero_point,
                         double t_begin,
                         double t_end) {
    TrackStep step{rereferenced(start, 0.5 * (t_begin + t_end)), model_sigma, zero_point};
    const auto [first, last] = index_range(pulses_, t_begin, t_end);
    step.pulses = last - first;
    if (step.pulses < 5) return step;
    AssignOptions options;
    options.timing_sigmas = settings_.timing_sigmas;
    // The fit needs only the stars a pulse can be on its own: to half a magnitude fainter than
    // the faintest pulses (the 2nd percentile of the areas). The final assignment, the blends
    // and the chance probabilities take the whole catalogue.
    const double fit_faintest = std::min(faintest_, faintest_pulse(step.zero_point, first, last));
    std::vector<PredictedTransit> predicted;
    for (int pass = 0; pass < 2; ++pass) {
      options.zero_point = step.zero_point;
      options.model_sigma_s = pass == 0 ? std::max(step.model_sigma_s, 2e-5) : step.model_sigma_s;
      predicted = predict_transits(step.attitude, slit_, catalogue_, fit_faintest, t_begin - 1e-3,
                                   t_end + 1e-3);
      const auto matches = assign(pulses_, first, last, predicted, catalogue_, options);
      step.matched = matches.size();
      if (matches.size() < 10) return step;
      // 800 transits fix the window's attitude far better than the assignment needs.
      const FitResult fit =
          fit_attitude(step.attitude, matches, pulses_, catalogue_, fit_all, 3, 800);
      step.attitude = fit.attitude;
      if (std::isfinite(fit.rms_s)) step.model_sigma_s = std::max(fit.rms_s, 2e-6);
      step.zero_point = fit_zero_point(matches, pulses_, catalogue_);
    }
    // Still the stars, not chance? The same test as the lost-in-space match, with two shifts.
    options.zero_point = step.zero_point;
    const double spin_period = two_pi / std::max(std::abs(step.attitude.rate), 1e-6);
    const Verification check =
        verify(pulses_, first, last, predicted, catalogue_, options, spin_period, 2);
    step.credible =
        check.log_false_alarm / std::log(10.0) < std::log10(settings_.false_alarm_limit);
    return step;
  }

  // V of the faintest pulses of [first, last) (the 2nd percentile of the areas), plus 0.5 mag.
  [[nodiscard]] double faintest_pulse(double zero_point,
                                      std::size_t first,
                                      std::size_t last) const {
    if (!(zero_point > 0) || last <= first) return faintest_;
    std::vector<double> areas;
    for (std::size_t i = first; i < last; ++i) areas.push_back(pulses_[i].amplitude);
    const auto k = areas.size() / 50;
    std::nth_element(areas.begin(), areas.begin() + static_cast<long>(k), areas.end());
    return -2.5 * std::log10(areas[k] / zero_point) + 0.5;
  }

  const std::vector<Pulse>& pulses_;
  const std::vector<Star>& catalogue_;
  SlitGeometry slit_;
  Settings settings_;
  double faintest_ = -100;
  std::vector<Star> bright_;
};

// Runs two independent pieces of work on two threads (the caller's and one more); an
// exception in either is rethrown here after both have finished.
template <class First, class Second>
void in_parallel(First first, Second second) {
  std::exception_ptr second_error;
  std::thread other([&] {
    try {
      second();
    } catch (...) {
      second_error = std::current_exception();
    }
  });
  std::exception_ptr first_error;
  try {
    first();
  } catch (...) {
    first_error = std::current_exception();
  }
  other.join();
  if (first_error) std::rethrow_exception(first_error);
  if (second_error) std::rethrow_exception(second_error);
}

}  // namespace

Result identify(const std::vector<Pulse>& pulses,
                const std::vector<Star>& catalogue,
                const SlitGeometry& slit,
                const Settings& settings) {
  Result result;
  result.pulses.assign(pulses.size(), PulseResult{});
  if (pulses.empty() || catalogue.empty()) {
    result.message = pulses.empty() ? "no pulses" : "empty catalogue";
    return result;
  }
  Identifier identifier(pulses, catalogue, slit, settings);
  const double t_first = pulses.front().t_s, t_last = pulses.back().t_s;

  // Lost in space: the first window that gives a credible match.
  WindowSolution solution;
  double best_log10 = 0;
  std::string last_message;
  double window_begin = t_first;
  for (int attempt = 0; attempt < settings.max_attempts && window_begin < t_last; ++attempt) {
    const double window_end = std::min(window_begin + settings.window_s, t_last + 1e-9);
    WindowSolution s = identifier.lost_in_space(window_begin, window_end);
    best_log10 = std::min(best_log10, s.log10_false_alarm);
    last_message = s.message;
    if (s.credible) {
      solution = s;
      break;
    }
    window_begin += settings.window_s;
  }
  if (!solution.credible) {
    result.false_alarm_probability = std::pow(10.0, best_log10);
    result.message = last_message;
    return result;
  }
  result.identified = true;
  result.false_alarm_probability = std::pow(10.0, solution.log10_false_alarm);
  result.spin_period_s = two_pi / std::abs(solution.attitude.rate);

  // The track: segments of half a track window, each fitted over the whole window around it,
  // outward from the lost-in-space window, each started from its neighbour's attitude.
  const double segment = 0.5 * settings.track_window_s;
  const double span_begin = t_first, span_end = t_last + 1e-9;
  const auto segments = static_cast<long>(std::ceil((span_end - span_begin) / segment));
  const long start = std::clamp(static_cast<long>((solution.attitude.t_ref - span_begin) / segment),
                                0L, segments - 1);
  std::vector<Identifier::TrackStep> steps(static_cast<std::size_t>(segments));
  std::vector<char> done(static_cast<std::size_t>(segments), 0);
  // Outward in both directions at once (two threads): the two walks write disjoint segments.
  const auto walk = [&](int direction) {
    LocalAttitude attitude = solution.attitude;
    double model_sigma = solution.model_sigma_s;
    double zero_point = solution.zero_point;
    for (long k = (direction > 0 ? start : start - 1); k >= 0 && k < segments; k += direction) {
      const double centre = span_begin + (static_cast<double>(k) + 0.5) * segment;
      auto step = identifier.track_window(attitude, model_sigma, zero_point,
                                          centre - 0.5 * settings.track_window_s,
                                          centre + 0.5 * settings.track_window_s);
      if (step.pulses > 0 && !step.credible) {
        // Lost the track (a gap, a jump): find the stars again here.
        WindowSolution again = identifier.lost_in_space(centre - 0.5 * settings.window_s,
                                                        centre + 0.5 * settings.window_s);
        if (again.credible) {
          step = identifier.track_window(again.attitude, again.model_sigma_s, again.zero_point,
                                         centre - 0.5 * settings.track_window_s,
                                         centre + 0.5 * settings.track_window_s);
        }
      }
      steps[static_cast<std::size_t>(k)] = step;
      done[static_cast<std::size_t>(k)] = step.credible;
      if (done[static_cast<std::size_t>(k)]) {
        attitude = step.attitude;
        model_sigma = step.model_sigma_s;
        zero_point = step.zero_point;
      }
    }
  };
  in_parallel([&] { walk(1); }, [&] { walk(-1); });

  // Final assignment of each segment's own pulses by its window's attitude; blends and each
  // pulse's chance probability against every catalogue transit to the catalogue's limit.
  const double faintest = catalogue.back().V_mag;
  std::vector<char> assigned(static_cast<std::size_t>(segments), 0);
  // Each segment writes only its own pulses' rows, so halves of the flight run in parallel.
  const auto assign_segments = [&](long k_begin, long k_end) {
    for (long k = k_begin; k < k_end; ++k) {
      if (!done[static_cast<std::size_t>(k)]) continue;
      const auto& step = steps[static_cast<std::size_t>(k)];
      const double t0 = span_begin + static_cast<double>(k) * segment;
      const double t1 = t0 + segment;
      const auto [first, last] = index_range(pulses, t0, t1);
      if (first == last) continue;
      const auto predicted =
          predict_transits(step.attitude, slit, catalogue, faintest, t0 - 0.01, t1 + 0.01);
      AssignOptions options;
      options.zero_point = step.zero_point;
      options.timing_sigmas = settings.timing_sigmas;
      options.model_sigma_s = step.model_sigma_s;
      const auto matches = assign(pulses, first, last, predicted, catalogue, options);
      assigned[static_cast<std::size_t>(k)] = 1;
      // Compatible-transit density for the chance probability: transits per second of stars
      // within the magnitude window of each pulse, from the predicted list.
      const double duration = (t1 - t0) + 0.02;
      std::vector<double> areas;
      areas.reserve(predicted.size());
      for (const auto& q : predicted) areas.push_back(step.zero_point * q.flux);
      std::sort(areas.begin(), areas.end());
      for (const auto& m : matches) {
        const Pulse& p = pulses[m.pulse];
        PulseResult& out = result.pulses[m.pulse];
        out.star = static_cast<std::int64_t>(m.star);
        out.blend = m.blend_share >= settings.blend_flux_ratio;
        // Chance: catalogue transits of a fitting area within the pulse's tolerance.
        const double given = p.sigma_amplitude;
        const double sigma_area = std::hypot(
            std::isfinite(given) && given > 0 ? given : 0.3 * p.amplitude, 0.1 * p.amplitude);
        const auto compatible = static_cast<std::size_t>(
            std::upper_bound(areas.begin(), areas.end(), p.amplitude + 3 * sigma_area) -
            std::lower_bound(areas.begin(), areas.end(), p.amplitude - 3 * sigma_area));
        const double tolerance =
            2 * settings.timing_sigmas * std::hypot(p.sigma_t_s, options.model_sigma_s);
        const double expected_chance = static_cast<double>(compatible) / duration * tolerance;
        const double chance = 1 - std::exp(-expected_chance);
        out.false_alarm_probability = 1 - (1 - chance) * (1 - result.false_alarm_probability);
      }
    }
  };
  in_parallel([&] { assign_segments(0, segments / 2); },
              [&] { assign_segments(segments / 2, segments); });
  std::vector<double> zero_points;
  for (long k = 0; k < segments; ++k) {
    if (!assigned[static_cast<std::size_t>(k)]) continue;
    result.attitudes.push_back(steps[static_cast<std::size_t>(k)].attitude);
    zero_points.push_back(steps[static_cast<std::size_t>(k)].zero_point);
  }
  if (!zero_points.empty()) {
    std::nth_element(zero_points.begin(), zero_points.begin() + zero_points.size() / 2,
                     zero_points.end());
    result.zero_point = zero_points[zero_points.size() / 2];
  }
  result.message = "identified";
  return result;
}

}  // namespace larmor::starsensor::identification
