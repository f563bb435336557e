#include "larmor/physics/star_sensor.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace larmor::physics {

namespace {

constexpr double pi = std::numbers::pi;
constexpr double deg = pi / 180.0;

// sin and cos of a slowly changing angle (the coning center's RA and DE, rho): from an anchor
// by the angle-addition formulas with Taylor series of the small difference (|d| <= 0.01 rad,
// so the series' error is below 1e-20), re-anchored when the angle has moved further. Saves
// the transit search three of its five sine-cosine pairs per evaluation.
class SlowSinCos {
 public:
  void operator()(double angle, double& sine, double& cosine) {
    double d = angle - anchor_;
    if (!(std::abs(d) <= 0.01)) {
      anchor_ = angle;
      anchor_sin_ = std::sin(angle);
      anchor_cos_ = std::cos(angle);
      d = 0;
    }
    const double d2 = d * d;
    const double sin_d = d * (1 - d2 / 6 * (1 - d2 / 20 * (1 - d2 / 42)));
    const double cos_d = 1 - d2 / 2 * (1 - d2 / 12 * (1 - d2 / 30));
    sine = anchor_sin_ * cos_d + anchor_cos_ * sin_d;
    cosine = anchor_cos_ * cos_d - anchor_sin_ * sin_d;
  }

 private:
  double anchor_ = std::numeric_limits<double>::quiet_NaN();
  double anchor_sin_ = 0, anchor_cos_ = 1;
};

// A star under the attitude at one time, with time derivatives, from closed-form rotations
// (physics.md sec. 3) instead of matrix products: the transit search evaluates this about once
// per transit, so it computes each sine and cosine once and differentiates analytically.
//   k = R_IK^T s (the star in K), u = Rz(pi - CRA) k, q = Rx(-rho) u (the star in the
//   precessing frame P), b = Rz(-SRA) q (the star in B).
// R_IK's columns are x_K = (-sin ra, cos ra, 0), y_K = (-sin de cos ra, -sin de sin ra,
// cos de), z_K = C: what coning_frame() gives for C at (ra, de), in closed form.
struct StarInBody {
  Eigen::Vector3d precessing;       // q
  Eigen::Vector3d precessing_rate;  // dq/dt
  Eigen::Vector3d body;             // s^B
  Eigen::Vector3d body_rate;        // ds^B/dt
  double spin_rotation = 0;         // SRA
  double spin_rate = 0;             // omega_s
};

class StarEvaluator {
 public:
  StarEvaluator(const ConingAttitude& attitude, const Eigen::Vector3d& star)
      : attitude_(attitude), s_(star) {}

  StarInBody operator()(double t) {
    const auto center = attitude_.coning_center_ra_de(t);
    const double ra_rate = attitude_.coning_center_ra_rate;
    const double de_rate = attitude_.coning_center_de_rate;
    double sa = 0, ca = 1, sd = 0, cd = 1;
    ra_(center.right_ascension, sa, ca);
    de_(center.declination, sd, cd);
    const Eigen::Vector3d x_k(-sa, ca, 0.0), y_k(-sd * ca, -sd * sa, cd), z_k(cd * ca, cd * sa, sd);
    const Eigen::Vector3d x_k_rate = ra_rate * Eigen::Vector3d(-ca, -sa, 0.0);
    const Eigen::Vector3d y_k_rate = ra_rate * Eigen::Vector3d(sd * sa, -sd * ca, 0.0) +
                                     de_rate * Eigen::Vector3d(-cd * ca, -cd * sa, -sd);
    const Eigen::Vector3d z_k_rate = ra_rate * Eigen::Vector3d(-cd * sa, cd * ca, 0.0) +
                                     de_rate * Eigen::Vector3d(-sd * ca, -sd * sa, cd);
    const Eigen::Vector3d k(x_k.dot(s_), y_k.dot(s_), z_k.dot(s_));
    const Eigen::Vector3d k_rate(x_k_rate.dot(s_), y_k_rate.dot(s_), z_k_rate.dot(s_));

    const auto angles = attitude_.angles(t);
    // Rz(pi - CRA): cos = -cos CRA, sin = sin CRA.
    const double cb = -std::cos(angles.coning_rotation), sb = std::sin(angles.coning_rotation);
    const Eigen::Vector3d u(cb * k.x() - sb * k.y(), sb * k.x() + cb * k.y(), k.z());
    const Eigen::Vector3d u_rate = Eigen::Vector3d(cb * k_rate.x() - sb * k_rate.y(),
                                                   sb * k_rate.x() + cb * k_rate.y(), k_rate.z()) -
                                   attitude_.coning_rate * Eigen::Vector3d(-u.y(), u.x(), 0.0);
    // Rx(-rho) = [[1, 0, 0], [0, c, s], [0, -s, c]].
    double sr = 0, cr = 1;
    rho_(angles.coning_angle, sr, cr);
    StarInBody out;
    auto& q = out.precessing;
    q = {u.x(), cr * u.y() + sr * u.z(), -sr * u.y() + cr * u.z()};
    out.precessing_rate = Eigen::Vector3d(u_rate.x(), cr * u_rate.y() + sr * u_rate.z(),
                                          -sr * u_rate.y() + cr * u_rate.z()) +
                          attitude_.coning_angle_rate * Eigen::Vector3d(0.0, q.z(), -q.y());
    // Rz(-SRA), and the spin's own turn of the body vector.
    out.spin_rotation = angles.spin_rotation;
    out.spin_rate = attitude_.spin_rate(t);
    const double cs = std::cos(angles.spin_rotation), ss = std::sin(angles.spin_rotation);
    const auto& qr = out.precessing_rate;
    out.body = {cs * q.x() + ss * q.y(), -ss * q.x() + cs * q.y(), q.z()};
    out.body_rate = Eigen::Vector3d(cs * qr.x() + ss * qr.y(), -ss * qr.x() + cs * qr.y(), qr.z()) +
                    out.spin_rate * Eigen::Vector3d(out.body.y(), -out.body.x(), 0.0);
    return out;
  }

 private:
  const ConingAttitude& attitude_;
  Eigen::Vector3d s_;
  SlowSinCos ra_, de_, rho_;
};

// a - 2 pi round(a / 2 pi): the wrap to [-pi, pi] without std::remainder's exact (slow)
// reduction; its rounding, ~1e-16 |a|, is that of the angle itself.
double fast_wrap_pi(double a) {
  constexpr double two_pi = 2 * pi;
  return a - two_pi * std::nearbyint(a * (1 / two_pi));
}

// The slit plane as a phase condition. With q = (r cos a, r sin a, q_z) in P, the body vector
// is (r cos(a - SRA), r sin(a - SRA), q_z), and n . s^B = 0 on the optical axis's side means
// a - SRA = phi_n + acos(-n_z q_z / (r n_xy)) with n_xy, phi_n the length and azimuth of n's
// x-y part (for the untilted slit n = x_B: a - SRA = pi/2). The phase
//   h(t) = a - SRA - phi_n - acos(-n_z q_z / (r n_xy))
// falls by about omega_s per second and is zero (mod 2 pi) at each transit.
struct SlitPhase {
  double normal_z = 0, normal_xy = 1, normal_azimuth = 0;
  explicit SlitPhase(const Eigen::Vector3d& n) {
    normal_z = n.z();
    normal_xy = std::hypot(n.x(), n.y());
    normal_azimuth = std::atan2(n.y(), n.x());
  }
  struct Value {
    double phase;  // wrapped to [-pi, pi]
    double rate;
  };
  [[nodiscard]] Value operator()(const StarInBody& star) const {
    const auto& q = star.precessing;
    const auto& dq = star.precessing_rate;
    const double r2 = q.x() * q.x() + q.y() * q.y();
    const double azimuth = std::atan2(q.y(), q.x());
    const double azimuth_rate = (q.x() * dq.y() - q.y() * dq.x()) / r2;
    double offset = 0.5 * pi, offset_rate = 0;
    if (normal_z != 0.0) {
      const double r = std::sqrt(r2);
      const double r_rate = (q.x() * dq.x() + q.y() * dq.y()) / r;
      const double c = std::clamp(-normal_z * q.z() / (r * normal_xy), -1.0, 1.0);
      const double c_rate = -normal_z / normal_xy * (dq.z() * r - q.z() * r_rate) / r2;
      offset = std::acos(c);
      offset_rate = std::abs(c) < 1 ? -c_rate / std::sqrt(1 - c * c) : 0.0;
    }
    return {fast_wrap_pi(azimuth - fast_wrap_pi(star.spin_rotation) - normal_azimuth - offset),
            azimuth_rate - star.spin_rate - offset_rate};
  }
};

// Polar angles (from z_B) that the slit covers, widened by `margin`.
std::pair<double, double> polar_range(const SlitSensor& sensor, double margin) {
  double low = pi, high = 0;
  const int steps = 16;
  for (int k = 0; k <= steps; ++k) {
    const double a = -0.5 * sensor.field_of_view + sensor.field_of_view * k / steps;
    const Eigen::Vector3d direction =
        std::cos(a) * sensor.optical_axis() + std::sin(a) * sensor.along();
    const double polar = std::acos(std::clamp(direction.z(), -1.0, 1.0));
    low = std::min(low, polar);
    high = std::max(high, polar);
  }
  return {std::max(0.0, low - margin), std::min(pi, high + margin)};
}

}  // namespace

Eigen::Vector3d SlitSensor::optical_axis() const {
  return {0.0, std::sin(optical_axis_angle), std::cos(optical_axis_angle)};
}

Eigen::Vector3d SlitSensor::normal() const {
  return Eigen::AngleAxisd(tilt, optical_axis()) * Eigen::Vector3d::UnitX();
}

Eigen::Vector3d SlitSensor::along() const {
  return normal().cross(optical_axis());
}

double SlitSensor::cross_slit_angle(const Eigen::Vector3d& star_body) const {
  return std::asin(std::clamp(normal().dot(star_body), -1.0, 1.0));
}

double SlitSensor::along_slit_angle(const Eigen::Vector3d& star_body) const {
  return std::atan2(along().dot(star_body), optical_axis().dot(star_body));
}

bool SlitSensor::sees(const Eigen::Vector3d& star_body) const {
  return optical_axis().dot(star_body) > 0.0 &&
         std::abs(along_slit_angle(star_body)) <= 0.5 * field_of_view;
}

SlitSensor slit_sensor_1978() {
  return {
      .optical_axis_angle = 45 * deg, .field_of_view = 30 * deg, .width = 0.1 * deg, .tilt = 0.0};
}

CrossSlit cross_slit(const ConingAttitude& attitude,
                     const SlitSensor& sensor,
                     const Eigen::Vector3d& star_inertial,
                     double t) {
  // d asin(n . s^B)/dt = n . ds^B/dt / sqrt(1 - (n . s^B)^2), with ds^B/dt in closed form.
  const auto star = StarEvaluator(attitude, star_inertial.normalized())(t);
  const Eigen::Vector3d n = sensor.normal();
  const double x = std::clamp(n.dot(star.body), -1.0, 1.0);
  return {std::asin(x), n.dot(star.body_rate) / std::sqrt(std::max(1e-300, 1 - x * x))};
}

std::vector<SlitTransit> slit_transits(const ConingAttitude& attitude,
                                       const SlitSensor& sensor,
                                       const Eigen::Vector3d& star_inertial,
                                       double t_begin,
                                       double t_end) {
  std::vector<SlitTransit> found;
  if (!(t_end > t_begin)) return found;
  const Eigen::Vector3d star = star_inertial.normalized();

  // The spin axis stays within rho of C, so the star's polar angle stays within rho of its
  // angle from C: skip a star the slit cannot reach anywhere in the window.
  const double rho_max = std::max(std::abs(attitude.angles(t_begin).coning_angle),
                                  std::abs(attitude.angles(t_end).coning_angle));
  const auto [polar_low, polar_high] = polar_range(sensor, rho_max + 0.5 * deg);
  const double from_c_begin = angle_between(star, attitude.coning_center(t_begin));
  const double from_c_end = angle_between(star, attitude.coning_center(t_end));
  const double drift =
      angle_between(attitude.coning_center(t_begin), attitude.coning_center(t_end));
  if (std::max(from_c_begin, from_c_end) + drift < polar_low ||
      std::min(from_c_begin, from_c_end) - drift > polar_high)
    return found;

  // The slit's axes, once.
  const Eigen::Vector3d normal = sensor.normal(), axis = sensor.optical_axis();
  const Eigen::Vector3d along = normal.cross(axis);
  const double half_fov = 0.5 * sensor.field_of_view;
  const SlitPhase slit_phase(normal);
  StarEvaluator evaluate(attitude, star);

  // Newton's method on the wrapped phase h(t). The derivative is exact, so a step d leaves an
  // error of about |h''/(2 h')| d^2; `curvature` estimates |h''/h'| (from the change of h'
  // between crossings, which the coning wobble drives; a floor covers the first ones), and
  // the last step is taken without another evaluation once that error is below 1e-12 s.
  struct Solution {
    double t = 0;
    StarInBody state;  // at t_evaluated
    double t_evaluated = 0;
    double rate = 0;  // h' at t_evaluated
    bool converged = false;
  };
  double curvature = 1.0;  // |h''/h'| in 1/s: until estimated, a bound 1e3 times the 1978 value
  const auto solve = [&](double guess, int max_iterations) {
    Solution s;
    s.t = guess;
    for (int iteration = 0; iteration < max_iterations; ++iteration) {
      s.state = evaluate(s.t);
      s.t_evaluated = s.t;
      const auto h = slit_phase(s.state);
      s.rate = h.rate;
      if (!(std::abs(h.rate) > 0)) return s;
      const double step = h.phase / h.rate;
      s.t -= step;
      if (0.5 * curvature * step * step < 1e-12 && std::abs(step) < 1e-3) {
        s.converged = true;
        return s;
      }
    }
    return s;
  };
  // Time from t to the next zero of the phase (it falls when the payload spins positively).
  const auto to_next_zero = [&](double t) {
    const auto h = slit_phase(evaluate(t));
    const double speed = std::abs(h.rate);
    if (!(speed > 0)) return std::numeric_limits<double>::infinity();
    const double phase = h.rate < 0 ? h.phase : -h.phase;
    return std::fmod(phase + 2 * pi, 2 * pi) / speed;
  };

  // Crossings one after another (in or out of the field of view): each guessed from the last
  // three by a quadratic extrapolation (to ~1e-5 s, so one evaluation usually suffices), or
  // from the last one and the spin period; a solution that does not land about one period
  // later falls back to a search from half a period after the last crossing.
  double previous[3] = {0, 0, 0};  // the last three crossings, newest first
  double previous_rate = 0;
  std::size_t crossings = 0;
  double guess = t_begin + to_next_zero(t_begin);
  while (std::isfinite(guess)) {
    auto solution = solve(guess, 8);
    const double period = 2 * pi / std::max(std::abs(solution.rate), 1e-300);
    const bool plausible =
        solution.converged && (crossings == 0 || (solution.t > previous[0] + 0.5 * period &&
                                                  solution.t < previous[0] + 1.5 * period));
    if (!plausible) {
      const double from = crossings == 0 ? t_begin : previous[0] + 0.5 * period;
      const double delay = to_next_zero(from);
      if (!std::isfinite(delay)) break;
      solution = solve(from + delay, 50);
      if (!solution.converged || (crossings > 0 && !(solution.t > previous[0]))) break;
    }
    const double crossing = solution.t;
    if (crossing > t_end) break;
    if (crossings > 0) {
      const double estimate = std::abs(solution.rate - previous_rate) /
                              ((crossing - previous[0]) * std::abs(solution.rate));
      curvature = std::max(3 * estimate, 1e-3);
    }
    if (crossing >= t_begin) {
      // The state at the crossing from the last evaluation (dt ~ 1e-5 s), to second order in
      // the spin: with b' = R q' + w J b (J b = (b_y, -b_x, 0), R = Rz(-SRA), w = omega_s),
      // b'' = 2 w J b' + w^2 (b_x, b_y, 0) + R q'' + w' J b, the last two negligible here
      // (coning: q'' ~ omega_c^2, under 1e-9 rad over dt).
      const double dt = crossing - solution.t_evaluated;
      const auto& state = solution.state;
      const double w = state.spin_rate;
      const Eigen::Vector3d turn =
          2 * w * Eigen::Vector3d(state.body_rate.y(), -state.body_rate.x(), 0.0) +
          w * w * Eigen::Vector3d(state.body.x(), state.body.y(), 0.0);
      const Eigen::Vector3d body =
          (state.body + dt * state.body_rate + 0.5 * dt * dt * turn).normalized();
      const double on_axis = axis.dot(body);
      const double along_angle = std::atan2(along.dot(body), on_axis);
      if (on_axis > 0 && std::abs(along_angle) <= half_fov) {
        SlitTransit transit;
        transit.t_s = crossing;
        transit.polar = std::acos(std::clamp(body.z(), -1.0, 1.0));
        transit.along = along_angle;
        transit.cross_rate = std::abs(normal.dot(state.body_rate + dt * turn));
        transit.width_s = sensor.width / transit.cross_rate;
        found.push_back(transit);
      }
    }
    previous[2] = previous[1];
    previous[1] = previous[0];
    previous[0] = crossing;
    previous_rate = solution.rate;
    ++crossings;
    guess = crossings >= 3 ? 3 * previous[0] - 3 * previous[1] + previous[2]
                           : crossing + 2 * pi / std::abs(solution.rate);
  }
  return found;
}

double pulse_area(double zero_point, double V_mag) {
  return zero_point * std::pow(10.0, -0.4 * V_mag);
}

void add_boxcar_pulse(std::span<float> samples,
                      double t0_s,
                      double sample_rate_Hz,
                      double t_center_s,
                      double width_s,
                      double area) {
  if (samples.empty() || !(width_s > 0) || !(sample_rate_Hz > 0)) return;
  const double begin = (t_center_s - 0.5 * width_s - t0_s) * sample_rate_Hz;  // in samples
  const double end = (t_center_s + 0.5 * width_s - t0_s) * sample_rate_Hz;
  const double height = area / width_s;
  const auto n = static_cast<double>(samples.size());
  const double first = std::max(0.0, std::floor(begin));
  const double last = std::min(n - 1, std::floor(end));
  for (double i = first; i <= last; i += 1.0) {
    const double covered = std::min(end, i + 1) - std::max(begin, i);  // in sample intervals
    if (covered > 0) samples[static_cast<std::size_t>(i)] += static_cast<float>(height * covered);
  }
}

}  // namespace larmor::physics
