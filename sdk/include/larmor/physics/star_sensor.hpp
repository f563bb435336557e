// The slit star sensor's forward model (physics.md sec. 5, 5.1): slit geometry in the body
// frame, the transit of a star across the slit under a coning attitude, and the pulse it
// gives. The simulator and the reduction share it, so a fit inverts exactly what was simulated.
//
// Units: radians, seconds of flight time (payload), detector units for pulse heights and
// detector units x seconds for pulse areas.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "larmor/physics/attitude.hpp"

namespace larmor::physics {

// The slit: a plane through the optical axis o^B = (0, sin eta, cos eta). Untilted, it is the
// y_B-z_B plane (normal x_B); `tilt` rotates it about o^B (right-handed). The field of view
// spans +-fov/2 along the slit from o^B; the slit is `width` wide across it.
struct SlitSensor {
  double optical_axis_angle = 0;  // eta, from z_B, rad
  double field_of_view = 0;       // along the slit, rad
  double width = 0;               // across the slit, rad
  double tilt = 0;                // rotation of the slit about o^B, rad

  [[nodiscard]] Eigen::Vector3d optical_axis() const;  // o^B
  [[nodiscard]] Eigen::Vector3d normal() const;        // n^B: x_B rotated by tilt about o^B
  // In the slit plane, perpendicular to o^B, towards z_B (decreasing polar angle).
  [[nodiscard]] Eigen::Vector3d along() const;
  // Cross-slit angle asin(n . s^B) of a unit body vector: zero at a transit.
  [[nodiscard]] double cross_slit_angle(const Eigen::Vector3d& star_body) const;
  // Angle along the slit from o^B, atan2(a . s^B, o . s^B), positive towards z_B.
  [[nodiscard]] double along_slit_angle(const Eigen::Vector3d& star_body) const;
  // A star on the slit plane is seen when it is on the optical axis's side (o . s^B > 0) and
  // within +-fov/2 along the slit.
  [[nodiscard]] bool sees(const Eigen::Vector3d& star_body) const;
};

// The 1978-like sensor of physics.md sec. 5.1: eta 45 deg, fov 30 deg, slit 0.1 deg, no tilt.
SlitSensor slit_sensor_1978();

// One crossing of the slit plane by a star, inside the field of view.
struct SlitTransit {
  double t_s = 0;         // payload time of n . s^B = 0
  double polar = 0;       // angle of s^B from z_B, rad
  double along = 0;       // along-slit angle from o^B, rad
  double cross_rate = 0;  // |d(cross-slit angle)/dt|, rad/s
  double width_s = 0;     // pulse duration: slit width / cross_rate
};

// Every transit of the star with unit inertial direction `star_inertial` in [t_begin, t_end],
// in time order, under `attitude`. Each crossing is found from the spin phase and refined by
// Newton's method to 1e-10 s. A star that the field of view cannot reach in the window (its
// angle from C outside eta +- (fov/2 + rho + margin)) costs one check.
std::vector<SlitTransit> slit_transits(const ConingAttitude& attitude,
                                       const SlitSensor& sensor,
                                       const Eigen::Vector3d& star_inertial,
                                       double t_begin,
                                       double t_end);

// The star's cross-slit angle at t under `attitude` (rad), and its time derivative (rad/s).
struct CrossSlit {
  double angle = 0;
  double rate = 0;
};
CrossSlit cross_slit(const ConingAttitude& attitude,
                     const SlitSensor& sensor,
                     const Eigen::Vector3d& star_inertial,
                     double t);

// Pulse area of a star of V magnitude `V_mag` for the photometric zero point A0 (detector*s):
// A0 10^(-0.4 V).
double pulse_area(double zero_point, double V_mag);

// Adds a boxcar pulse (area `area`, centred on t_center_s, duration width_s) to samples that
// average the signal over [t0_s + i/fs, t0_s + (i+1)/fs): each sample gains the exact mean of
// the boxcar (height area / width_s) over its interval. Parts outside the span are dropped.
void add_boxcar_pulse(std::span<float> samples,
                      double t0_s,
                      double sample_rate_Hz,
                      double t_center_s,
                      double width_s,
                      double area);

}  // namespace larmor::physics
