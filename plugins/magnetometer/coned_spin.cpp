// The exact coned-spin model of coned_spin.hpp.

#include "coned_spin.hpp"

#include <algorithm>

#include "larmor/physics/rlcd.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::magnetometer::coned {

using larmor::units::degree;

double reference_level_Hz(const ConedPayload& p, double fraction) {
  double lo = 0, hi = 1e300;
  const int n = 200;
  for (int i = 0; i <= n; ++i) {
    const double theta = p.theta_c - p.rho + 2 * p.rho * i / n;
    const double X = physics::peak_X_nT2(p.Bg_nT, theta, p.magnetometer.bias);
    const double m = physics::modulus_k2(p.Bg_nT, theta, p.magnetometer.bias);
    hi = std::min(hi, p.magnetometer.K_Hz_per_nT * std::sqrt(X));
    lo = std::max(lo, p.magnetometer.K_Hz_per_nT * std::sqrt(X * (1 - m)));
  }
  if (!(lo < hi))
    throw DataError(fmt::format(
        "no fixed f_ref is crossed by every spin: largest minimum {} Hz >= smallest maximum {} Hz",
        lo, hi));
  return lo + fraction * (hi - lo);
}

ConedSpin coned_spin(const ConedPayload& p, double coning_phase) {
  const double t_target = coning_phase / p.omega_c;
  const Eigen::Vector3d B_K = -p.Bg_nT * p.tail_K();
  const physics::AttitudeAngles at_target{p.coning_rotation(t_target), p.rho, 0.0};
  const Eigen::Vector3d B_P = physics::precessing_to_coning(at_target).transpose() * B_K;
  const double sra_target = physics::azimuth(B_P) - p.magnetometer.bias.azimuth();
  auto f = [&](double t) {
    const physics::AttitudeAngles angles{p.coning_rotation(t), p.rho,
                                         sra_target + p.omega_s * (t - t_target)};
    return p.magnetometer.frequency_Hz(physics::body_to_coning(angles).transpose() * B_K);
  };
  const double T = p.apparent_period_s();
  physics::RlcdSettings settings;
  settings.level_Hz = p.level_Hz;
  settings.reference_frequency_Hz = p.f_R_Hz;
  settings.search_step_s = T / 128;
  settings.t_begin_s = t_target - 0.75 * T;
  settings.t_end_s = t_target + 1.25 * T;
  for (const auto& spin : physics::count_spins(f, settings)) {
    if (spin.t1_s <= t_target && t_target <= spin.t2_s) {
      ConedSpin out;
      out.counts = {spin.R1_real, spin.R2_real, spin.C1_real, spin.C2_real};
      out.t1_s = spin.t1_s;
      out.t2_s = spin.t2_s;
      out.t3_s = spin.t3_s;
      out.t_peak_s = spin.t_peak_s;
      out.t_max_s = spin.t1_s + spin.R1_real / (2 * p.f_R_Hz);
      return out;
    }
  }
  throw DataError(fmt::format("no complete spin around coning phase {} deg (f_ref {} Hz)",
                              coning_phase / degree, p.level_Hz));
}

physics::FieldBranch nearest_branch(const physics::SpinInversion& inversion, double theta) {
  return std::abs(inversion.plus.theta - theta) <= std::abs(inversion.minus.theta - theta)
             ? inversion.plus
             : inversion.minus;
}

}  // namespace larmor::magnetometer::coned
