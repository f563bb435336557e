#include "larmor/flight/coning.hpp"

namespace larmor {

const Schema& ConingParameters::kind_schema() {
  static const Schema schema{
      .name = "ConingParameters",
      .doc = "coning parameters fitted to theta(t), one row (physics.md sec. 4.3)",
      .columns = {status, omega_theta, rho, rho_rate, t0, theta_c, theta_c_rate, sigma_omega_theta,
                  sigma_rho, sigma_rho_rate, sigma_t0, sigma_theta_c, sigma_theta_c_rate,
                  residual_rms, n_spins},
      .flags = {},
      .pass_through = false};
  return schema;
}

const Schema& ThetaCSeries::kind_schema() {
  static const Schema schema{
      .name = "ThetaCSeries",
      .doc = "theta_c per spin from theta and the coning parameters",
      .columns = {spin, t_mid_s, theta_c, residual},
      .flags = {{theta_c_flag::no_root, "no_root", "the coning equation has no theta_c here"}},
      .pass_through = false};
  return schema;
}

const Schema& ThetaCFit::kind_schema() {
  static const Schema schema{
      .name = "ThetaCFit",
      .doc = "linear fit of theta_c(t) and the modulation left at the coning rate, one row",
      .columns = {theta_c0, theta_c_rate, sigma_theta_c0, sigma_theta_c_rate, rms, modulation,
                  sigma_modulation, modulation_phase, n_spins},
      .flags = {},
      .pass_through = false};
  return schema;
}

}  // namespace larmor
