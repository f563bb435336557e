#include "larmor/flight/currents.hpp"

namespace larmor {

const Schema& TruthSheets::kind_schema() {
  static const Schema schema{
      .name = "TruthSheets",
      .doc = "the current sheets a simulation placed, one row each (physics.md sec. 6)",
      .columns = {t_enter_s, t_exit_s, J_A_per_m2, orientation_deg, thickness_m, jump_nT},
      .flags = {},
      .pass_through = false};
  return schema;
}

const Schema& Sheets::kind_schema() {
  static const Schema schema{
      .name = "Sheets",
      .doc = "field-aligned current sheets found by a reduction, one row each, with sigmas",
      .columns = {source, t_enter_s, sigma_t_enter_s, t_exit_s, sigma_t_exit_s, J_A_per_m2,
                  sigma_J_A_per_m2, orientation_deg, sigma_orientation_deg, reason},
      .flags = {{sheet_flag::along_field, "along_field",
                 "the payload moves nearly along the field line (beta near -I): J undetermined"},
                {sheet_flag::not_significant, "not_significant",
                 "|J| is below the detection rule: no current shown"},
                {sheet_flag::gap, "gap", "the segment spans a gap in the data"},
                {sheet_flag::not_converged, "not_converged", "the sheet fit did not converge"},
                {sheet_flag::at_data_edge, "at_data_edge",
                 "entry or exit lies at the edge of the data: a bound, not a crossing"}},
      .pass_through = false};
  return schema;
}

}  // namespace larmor
