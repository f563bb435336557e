#include "larmor/physics/star_sensor.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace larmor::physics {

namespace {

constexpr double pi = std::numbers::pi;
constexpr double deg = pi / 180.0;

double wrap_pi(double a) {
  return std::remainder(a, 2.0 * pi);
}

// The star in the precessing frame P (physics.md sec. 4.5): its body components are this
// rotated by -SRA about z, so a transit of the untilted slit is az(q) - SRA = pi/2.
Eigen::Vector3d in_precessing_frame(const ConingAttitude& attitude,
                                    const Eigen::Vector3d& star_inertial,
                                    double t,
                                    double* spin_rotation) {
  const auto angles = attitude.angles(t);
  *spin_rotation = angles.spin_rotation;
  return (attitude.coning_to_inertial(t) * precessing_to_coning(angles)).transpose() *
         star_inertial;
}

Eigen::Vector3d in_body_frame(const ConingAttitude& attitude,
                              const Eigen::Vector3d& star_inertial,
                              double t) {
  return attitude.body_to_inertial(t).transpose() * star_inertial;
}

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
  // The angle changes by about 15 rad/s; a central difference over 1 us is good to ~1e-10 rad/s.
  constexpr double dt = 1e-6;
  const auto angle_at = [&](double time) {
    return sensor.cross_slit_angle(in_body_frame(attitude, star_inertial, time));
  };
  return {angle_at(t), (angle_at(t + dt) - angle_at(t - dt)) / (2 * dt)};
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

  // Phase of the untilted crossing, az(q) - SRA - pi/2: zero at a transit, falling at about
  // the spin rate.
  const auto phase = [&](double t) {
    double spin_rotation = 0;
    const auto q = in_precessing_frame(attitude, star, t, &spin_rotation);
    return std::atan2(q.y(), q.x()) - spin_rotation - 0.5 * pi;
  };
  const auto normal_component = [&](double t) {
    return sensor.normal().dot(in_body_frame(attitude, star, t));
  };

  double t = t_begin;
  while (t < t_end) {
    const double rate = std::abs(attitude.spin_rate(t));
    if (!(rate > 0)) break;
    // Time to the next zero of the phase, then Newton on the wrapped phase.
    double crossing = t + std::fmod(std::fmod(phase(t), 2 * pi) + 2 * pi, 2 * pi) / rate;
    for (int iteration = 0; iteration < 8; ++iteration) {
      constexpr double dt = 1e-7;
      const double g = wrap_pi(phase(crossing));
      const double slope = (wrap_pi(phase(crossing + dt) - phase(crossing - dt))) / (2 * dt);
      if (!(std::abs(slope) > 0)) break;
      const double step = g / slope;
      crossing -= step;
      if (std::abs(step) < 1e-11) break;
    }
    if (sensor.tilt != 0.0) {
      // The tilted slit's plane: Newton on n . s^B from the untilted crossing.
      for (int iteration = 0; iteration < 8; ++iteration) {
        constexpr double dt = 1e-7;
        const double h = normal_component(crossing);
        const double slope =
            (normal_component(crossing + dt) - normal_component(crossing - dt)) / (2 * dt);
        if (!(std::abs(slope) > 0)) break;
        const double step = h / slope;
        crossing -= step;
        if (std::abs(step) < 1e-11) break;
      }
    }
    if (crossing >= t_end) break;
    if (crossing >= t_begin &&
        (found.empty() || crossing > found.back().t_s + 0.25 * 2 * pi / rate)) {
      const Eigen::Vector3d body = in_body_frame(attitude, star, crossing);
      if (sensor.sees(body)) {
        const auto cross = cross_slit(attitude, sensor, star, crossing);
        SlitTransit transit;
        transit.t_s = crossing;
        transit.polar = std::acos(std::clamp(body.z(), -1.0, 1.0));
        transit.along = sensor.along_slit_angle(body);
        transit.cross_rate = std::abs(cross.rate);
        transit.width_s = sensor.width / transit.cross_rate;
        found.push_back(transit);
      }
    }
    t = std::max(crossing, t) + 0.5 * 2 * pi / rate;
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
