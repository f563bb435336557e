// report.legacy_magnetometer_quantities: BRIDGE, to be deleted when the magnetometer stages
// have their own `quantities` outputs (helpers A1 and A2). It turns today's one-row result
// tables into Quantities rows exactly as the old summary read them, so the pipelines run until
// then. Like the old summary it reports the coning stages' omega_c_deg_per_s (the theta
// modulation rate) as omega_c and the coning center's first row as C at t_ref_s.

#include <cmath>
#include <optional>

#include "larmor/flight/quantities.hpp"
#include "larmor/physics/polynomial.hpp"
#include "larmor/sdk.hpp"

namespace larmor::report {

class LegacyMagnetometerQuantities final : public Stage {
 public:
  OptionalInput<Table> coning{this, "coning", "coning parameters, one row"};
  OptionalInput<Table> theta_c_fit{this, "theta_c_fit", "the linear fit of theta_c(t), one row"};
  OptionalInput<Table> spin_fit{this, "spin_fit", "omega_s polynomial, one row"};
  OptionalInput<Table> rotation_angles{this, "rotation_angles", "CRA and SRA at t_ref, one row"};
  OptionalInput<Table> center{this, "center", "coning center, the first row is used"};
  Output<Quantities> quantities{this, "quantities", "the magnetometer's quantities"};
  Param<double> t_ref{this,
                      {.name = "t_ref_s",
                       .unit = "s",
                       .doc = "time of CRA, SRA, omega_s and C",
                       .default_value = 200.0}};

  void run(StageContext& context) override;
};

namespace {

std::optional<double> cell(const OptionalInput<Table>& table, const std::string& column) {
  if (!table || table.get()->rows() == 0 || !table.get()->has_column(column)) return std::nullopt;
  return table.get()->doubles(column)[0];
}

}  // namespace

void LegacyMagnetometerQuantities::run(StageContext& context) {
  QuantitiesBuilder rows{"magnetometer"};
  const double t0 = t_ref();
  const auto add = [&](const char* quantity, const OptionalInput<Table>& table,
                       const std::string& column, const char* unit, const char* source,
                       double t_s) {
    const auto value = cell(table, column);
    if (!value) return;
    QuantityRow row;
    row.quantity = quantity;
    row.t_s = t_s;
    row.unit = unit;
    row.value = *value;
    row.sigma = cell(table, "sigma_" + column).value_or(no_value);
    row.source = source;
    rows.add(std::move(row));
  };
  add("omega_c", coning, "omega_c_deg_per_s", "deg/s", "magnetometer.coning_fit", no_value);
  add("rho_0", coning, "rho_deg", "deg", "magnetometer.coning_fit", no_value);
  add("rho_rate", coning, "rho_rate_deg_per_s", "deg/s", "magnetometer.coning_fit", no_value);
  add("theta_c_0", theta_c_fit, "theta_c0_deg", "deg", "magnetometer.theta_c", no_value);
  add("theta_c_rate", theta_c_fit, "theta_c_rate_deg_per_s", "deg/s", "magnetometer.theta_c",
      no_value);
  if (const auto a0 = cell(spin_fit, "omega_s_a0_deg_per_s")) {
    std::vector<double> c{*a0};
    for (int k = 1;; ++k) {
      const auto coefficient = cell(spin_fit, fmt::format("omega_s_a{}_deg_per_s{}", k, k + 1));
      if (!coefficient) break;
      c.push_back(*coefficient);
    }
    QuantityRow row;
    row.quantity = "omega_s";
    row.t_s = t0;
    row.unit = "deg/s";
    row.value = physics::polynomial_value(c, t0);
    row.source = "magnetometer.spin_phase";
    rows.add(std::move(row));
  }
  add("CRA", rotation_angles, "CRA_deg", "deg", "magnetometer.spin_phase", t0);
  add("SRA", rotation_angles, "SRA_deg", "deg", "magnetometer.spin_phase", t0);
  add("RA_C", center, "RA_deg", "deg", "magnetometer.coning_center", t0);
  add("DE_C", center, "DE_deg", "deg", "magnetometer.coning_center", t0);
  add("zenith_C", center, "zenith_angle_deg", "deg", "magnetometer.coning_center", t0);
  add("azimuth_C", center, "azimuth_deg", "deg", "magnetometer.coning_center", t0);
  auto table = rows.build();
  context.info("{} magnetometer quantities (bridge from the one-row result tables)", table->rows());
  quantities.put(std::move(table));
}

}  // namespace larmor::report

LARMOR_STAGE(larmor::report::LegacyMagnetometerQuantities,
             "report.legacy_magnetometer_quantities",
             "BRIDGE: the magnetometer's one-row result tables as Quantities");
