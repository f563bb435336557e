// Cone geometry and the coning center's least squares (cone.hpp).

#include "larmor/physics/cone.hpp"

#include <ceres/ceres.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "larmor/geo/angles.hpp"
#include "larmor/geo/celestial.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/polynomial.hpp"

namespace larmor::physics {

ConeIntersection intersect_cones(const Eigen::Vector3d& u1,
                                 const Eigen::Vector3d& u2,
                                 double theta_c1,
                                 double theta_c2) {
  ConeIntersection cones;
  const Eigen::Vector3d cross = u1.cross(u2);
  const double sin_gamma = cross.norm(), cos_gamma = u1.dot(u2);
  cones.separation = std::atan2(sin_gamma, cos_gamma);
  const Eigen::Vector3d normal = cross / sin_gamma;
  const double c1 = std::cos(theta_c1), c2 = std::cos(theta_c2);
  const double sin2 = sin_gamma * sin_gamma;
  const double x = (c1 - c2 * cos_gamma) / sin2, y = (c2 - c1 * cos_gamma) / sin2;
  const Eigen::Vector3d in_plane = x * u1 + y * u2;
  const double z2 = 1.0 - in_plane.squaredNorm();
  if (z2 >= 0) {
    const double z = std::sqrt(z2);
    cones.solutions.push_back((in_plane + z * normal).normalized());
    if (z > 0) cones.solutions.push_back((in_plane - z * normal).normalized());
    return cones;
  }
  // The cones miss. Cone 1 meets the great circle through u1, u2 at +-theta_c1 from u1 (u2 is
  // at +gamma); those two points are the nearest and farthest of cone 1 from u2, so one of them
  // needs the smallest change of theta_c2, and that change is the gap between the cones.
  const Eigen::Vector3d toward_u2 = normal.cross(u1);  // unit, u1 rotated 90 deg toward u2
  double best_change = std::numeric_limits<double>::infinity();
  for (double sign : {1.0, -1.0}) {
    const Eigen::Vector3d point = std::cos(theta_c1) * u1 + sign * std::sin(theta_c1) * toward_u2;
    const double change = angle_between(point, u2) - theta_c2;
    if (std::abs(change) < std::abs(best_change)) {
      best_change = change;
      cones.touching = point.normalized();
    }
  }
  cones.theta_c2_change = best_change;
  cones.closure = std::abs(best_change);
  return cones;
}

Eigen::Vector3d CenterTrack::at(double t_s) const {
  const double dt = t_s - epoch_s;
  return geo::unit_vector({ra + ra_rate * dt, de + de_rate * dt});
}

double CenterFit::residual_variance() const {
  return ssr / (static_cast<double>(residuals.size()) - parameters());
}

std::vector<Eigen::Vector3d> center_starting_points(const Eigen::Vector3d& u1,
                                                    const Eigen::Vector3d& u2,
                                                    const ConeIntersection& cones) {
  std::vector<Eigen::Vector3d> starts = cones.solutions;
  Eigen::Vector3d middle = cones.touching ? *cones.touching : Eigen::Vector3d::Zero();
  for (const auto& s : cones.solutions) middle += s;
  const Eigen::Vector3d normal = u1.cross(u2).normalized();
  middle -= middle.dot(normal) * normal;
  if (middle.norm() < 1e-9) middle = (u1 + u2).normalized().cross(normal);
  middle.normalize();
  const double degree = std::numbers::pi / 180;
  for (double tilt_deg : {0.0, 2.0, -2.0, 10.0, -10.0})
    starts.push_back(std::cos(tilt_deg * degree) * middle + std::sin(tilt_deg * degree) * normal);
  return starts;
}

namespace {

// r = angle(C(t), u) - theta_c, C(t) at RA = p0 + p2 dt, DE = p1 + p3 dt (rates when N = 4).
template <int N>
struct AngleResidual {
  ConeSample sample;
  double dt;
  template <class T>
  bool operator()(const T* p, T* r) const {
    using std::atan2, std::cos, std::sin, std::sqrt;
    T ra = p[0], de = p[1];
    if constexpr (N == 4) {
      ra += p[2] * dt;
      de += p[3] * dt;
    }
    const T c[3] = {cos(de) * cos(ra), cos(de) * sin(ra), sin(de)};
    const double* u = sample.tail.data();
    const T cross[3] = {c[1] * u[2] - c[2] * u[1], c[2] * u[0] - c[0] * u[2],
                        c[0] * u[1] - c[1] * u[0]};
    const T along = c[0] * u[0] + c[1] * u[1] + c[2] * u[2];
    r[0] = atan2(sqrt(cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]), along) -
           sample.theta_c;
    return true;
  }
};

template <int N>
CenterFit solve(const std::vector<ConeSample>& samples, double t1_s, std::array<double, N> p) {
  ceres::Problem problem;
  for (const auto& sample : samples)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AngleResidual<N>, 1, N>(
                                 new AngleResidual<N>{sample, sample.t_s - t1_s}),
                             nullptr, p.data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 200;
  options.function_tolerance = 1e-16;
  options.gradient_tolerance = 1e-20;
  options.parameter_tolerance = 1e-15;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable())
    throw std::runtime_error("coning center least squares: " + summary.message);

  CenterFit fit;
  fit.drift = N == 4;
  fit.track.epoch_s = t1_s;
  fit.track.ra = p[0];
  fit.track.de = p[1];
  if constexpr (N == 4) {
    fit.track.ra_rate = p[2];
    fit.track.de_rate = p[3];
  }
  fit.residuals = center_residuals(samples, fit.track);
  for (double r : fit.residuals) fit.ssr += r * r;

  ceres::Covariance::Options covariance_options;
  covariance_options.algorithm_type = ceres::DENSE_SVD;
  // C and its rates are strongly correlated along the tails' great circle (|corr| ~ 0.9999 in
  // 1978): the normal matrix is ill-conditioned but not singular, so allow it.
  covariance_options.min_reciprocal_condition_number = 1e-24;
  ceres::Covariance covariance(covariance_options);
  const std::vector<std::pair<const double*, const double*>> blocks{{p.data(), p.data()}};
  Eigen::Matrix<double, N, N, Eigen::RowMajor> unscaled;
  if (!covariance.Compute(blocks, &problem) ||
      !covariance.GetCovarianceBlock(p.data(), p.data(), unscaled.data()))
    throw std::runtime_error(
        "coning center least squares: the normal matrix is singular (no covariance)");
  fit.covariance = fit.residual_variance() * unscaled;
  return fit;
}

}  // namespace

std::vector<CenterFit> fit_coning_center(const std::vector<ConeSample>& samples,
                                         double t1_s,
                                         const std::vector<Eigen::Vector3d>& starts,
                                         bool drift) {
  const std::size_t parameters = drift ? 4 : 2;
  if (samples.size() <= parameters)
    throw std::invalid_argument("fit_coning_center: need more samples than parameters");
  std::vector<CenterFit> minima;
  for (const auto& start : starts) {
    const auto radec = geo::radec_of(start);
    CenterFit fit = solve<2>(samples, t1_s, {radec.right_ascension, radec.declination});
    // With drift, the fixed-center minimum is the start of the 4-parameter fit.
    if (drift) fit = solve<4>(samples, t1_s, {fit.track.ra, fit.track.de, 0.0, 0.0});
    minima.push_back(std::move(fit));
  }
  std::sort(minima.begin(), minima.end(),
            [](const CenterFit& a, const CenterFit& b) { return a.ssr < b.ssr; });
  std::vector<CenterFit> distinct;
  for (auto& fit : minima) {
    const bool seen = std::any_of(distinct.begin(), distinct.end(), [&](const CenterFit& other) {
      return angle_between(other.track.at(t1_s), fit.track.at(t1_s)) < 1e-6;
    });
    if (!seen) distinct.push_back(std::move(fit));
  }
  return distinct;
}

std::vector<double> center_residuals(const std::vector<ConeSample>& samples,
                                     const CenterTrack& track) {
  std::vector<double> residuals;
  residuals.reserve(samples.size());
  for (const auto& sample : samples)
    residuals.push_back(angle_between(track.at(sample.t_s), sample.tail) - sample.theta_c);
  return residuals;
}

double tail_azimuth(const Eigen::Vector3d& tail_inertial,
                    const Eigen::Matrix3d& coning_to_inertial) {
  return azimuth(coning_to_inertial.transpose() * tail_inertial);
}

double tail_azimuth(const Eigen::Vector3d& tail_inertial, const Eigen::Vector3d& center_inertial) {
  return tail_azimuth(tail_inertial, coning_frame(center_inertial));
}

double tail_azimuth_rate(const std::vector<ConeSample>& samples, const CenterTrack& track) {
  if (samples.size() < 3) throw std::invalid_argument("tail_azimuth_rate: need 3 samples");
  std::vector<double> t, phi;
  t.reserve(samples.size());
  phi.reserve(samples.size());
  for (const auto& sample : samples) {
    const double azimuth_here = tail_azimuth(sample.tail, track.at(sample.t_s));
    t.push_back(sample.t_s);
    phi.push_back(phi.empty() ? azimuth_here
                              : phi.back() + geo::wrap_pi(azimuth_here - phi.back()));
  }
  return fit_polynomial(t, phi, 1).coefficients[1];
}

}  // namespace larmor::physics
