#include "larmor/flight/star_attitude_model.hpp"

#include <cmath>
#include <limits>

#include "larmor/units.hpp"

namespace larmor {

std::optional<physics::ConingAttitude> star_coning_attitude(const StarAttitudeParameters& p) {
  using P = StarAttitudeParameters;
  using units::degree;
  if (p.rows() == 0) return std::nullopt;
  const auto cell = [&](const RealColumn& key) {
    return p.has(key) ? p.value(key) : std::numeric_limits<double>::quiet_NaN();
  };
  physics::ConingAttitude a;
  a.t_ref_s = cell(P::t_ref_s);
  a.coning_center_ra_ref = cell(P::RA_C_deg) * degree;
  a.coning_center_de_ref = cell(P::DE_C_deg) * degree;
  a.coning_center_ra_rate = cell(P::RA_C_rate_deg_per_s) * degree;
  a.coning_center_de_rate = cell(P::DE_C_rate_deg_per_s) * degree;
  a.coning_angle_rate = cell(P::rho_rate_deg_per_s) * degree;
  a.coning_angle_ref = cell(P::rho_deg) * degree + a.coning_angle_rate * a.t_ref_s;  // rho at 0
  a.coning_rotation_ref = cell(P::CRA_deg) * degree;
  a.coning_rate = cell(P::omega_c_deg_per_s) * degree;
  a.spin_rotation_ref = cell(P::SRA_deg) * degree;
  for (double v : {a.t_ref_s, a.coning_center_ra_ref, a.coning_center_de_ref,
                   a.coning_center_ra_rate, a.coning_center_de_rate, a.coning_angle_rate,
                   a.coning_angle_ref, a.coning_rotation_ref, a.coning_rate, a.spin_rotation_ref})
    if (!std::isfinite(v)) return std::nullopt;
  for (const RealColumn& key :
       {P::omega_s_a0_deg_per_s, P::omega_s_a1_deg_per_s2, P::omega_s_a2_deg_per_s3}) {
    if (!p.has(key)) break;
    const double c = p.value(key);
    if (!std::isfinite(c)) break;
    a.spin_rate_coefficients.push_back(c * degree);
  }
  if (a.spin_rate_coefficients.empty()) return std::nullopt;
  return a;
}

std::vector<ColumnSpec> star_coning_attitude_columns() {
  using P = StarAttitudeParameters;
  std::vector<ColumnSpec> columns;
  for (const auto& key :
       {P::t_ref_s, P::RA_C_deg, P::DE_C_deg, P::RA_C_rate_deg_per_s, P::DE_C_rate_deg_per_s,
        P::omega_c_deg_per_s, P::rho_deg, P::rho_rate_deg_per_s, P::CRA_deg, P::SRA_deg,
        P::omega_s_a0_deg_per_s, P::omega_s_a1_deg_per_s2, P::omega_s_a2_deg_per_s3})
    columns.push_back(key.optional());
  return columns;
}

}  // namespace larmor
