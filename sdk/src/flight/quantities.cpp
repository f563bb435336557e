#include "larmor/flight/quantities.hpp"

#include <fmt/format.h>

#include <array>
#include <stdexcept>

namespace larmor {

namespace {
constexpr std::array<QuantityInfo, 27> canonical{{
    {"omega_c", "deg/s", false, "coning rate dCRA/dt, inertial (physics.md sec. 3)"},
    {"omega_theta", "deg/s", false,
     "rate of the coning modulation of theta: omega_c - dphi_c/dt (sec. 4.3)"},
    {"rho_0", "deg", false, "coning half-angle at t = 0"},
    {"rho_rate", "deg/s", false, "rate of the coning half-angle"},
    {"t_0", "s", false, "first maximum of theta at or after the first spin used"},
    {"theta_c_0", "deg", false, "angle from C to the field's tail at t = 0"},
    {"theta_c_rate", "deg/s", false, "rate of theta_c"},
    {"RA_C", "deg", true, "right ascension of the coning center C, J2000"},
    {"DE_C", "deg", true, "declination of the coning center C, J2000"},
    {"zenith_C", "deg", true, "zenith angle of C at the payload"},
    {"azimuth_C", "deg", true, "azimuth of C at the payload, east of north"},
    {"CRA", "deg", true, "coning rotation angle, in [0, 360)"},
    {"SRA", "deg", true, "spin rotation angle, in [0, 360)"},
    {"CRA_plus_SRA", "deg", true, "CRA + SRA, in [0, 360): what a magnetometer fixes at rho = 0"},
    {"omega_s", "deg/s", true, "spin rate dSRA/dt"},
    {"omega_s_plus_omega_c", "deg/s", true, "omega_s + omega_c"},
    {"phi_c", "deg", true, "azimuth of the field's tail about C in K"},
    {"Delta_phi_c", "deg", true, "phi_c(t) - phi_c(t_ref)"},
    {"Bg_rms_vs_truth", "nT", false, "per-spin Bg RMS error against the midpoint truth"},
    {"theta_rms_vs_truth", "deg", false, "per-spin theta RMS error against the midpoint truth"},
    {"omega_s_fit_max_error", "deg/s", false, "largest |omega_s fit - truth| over the scored span"},
    {"J_sheet", "A/m^2", true, "field-aligned sheet current density, + upward"},
    {"J_sheet_ratio", "", true, "found sheet J / true J (at the true sheet's midpoint)"},
    {"J_sheet_error", "%", true, "found sheet J - true J, per cent of |true J|"},
    {"sheet_entry_error", "s", true, "found sheet entry - true entry"},
    {"sheet_exit_error", "s", true, "found sheet exit - true exit"},
    {"omega_s_absorbed", "deg/s", true,
     "omega_s (star sensor) - omega_s (magnetometer-only fit): what a slow current puts into "
     "the magnetometer's spin fit"},
}};
}  // namespace

std::span<const QuantityInfo> canonical_quantities() {
  return canonical;
}

std::optional<QuantityInfo> canonical_quantity(std::string_view name) {
  for (const auto& q : canonical)
    if (q.name == name) return q;
  return std::nullopt;
}

const Schema& Quantities::kind_schema() {
  static const Schema schema{
      .name = "Quantities",
      .doc = "quantities of a flight, one per row (larmor/flight/quantities.hpp)",
      .columns = {quantity, t_s, unit, number, sigma, status, limit, source, truth},
      .flags = {},
      .pass_through = false};
  return schema;
}

QuantitiesBuilder& QuantitiesBuilder::add(QuantityRow row) {
  if (const auto info = canonical_quantity(row.quantity); info && info->unit != row.unit)
    throw std::logic_error(
        fmt::format("quantity {} is reported in {}, not {}", row.quantity, info->unit, row.unit));
  if (row.status != quantity_status::measured && row.status != quantity_status::upper_limit &&
      row.status != quantity_status::undetermined)
    throw std::logic_error(
        fmt::format("quantity {}: unknown status '{}'", row.quantity, row.status));
  if (row.source.empty()) row.source = source_;
  rows_.push_back(std::move(row));
  return *this;
}

namespace {
QuantityRow row_of(std::string_view quantity, std::string_view unit, double t_s) {
  QuantityRow row;
  row.quantity = quantity;
  row.t_s = t_s;
  row.unit = unit;
  return row;
}
}  // namespace

QuantitiesBuilder& QuantitiesBuilder::measured(
    std::string_view quantity, double value, double sigma, std::string_view unit, double t_s) {
  auto row = row_of(quantity, unit, t_s);
  row.value = value;
  row.sigma = sigma;
  return add(std::move(row));
}

QuantitiesBuilder& QuantitiesBuilder::upper_limit(std::string_view quantity,
                                                  double limit,
                                                  std::string_view unit,
                                                  double t_s) {
  auto row = row_of(quantity, unit, t_s);
  row.status = quantity_status::upper_limit;
  row.limit = limit;
  return add(std::move(row));
}

QuantitiesBuilder& QuantitiesBuilder::undetermined(std::string_view quantity,
                                                   std::string_view unit,
                                                   double t_s) {
  auto row = row_of(quantity, unit, t_s);
  row.status = quantity_status::undetermined;
  return add(std::move(row));
}

std::shared_ptr<Quantities> QuantitiesBuilder::build() {
  std::vector<std::string> quantity, unit, status, source;
  std::vector<double> t, value, sigma, limit, truth;
  for (auto& r : rows_) {
    quantity.push_back(std::move(r.quantity));
    t.push_back(r.t_s);
    unit.push_back(std::move(r.unit));
    value.push_back(r.value);
    sigma.push_back(r.sigma);
    status.push_back(std::move(r.status));
    limit.push_back(r.limit);
    source.push_back(std::move(r.source));
    truth.push_back(r.truth);
  }
  rows_.clear();
  auto table = std::make_shared<Quantities>();
  table->set(Quantities::quantity, std::move(quantity));
  table->set(Quantities::t_s, std::move(t));
  table->set(Quantities::unit, std::move(unit));
  table->set(Quantities::number, std::move(value));
  table->set(Quantities::sigma, std::move(sigma));
  table->set(Quantities::status, std::move(status));
  table->set(Quantities::limit, std::move(limit));
  table->set(Quantities::source, std::move(source));
  table->set(Quantities::truth, std::move(truth));
  return table;
}

}  // namespace larmor
