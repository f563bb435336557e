#pragma once
// The slit transit model of the attitude fit (physics.md sec. 3 and 5.1) as a parameter
// vector: a templated twin of physics::cross_slit (for automatic differentiation and for the
// test against the SDK's forward model) and the same angle with its analytic gradient (the
// fit's cost: about ten times cheaper than dual numbers over 300,000 transits).
//
// Parameters, radians and seconds, every *_ref at the vector's reference time t_ref:
//   0 RA of C, 1 DE of C, 2 dRA/dt, 3 dDE/dt, 4 rho, 5 drho/dt, 6 CRA, 7 omega_c, 8 SRA,
//   9 eta (optical axis from z_B), 10 slit tilt about the optical axis,
//   11... omega_s polynomial: omega_s(t) = sum_i c_i (t - t_ref)^i.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "larmor/physics/attitude.hpp"
#include "larmor/physics/star_sensor.hpp"

namespace larmor::starsensor::attitude {

namespace index {
inline constexpr int ra = 0, de = 1, ra_rate = 2, de_rate = 3, rho = 4, rho_rate = 5, cra = 6,
                     omega_c = 7, sra = 8, eta = 9, tilt = 10, spin = 11;
}  // namespace index

// Parameter count for a spin-rate polynomial of `spin_degree`.
inline int parameter_count(int spin_degree) {
  return index::spin + spin_degree + 1;
}

// The vector of an attitude and a sensor at the attitude's own t_ref.
inline Eigen::VectorXd to_parameters(const physics::ConingAttitude& a,
                                     const physics::SlitSensor& sensor,
                                     int spin_degree) {
  Eigen::VectorXd p = Eigen::VectorXd::Zero(parameter_count(spin_degree));
  p[index::ra] = a.coning_center_ra_ref;
  p[index::de] = a.coning_center_de_ref;
  p[index::ra_rate] = a.coning_center_ra_rate;
  p[index::de_rate] = a.coning_center_de_rate;
  p[index::rho] = a.coning_angle_ref;
  p[index::rho_rate] = a.coning_angle_rate;
  p[index::cra] = a.coning_rotation_ref;
  p[index::omega_c] = a.coning_rate;
  p[index::sra] = a.spin_rotation_ref;
  p[index::eta] = sensor.optical_axis_angle;
  p[index::tilt] = sensor.tilt;
  for (int i = 0; i <= spin_degree && i < int(a.spin_rate_coefficients.size()); ++i)
    p[index::spin + i] = a.spin_rate_coefficients[std::size_t(i)];
  return p;
}

inline physics::ConingAttitude to_attitude(const Eigen::VectorXd& p, double t_ref) {
  physics::ConingAttitude a;
  a.t_ref_s = t_ref;
  a.coning_center_ra_ref = p[index::ra];
  a.coning_center_de_ref = p[index::de];
  a.coning_center_ra_rate = p[index::ra_rate];
  a.coning_center_de_rate = p[index::de_rate];
  a.coning_angle_ref = p[index::rho];
  a.coning_angle_rate = p[index::rho_rate];
  a.coning_rotation_ref = p[index::cra];
  a.coning_rate = p[index::omega_c];
  a.spin_rotation_ref = p[index::sra];
  for (Eigen::Index i = index::spin; i < p.size(); ++i) a.spin_rate_coefficients.push_back(p[i]);
  return a;
}

inline physics::SlitSensor to_sensor(const Eigen::VectorXd& p, physics::SlitSensor sensor) {
  sensor.optical_axis_angle = p[index::eta];
  sensor.tilt = p[index::tilt];
  return sensor;
}

// The same attitude referred to another time: every *_ref value moved to t_new and the
// spin-rate polynomial re-expanded about it. Linear in p, so M = d(new)/d(old) maps
// covariances.
inline Eigen::MatrixXd rereference_matrix(int n, double t_old, double t_new) {
  const double d = t_new - t_old;
  Eigen::MatrixXd M = Eigen::MatrixXd::Identity(n, n);
  M(index::ra, index::ra_rate) = d;
  M(index::de, index::de_rate) = d;
  M(index::rho, index::rho_rate) = d;
  M(index::cra, index::omega_c) = d;
  const int terms = n - index::spin;
  for (int i = 0; i < terms; ++i) {
    // SRA(t_new) = SRA + sum_i c_i d^(i+1) / (i+1)
    M(index::sra, index::spin + i) = std::pow(d, i + 1) / (i + 1);
    // c'_j = sum_{i >= j} c_i binom(i, j) d^(i-j)
    for (int j = 0; j < i; ++j) {
      double binomial = 1;
      for (int k = 0; k < j; ++k) binomial = binomial * (i - k) / (k + 1);
      M(index::spin + j, index::spin + i) = binomial * std::pow(d, i - j);
    }
  }
  return M;
}

// ---- The templated twin of physics::cross_slit -------------------------------------------
// Built from the definitions of physics.md sec. 3 (R_IB = R_IK Rz(CRA - pi) Rx(rho) Rz(SRA))
// and the slit normal of physics::SlitSensor, with T a double or a ceres::Jet.

namespace twin {
template <class T>
Eigen::Matrix<T, 3, 3> rot_z(const T& a) {
  using std::cos, std::sin;
  Eigen::Matrix<T, 3, 3> m;
  m << cos(a), -sin(a), T(0), sin(a), cos(a), T(0), T(0), T(0), T(1);
  return m;
}
template <class T>
Eigen::Matrix<T, 3, 3> rot_x(const T& a) {
  using std::cos, std::sin;
  Eigen::Matrix<T, 3, 3> m;
  m << T(1), T(0), T(0), T(0), cos(a), -sin(a), T(0), sin(a), cos(a);
  return m;
}
}  // namespace twin

// Cross-slit angle asin(n . s^B) of the star at time t (rad).
template <class T>
T cross_slit_angle(
    const T* p, int n_parameters, double t_ref, const Eigen::Vector3d& star, double t) {
  using std::asin, std::cos, std::sin, std::sqrt;
  const double dt = t - t_ref;
  const T ra = p[index::ra] + p[index::ra_rate] * dt;
  const T de = p[index::de] + p[index::de_rate] * dt;
  const Eigen::Matrix<T, 3, 1> z_k(cos(de) * cos(ra), cos(de) * sin(ra), sin(de));
  const Eigen::Matrix<T, 3, 1> pole(T(0), T(0), T(1));
  Eigen::Matrix<T, 3, 1> y_k = pole - z_k * z_k.z();
  y_k /= sqrt(y_k.squaredNorm());
  const Eigen::Matrix<T, 3, 1> x_k = y_k.cross(z_k);
  Eigen::Matrix<T, 3, 3> r_ik;
  r_ik.col(0) = x_k;
  r_ik.col(1) = y_k;
  r_ik.col(2) = z_k;
  T spin_advance = T(0);
  for (int i = n_parameters - index::spin - 1; i >= 0; --i)
    spin_advance = spin_advance * dt + p[index::spin + i] / double(i + 1);
  spin_advance *= dt;
  const T cra = p[index::cra] + p[index::omega_c] * dt;
  const T rho = p[index::rho] + p[index::rho_rate] * dt;
  const T sra = p[index::sra] + spin_advance;
  const Eigen::Matrix<T, 3, 3> r_ib =
      r_ik * twin::rot_z(T(cra - std::numbers::pi)) * twin::rot_x(rho) * twin::rot_z(sra);
  const Eigen::Matrix<T, 3, 1> body = r_ib.transpose() * star.cast<T>();
  // n = x_B rotated by the tilt about o = (0, sin eta, cos eta); o . x_B = 0.
  const T eta = p[index::eta], tilt = p[index::tilt];
  const Eigen::Matrix<T, 3, 1> normal(cos(tilt), sin(tilt) * cos(eta), -sin(tilt) * sin(eta));
  return asin(normal.dot(body));
}

// ---- The fast evaluation with analytic gradient ------------------------------------------

// Angle, its time rate, and (if `gradient` is non-null) d angle / d p for every parameter.
struct CrossSlitEvaluation {
  double angle = 0;
  double rate = 0;
  Eigen::Vector3d body;  // s^B
};

// Each attitude angle perturbs s^B by a rotation: d s^B = -(axis^B d angle) x s^B, with axis^B
// the rotation axis in body components (RA: the celestial pole; DE: -x_K; CRA: z_K; rho: the
// line of nodes; SRA: z_B). This gives the gradient without dual numbers.
inline CrossSlitEvaluation evaluate_cross_slit(const double* p,
                                               int n_parameters,
                                               double t_ref,
                                               const Eigen::Vector3d& star,
                                               double t,
                                               double* gradient) {
  const double dt = t - t_ref;
  const double ra = p[index::ra] + p[index::ra_rate] * dt;
  const double de = p[index::de] + p[index::de_rate] * dt;
  const double cd = std::cos(de), sd = std::sin(de), cr = std::cos(ra), sr = std::sin(ra);
  // K frame: z = C, y = north at C, x = east at C.
  const Eigen::Vector3d z_k(cd * cr, cd * sr, sd);
  const Eigen::Vector3d y_k(-sd * cr, -sd * sr, cd);
  const Eigen::Vector3d x_k(-sr, cr, 0.0);
  const Eigen::Vector3d s_k(x_k.dot(star), y_k.dot(star), z_k.dot(star));
  const int terms = n_parameters - index::spin;
  double spin_advance = 0, spin_rate = 0;
  for (int i = terms - 1; i >= 0; --i) {
    spin_advance = spin_advance * dt + p[index::spin + i] / double(i + 1);
    spin_rate = spin_rate * dt + p[index::spin + i];
  }
  spin_advance *= dt;
  const double cra = p[index::cra] + p[index::omega_c] * dt;
  const double rho = p[index::rho] + p[index::rho_rate] * dt;
  const double sra = p[index::sra] + spin_advance;
  // s^B = Rz(-SRA) Rx(-rho) Rz(pi - CRA) s^K, step by step.
  const double cc = std::cos(cra), sc = std::sin(cra);  // Rz(pi - CRA) = -Rz(-CRA)
  const Eigen::Vector3d s1(-(cc * s_k.x() + sc * s_k.y()), -(-sc * s_k.x() + cc * s_k.y()),
                           s_k.z());
  const double crh = std::cos(rho), srh = std::sin(rho);
  const Eigen::Vector3d s2(s1.x(), crh * s1.y() + srh * s1.z(), -srh * s1.y() + crh * s1.z());
  const double cs = std::cos(sra), ss = std::sin(sra);
  const Eigen::Vector3d body(cs * s2.x() + ss * s2.y(), -ss * s2.x() + cs * s2.y(), s2.z());

  const double eta = p[index::eta], tilt = p[index::tilt];
  const double ct = std::cos(tilt), st = std::sin(tilt), ce = std::cos(eta), se = std::sin(eta);
  const Eigen::Vector3d normal(ct, st * ce, -st * se);
  const double sine = std::clamp(normal.dot(body), -1.0, 1.0);
  const double cosine = std::sqrt(std::max(1e-300, 1 - sine * sine));

  // Rotation axes in body components.
  const Eigen::Vector3d axis_sra(0, 0, 1);
  const Eigen::Vector3d axis_rho(cs, -ss, 0);               // Rz(-SRA) x
  const Eigen::Vector3d axis_cra(srh * ss, srh * cs, crh);  // Rz(-SRA) Rx(-rho) z
  const auto to_body = [&](const Eigen::Vector3d& v_k) {    // K -> B
    const Eigen::Vector3d v1(-(cc * v_k.x() + sc * v_k.y()), -(-sc * v_k.x() + cc * v_k.y()),
                             v_k.z());
    const Eigen::Vector3d v2(v1.x(), crh * v1.y() + srh * v1.z(), -srh * v1.y() + crh * v1.z());
    return Eigen::Vector3d(cs * v2.x() + ss * v2.y(), -ss * v2.x() + cs * v2.y(), v2.z());
  };
  const Eigen::Vector3d axis_ra = to_body(Eigen::Vector3d(0, cd, sd));  // the pole in K
  const Eigen::Vector3d axis_de = to_body(Eigen::Vector3d(-1, 0, 0));
  // d angle / d (rotation about axis) = n . (s^B x axis) / cos
  const Eigen::Vector3d s_cross_n = body.cross(normal);  // n . (axis x s) = axis . (s x n)
  const auto slope = [&](const Eigen::Vector3d& axis) { return -axis.dot(s_cross_n) / cosine; };
  const double g_ra = slope(axis_ra), g_de = slope(axis_de), g_rho = slope(axis_rho),
               g_cra = slope(axis_cra), g_sra = slope(axis_sra);

  CrossSlitEvaluation out;
  out.angle = std::asin(sine);
  out.body = body;
  out.rate = g_ra * p[index::ra_rate] + g_de * p[index::de_rate] + g_rho * p[index::rho_rate] +
             g_cra * p[index::omega_c] + g_sra * spin_rate;
  if (gradient) {
    gradient[index::ra] = g_ra;
    gradient[index::de] = g_de;
    gradient[index::ra_rate] = g_ra * dt;
    gradient[index::de_rate] = g_de * dt;
    gradient[index::rho] = g_rho;
    gradient[index::rho_rate] = g_rho * dt;
    gradient[index::cra] = g_cra;
    gradient[index::omega_c] = g_cra * dt;
    gradient[index::sra] = g_sra;
    // dn/d tilt and dn/d eta
    const Eigen::Vector3d dn_tilt(-st, ct * ce, -ct * se);
    const Eigen::Vector3d dn_eta(0, -st * se, -st * ce);
    gradient[index::tilt] = dn_tilt.dot(body) / cosine;
    gradient[index::eta] = dn_eta.dot(body) / cosine;
    double power = dt;
    for (int i = 0; i < terms; ++i) {
      gradient[index::spin + i] = g_sra * power / double(i + 1);
      power *= dt;
    }
  }
  return out;
}

}  // namespace larmor::starsensor::attitude
