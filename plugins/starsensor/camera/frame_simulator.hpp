#pragma once
// A star-camera frame simulator: catalogue stars through the pinhole of camera_model.hpp, a
// Gaussian point-spread function, shot and read noise, hot pixels, injected false stars, and
// optionally the smear of a stated body rate over the exposure.

#include <Eigen/Geometry>
#include <cstdint>
#include <random>
#include <vector>

#include "camera_model.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/flight/stars.hpp"

namespace larmor::starcamera {

struct FrameSimulationOptions {
  CameraIntrinsics camera = CameraIntrinsics::from_fov(1024, 768, 12);
  double faintest_V_mag = 6.5;
  double psf_sigma_px = 1.0;
  double exposure_s = 0.05;
  double electrons_per_s_at_V0 = 2e7;  // photometric zero point
  double background_e_per_s = 2000;    // per pixel, sky and dark
  double read_noise_e = 10;
  double gain_e_per_DN = 1;
  int bits = 16;
  int hot_pixels = 20;
  int false_stars = 0;                      // spurious point sources (glints, debris)
  double false_star_brightest_V = 3;        // their magnitudes are uniform from here to faintest
  Eigen::Vector3d rate_rad_per_s{0, 0, 0};  // camera-frame angular rate during the exposure
};

struct SimulatedStar {
  std::int64_t bsn = 0;  // 0: a false star
  double V_mag = 0;
  double x_px = 0, y_px = 0;  // mid-exposure position
};

struct SimulatedFrame {
  CameraImages::Image image;
  std::vector<SimulatedStar> stars;  // on the sensor
};

// q_inertial_from_camera is the attitude at mid-exposure.
SimulatedFrame simulate_frame(const StarCatalogue& catalogue,
                              const Eigen::Quaterniond& q_inertial_from_camera,
                              const FrameSimulationOptions& options,
                              std::mt19937_64& random);

}  // namespace larmor::starcamera
