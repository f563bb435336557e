// Exact model of one spin of a coning payload in a steady field, shared by
// magnetometer.approximation_error and magnetometer.bias_sensitivity (physics.md sec. 4.1, 4.2,
// 4.5): the payload, the fixed RLCD reference level, one spin counted with unfloored
// (real-valued) RLCD counts at a given coning phase, and the choice of inversion branch.
//
// Coning phase: omega_c (t - t_0), with t_0 a maximum of theta (theta = theta_c + rho), as in
// physics.md sec. 4.3: phase 0 = theta maximum, pi = theta minimum. Inside: rad, rad/s, s.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <numbers>

#include "larmor/physics/attitude.hpp"
#include "larmor/physics/inversion.hpp"
#include "larmor/physics/magnetometer.hpp"

namespace larmor::magnetometer::coned {

struct ConedPayload {
  double Bg_nT = 0;
  double theta_c = 0;  // angle(field tail, C), rad
  double rho = 0;      // coning half-angle, rad
  double omega_c = 0;  // coning rate, rad/s (> 0)
  double omega_s = 0;  // Euler spin rate, rad/s (> 0)
  physics::ScalarMagnetometer magnetometer;
  double f_R_Hz = 1e6;
  double level_Hz = 0;  // f_ref

  // The field's tail in K at phi_c = 0. With CRA(t) = 90 deg + omega_c t,
  // cos theta = cos theta_c cos rho - sin theta_c sin rho cos(omega_c t): theta is at its
  // maximum at t = 0, so the coning phase of time t is omega_c t.
  [[nodiscard]] Eigen::Vector3d tail_K() const {
    return {std::sin(theta_c), 0.0, std::cos(theta_c)};
  }
  [[nodiscard]] double coning_rotation(double t) const {
    return std::numbers::pi / 2 + omega_c * t;
  }
  [[nodiscard]] double theta_at(double t) const {
    return physics::angle_between(tail_K(),
                                  physics::spin_axis_in_coning_frame(rho, coning_rotation(t)));
  }
  // The magnetometer's apparent spin period (physics.md sec. 4.1).
  [[nodiscard]] double apparent_period_s() const {
    return 2 * std::numbers::pi / (omega_s + omega_c * std::cos(rho));
  }
};

// f_ref = lo + fraction (hi - lo), lo the largest per-spin minimum and hi the smallest per-spin
// maximum of f over the coning cycle, from the no-coning closed form at theta in
// [theta_c - rho, theta_c + rho] (the per-spin extremes of the exact model differ from it by
// far less than hi - lo). DataError when no fixed level is crossed by every spin.
double reference_level_Hz(const ConedPayload& p, double fraction);

struct ConedSpin {
  physics::SpinCounts counts;  // unfloored
  double t1_s = 0, t2_s = 0, t3_s = 0;
  double t_peak_s = 0;  // true time of the maximum of f
  double t_max_s = 0;   // the middle of the high half, t1 + R1 / (2 f_R), as a reduction measures
};

// One spin placed so that f peaks (to first order) at the given coning phase (rad): the spin
// rotation angle at that time is set so that the field head's body azimuth meets the bias
// azimuth (physics.md sec. 4.5), then the exact f(t) is counted around it. DataError when no
// complete spin contains that time.
ConedSpin coned_spin(const ConedPayload& p, double coning_phase);

// The branch nearest the expected theta (the plus branch for the 1978 geometry).
physics::FieldBranch nearest_branch(const physics::SpinInversion& inversion, double theta);

}  // namespace larmor::magnetometer::coned
