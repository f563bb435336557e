#pragma once
// The attitude of one star-camera frame from matched stars (plugins/starsensor/README.md,
// "Star camera: identification and attitude"): Wahba's problem by SVD, then the rotation,
// focal length and optionally first-order distortion refined by Ceres on pixel residuals
// weighted by the centroid sigmas, with the covariance of the rotation.

#include <Eigen/Geometry>
#include <vector>

#include "camera_model.hpp"

namespace larmor::starcamera::detail {

// The rotation R (camera to inertial) that minimises sum w_i |inertial_i - R camera_i|^2.
// Needs two non-parallel pairs; weights empty means all one.
Eigen::Matrix3d wahba_svd(const std::vector<Eigen::Vector3d>& camera,
                          const std::vector<Eigen::Vector3d>& inertial,
                          const std::vector<double>& weights = {});

struct FitObservation {
  Eigen::Vector2d pixel;     // observed centroid
  Eigen::Vector2d sigma_px;  // its one-sigma errors (x, y)
  Eigen::Vector3d inertial;  // the matched catalogue star
};

struct CameraFit {
  Eigen::Quaterniond q_inertial_from_camera = Eigen::Quaterniond::Identity();
  CameraIntrinsics camera;
  // Small rotations about x_C, y_C, z_C (v_I = q Exp(delta) v_C), rad^2; scaled by the
  // reduced chi-square when that is above one.
  Eigen::Matrix3d covariance_rad2 = Eigen::Matrix3d::Zero();
  double sigma_focal_px = 0, sigma_k1 = 0;
  double chi_square = 0;
  int degrees_of_freedom = 0;
  bool covariance_known = false;  // false when the problem is singular (too few stars)
};

CameraFit fit_camera(const std::vector<FitObservation>& observations,
                     const Eigen::Quaterniond& q_start,
                     const CameraIntrinsics& camera_start,
                     bool fit_focal_length,
                     bool fit_distortion);

}  // namespace larmor::starcamera::detail
