#pragma once
// Star extraction from one frame with OpenCV (plugins/starsensor/README.md, "Star camera"):
// background estimation and subtraction, a threshold in sigmas of a robust noise estimate,
// connected components, intensity-weighted centroids with sigmas, and rejection of hot pixels
// and of blobs too large or too elongated for a star. A known smear (the streak a star draws
// over the exposure) widens the detection kernel and the acceptable blob shape; the centroid of
// a streak is its mid-exposure point.

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "camera_model.hpp"

namespace larmor::starcamera {

struct ExtractionOptions {
  double threshold_sigma = 5;       // detection threshold over the background, in noise sigmas
  int background_cell_px = 64;      // scale of the background estimate
  int min_pixels = 2;               // a blob of fewer pixels above threshold is a noise spike
  int max_pixels = 1000;            // a larger blob is not a star (before smear)
  double max_elongation = 3;        // major/minor axis ratio of a star's blob (before smear)
  Eigen::Vector2d smear_px{0, 0};   // a star's streak over the exposure, pixels (x, y)
  std::size_t max_stars = 50;       // the brightest kept
  double saturated_fraction = 0.5;  // a frame with more pixels at full scale is saturated
  // Added by camextract:
  double psf_sigma_px = 1.0;  // Gaussian sigma of the detection (matched) filter, pixels
  double max_sigma_px = 5;  // a blob wider than this (rms, minor axis, smear removed) is not a star
  // A pixel above threshold with at most one of its 8 neighbours above this fraction of it is a
  // hot pixel (a star spreads over its neighbours; one sharper than ~0.4 px sigma would not).
  double hot_pixel_neighbour_fraction = 0.1;
  // Sensor gain, electrons per DN: adds each star pixel's shot noise to the centroid sigmas.
  // 0 = unknown: only the measured background noise (read noise + sky shot noise) is used,
  // which underestimates the sigmas of stars much brighter than the sky.
  double gain_e_per_dn = 0;
  double min_snr = 5;  // a blob whose background-subtracted sum has a lower SNR is noise
};

struct ExtractedStar {
  double x_px = 0, y_px = 0;              // mid-exposure centroid
  double sigma_x_px = 0, sigma_y_px = 0;  // one-sigma centroid errors
  double flux = 0;                        // background-subtracted sum, DN
  double snr = 0;                         // of the sum
  int pixels = 0;                         // above threshold
  bool on_edge = false;                   // the centroid window was cut by the frame's edge
};

struct FrameExtraction {
  std::vector<ExtractedStar> stars;  // brightest first
  double background = 0;             // median background, DN
  double noise_sigma = 0;            // robust per-pixel noise, DN (median over the frame)
  std::uint32_t flags = 0;           // camera_frame_flag::saturated / blank (/ unreadable)
  std::string reason;                // empty when the frame is usable
  int hot_pixels = 0;                // single-pixel spikes rejected
  int rejected_blobs = 0;  // too small (a noise spike), too faint (min_snr), large or elongated
};

// image: CV_8UC1 or CV_16UC1 (another type is flagged unreadable); bits its full scale, 2^bits - 1
// (8 or 16, or e.g. 12 for a 12-bit sensor in a 16-bit container). Never throws. The buffers
// are kept per thread between calls (thread-safe; a frame's float images are megabytes).
FrameExtraction extract_stars(const cv::Mat& image, int bits, const ExtractionOptions& options);

// The streak a star draws over an exposure while the camera turns at a constant rate: the
// pixel at the end of the exposure minus the pixel at its start (so mid-exposure is the
// streak's midpoint). rate_camera_rad_s is the camera's angular velocity relative to the
// stars, in the camera frame (e.g. the previous frame's solved rate). Extraction takes one
// smear per frame; at_px defaults to the image centre (a roll rate, about +z_C, adds a
// rotation about the centre that grows toward the edges: 0.5 deg/s over 50 ms moves a star
// 640 px from the centre by 0.3 px).
Eigen::Vector2d smear_px(const CameraIntrinsics& camera,
                         const Eigen::Vector3d& rate_camera_rad_s,
                         double exposure_s,
                         std::optional<Eigen::Vector2d> at_px = std::nullopt);

}  // namespace larmor::starcamera
