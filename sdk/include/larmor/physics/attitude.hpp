// Frames and attitude of a coning, spinning payload (docs/physics.md sec. 3).
//
// Units: angles in radians, angular rates in rad/s, times in seconds of flight time (since
// launch); magnetic fields, where they appear, in nT (the project's exception to SI).
//
// Frames:
//   I  inertial, mean equator and equinox of J2000 (RA/DE refer to it);
//   K  coning frame: z_K = C (angular-momentum direction), y_K = the celestial north pole
//      projected perpendicular to C and normalised, x_K = y_K x z_K;
//   B  body frame: z_B the spin axis towards the nose, y_B towards the star-sensor side,
//      x_B = y_B x z_B.
// A matrix named R_XY (or "y_to_x") maps components in Y to components in X: v^X = R_XY v^Y.
// Every azimuth is atan2(v_y, v_x) in the frame named, increasing with a positive (right-hand)
// rotation about that frame's z axis.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "larmor/geo/celestial.hpp"

namespace larmor::physics {

// Active rotations about z and x (rotate a vector by +a about the axis, right-handed). They are
// the building blocks of the 3-1-3 attitude sequence, so their sign convention is the contract.
Eigen::Matrix3d rot_z(double a);
Eigen::Matrix3d rot_x(double a);

// atan2(v_y, v_x) of a vector given in some frame: its azimuth about that frame's z axis, in
// (-pi, pi].
double azimuth(const Eigen::Vector3d& v);

// Angle between two non-zero vectors, in [0, pi]; via atan2 so it stays accurate near 0 and pi.
double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// R_IK: columns x_K, y_K, z_K expressed in I, for the coning center C given in I (any length).
// Throws std::invalid_argument if C is zero or (anti)parallel to the celestial pole, where y_K
// is undefined.
Eigen::Matrix3d coning_frame(const Eigen::Vector3d& coning_center_inertial);

// Euler angles of the 3-1-3 sequence R_KB = Rz(CRA - pi) Rx(rho) Rz(SRA).
struct AttitudeAngles {
  double coning_rotation;  // CRA, rad
  double coning_angle;     // rho, the coning half-angle between z_B and C, rad
  double spin_rotation;    // SRA, rad
};

// R_KB: body components to coning-frame components.
Eigen::Matrix3d body_to_coning(const AttitudeAngles& angles);

// R_KP for the precessing, non-spinning frame P (sec. 4.5): Rz(CRA - pi) Rx(rho). Its z axis is
// z_B, and the body frame is P rotated by SRA about it, so azimuths about z_B measured in P
// differ from body azimuths by exactly SRA.
Eigen::Matrix3d precessing_to_coning(const AttitudeAngles& angles);

// z_B in K: (-sin rho sin CRA, sin rho cos CRA, cos rho).
Eigen::Vector3d spin_axis_in_coning_frame(double coning_angle, double coning_rotation);

// Angles of the field relative to the payload, all measured to the field's TAIL u = -B/|B|
// (the thesis's convention; in the northern auroral zone the tail points up).
struct FieldAngles {
  double theta;    // angle(u, z_B), rad
  double theta_c;  // angle(u, C), rad
  double phi_c;    // azimuth of u in K, rad in (-pi, pi]
};
// field_inertial_nT is the field vector (its head) in I; R_IK from coning_frame(); R_IB the
// body-to-inertial attitude.
FieldAngles field_angles(const Eigen::Vector3d& field_inertial_nT,
                         const Eigen::Matrix3d& coning_to_inertial,
                         const Eigen::Matrix3d& body_to_inertial);

// A smooth attitude model for simulation and for fitted results: the coning center drifts
// linearly in RA/DE, rho drifts linearly, the coning rotation advances at a constant rate and
// the spin rate is a polynomial in (t - t_ref). Defaults describe a non-coning payload
// (rho = 0) with C at RA = DE = 0 and no spin.
struct ConingAttitude {
  double t_ref_s = 0.0;  // reference time of every *_ref value, flight time in s

  double coning_center_ra_ref = 0.0;   // RA of C in I at t_ref, rad
  double coning_center_de_ref = 0.0;   // DE of C in I at t_ref, rad
  double coning_center_ra_rate = 0.0;  // rad/s
  double coning_center_de_rate = 0.0;  // rad/s

  double coning_angle_ref = 0.0;   // rho(t_ref), rad
  double coning_angle_rate = 0.0;  // d rho/dt, rad/s

  double coning_rotation_ref = 0.0;  // CRA(t_ref), rad
  double coning_rate = 0.0;          // omega_c = dCRA/dt, rad/s

  double spin_rotation_ref = 0.0;  // SRA(t_ref), rad
  // omega_s(t) = sum_i spin_rate_coefficients[i] * (t - t_ref)^i, in rad/s (coefficient i in
  // rad/s^(i+1)); SRA(t) = SRA_ref + its integral from t_ref, exact for the polynomial.
  std::vector<double> spin_rate_coefficients;

  geo::RaDec coning_center_ra_de(double t) const;
  Eigen::Vector3d coning_center(double t) const;       // unit C in I
  Eigen::Matrix3d coning_to_inertial(double t) const;  // R_IK(t)
  AttitudeAngles angles(double t) const;               // CRA(t), rho(t), SRA(t)
  double spin_rate(double t) const;                    // omega_s(t), rad/s
  Eigen::Matrix3d body_to_inertial(double t) const;    // R_IB(t) = R_IK(t) R_KB(t)
};

// The 1978 flight's attitude from the star sensor (physics.md sec. 5; RA/DE taken as J2000):
// DE = 73.30 - 1.49e-4 t deg, RA = 243.75 - 1.72e-4 t deg, rho = 0.22 + 7.4e-5 t deg,
// omega_c = 44.32 deg/s, omega_s = 847.97 - 4.6e-4 (t - 200) deg/s, CRA(200 s) = 348.29 deg,
// SRA(200 s) = 135.72 deg.
ConingAttitude star_sensor_attitude_1978();

}  // namespace larmor::physics
