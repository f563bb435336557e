#include "larmor/flight/star_attitude.hpp"

#include <initializer_list>

namespace larmor {

namespace {

// Each value column followed by its sigma_ column (same unit), as data.
void add_with_sigma(std::vector<ColumnSpec>& columns, ColumnSpec column) {
  ColumnSpec sigma = column;
  sigma.name = "sigma_" + column.name;
  sigma.doc = "one-sigma uncertainty of " + column.name;
  columns.push_back(std::move(column));
  columns.push_back(std::move(sigma));
}

}  // namespace

const Schema& StarIdentification::kind_schema() {
  static const Schema schema{
      .name = "StarIdentification",
      .doc =
          "each pulse's catalogue star (bsn 0: unmatched); metadata status, "
          "false_alarm_probability, A0, spin_period_s",
      .columns = {t_s, sigma_t_s, amplitude, t_rx_s.optional(), bsn, V_mag, ra_deg, de_deg, blend,
                  false_alarm_probability},
      .flags = {{star_id_flag::unmatched, "unmatched", "no catalogue star (bsn 0)"},
                {star_id_flag::blend, "blend", "another catalogue transit overlaps"},
                {star_id_flag::excluded, "excluded", "the input row was flagged upstream"}},
      .pass_through = true};
  return schema;
}

const Schema& StarAttitudeParameters::kind_schema() {
  static const Schema schema = [] {
    Schema s{.name = "StarAttitudeParameters",
             .doc =
                 "the star sensor's batch attitude fit (physics.md sec. 5.1), one row; "
                 "no row when undetermined",
             .columns = {t_ref_s},
             .flags = {},
             .pass_through = true};
    for (const auto& key :
         {RA_C_deg, DE_C_deg, RA_C_rate_deg_per_s, DE_C_rate_deg_per_s, omega_c_deg_per_s, rho_deg,
          rho_rate_deg_per_s, CRA_deg, SRA_deg, CRA_plus_SRA_deg, omega_s_a0_deg_per_s})
      add_with_sigma(s.columns, key.spec());
    add_with_sigma(s.columns, omega_s_a1_deg_per_s2.optional());
    add_with_sigma(s.columns, omega_s_a2_deg_per_s3.optional());
    return s;
  }();
  return schema;
}

const Schema& StarAttitudeHistory::kind_schema() {
  static const Schema schema = [] {
    Schema s{.name = "StarAttitudeHistory",
             .doc = "the star sensor's attitude history, each value with its sigma_ column",
             .columns = {t_s},
             .flags = {},
             .pass_through = true};
    for (const auto& key :
         {RA_C_deg, DE_C_deg, rho_deg, CRA_deg, SRA_deg, CRA_plus_SRA_deg, omega_s_deg_per_s})
      add_with_sigma(s.columns, key.spec());
    add_with_sigma(s.columns, omega_c_deg_per_s.optional());
    s.columns.push_back(transits.spec());
    return s;
  }();
  return schema;
}

const Schema& StarTransits::kind_schema() {
  static const Schema schema{
      .name = "StarTransits",
      .doc = "one row per pulse given to the attitude fit, with its residual",
      .columns = {t_s, t_rx_s, bsn, V_mag, blend, residual_s},
      .flags = {},
      .pass_through = true};
  return schema;
}

}  // namespace larmor
