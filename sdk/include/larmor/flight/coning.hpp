#pragma once
// Products of the coning analysis (physics.md sec. 3, 4.3, 4.6) that more than one family
// reads: the coning parameters from theta(t), theta_c(t) and its fit, the coning center C.
// Written by the magnetometer stages today and by any instrument that measures the same things
// (a fluxgate, a star sensor); read by the spin-phase, comparison and current stages.
//
// Rates. theta(t) is modulated at omega_theta = omega_c - dphi_c/dt: the coning rate seen
// from the field's tail, which itself moves about C. The canonical coning rate omega_c is the
// inertial dCRA/dt (what the simulator's truth and a star sensor give); it needs C and the
// field model, so the coning-center stage reports it.
//
// A flight without measurable coning: `coning_status` is `upper_limit`, rho_deg is the limit
// (the coning half-angle is below it), and every rate and phase of the coning is NaN with
// status undetermined in the stage's quantities. Stages that need omega_c or t_0 check the
// status; the others go on.

#include <string_view>

#include "larmor/table.hpp"

namespace larmor {

namespace coning_status {
inline constexpr std::string_view measured = "measured";
inline constexpr std::string_view upper_limit = "upper_limit";  // rho below rho_deg; no rate
}  // namespace coning_status

// One row: the coning parameters fitted to theta(t).
class ConingParameters : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "ConingParameters";
  static constexpr TextColumn status{"coning_status", "", "measured or upper_limit"};
  static constexpr RealColumn omega_theta{"omega_theta_deg_per_s", "deg/s",
                                          "rate of the theta modulation, omega_c - dphi_c/dt"};
  static constexpr RealColumn rho{"rho_deg", "deg",
                                  "coning half-angle at t = 0 (its upper limit when not measured)"};
  static constexpr RealColumn rho_rate{"rho_rate_deg_per_s", "deg/s", "rate of rho"};
  static constexpr RealColumn t0{"t0_s", "s", "first maximum of theta at or after the first spin"};
  static constexpr RealColumn theta_c{"theta_c_deg", "deg", "theta_c at t = 0"};
  static constexpr RealColumn theta_c_rate{"theta_c_rate_deg_per_s", "deg/s", "rate of theta_c"};
  static constexpr RealColumn sigma_omega_theta{"sigma_omega_theta_deg_per_s", "deg/s",
                                                "sigma of omega_theta"};
  static constexpr RealColumn sigma_rho{"sigma_rho_deg", "deg", "sigma of rho"};
  static constexpr RealColumn sigma_rho_rate{"sigma_rho_rate_deg_per_s", "deg/s",
                                             "sigma of rho_rate"};
  static constexpr RealColumn sigma_t0{"sigma_t0_s", "s", "sigma of t0"};
  static constexpr RealColumn sigma_theta_c{"sigma_theta_c_deg", "deg", "sigma of theta_c"};
  static constexpr RealColumn sigma_theta_c_rate{"sigma_theta_c_rate_deg_per_s", "deg/s",
                                                 "sigma of theta_c_rate"};
  static constexpr RealColumn residual_rms{"residual_rms_deg", "deg", "RMS of theta - model"};
  static constexpr IntegerColumn n_spins{"n_spins", "", "spins used"};
  static const Schema& kind_schema();

  ConingParameters() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
  [[nodiscard]] bool coning_measured() const { return value(status) == coning_status::measured; }
};

namespace theta_c_flag {
inline constexpr std::uint32_t no_root = 1u << 0;  // the coning equation has no theta_c here
}  // namespace theta_c_flag

// theta_c per spin, from theta and the coning parameters.
class ThetaCSeries : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "ThetaCSeries";
  static constexpr IntegerColumn spin{"spin", "", "spin counter"};
  static constexpr RealColumn t_mid_s{"t_mid_s", "s", "payload time of the spin midpoint"};
  static constexpr RealColumn theta_c{"theta_c_deg", "deg", "angle from C to the field's tail"};
  static constexpr RealColumn residual{"residual_deg", "deg", "theta_c minus its linear fit"};
  static const Schema& kind_schema();

  ThetaCSeries() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// One row: the linear fit of theta_c(t) and the modulation left at the coning rate.
class ThetaCFit : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "ThetaCFit";
  static constexpr RealColumn theta_c0{"theta_c0_deg", "deg", "theta_c at t = 0"};
  static constexpr RealColumn theta_c_rate{"theta_c_rate_deg_per_s", "deg/s", "rate of theta_c"};
  static constexpr RealColumn sigma_theta_c0{"sigma_theta_c0_deg", "deg", "sigma of theta_c0"};
  static constexpr RealColumn sigma_theta_c_rate{"sigma_theta_c_rate_deg_per_s", "deg/s",
                                                 "sigma of theta_c_rate"};
  static constexpr RealColumn rms{"rms_deg", "deg", "RMS of theta_c about the line"};
  static constexpr RealColumn modulation{"modulation_deg", "deg",
                                         "amplitude left at the coning rate (NaN without coning)"};
  static constexpr RealColumn sigma_modulation{"sigma_modulation_deg", "deg",
                                               "sigma of the modulation"};
  static constexpr RealColumn modulation_phase{"modulation_phase_deg", "deg",
                                               "phase of the modulation"};
  static constexpr IntegerColumn n_spins{"n_spins", "", "spins used"};
  static const Schema& kind_schema();

  ThetaCFit() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

}  // namespace larmor
