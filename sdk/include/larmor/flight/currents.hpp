#pragma once
// Field-aligned sheet currents (physics.md sec. 6): the sheets a simulator placed (truth) and
// the sheets a reduction found, one row per sheet, with their uncertainties as columns.

#include <cstdint>
#include <string_view>

#include "larmor/table.hpp"

namespace larmor {

// Where a sheet estimate comes from (the `source` column).
namespace sheet_source {
inline constexpr std::string_view magnetometer = "magnetometer";  // magnetometer-only Delta phi_c
inline constexpr std::string_view star_sensor = "star_sensor";    // Delta phi_c, star spin phase
inline constexpr std::string_view vector = "vector";  // the magnetometer as a vector instrument
}  // namespace sheet_source

// Flag bits of a found sheet. A flagged row is still written, with the reason in `reason`.
namespace sheet_flag {
inline constexpr std::uint32_t along_field = 1u << 0;      // beta near -I: J undetermined
inline constexpr std::uint32_t not_significant = 1u << 1;  // |J| below the detection rule
inline constexpr std::uint32_t gap = 1u << 2;              // the segment spans a gap in the data
inline constexpr std::uint32_t not_converged = 1u << 3;    // the fit did not converge
inline constexpr std::uint32_t at_data_edge = 1u << 4;     // entry or exit at the data's edge
}  // namespace sheet_flag

// One row per sheet a simulation placed (simulation.flight's `truth_sheets`, and
// telemetry.flight_folder's from truth_params.yaml's `perturbations`). Empty for a real flight.
class TruthSheets : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "TruthSheets";
  static constexpr RealColumn t_enter_s{"t_enter_s", "s", "flight time the payload enters it"};
  static constexpr RealColumn t_exit_s{"t_exit_s", "s", "flight time the payload leaves it"};
  static constexpr RealColumn J_A_per_m2{"J_A_per_m2", "A/m^2",
                                         "current density along the field, positive upward"};
  static constexpr RealColumn orientation_deg{
      "orientation_deg", "deg", "elongation from magnetic east-west, clockwise from above"};
  static constexpr RealColumn thickness_m{"thickness_m", "m", "w, across the sheet"};
  static constexpr RealColumn jump_nT{"jump_nT", "nT", "mu0 J w, the full change across it"};
  static const Schema& kind_schema();

  TruthSheets() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// One row per sheet found (or segment examined and flagged). Every fitted value has its
// `sigma_` column; a value a method does not fit (orientation from Delta phi_c) is empty (NaN
// in memory). Metadata: `method`, `rule` (how segments were found), and any `status`.
class Sheets : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "Sheets";
  static constexpr TextColumn source{"source", "",
                                     "magnetometer, star_sensor or vector (sheet_source)"};
  static constexpr RealColumn t_enter_s{"t_enter_s", "s", "flight time of entry"};
  static constexpr RealColumn sigma_t_enter_s{"sigma_t_enter_s", "s", "one sigma of t_enter_s"};
  static constexpr RealColumn t_exit_s{"t_exit_s", "s", "flight time of exit"};
  static constexpr RealColumn sigma_t_exit_s{"sigma_t_exit_s", "s", "one sigma of t_exit_s"};
  static constexpr RealColumn J_A_per_m2{"J_A_per_m2", "A/m^2",
                                         "current density along the field, positive upward"};
  static constexpr RealColumn sigma_J_A_per_m2{"sigma_J_A_per_m2", "A/m^2",
                                               "one sigma of J_A_per_m2"};
  static constexpr RealColumn orientation_deg{
      "orientation_deg", "deg",
      "elongation from magnetic east-west, clockwise from above; empty where not fitted"};
  static constexpr RealColumn sigma_orientation_deg{"sigma_orientation_deg", "deg",
                                                    "one sigma of orientation_deg"};
  static constexpr TextColumn reason{"reason", "", "why the row is flagged; empty if not"};
  static const Schema& kind_schema();

  Sheets() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

}  // namespace larmor
