#include "larmor/flight/spin.hpp"

namespace larmor {

const Schema& ConingCenter::kind_schema() {
  static const Schema schema{
      .name = "ConingCenter",
      .doc =
          "the coning center C from theta_c and a field model, one row per solution, "
          "least squares first, with the inertial coning rate (physics.md sec. 3, 4.6)",
      .columns = {method,
                  t_s,
                  ra,
                  de,
                  ra_of_date,
                  de_of_date,
                  zenith,
                  azimuth,
                  sigma_ra,
                  sigma_de,
                  corr,
                  ra_rate,
                  de_rate,
                  sigma_ra_rate,
                  sigma_de_rate,
                  closure,
                  theta_c2_change,
                  series_rms,
                  tail_azimuth_rate,
                  omega_c,
                  sigma_omega_c},
      .flags = {},
      .pass_through = false};
  return schema;
}

const Schema& SpinPhase::kind_schema() {
  static const Schema schema{
      .name = "SpinPhase",
      .doc =
          "spin phase per magnetometer maximum and the residual Delta phi_c (physics.md "
          "sec. 4.5)",
      .columns = {spin, t_max_s, lambda, sra, cra, cra_plus_sra, omega_s, omega_s_plus_omega_c,
                  timing_correction, delta_phi_c, model_phi_c, delta_phi_c_corrected},
      .flags = {},
      .pass_through = false};
  return schema;
}

const Schema& RotationAngles::kind_schema() {
  static const Schema schema{
      .name = "RotationAngles",
      .doc = "CRA and SRA at a reference time, one row (physics.md sec. 4.5)",
      .columns = {t_ref_s, cra, sra, cra_plus_sra, omega_s, omega_s_plus_omega_c, omega_c, t0_s,
                  cra_t0, phi_c_t0, sra_from_spin},
      .flags = {},
      .pass_through = false};
  return schema;
}

const Schema& SpinFit::kind_schema() {
  static const Schema schema{
      .name = "SpinFit",
      .doc =
          "polynomial fit of the spin rate omega_s(t), one row (physics.md sec. 4.5); the "
          "coefficients above `degree` are absent",
      .columns = {rate, degree, a0, a1.optional(), a2.optional(), sigma_a0, sigma_a1.optional(),
                  sigma_a2.optional(), residual_rms, phase_residual_rms, fit_begin, fit_end,
                  intervals, uncorrected_spins},
      .flags = {},
      .pass_through = false};
  return schema;
}

}  // namespace larmor
