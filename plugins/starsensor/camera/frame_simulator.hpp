#pragma once
// A star-camera frame simulator: catalogue stars through the pinhole of camera_model.hpp, a
// Gaussian point-spread function, shot and read noise, hot pixels, injected false stars, and
// optionally the smear of a stated body rate over the exposure.
//
// The defaults are a small star camera (12 deg across 1024x768, 50 ms): a V 6.5 star centred
// on a pixel peaks about 8.5 sigma of the background noise over the background and its sum has
// an SNR of about 14 (plugins/starsensor/README.md, "Star camera: the frame simulator", gives
// the table per magnitude).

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
  double electrons_per_s_at_V0 = 5e6;  // photometric zero point
  double background_e_per_s = 200;     // per pixel, sky and dark
  double read_noise_e = 10;
  double gain_e_per_DN = 1;
  double bias_DN = 100;  // the pedestal the read-out adds, so the noise is not clipped at 0
  int bits = 16;
  int hot_pixels = 20;
  // Hot pixels are defects of the sensor: their places and levels come from this seed, not
  // from the frame's random engine, so that every frame of a camera shows the same ones.
  std::uint64_t hot_pixel_seed = 20190729;
  double hot_pixel_min_fraction = 0.2;      // their level: uniform from this fraction of full
                                            // scale to full scale, over the bias
  int false_stars = 0;                      // spurious point sources (glints, debris)
  double false_star_brightest_V = 3;        // their magnitudes are uniform from here to faintest
  Eigen::Vector3d rate_rad_per_s{0, 0, 0};  // camera-frame angular rate during the exposure
};

struct SimulatedStar {
  std::int64_t bsn = 0;  // 0: a false star
  double V_mag = 0;
  double x_px = 0, y_px = 0;  // mid-exposure position
  double electrons = 0;       // the star's total signal over the exposure
};

struct SimulatedFrame {
  CameraImages::Image image;
  std::vector<SimulatedStar> stars;         // on the sensor
  std::vector<Eigen::Vector2i> hot_pixels;  // (x, y) of each hot pixel
};

// q_inertial_from_camera is the attitude at mid-exposure. The attitude at time tau from
// mid-exposure is q_inertial_from_camera * exp(rate_rad_per_s tau).
SimulatedFrame simulate_frame(const StarCatalogue& catalogue,
                              const Eigen::Quaterniond& q_inertial_from_camera,
                              const FrameSimulationOptions& options,
                              std::mt19937_64& random);

// The streak (x, y) in pixels that a star at the optical centre draws over an exposure at a
// camera-frame rate: f T (-rate_y, rate_x) to first order (what extraction's smear_px takes).
Eigen::Vector2d central_streak_px(const CameraIntrinsics& camera,
                                  const Eigen::Vector3d& rate_rad_per_s,
                                  double exposure_s);

}  // namespace larmor::starcamera
