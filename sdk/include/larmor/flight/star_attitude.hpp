#pragma once
// Star-sensor results (physics.md sec. 5.1): the identification of each pulse, and the
// attitude fitted to the identified transit times, with its time history and residuals.
// Column names and meanings match the magnetometer's (coning.hpp, spin.hpp) so that the
// summary pairs both instruments' quantities.

#include <string_view>

#include "larmor/table.hpp"

namespace larmor {

// How an identification or attitude came out (the tables' `status` metadata).
namespace star_status {
inline constexpr std::string_view identified = "identified";      // a credible match
inline constexpr std::string_view undetermined = "undetermined";  // no credible match
inline constexpr std::string_view no_star_data = "no star data";  // the flight has none
}  // namespace star_status

// Flag bits of identified pulses.
namespace star_id_flag {
inline constexpr std::uint32_t unmatched = 1u << 0;  // no catalogue star (bsn 0)
inline constexpr std::uint32_t blend = 1u << 1;      // two catalogue transits overlap
inline constexpr std::uint32_t excluded = 1u << 2;   // an input row flagged upstream
}  // namespace star_id_flag

// One row per input pulse: its time and the catalogue star it is, or bsn 0. Metadata:
// `status` (star_status), `false_alarm_probability` of the whole match, `A0` (the fitted
// photometric zero point, detector*s), `spin_period_s`.
class StarIdentification : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "StarIdentification";
  static constexpr RealColumn t_s{"t_s", "s", "payload time of the pulse centre"};
  static constexpr RealColumn sigma_t_s{"sigma_t_s", "s", "one-sigma timing uncertainty"};
  static constexpr RealColumn amplitude{"amplitude", "detector*s", "pulse area"};
  static constexpr RealColumn t_rx_s{"t_rx_s", "s", "receiver time (pulse lists only)"};
  static constexpr IntegerColumn bsn{"bsn", "", "BSC number of the star, 0 for unmatched"};
  static constexpr RealColumn V_mag{"V_mag", "mag", "catalogue V magnitude (empty if unmatched)"};
  static constexpr RealColumn ra_deg{"ra_deg", "deg", "J2000 RA of the star"};
  static constexpr RealColumn de_deg{"de_deg", "deg", "J2000 DE of the star"};
  static constexpr IntegerColumn blend{"blend", "", "1 when another catalogue transit overlaps"};
  static constexpr RealColumn false_alarm_probability{
      "false_alarm_probability", "", "probability that this pulse's match is chance"};
  static const Schema& kind_schema();

  StarIdentification() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// The batch fit, one row (no row when undetermined; metadata `status`). Every value has its
// `sigma_` column; omega_s(t) = a0 + a1 (t - t_ref) + a2 (t - t_ref)^2 + ... (the columns
// present give the degree).
class StarAttitudeParameters : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "StarAttitudeParameters";
  static constexpr RealColumn t_ref_s{"t_ref_s", "s", "reference time"};
  static constexpr RealColumn RA_C_deg{"RA_C_deg", "deg", "RA of C at t_ref_s"};
  static constexpr RealColumn DE_C_deg{"DE_C_deg", "deg", "DE of C at t_ref_s"};
  static constexpr RealColumn RA_C_rate_deg_per_s{"RA_C_rate_deg_per_s", "deg/s", "dRA_C/dt"};
  static constexpr RealColumn DE_C_rate_deg_per_s{"DE_C_rate_deg_per_s", "deg/s", "dDE_C/dt"};
  static constexpr RealColumn omega_c_deg_per_s{"omega_c_deg_per_s", "deg/s", "coning rate"};
  static constexpr RealColumn rho_deg{"rho_deg", "deg", "coning angle at t = 0"};
  static constexpr RealColumn rho_rate_deg_per_s{"rho_rate_deg_per_s", "deg/s", "drho/dt"};
  static constexpr RealColumn CRA_deg{"CRA_deg", "deg", "coning rotation angle at t_ref_s"};
  static constexpr RealColumn SRA_deg{"SRA_deg", "deg", "spin rotation angle at t_ref_s"};
  static constexpr RealColumn CRA_plus_SRA_deg{"CRA_plus_SRA_deg", "deg", "CRA + SRA at t_ref_s"};
  static constexpr RealColumn omega_s_a0_deg_per_s{"omega_s_a0_deg_per_s", "deg/s",
                                                   "spin rate at t_ref_s"};
  static constexpr RealColumn omega_s_a1_deg_per_s2{"omega_s_a1_deg_per_s2", "deg/s^2",
                                                    "spin-rate polynomial, degree 1"};
  static constexpr RealColumn omega_s_a2_deg_per_s3{"omega_s_a2_deg_per_s3", "deg/s^3",
                                                    "spin-rate polynomial, degree 2"};
  static const Schema& kind_schema();

  StarAttitudeParameters() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// The attitude's time history (one row per window or per smoothed step), each value with its
// sigma_ column.
class StarAttitudeHistory : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "StarAttitudeHistory";
  static constexpr RealColumn t_s{"t_s", "s", "flight time"};
  static constexpr RealColumn RA_C_deg{"RA_C_deg", "deg", "RA of C"};
  static constexpr RealColumn DE_C_deg{"DE_C_deg", "deg", "DE of C"};
  static constexpr RealColumn rho_deg{"rho_deg", "deg", "coning angle"};
  static constexpr RealColumn CRA_deg{"CRA_deg", "deg", "coning rotation angle"};
  static constexpr RealColumn SRA_deg{"SRA_deg", "deg", "spin rotation angle"};
  static constexpr RealColumn CRA_plus_SRA_deg{"CRA_plus_SRA_deg", "deg", "CRA + SRA"};
  static constexpr RealColumn omega_s_deg_per_s{"omega_s_deg_per_s", "deg/s", "spin rate"};
  static constexpr RealColumn omega_c_deg_per_s{"omega_c_deg_per_s", "deg/s", "coning rate"};
  static constexpr IntegerColumn transits{"transits", "", "transits that fixed this row"};
  static const Schema& kind_schema();

  StarAttitudeHistory() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// One row per pulse given to the attitude fit.
class StarTransits : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "StarTransits";
  static constexpr RealColumn t_s{"t_s", "s", "payload time of the transit"};
  static constexpr RealColumn t_rx_s{"t_rx_s", "s", "receiver time (empty from the raw stream)"};
  static constexpr IntegerColumn bsn{"bsn", "", "BSC number, 0 if unmatched"};
  static constexpr RealColumn V_mag{"V_mag", "mag", "catalogue V magnitude"};
  static constexpr IntegerColumn blend{"blend", "", "1 when another transit overlaps"};
  static constexpr RealColumn residual_s{"residual_s", "s",
                                         "observed minus fitted transit time (empty if unused)"};
  static const Schema& kind_schema();

  StarTransits() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

}  // namespace larmor
