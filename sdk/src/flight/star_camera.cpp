#include "larmor/flight/star_camera.hpp"

#include <fmt/format.h>

#include <ostream>

namespace larmor {

const std::vector<FlagBit>& camera_frame_flags() {
  static const std::vector<FlagBit> flags{
      {camera_frame_flag::missing, "missing", "the frame's file is not there"},
      {camera_frame_flag::unreadable, "unreadable", "not an image the readers know, or truncated"},
      {camera_frame_flag::saturated, "saturated", "most pixels at the top of the sensor's range"},
      {camera_frame_flag::blank, "blank", "no signal above the noise"},
      {camera_frame_flag::bad_row, "bad_row", "t_rx_s or exposure_s not finite or not positive"},
      {camera_frame_flag::out_of_order, "out_of_order", "t_rx_s not increasing"},
      {camera_frame_flag::too_few_stars, "too_few_stars", "fewer stars than a pattern needs"},
      {camera_frame_flag::no_match, "no_match", "nothing credible matched the catalogue"}};
  return flags;
}

const Schema& CameraFrames::kind_schema() {
  static const Schema schema{
      .name = "CameraFrames",
      .doc =
          "star_camera.csv: the camera's frames (metadata `folder`: where `file` is relative to)",
      .columns = {frame, t_rx_s, file, exposure_s, fov_deg.optional()},
      .flags = camera_frame_flags(),
      .pass_through = true};
  return schema;
}

void CameraImages::write(std::ostream& out) const {
  out << fmt::format("frames: {}\n", images.size());
  if (!images.empty())
    out << fmt::format("width_px: {}\nheight_px: {}\nbits: {}\n", images.front().width,
                       images.front().height, images.front().bits);
}

const Schema& ImageStars::kind_schema() {
  static const Schema schema{
      .name = "ImageStars",
      .doc = "stars extracted from the camera frames, with their catalogue match",
      .columns = {frame, x_px, y_px, sigma_x_px, sigma_y_px, flux, snr, pixels, bsn,
                  residual_arcsec},
      .flags = {},
      .pass_through = true};
  return schema;
}

const Schema& CameraAttitudes::kind_schema() {
  static const Schema schema{
      .name = "CameraAttitudes",
      .doc =
          "the attitude solved per camera frame (q: camera to J2000); solved = 0 with the "
          "reason and flag bits when a frame gave none",
      .columns = {frame,
                  t_rx_s,
                  t_s,
                  solved,
                  mode,
                  reason,
                  ra_deg,
                  dec_deg,
                  roll_deg,
                  sigma_cross_arcsec,
                  sigma_roll_arcsec,
                  q_w,
                  q_x,
                  q_y,
                  q_z,
                  fov_deg,
                  sigma_fov_deg,
                  k1,
                  stars,
                  matched,
                  false_match_probability,
                  rms_residual_arcsec,
                  smear_px},
      .flags = camera_frame_flags(),
      .pass_through = true};
  return schema;
}

const Schema& TruthCamera::kind_schema() {
  static const Schema schema{
      .name = "TruthCamera",
      .doc = "a simulated flight's true camera attitude per frame",
      .columns = {frame, t_s, ra_deg, dec_deg, roll_deg, q_w, q_x, q_y, q_z, rate_deg_per_s,
                  body_q_w.optional(), body_q_x.optional(), body_q_y.optional(),
                  body_q_z.optional(), omega_x_deg_per_s.optional(), omega_y_deg_per_s.optional(),
                  omega_z_deg_per_s.optional()},
      .flags = {},
      .pass_through = true};
  return schema;
}

const Schema& CameraBodyAttitudes::kind_schema() {
  static const Schema schema{
      .name = "CameraBodyAttitudes",
      .doc =
          "the body attitude per camera frame (q: body to J2000), z_B's RA/Dec and the body "
          "rates of a local fit, with sigmas",
      .columns = {frame, t_s, solved, q_w, q_x, q_y, q_z, ra_z_deg, dec_z_deg, sigma_z_arcsec,
                  sigma_about_z_arcsec, omega_x_deg_per_s, omega_y_deg_per_s, omega_z_deg_per_s,
                  sigma_omega_x_deg_per_s, sigma_omega_y_deg_per_s, sigma_omega_z_deg_per_s,
                  rate_frames},
      .flags = camera_frame_flags(),
      .pass_through = true};
  return schema;
}

const Schema& CameraScores::kind_schema() {
  static const Schema schema{
      .name = "CameraScores",
      .doc = "camera attitudes against a simulated flight's truth, per frame",
      .columns = {frame, t_s, solved, wrong, boresight_error_arcsec, roll_error_arcsec, pull_x,
                  pull_y, pull_roll},
      .flags = camera_frame_flags(),
      .pass_through = true};
  return schema;
}

}  // namespace larmor
