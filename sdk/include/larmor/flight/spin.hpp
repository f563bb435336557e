#pragma once
// Products of the coning-center and spin-phase analyses (physics.md sec. 3, 4.5, 4.6) that more
// than one family reads: the coning center C with the inertial coning rate, the per-spin spin
// phase (the currents read Delta phi_c from it), the rotation angles at a reference time and
// the spin-rate fit.
//
// Without measurable coning (ConingParameters::coning_status upper_limit) the magnetometer
// still fixes CRA + SRA and omega_s + omega_c, not their parts: the columns of the parts are
// NaN, and the SpinFit's polynomial is of omega_s + omega_c (SpinFit::rate says which).

#include <string_view>

#include "larmor/table.hpp"

namespace larmor {

// The coning center C, one row per solution, the least-squares row first (the one downstream
// stages use). Every row gives C and its local direction at t_s; only the least-squares row has
// sigmas, the correlation and the drift rates (NaN, or 0 for the rates, elsewhere).
class ConingCenter : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "ConingCenter";
  static constexpr TextColumn method{"method", "",
                                     "least_squares, intersection_1, intersection_2, touching "
                                     "or trajectory_plane"};
  static constexpr RealColumn t_s{"t_s", "s", "flight time the row's C and direction refer to"};
  static constexpr RealColumn ra{"RA_deg", "deg", "right ascension of C at t_s, J2000"};
  static constexpr RealColumn de{"DE_deg", "deg", "declination of C at t_s, J2000"};
  static constexpr RealColumn ra_of_date{"RA_of_date_deg", "deg", "RA of C, of date"};
  static constexpr RealColumn de_of_date{"DE_of_date_deg", "deg", "declination of C, of date"};
  static constexpr RealColumn zenith{"zenith_angle_deg", "deg",
                                     "zenith angle of C from the geodetic up at the payload"};
  static constexpr RealColumn azimuth{"azimuth_deg", "deg",
                                      "azimuth of C from geodetic north through east"};
  static constexpr RealColumn sigma_ra{"sigma_RA_deg", "deg", "sigma of RA (not RA cos DE)"};
  static constexpr RealColumn sigma_de{"sigma_DE_deg", "deg", "sigma of DE"};
  static constexpr RealColumn corr{"corr_RA_DE", "", "correlation of RA and DE"};
  static constexpr RealColumn ra_rate{"RA_rate_deg_per_s", "deg/s", "drift of RA (0 without)"};
  static constexpr RealColumn de_rate{"DE_rate_deg_per_s", "deg/s", "drift of DE (0 without)"};
  static constexpr RealColumn sigma_ra_rate{"sigma_RA_rate_deg_per_s", "deg/s", "sigma of it"};
  static constexpr RealColumn sigma_de_rate{"sigma_DE_rate_deg_per_s", "deg/s", "sigma of it"};
  static constexpr RealColumn closure{"closure_deg", "deg", "gap of the two cones (0: they meet)"};
  static constexpr RealColumn theta_c2_change{"theta_c2_change_deg", "deg",
                                              "angle(C(t2), u2) - theta_c2 of the row's C"};
  static constexpr RealColumn series_rms{"series_rms_deg", "deg",
                                         "RMS of angle(C, u) - theta_c over the series"};
  static constexpr RealColumn tail_azimuth_rate{
      "phi_c_rate_deg_per_s", "deg/s",
      "mean rate of the model tail's azimuth phi_c about the row's C over the series"};
  static constexpr RealColumn omega_c{
      "omega_c_deg_per_s", "deg/s",
      "inertial coning rate dCRA/dt = omega_theta + dphi_c/dt (NaN without measured coning)"};
  static constexpr RealColumn sigma_omega_c{"sigma_omega_c_deg_per_s", "deg/s",
                                            "sigma of omega_c (that of omega_theta)"};
  static const Schema& kind_schema();

  ConingCenter() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// Per magnetometer maximum: the spin phase and the residual that is Delta phi_c.
class SpinPhase : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "SpinPhase";
  static constexpr IntegerColumn spin{"spin", "", "spin counter"};
  static constexpr RealColumn t_max_s{"t_max_s", "s", "payload time of the maximum"};
  static constexpr RealColumn lambda{"lambda_deg", "deg",
                                     "azimuth of the model field's head about z_B in P"};
  static constexpr RealColumn sra{"SRA_deg", "deg",
                                  "spin rotation angle, unwrapped (NaN at rho = 0)"};
  static constexpr RealColumn cra{"CRA_deg", "deg", "coning rotation angle (NaN at rho = 0)"};
  static constexpr RealColumn cra_plus_sra{"CRA_plus_SRA_deg", "deg", "CRA + SRA, unwrapped"};
  static constexpr RealColumn omega_s{"omega_s_deg_per_s", "deg/s",
                                      "local Euler spin rate (NaN at rho = 0)"};
  static constexpr RealColumn omega_s_plus_omega_c{"omega_s_plus_omega_c_deg_per_s", "deg/s",
                                                   "local rate of CRA + SRA"};
  static constexpr RealColumn timing_correction{"timing_correction_deg", "deg",
                                                "SRA moved by the forward model of T_n"};
  static constexpr RealColumn delta_phi_c{"delta_phi_c_deg", "deg",
                                          "total change of phi_c since t_ref (Fig. 3-11 form)"};
  static constexpr RealColumn model_phi_c{"model_phi_c_deg", "deg",
                                          "the model tail's azimuth about C"};
  static constexpr RealColumn delta_phi_c_corrected{
      "delta_phi_c_corrected_deg", "deg",
      "change of phi_c since t_ref beyond the model's (thesis eq. 3-24)"};
  static const Schema& kind_schema();

  SpinPhase() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// One row: the rotation angles at a reference time (NaN where rho = 0 leaves them undetermined).
class RotationAngles : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "RotationAngles";
  static constexpr RealColumn t_ref_s{"t_ref_s", "s", "the reference time"};
  static constexpr RealColumn cra{"CRA_deg", "deg", "CRA(t_ref) in [0, 360)"};
  static constexpr RealColumn sra{"SRA_deg", "deg", "SRA(t_ref) in [0, 360)"};
  static constexpr RealColumn cra_plus_sra{"CRA_plus_SRA_deg", "deg",
                                           "(CRA + SRA)(t_ref) in [0, 360)"};
  static constexpr RealColumn omega_s{"omega_s_deg_per_s", "deg/s", "omega_s(t_ref) of the fit"};
  static constexpr RealColumn omega_s_plus_omega_c{"omega_s_plus_omega_c_deg_per_s", "deg/s",
                                                   "(omega_s + omega_c)(t_ref)"};
  static constexpr RealColumn omega_c{"omega_c_deg_per_s", "deg/s", "inertial coning rate used"};
  static constexpr RealColumn t0_s{"t0_s", "s", "the maximum of theta CRA is anchored at"};
  static constexpr RealColumn cra_t0{"CRA_t0_deg", "deg", "CRA(t0) = phi_c(t0) + 90 deg"};
  static constexpr RealColumn phi_c_t0{"phi_c_t0_deg", "deg", "phi_c(t0)"};
  static constexpr IntegerColumn sra_from_spin{"SRA_from_spin", "",
                                               "the maximum SRA(t_ref) is propagated from"};
  static const Schema& kind_schema();

  RotationAngles() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

namespace spin_rate {
inline constexpr std::string_view omega_s = "omega_s";
inline constexpr std::string_view omega_s_plus_omega_c = "omega_s_plus_omega_c";  // rho = 0
}  // namespace spin_rate

// One row: the polynomial fit omega_s(t) = a0 + a1 t + a2 t^2 of the per-spin spin rates.
class SpinFit : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "SpinFit";
  static constexpr TextColumn rate{"rate", "",
                                   "what the polynomial fits: omega_s, or omega_s_plus_omega_c "
                                   "when the coning is not measured"};
  static constexpr IntegerColumn degree{"degree", "", "polynomial degree (0 to 2)"};
  static constexpr RealColumn a0{"omega_s_a0_deg_per_s", "deg/s", "omega_s at t = 0"};
  static constexpr RealColumn a1{"omega_s_a1_deg_per_s2", "deg/s^2", "linear coefficient"};
  static constexpr RealColumn a2{"omega_s_a2_deg_per_s3", "deg/s^3", "quadratic coefficient"};
  static constexpr RealColumn sigma_a0{"sigma_omega_s_a0_deg_per_s", "deg/s", "sigma of a0"};
  static constexpr RealColumn sigma_a1{"sigma_omega_s_a1_deg_per_s2", "deg/s^2", "sigma of a1"};
  static constexpr RealColumn sigma_a2{"sigma_omega_s_a2_deg_per_s3", "deg/s^3", "sigma of a2"};
  static constexpr RealColumn residual_rms{"residual_rms_deg_per_s", "deg/s",
                                           "RMS of the per-spin rates about the fit"};
  static constexpr RealColumn phase_residual_rms{"phase_residual_rms_deg", "deg",
                                                 "RMS of the spin phase about the fit's integral"};
  static constexpr RealColumn fit_begin{"fit_begin_s", "s", "first spin time used"};
  static constexpr RealColumn fit_end{"fit_end_s", "s", "last spin time used"};
  static constexpr IntegerColumn intervals{"intervals", "", "spin intervals used"};
  static constexpr IntegerColumn uncorrected_spins{"uncorrected_spins", "",
                                                   "spins without the peak-timing correction"};
  static const Schema& kind_schema();

  SpinFit() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

}  // namespace larmor
