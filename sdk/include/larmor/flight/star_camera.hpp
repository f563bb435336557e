#pragma once
// Star-camera products (issue 11; the layout is in plugins/starsensor/README.md, "Star camera"):
// the frame list star_camera.csv, frames held in memory by the simulator, the stars extracted
// from each frame, and the attitude solved per frame. Each table declares its columns and flag
// bits as data (schema.hpp).
//
// Pixel coordinates: x_px along the column index, y_px along the row index, (0, 0) the centre
// of the first pixel (OpenCV's convention); the image centre is ((W-1)/2, (H-1)/2). Camera
// frame: +z_C the boresight, +x_C toward increasing x_px, +y_C toward increasing y_px.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "larmor/table.hpp"

namespace larmor {

// Flag bits of frame rows (CameraFrames, CameraAttitudes). Any bit set means the frame gave no
// attitude; `reason` says why in words.
namespace camera_frame_flag {
inline constexpr std::uint32_t missing = 1u << 0;        // listed, but the file is not there
inline constexpr std::uint32_t unreadable = 1u << 1;     // not an image, or truncated
inline constexpr std::uint32_t saturated = 1u << 2;      // most pixels at the top of the range
inline constexpr std::uint32_t blank = 1u << 3;          // no signal above the noise
inline constexpr std::uint32_t bad_row = 1u << 4;        // time or exposure not finite/positive
inline constexpr std::uint32_t out_of_order = 1u << 5;   // t_rx_s not increasing
inline constexpr std::uint32_t too_few_stars = 1u << 6;  // fewer stars than a pattern needs
inline constexpr std::uint32_t no_match = 1u << 7;       // nothing credible matched
}  // namespace camera_frame_flag

// The flag bits above, as schema data (shared by the frame and attitude tables).
const std::vector<FlagBit>& camera_frame_flags();

// star_camera.csv: frame, t_rx_s (mid-exposure, receiver time), file (relative to the flight
// folder, metadata `folder`), exposure_s, optionally fov_deg; other columns are passed on.
class CameraFrames : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "CameraFrames";
  static constexpr IntegerColumn frame{"frame", "", "frame number"};
  static constexpr RealColumn t_rx_s{"t_rx_s", "s", "receiver time of mid-exposure"};
  static constexpr TextColumn file{"file", "", "image file, relative to the flight folder"};
  static constexpr RealColumn exposure_s{"exposure_s", "s", "exposure time"};
  static constexpr RealColumn fov_deg{"fov_deg", "deg", "horizontal field of view, if known"};
  static const Schema& kind_schema();

  CameraFrames() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// Frames made in memory (the simulator's), one per CameraFrames row, in the same order. A
// frame read from disk never passes through this. In a run folder it is a short YAML summary.
class CameraImages : public Product {
 public:
  using Base = Product;
  static constexpr std::string_view kind = "CameraImages";
  struct Image {
    int width = 0, height = 0;
    int bits = 16;                      // 8 or 16: the sensor's range is 2^bits - 1
    std::vector<std::uint16_t> pixels;  // row-major, width * height
  };
  std::vector<Image> images;

  [[nodiscard]] std::string_view product_kind() const override { return kind; }
  void write(std::ostream& out) const override;  // YAML: frames, size, bits
  [[nodiscard]] std::string_view file_extension() const override { return "yaml"; }
};

// Stars extracted from the frames, one row per star, frames in order. bsn and residual_arcsec
// are filled by identification (0 and empty when unmatched).
class ImageStars : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "ImageStars";
  static constexpr IntegerColumn frame{"frame", "", "frame number"};
  static constexpr RealColumn x_px{"x_px", "px", "centroid column (mid-exposure)"};
  static constexpr RealColumn y_px{"y_px", "px", "centroid row (mid-exposure)"};
  static constexpr RealColumn sigma_x_px{"sigma_x_px", "px", "one-sigma centroid error"};
  static constexpr RealColumn sigma_y_px{"sigma_y_px", "px", "one-sigma centroid error"};
  static constexpr RealColumn flux{"flux", "DN", "background-subtracted sum"};
  static constexpr RealColumn snr{"snr", "", "signal-to-noise ratio of the sum"};
  static constexpr IntegerColumn pixels{"pixels", "", "pixels above the threshold"};
  static constexpr IntegerColumn bsn{"bsn", "", "BSC number of the matched star, 0 if none"};
  static constexpr RealColumn residual_arcsec{"residual_arcsec", "arcsec",
                                              "observed minus fitted direction"};
  static const Schema& kind_schema();

  ImageStars() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// The attitude of each frame. q_* is the rotation from the camera frame to J2000 (v_I = q v_C).
// RA/Dec are the boresight's; roll is tetra3's (the rotation of the image's up direction, -y_C,
// from the direction of the celestial north pole, deg). A frame that did not solve has
// solved = 0, the reason, flag bits, and empty attitude columns.
class CameraAttitudes : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "CameraAttitudes";
  static constexpr IntegerColumn frame{"frame", "", "frame number"};
  static constexpr RealColumn t_rx_s{"t_rx_s", "s", "receiver time of mid-exposure"};
  static constexpr RealColumn t_s{"t_s", "s", "payload time of mid-exposure"};
  static constexpr IntegerColumn solved{"solved", "", "1 when the frame gave an attitude"};
  static constexpr TextColumn mode{"mode", "", "lost_in_space or tracking"};
  static constexpr TextColumn reason{"reason", "", "why the frame did not solve"};
  static constexpr RealColumn ra_deg{"ra_deg", "deg", "J2000 RA of the boresight"};
  static constexpr RealColumn dec_deg{"dec_deg", "deg", "J2000 Dec of the boresight"};
  static constexpr RealColumn roll_deg{"roll_deg", "deg", "roll (tetra3's definition)"};
  static constexpr RealColumn sigma_cross_arcsec{"sigma_cross_arcsec", "arcsec",
                                                 "one-sigma boresight error, per axis"};
  static constexpr RealColumn sigma_roll_arcsec{"sigma_roll_arcsec", "arcsec",
                                                "one-sigma roll error"};
  static constexpr RealColumn q_w{"q_w", "", "camera-to-J2000 quaternion, scalar"};
  static constexpr RealColumn q_x{"q_x", "", "camera-to-J2000 quaternion, x"};
  static constexpr RealColumn q_y{"q_y", "", "camera-to-J2000 quaternion, y"};
  static constexpr RealColumn q_z{"q_z", "", "camera-to-J2000 quaternion, z"};
  static constexpr RealColumn fov_deg{"fov_deg", "deg", "fitted horizontal field of view"};
  static constexpr RealColumn sigma_fov_deg{"sigma_fov_deg", "deg", "one-sigma fov error"};
  static constexpr RealColumn k1{"k1", "", "fitted first-order radial distortion (0 if off)"};
  static constexpr IntegerColumn stars{"stars", "", "stars extracted"};
  static constexpr IntegerColumn matched{"matched", "", "stars matched to the catalogue"};
  static constexpr RealColumn false_match_probability{"false_match_probability", "",
                                                      "probability that the match is chance"};
  static constexpr RealColumn rms_residual_arcsec{"rms_residual_arcsec", "arcsec",
                                                  "RMS of the matched stars' residuals"};
  static constexpr RealColumn smear_px{"smear_px", "px", "streak length assumed in extraction"};
  static const Schema& kind_schema();

  CameraAttitudes() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// A simulated flight's camera truth, one row per frame: the true camera-to-J2000 quaternion at
// mid-exposure and the true body rates.
class TruthCamera : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "TruthCamera";
  static constexpr IntegerColumn frame{"frame", "", "frame number"};
  static constexpr RealColumn t_s{"t_s", "s", "payload time of mid-exposure"};
  static constexpr RealColumn ra_deg{"ra_deg", "deg", "true boresight RA"};
  static constexpr RealColumn dec_deg{"dec_deg", "deg", "true boresight Dec"};
  static constexpr RealColumn roll_deg{"roll_deg", "deg", "true roll (tetra3's definition)"};
  static constexpr RealColumn q_w{"q_w", "", "true camera-to-J2000 quaternion, scalar"};
  static constexpr RealColumn q_x{"q_x", "", "true camera-to-J2000 quaternion, x"};
  static constexpr RealColumn q_y{"q_y", "", "true camera-to-J2000 quaternion, y"};
  static constexpr RealColumn q_z{"q_z", "", "true camera-to-J2000 quaternion, z"};
  static constexpr RealColumn rate_deg_per_s{"rate_deg_per_s", "deg/s", "true body rate"};
  // Optional (issue 11, despun flight): the true body-to-J2000 quaternion from the attitude
  // model itself, and the true body rate vector in body components.
  static constexpr RealColumn body_q_w{"body_q_w", "", "true body-to-J2000 quaternion, scalar"};
  static constexpr RealColumn body_q_x{"body_q_x", "", "true body-to-J2000 quaternion, x"};
  static constexpr RealColumn body_q_y{"body_q_y", "", "true body-to-J2000 quaternion, y"};
  static constexpr RealColumn body_q_z{"body_q_z", "", "true body-to-J2000 quaternion, z"};
  static constexpr RealColumn omega_x_deg_per_s{"omega_x_deg_per_s", "deg/s",
                                                "true body rate about x_B"};
  static constexpr RealColumn omega_y_deg_per_s{"omega_y_deg_per_s", "deg/s",
                                                "true body rate about y_B"};
  static constexpr RealColumn omega_z_deg_per_s{"omega_z_deg_per_s", "deg/s",
                                                "true body rate about z_B"};
  static const Schema& kind_schema();

  TruthCamera() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// The body attitude per camera frame (starsensor.camera_history): the camera attitude turned
// into the body frame through flight.yaml's star_camera.q_body_from_camera, with the body
// rates of a local fit over neighbouring frames. q_* maps body to J2000 (v_I = q v_B). A frame
// that did not solve keeps its row with solved = 0, its flag bits and empty attitude cells.
class CameraBodyAttitudes : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "CameraBodyAttitudes";
  static constexpr IntegerColumn frame{"frame", "", "frame number"};
  static constexpr RealColumn t_s{"t_s", "s", "payload time of mid-exposure"};
  static constexpr IntegerColumn solved{"solved", "", "1 when the frame gave an attitude"};
  static constexpr RealColumn q_w{"q_w", "", "body-to-J2000 quaternion, scalar"};
  static constexpr RealColumn q_x{"q_x", "", "body-to-J2000 quaternion, x"};
  static constexpr RealColumn q_y{"q_y", "", "body-to-J2000 quaternion, y"};
  static constexpr RealColumn q_z{"q_z", "", "body-to-J2000 quaternion, z"};
  static constexpr RealColumn ra_z_deg{"ra_z_deg", "deg", "J2000 RA of the body axis z_B"};
  static constexpr RealColumn dec_z_deg{"dec_z_deg", "deg", "J2000 Dec of the body axis z_B"};
  static constexpr RealColumn sigma_z_arcsec{"sigma_z_arcsec", "arcsec",
                                             "one-sigma error of z_B's direction, per axis"};
  static constexpr RealColumn sigma_about_z_arcsec{"sigma_about_z_arcsec", "arcsec",
                                                   "one-sigma error of the rotation about z_B"};
  static constexpr RealColumn omega_x_deg_per_s{"omega_x_deg_per_s", "deg/s",
                                                "body rate about x_B (local fit)"};
  static constexpr RealColumn omega_y_deg_per_s{"omega_y_deg_per_s", "deg/s",
                                                "body rate about y_B (local fit)"};
  static constexpr RealColumn omega_z_deg_per_s{"omega_z_deg_per_s", "deg/s",
                                                "body rate about z_B (local fit)"};
  static constexpr RealColumn sigma_omega_x_deg_per_s{"sigma_omega_x_deg_per_s", "deg/s",
                                                      "one-sigma error of omega_x"};
  static constexpr RealColumn sigma_omega_y_deg_per_s{"sigma_omega_y_deg_per_s", "deg/s",
                                                      "one-sigma error of omega_y"};
  static constexpr RealColumn sigma_omega_z_deg_per_s{"sigma_omega_z_deg_per_s", "deg/s",
                                                      "one-sigma error of omega_z"};
  static constexpr IntegerColumn rate_frames{"rate_frames", "",
                                             "solved frames in the rate fit (0: no rate)"};
  static const Schema& kind_schema();

  CameraBodyAttitudes() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// A simulated flight's camera attitudes against the truth (starsensor.camera_scores), one row
// per frame: the boresight's angular error, the roll error (signed, about the boresight), and
// the errors over the stated sigmas (pulls) along x_C, y_C and about z_C. Unsolved frames have
// solved = 0 and empty errors.
class CameraScores : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "CameraScores";
  static constexpr IntegerColumn frame{"frame", "", "frame number"};
  static constexpr RealColumn t_s{"t_s", "s", "payload time of mid-exposure"};
  static constexpr IntegerColumn solved{"solved", "", "1 when the frame gave an attitude"};
  static constexpr IntegerColumn wrong{"wrong", "",
                                       "1 when the boresight is further off than the limit"};
  static constexpr RealColumn boresight_error_arcsec{"boresight_error_arcsec", "arcsec",
                                                     "angle between solved and true boresight"};
  static constexpr RealColumn roll_error_arcsec{"roll_error_arcsec", "arcsec",
                                                "solved minus true rotation about the boresight"};
  static constexpr RealColumn pull_x{"pull_x", "", "error about x_C over sigma_cross"};
  static constexpr RealColumn pull_y{"pull_y", "", "error about y_C over sigma_cross"};
  static constexpr RealColumn pull_roll{"pull_roll", "", "error about z_C over sigma_roll"};
  static const Schema& kind_schema();

  CameraScores() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

}  // namespace larmor
