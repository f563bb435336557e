#include "larmor/physics/attitude.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace larmor::physics {

Eigen::Matrix3d rot_z(double a) {
  const double c = std::cos(a);
  const double s = std::sin(a);
  Eigen::Matrix3d r;
  r << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return r;
}

Eigen::Matrix3d rot_x(double a) {
  const double c = std::cos(a);
  const double s = std::sin(a);
  Eigen::Matrix3d r;
  r << 1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c;
  return r;
}

double azimuth(const Eigen::Vector3d& v) {
  return std::atan2(v.y(), v.x());
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

Eigen::Matrix3d coning_frame(const Eigen::Vector3d& coning_center_inertial) {
  const double length = coning_center_inertial.norm();
  if (!(length > 0.0) || !std::isfinite(length)) {
    throw std::invalid_argument("coning_frame: the coning center must be a finite non-zero vector");
  }
  const Eigen::Vector3d z_k = coning_center_inertial / length;
  const Eigen::Vector3d pole(0.0, 0.0, 1.0);
  const Eigen::Vector3d pole_projection = pole - pole.dot(z_k) * z_k;
  const double projection_length = pole_projection.norm();
  // Below ~1e-12 rad from the pole the projection is rounding noise and y_K meaningless.
  if (projection_length < 1e-12) {
    throw std::invalid_argument(
        "coning_frame: the coning center is (anti)parallel to the celestial pole");
  }
  const Eigen::Vector3d y_k = pole_projection / projection_length;
  const Eigen::Vector3d x_k = y_k.cross(z_k);
  Eigen::Matrix3d r_ik;
  r_ik.col(0) = x_k;
  r_ik.col(1) = y_k;
  r_ik.col(2) = z_k;
  return r_ik;
}

Eigen::Matrix3d precessing_to_coning(const AttitudeAngles& angles) {
  return rot_z(angles.coning_rotation - std::numbers::pi) * rot_x(angles.coning_angle);
}

Eigen::Matrix3d body_to_coning(const AttitudeAngles& angles) {
  return precessing_to_coning(angles) * rot_z(angles.spin_rotation);
}

Eigen::Vector3d spin_axis_in_coning_frame(double coning_angle, double coning_rotation) {
  const double s = std::sin(coning_angle);
  return {-s * std::sin(coning_rotation), s * std::cos(coning_rotation), std::cos(coning_angle)};
}

FieldAngles field_angles(const Eigen::Vector3d& field_inertial_nT,
                         const Eigen::Matrix3d& coning_to_inertial,
                         const Eigen::Matrix3d& body_to_inertial) {
  const Eigen::Vector3d tail = -field_inertial_nT;
  FieldAngles result{};
  result.theta = angle_between(tail, body_to_inertial.col(2));
  result.theta_c = angle_between(tail, coning_to_inertial.col(2));
  result.phi_c = azimuth(coning_to_inertial.transpose() * tail);
  return result;
}

geo::RaDec ConingAttitude::coning_center_ra_de(double t) const {
  const double dt = t - t_ref_s;
  return {coning_center_ra_ref + coning_center_ra_rate * dt,
          coning_center_de_ref + coning_center_de_rate * dt};
}

Eigen::Vector3d ConingAttitude::coning_center(double t) const {
  return geo::unit_vector(coning_center_ra_de(t));
}

Eigen::Matrix3d ConingAttitude::coning_to_inertial(double t) const {
  return coning_frame(coning_center(t));
}

double ConingAttitude::spin_rate(double t) const {
  const double dt = t - t_ref_s;
  double rate = 0.0;
  for (auto it = spin_rate_coefficients.rbegin(); it != spin_rate_coefficients.rend(); ++it) {
    rate = rate * dt + *it;
  }
  return rate;
}

AttitudeAngles ConingAttitude::angles(double t) const {
  const double dt = t - t_ref_s;
  // Horner form of sum_i c_i dt^(i+1) / (i+1), the exact integral of the spin-rate polynomial.
  double spin_advance = 0.0;
  for (std::size_t i = spin_rate_coefficients.size(); i-- > 0;) {
    spin_advance = spin_advance * dt + spin_rate_coefficients[i] / static_cast<double>(i + 1);
  }
  spin_advance *= dt;
  return {coning_rotation_ref + coning_rate * dt, coning_angle_ref + coning_angle_rate * dt,
          spin_rotation_ref + spin_advance};
}

Eigen::Matrix3d ConingAttitude::body_to_inertial(double t) const {
  return coning_to_inertial(t) * body_to_coning(angles(t));
}

ConingAttitude star_sensor_attitude_1978() {
  constexpr double degree = std::numbers::pi / 180.0;
  constexpr double t_ref = 200.0;
  ConingAttitude attitude;
  attitude.t_ref_s = t_ref;
  attitude.coning_center_ra_ref = (243.75 - 1.72e-4 * t_ref) * degree;
  attitude.coning_center_de_ref = (73.30 - 1.49e-4 * t_ref) * degree;
  attitude.coning_center_ra_rate = -1.72e-4 * degree;
  attitude.coning_center_de_rate = -1.49e-4 * degree;
  attitude.coning_angle_ref = (0.22 + 0.000074 * t_ref) * degree;
  attitude.coning_angle_rate = 0.000074 * degree;
  attitude.coning_rotation_ref = 348.29 * degree;
  attitude.coning_rate = 44.32 * degree;
  attitude.spin_rotation_ref = 135.72 * degree;
  attitude.spin_rate_coefficients = {847.97 * degree, -4.6e-4 * degree};
  return attitude;
}

}  // namespace larmor::physics
