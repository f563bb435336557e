// The geometry of magnetometer.spin_phase (physics.md sec. 3 and 4.5), header-only so that
// tests check the stage's own formulas against hand-derived cases.
//
// Frames: I inertial (J2000), K coning frame (z_K = C), P the precessing, non-spinning frame
// P = K Rz(CRA - 180 deg) Rx(rho), whose z axis is the spin axis z_B; the body frame is P
// turned by SRA about z_B. Angles in rad.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <numbers>

#include "larmor/geo/angles.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/cone.hpp"

namespace larmor::magnetometer::spin {

// R_IP: precessing-frame components to inertial components, for the coning frame R_IK and
// the coning rotation angle CRA and coning angle rho (rad).
inline Eigen::Matrix3d precessing_to_inertial(const Eigen::Matrix3d& coning_to_inertial,
                                              double coning_rotation,
                                              double coning_angle) {
  return coning_to_inertial * physics::precessing_to_coning({coning_rotation, coning_angle, 0.0});
}

// lambda: azimuth of the field vector's HEAD about z_B, measured in P (rad, (-pi, pi]).
// Because the body frame is P turned by SRA about z_B, the field's body azimuth is
// lambda - SRA, and f peaks where that equals the bias azimuth alpha_bias = 90 deg + psi0:
// SRA(T_n) = lambda(T_n) - alpha_bias (mod 2 pi).
inline double field_azimuth_in_precessing_frame(const Eigen::Vector3d& field_inertial_nT,
                                                const Eigen::Matrix3d& precessing_to_inertial) {
  return physics::azimuth(precessing_to_inertial.transpose() * field_inertial_nT);
}

// CRA at t_0, the time of a maximum of theta = angle(u, z_B).
// In K, u = (sin theta_c cos phi_c, sin theta_c sin phi_c, cos theta_c) and
// z_B = (-sin rho sin CRA, sin rho cos CRA, cos rho), so
//   cos theta = cos theta_c cos rho + sin theta_c sin rho sin(phi_c - CRA).
// theta is largest (theta = theta_c + rho: z_B on the far side of C from u) where
// sin(phi_c - CRA) = -1, i.e. CRA(t_0) = phi_c(t_0) + 90 deg. With CRA = CRA(t_0) +
// omega_c (t - t_0) this is physics.md's cos theta = cos theta_c cos rho -
// sin theta_c sin rho cos(omega_c (t - t_0)). Result wrapped to [0, 2 pi).
inline double coning_rotation_at_theta_maximum(double tail_azimuth_phi_c) {
  return geo::wrap_2pi(tail_azimuth_phi_c + std::numbers::pi / 2);
}

}  // namespace larmor::magnetometer::spin
