#pragma once
// The star camera's geometry, shared by extraction, identification, attitude and the frame
// simulator: a pinhole with first-order radial distortion, and the pointing angles of a
// camera attitude (RA, Dec of the boresight and tetra3's roll).
//
// Pixels: x along the column index, y along the row index, (0, 0) the centre of the first
// pixel; the optical centre defaults to the image centre ((W-1)/2, (H-1)/2). Camera frame:
// +z_C the boresight, +x_C toward increasing x, +y_C toward increasing y (so the image's "up",
// toward row 0, is -y_C and its "left" is -x_C).
//
// Distortion acts on the normalised coordinates u = X/Z, v = Y/Z of the ideal pinhole:
// (u_d, v_d) = (u, v) (1 + k1 (u^2 + v^2)), and the pixel is (cx + f u_d, cy + f v_d).

#include <Eigen/Geometry>
#include <optional>

namespace larmor::starcamera {

struct CameraIntrinsics {
  int width = 0, height = 0;  // pixels
  double focal_px = 0;        // focal length in pixels
  double cx = 0, cy = 0;      // optical centre, pixels
  double k1 = 0;              // first-order radial distortion

  // A camera of this size whose horizontal field of view (across the width) is fov_deg.
  static CameraIntrinsics from_fov(int width, int height, double fov_deg, double k1 = 0);
  // The horizontal field of view of this focal length, deg.
  [[nodiscard]] double fov_deg() const;
};

// The unit vector in the camera frame of pixel (x, y), distortion removed.
Eigen::Vector3d camera_vector(const CameraIntrinsics& camera, double x_px, double y_px);
// The pixel of a camera-frame direction; nullopt when it is behind the camera (Z <= 0).
// It may fall outside the image: the caller checks `inside`.
std::optional<Eigen::Vector2d> pixel_of(const CameraIntrinsics& camera, const Eigen::Vector3d& v);
// Whether a pixel position lies on the sensor (within margin_px of its edge or further in).
bool inside(const CameraIntrinsics& camera, const Eigen::Vector2d& pixel, double margin_px = 0);

// RA and Dec of the boresight and tetra3's roll: the angle from the image's up direction
// (-y_C) to the projection of the celestial north pole, counted toward the image's left
// (-x_C), in [0, 360). All in degrees; the attitude is camera to J2000 (v_I = q v_C).
struct Pointing {
  double ra_deg = 0, dec_deg = 0, roll_deg = 0;
};
Pointing pointing_of(const Eigen::Quaterniond& q_inertial_from_camera);
// The inverse of pointing_of.
Eigen::Quaterniond attitude_of(const Pointing& pointing);

}  // namespace larmor::starcamera
