#include "camera_attitude_fit.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace larmor::starcamera::detail {

Eigen::Matrix3d wahba_svd(const std::vector<Eigen::Vector3d>& camera,
                          const std::vector<Eigen::Vector3d>& inertial,
                          const std::vector<double>& weights) {
  Eigen::Matrix3d B = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < camera.size(); ++i)
    B += (weights.empty() ? 1.0 : weights[i]) * inertial[i] * camera[i].transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(B, Eigen::ComputeFullU | Eigen::ComputeFullV);
  // The proper rotation nearest B: flip the weakest axis when U V^T is a reflection.
  Eigen::Vector3d d(1, 1, (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1);
  return svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
}

namespace {

// One star's pixel residual, in sigmas. The rotation is a small correction delta (angle-axis,
// camera frame) to the start: v_C = Exp(-delta) R0^T v_I.
struct PixelResidual {
  Eigen::Vector3d star_in_start_frame;  // R0^T v_I
  double x, y, sigma_x, sigma_y, cx, cy;

  template <class T>
  bool operator()(const T* delta, const T* focal, const T* k1, T* residual) const {
    const T minus_delta[3] = {-delta[0], -delta[1], -delta[2]};
    const T w[3] = {T(star_in_start_frame.x()), T(star_in_start_frame.y()),
                    T(star_in_start_frame.z())};
    T v[3];
    ceres::AngleAxisRotatePoint(minus_delta, w, v);
    const T u = v[0] / v[2], t = v[1] / v[2];
    const T scale = T(1) + k1[0] * (u * u + t * t);
    residual[0] = (T(cx) + focal[0] * u * scale - T(x)) / T(sigma_x);
    residual[1] = (T(cy) + focal[0] * t * scale - T(y)) / T(sigma_y);
    return true;
  }
};

}  // namespace

CameraFit fit_camera(const std::vector<FitObservation>& observations,
                     const Eigen::Quaterniond& q_start,
                     const CameraIntrinsics& camera_start,
                     bool fit_focal_length,
                     bool fit_distortion) {
  const Eigen::Matrix3d R0 = q_start.normalized().toRotationMatrix();
  double delta[3] = {0, 0, 0};
  double focal = camera_start.focal_px, k1 = camera_start.k1;
  ceres::Problem problem;
  for (const FitObservation& o : observations) {
    auto* cost = new ceres::AutoDiffCostFunction<PixelResidual, 2, 3, 1, 1>(
        new PixelResidual{R0.transpose() * o.inertial, o.pixel.x(), o.pixel.y(), o.sigma_px.x(),
                          o.sigma_px.y(), camera_start.cx, camera_start.cy});
    problem.AddResidualBlock(cost, nullptr, delta, &focal, &k1);
  }
  const int free_parameters = 3 + (fit_focal_length ? 1 : 0) + (fit_distortion ? 1 : 0);
  if (!fit_focal_length) problem.SetParameterBlockConstant(&focal);
  if (!fit_distortion) problem.SetParameterBlockConstant(&k1);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.logging_type = ceres::SILENT;
  options.max_num_iterations = 50;
  options.function_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  CameraFit fit;
  Eigen::Matrix3d correction;
  ceres::AngleAxisToRotationMatrix(delta, ceres::ColumnMajorAdapter3x3(correction.data()));
  fit.q_inertial_from_camera = Eigen::Quaterniond(R0 * correction).normalized();
  fit.camera = camera_start;
  fit.camera.focal_px = focal;
  fit.camera.k1 = k1;
  fit.chi_square = 2 * summary.final_cost;
  fit.degrees_of_freedom = 2 * static_cast<int>(observations.size()) - free_parameters;
  if (fit.degrees_of_freedom < 0) return fit;

  ceres::Covariance::Options covariance_options;
  covariance_options.algorithm_type = ceres::DENSE_SVD;
  covariance_options.null_space_rank = -1;  // a singular problem fails instead of guessing
  ceres::Covariance covariance(covariance_options);
  std::vector<std::pair<const double*, const double*>> blocks{{delta, delta}};
  if (fit_focal_length) blocks.emplace_back(&focal, &focal);
  if (fit_distortion) blocks.emplace_back(&k1, &k1);
  if (!covariance.Compute(blocks, &problem)) return fit;
  double c[9];
  covariance.GetCovarianceBlock(delta, delta, c);
  fit.covariance_rad2 = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c);
  if (fit_focal_length) covariance.GetCovarianceBlock(&focal, &focal, c), fit.sigma_focal_px = c[0];
  if (fit_distortion) covariance.GetCovarianceBlock(&k1, &k1, c), fit.sigma_k1 = c[0];
  // The sigmas of the centroids may understate the errors (the model's, a lens's distortion):
  // the covariance is scaled by the reduced chi-square when that exceeds one.
  const double reduced = fit.degrees_of_freedom > 0 ? fit.chi_square / fit.degrees_of_freedom : 1;
  const double scale = std::max(1.0, reduced);
  fit.covariance_rad2 *= scale;
  fit.sigma_focal_px = std::sqrt(std::max(0.0, fit.sigma_focal_px * scale));
  fit.sigma_k1 = std::sqrt(std::max(0.0, fit.sigma_k1 * scale));
  fit.covariance_known = true;
  return fit;
}

}  // namespace larmor::starcamera::detail
