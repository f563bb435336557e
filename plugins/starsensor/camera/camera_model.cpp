#include "camera_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace larmor::starcamera {

namespace {
constexpr double deg = std::numbers::pi / 180;
}

CameraIntrinsics CameraIntrinsics::from_fov(int width, int height, double fov_deg, double k1) {
  CameraIntrinsics camera;
  camera.width = width;
  camera.height = height;
  camera.focal_px = width / (2 * std::tan(fov_deg * deg / 2));
  camera.cx = (width - 1) / 2.0;
  camera.cy = (height - 1) / 2.0;
  camera.k1 = k1;
  return camera;
}

double CameraIntrinsics::fov_deg() const {
  return 2 * std::atan(width / (2 * focal_px)) / deg;
}

Eigen::Vector3d camera_vector(const CameraIntrinsics& camera, double x_px, double y_px) {
  const double ud = (x_px - camera.cx) / camera.focal_px;
  const double vd = (y_px - camera.cy) / camera.focal_px;
  // Invert (u, v)(1 + k1 r^2) by fixed-point iteration: it contracts for |k1| r^2 well below
  // one, the only regime in which a first-order model describes a lens.
  double u = ud, v = vd;
  if (camera.k1 != 0) {
    for (int iteration = 0; iteration < 20; ++iteration) {
      const double scale = 1 + camera.k1 * (u * u + v * v);
      const double u_next = ud / scale, v_next = vd / scale;
      const bool converged = std::abs(u_next - u) + std::abs(v_next - v) < 1e-15;
      u = u_next;
      v = v_next;
      if (converged) break;
    }
  }
  return Eigen::Vector3d(u, v, 1).normalized();
}

std::optional<Eigen::Vector2d> pixel_of(const CameraIntrinsics& camera, const Eigen::Vector3d& v) {
  if (!(v.z() > 0)) return std::nullopt;
  const double u = v.x() / v.z(), w = v.y() / v.z();
  const double scale = 1 + camera.k1 * (u * u + w * w);
  return Eigen::Vector2d(camera.cx + camera.focal_px * u * scale,
                         camera.cy + camera.focal_px * w * scale);
}

bool inside(const CameraIntrinsics& camera, const Eigen::Vector2d& pixel, double margin_px) {
  return pixel.x() >= -0.5 + margin_px && pixel.x() <= camera.width - 0.5 - margin_px &&
         pixel.y() >= -0.5 + margin_px && pixel.y() <= camera.height - 0.5 - margin_px;
}

Pointing pointing_of(const Eigen::Quaterniond& q_inertial_from_camera) {
  const Eigen::Matrix3d R = q_inertial_from_camera.normalized().toRotationMatrix();
  const Eigen::Vector3d boresight = R.col(2), up = -R.col(1), left = -R.col(0);
  const Eigen::Vector3d north(0, 0, 1);
  Pointing p;
  p.ra_deg = std::atan2(boresight.y(), boresight.x()) / deg;
  if (p.ra_deg < 0) p.ra_deg += 360;
  p.dec_deg = std::asin(std::clamp(boresight.z(), -1.0, 1.0)) / deg;
  p.roll_deg = std::atan2(left.dot(north), up.dot(north)) / deg;
  if (p.roll_deg < 0) p.roll_deg += 360;
  return p;
}

Eigen::Quaterniond attitude_of(const Pointing& pointing) {
  const double a = pointing.ra_deg * deg, d = pointing.dec_deg * deg;
  const Eigen::Vector3d boresight(std::cos(d) * std::cos(a), std::cos(d) * std::sin(a),
                                  std::sin(d));
  // At roll 0 the image's up is the local north on the sky: the unit vector toward the pole,
  // perpendicular to the boresight; east completes it.
  const Eigen::Vector3d north_on_sky(-std::sin(d) * std::cos(a), -std::sin(d) * std::sin(a),
                                     std::cos(d));
  const Eigen::Vector3d east = north_on_sky.cross(boresight);  // toward the image's left at roll 0
  const double r = pointing.roll_deg * deg;
  // The north pole sits at angle roll from up toward left: up = N cos r - ... solved for up.
  const Eigen::Vector3d up = north_on_sky * std::cos(r) - east * std::sin(r);
  const Eigen::Vector3d left = boresight.cross(up) * -1;
  Eigen::Matrix3d R;
  R.col(0) = -left;
  R.col(1) = -up;
  R.col(2) = boresight;
  return Eigen::Quaterniond(R).normalized();
}

}  // namespace larmor::starcamera
