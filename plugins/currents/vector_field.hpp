#pragma once
// The magnetometer as a vector instrument (physics.md sec. 4.2, 4.5): what currents.vector_field
// writes per spin and what currents.vector_sheets reads back, declared once, and the per-spin
// geometry both stages use.
//
// Frames: I inertial (J2000); P the precessing, non-spinning frame of the star attitude (z_P =
// z_B, physics.md sec. 4.5); NED the local geodetic north, east, down at the payload. Angles in
// rad in code, deg in the table.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "larmor/schema.hpp"
#include "larmor/table.hpp"

namespace larmor::currents::vector {

inline constexpr IntegerColumn spin{"spin", "", "spin counter"};
inline constexpr RealColumn t_max_s{"t_max_s", "s", "payload time of the maximum T_n"};
inline constexpr RealColumn t_mid_s{"t_mid_s", "s", "spin midpoint, where Bg and theta refer"};
inline constexpr RealColumn Bg_nT{"Bg_nT", "nT", "per-spin |B| at t_mid_s (flight.yaml's bias)"};
inline constexpr RealColumn theta_deg{"theta_deg", "deg",
                                      "per-spin angle z_B to the field's tail at t_mid_s"};
inline constexpr RealColumn lambda_deg{
    "lambda_deg", "deg",
    "azimuth of the field's head about z_B in P at T_n: star SRA + alpha_bias, timing-corrected"};
inline constexpr RealColumn B_I_x_nT{"B_I_x_nT", "nT", "measured field at T_n, I x (J2000)"};
inline constexpr RealColumn B_I_y_nT{"B_I_y_nT", "nT", "measured field at T_n, I y"};
inline constexpr RealColumn B_I_z_nT{"B_I_z_nT", "nT", "measured field at T_n, I z"};
inline constexpr RealColumn B_north_nT{"B_north_nT", "nT", "measured field at T_n, north"};
inline constexpr RealColumn B_east_nT{"B_east_nT", "nT", "measured field at T_n, east"};
inline constexpr RealColumn B_down_nT{"B_down_nT", "nT", "measured field at T_n, down"};
inline constexpr RealColumn model_north_nT{"model_north_nT", "nT", "model field at T_n, north"};
inline constexpr RealColumn model_east_nT{"model_east_nT", "nT", "model field at T_n, east"};
inline constexpr RealColumn model_down_nT{"model_down_nT", "nT", "model field at T_n, down"};
inline constexpr RealColumn dB_north_nT{"dB_north_nT", "nT",
                                        "measured - model at T_n, north (vector perturbation)"};
inline constexpr RealColumn dB_east_nT{"dB_east_nT", "nT", "measured - model at T_n, east"};
inline constexpr RealColumn dB_down_nT{"dB_down_nT", "nT", "measured - model at T_n, down"};

inline const Schema& vector_field_schema() {
  static const Schema s{
      .name = "VectorField",
      .doc =
          "per spin: the field vector from the magnetometer with the star attitude, the model "
          "field and the residual (currents.vector_field)",
      .columns = {spin, t_max_s, t_mid_s, Bg_nT, theta_deg, lambda_deg, B_I_x_nT, B_I_y_nT,
                  B_I_z_nT, B_north_nT, B_east_nT, B_down_nT, model_north_nT, model_east_nT,
                  model_down_nT, dB_north_nT, dB_east_nT, dB_down_nT},
      .flags = {},
      .pass_through = false};
  return s;
}

// The field's head in P from its magnitude, theta (to the TAIL, from z_B) and lambda (the
// head's azimuth about z_B in P): the head is at 180 deg - theta from z_B.
inline Eigen::Vector3d field_in_precessing_frame(double Bg_nT, double theta, double lambda) {
  return Bg_nT * Eigen::Vector3d(std::sin(theta) * std::cos(lambda),
                                 std::sin(theta) * std::sin(lambda), -std::cos(theta));
}

// What one spin's counts fix independently of the assumed bias (physics.md sec. 4.2), as the
// largest and smallest |B + b| over the spin (nT): X = |B + b|^2 at the peak, X (1 - k^2) at the
// trough, with the transverse parts of B and b parallel and antiparallel. `transverse` and
// `axial` are the field head's components perpendicular to and along z_B; the bias b^B =
// B0 (.. cos gamma transverse .., -sin gamma along z_B).
struct SpinExtremes {
  double largest_nT = 0, smallest_nT = 0;
};
inline SpinExtremes spin_extremes(double transverse_nT,
                                  double axial_nT,
                                  double B0_nT,
                                  double gamma) {
  const double bias_transverse = B0_nT * std::cos(gamma);
  const double along = axial_nT - B0_nT * std::sin(gamma);
  return {std::hypot(transverse_nT + bias_transverse, along),
          std::hypot(transverse_nT - bias_transverse, along)};
}
// The same from a per-spin (Bg, theta) inverted with a given bias: transverse Bg sin(theta),
// axial -Bg cos(theta) (theta to the tail).
inline SpinExtremes spin_extremes_of_inversion(double Bg_nT,
                                               double theta,
                                               double B0_nT,
                                               double gamma) {
  return spin_extremes(Bg_nT * std::sin(theta), -Bg_nT * std::cos(theta), B0_nT, gamma);
}

// The inverse: the (Bg, theta) an inversion with bias (B0, gamma) finds for given extremes, on
// the branch whose axial part |B + b| lies below the bias's (the field's tail within 90 deg of
// z_B, as in 1978). Used to make data from the forward model in tests.
struct InvertedSpin {
  double Bg_nT = 0, theta = 0;
};
inline InvertedSpin invert_spin_extremes(const SpinExtremes& extremes, double B0_nT, double gamma) {
  const double bias_transverse = B0_nT * std::cos(gamma);
  const double Fmax2 = extremes.largest_nT * extremes.largest_nT;
  const double Fmin2 = extremes.smallest_nT * extremes.smallest_nT;
  const double transverse = (Fmax2 - Fmin2) / (4 * bias_transverse);
  const double along2 = Fmax2 - (transverse + bias_transverse) * (transverse + bias_transverse);
  const double axial = B0_nT * std::sin(gamma) - std::sqrt(std::max(0.0, along2));
  return {std::hypot(transverse, axial), std::atan2(transverse, -axial)};
}

}  // namespace larmor::currents::vector
