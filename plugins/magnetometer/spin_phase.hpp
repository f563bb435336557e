// The geometry of magnetometer.spin_phase (physics.md sec. 3 and 4.5), header-only so that
// tests check the stage's own formulas against hand-derived cases.
//
// Frames: I inertial (J2000), K coning frame (z_K = C), P the precessing, non-spinning frame
// P = K Rz(CRA - 180 deg) Rx(rho), whose z axis is the spin axis z_B; the body frame is P
// turned by SRA about z_B. Angles in rad.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>

#include "larmor/flight/flight.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/cone.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::magnetometer::spin {

// What T_n (the per-spin field's t_max_s) measures and the bias azimuth: the parameters that
// magnetometer.spin_phase and magnetometer.star_spin_phase share, declared once.
struct PeakTimingParams : ParamGroup {
  using ParamGroup::ParamGroup;
  Param<double> psi0{owner(),
                     {.name = "psi0_deg",
                      .unit = "deg",
                      .doc = "bias azimuth from +y_B (default: flight.yaml magnetometer.bias)",
                      .optional = true,
                      .min = -360.0,
                      .max = 360.0}};
  Param<std::string> t_max_model{
      owner(),
      {.name = "t_max_model",
       .doc = "what t_max_s is, modelled with the forward model: the middle of the high half "
              "above f_ref (as magnetometer.per_spin_elliptic gives it), the peak of f, or "
              "none (SRA = lambda - alpha_bias exactly at t_max_s)",
       .default_value = "high_half_middle",
       .choices = {"high_half_middle", "f_peak", "none"}}};
  Param<double> f_ref{owner(),
                      {.name = "f_ref_Hz",
                       .unit = "Hz",
                       .doc = "RLCD reference level (default: flight.yaml magnetometer.f_ref_Hz)",
                       .optional = true,
                       .min = 0.0}};

  // alpha_bias = 90 deg + psi0 (physics.md sec. 4.5), rad.
  [[nodiscard]] double alpha_bias(const FlightMeta::Magnetometer& magnetometer) const {
    return std::numbers::pi / 2 + psi0.get().value_or(magnetometer.bias.psi0_deg) * units::degree;
  }
  struct Timing {
    std::string model;               // high_half_middle, f_peak or none
    std::optional<double> level_Hz;  // the RLCD level, when known
  };
  // The timing model to use: high_half_middle falls back to f_peak, with a warning, when the
  // RLCD level is neither a parameter nor in flight.yaml.
  [[nodiscard]] Timing timing(const FlightMeta::Magnetometer& magnetometer,
                              StageContext& context) const {
    Timing chosen{t_max_model(), f_ref.get()};
    if (!chosen.level_Hz) chosen.level_Hz = magnetometer.f_ref_Hz;
    if (chosen.model == "high_half_middle" && !chosen.level_Hz) {
      context.warn(
          "t_max_model high_half_middle needs the RLCD level (f_ref_Hz: flight.yaml or the "
          "parameter); modelling T_n as the peak of f instead");
      chosen.model = "f_peak";
    }
    return chosen;
  }
};

// R_IP: precessing-frame components to inertial components, for the coning frame R_IK and
// the coning rotation angle CRA and coning angle rho (rad).
inline Eigen::Matrix3d precessing_to_inertial(const Eigen::Matrix3d& coning_to_inertial,
                                              double coning_rotation,
                                              double coning_angle) {
  return coning_to_inertial * physics::precessing_to_coning({coning_rotation, coning_angle, 0.0});
}

// lambda: azimuth of the field vector's HEAD about z_B, measured in P (rad, (-pi, pi]).
// Because the body frame is P turned by SRA about z_B, the field's body azimuth is
// lambda - SRA, and f peaks where that equals the bias azimuth alpha_bias = 90 deg + psi0:
// SRA(T_n) = lambda(T_n) - alpha_bias (mod 2 pi).
inline double field_azimuth_in_precessing_frame(const Eigen::Vector3d& field_inertial_nT,
                                                const Eigen::Matrix3d& precessing_to_inertial) {
  return physics::azimuth(precessing_to_inertial.transpose() * field_inertial_nT);
}

// CRA at t_0, the time of a maximum of theta = angle(u, z_B).
// In K, u = (sin theta_c cos phi_c, sin theta_c sin phi_c, cos theta_c) and
// z_B = (-sin rho sin CRA, sin rho cos CRA, cos rho), so
//   cos theta = cos theta_c cos rho + sin theta_c sin rho sin(phi_c - CRA).
// theta is largest (theta = theta_c + rho: z_B on the far side of C from u) where
// sin(phi_c - CRA) = -1, i.e. CRA(t_0) = phi_c(t_0) + 90 deg. With CRA = CRA(t_0) +
// omega_c (t - t_0) this is physics.md's cos theta = cos theta_c cos rho -
// sin theta_c sin rho cos(omega_c (t - t_0)). Result wrapped to [0, 2 pi).
inline double coning_rotation_at_theta_maximum(double tail_azimuth_phi_c) {
  return geo::wrap_2pi(tail_azimuth_phi_c + std::numbers::pi / 2);
}

// Bisection for a sign change of g on [a, b]; nullopt when g(a), g(b) have the same sign.
template <class G>
std::optional<double> bisect(G g, double a, double b, int iterations) {
  double ga = g(a);
  const double gb = g(b);
  if (ga * gb > 0) return std::nullopt;
  for (int i = 0; i < iterations; ++i) {
    const double m = 0.5 * (a + b);
    const double gm = g(m);
    if ((gm > 0) == (ga > 0)) {
      a = m;
      ga = gm;
    } else {
      b = m;
    }
  }
  return 0.5 * (a + b);
}

// What the data's T_n is in a forward model f(tau) of the magnetometer frequency near it (tau =
// t - T_n, s): the peak of f, or with level_Hz (the RLCD's f_ref) the middle of the high half
// above it. Returns that time relative to T_n, or nullopt when f has no peak within 2 % of a
// spin of T_n or does not cross the level. Turning the body ahead by eps (or the field's
// azimuth back by eps) moves the pattern earlier by eps / the apparent spin rate, which is how
// magnetometer.spin_phase and magnetometer.star_spin_phase use it.
template <class Frequency>
std::optional<double> modelled_maximum_time(Frequency frequency,
                                            double period_s,
                                            std::optional<double> level_Hz) {
  const double h = 1e-5 * period_s;
  auto slope = [&](double tau) { return frequency(tau + h) - frequency(tau - h); };
  const double reach = 0.02 * period_s;  // 7 deg of spin; the peak moves ~0.05 deg
  const auto peak = bisect(slope, -reach, reach, 40);
  if (!peak || !level_Hz) return peak;
  auto above = [&](double tau) { return frequency(tau) - *level_Hz; };
  const auto up = bisect(above, *peak - 0.5 * period_s, *peak, 50);
  const auto down = bisect(above, *peak, *peak + 0.5 * period_s, 50);
  if (!up || !down) return std::nullopt;
  return 0.5 * (*up + *down);
}

}  // namespace larmor::magnetometer::spin
