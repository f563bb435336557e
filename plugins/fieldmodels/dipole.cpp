// fieldmodels.dipole: a centred or eccentric dipole from the degree-1 Gauss coefficients, for
// tests and teaching.
//
// The degree-1 potential V = a (a/r)^2 (g10 cos(theta) + (g11 cos(phi) + h11 sin(phi)) sin(theta))
// is, in ECEF components, V = a^3 (g . r) / r^3 with g = (g11, h11, g10). Its field
// B = -grad V = (a/r)^3 (3 (g . r^) r^ - g) has the form of a point dipole,
// B = mu0/(4 pi) (3 (m . r^) r^ - m) / r^3, with the moment m = (4 pi / mu0) a^3 g (SI: g in
// tesla). For IGRF 1975 that is 7.9e22 A m^2, pointing to the southern hemisphere (g10 < 0), so
// the field points down in the north. The eccentric dipole is the same field about a centre
// offset from the Earth's centre, evaluated at r - offset.

#include <Eigen/Core>
#include <cmath>
#include <numbers>

#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::fieldmodels {

namespace {

// The field depends on a^3 g only (the constant cancels); it matters for the moment reported.
constexpr double mu0_over_4pi_T_m_per_A = units::mu0_T_m_per_A / (4 * std::numbers::pi);

// A point dipole in ECEF: the moment and its secular variation (A m^2, A m^2 per year).
class DipoleModel final : public FieldModel {
 public:
  DipoleModel(FieldModelInfo info,
              Eigen::Vector3d moment_A_m2,
              Eigen::Vector3d moment_rate_A_m2_per_yr,
              double epoch_year,
              Eigen::Vector3d centre_ecef_m)
      : FieldModel(std::move(info)),
        moment_A_m2_(std::move(moment_A_m2)),
        moment_rate_A_m2_per_yr_(std::move(moment_rate_A_m2_per_yr)),
        epoch_year_(epoch_year),
        centre_ecef_m_(std::move(centre_ecef_m)) {}

  [[nodiscard]] FieldVector field(double year, const geo::Geodetic& position) const override {
    const Eigen::Vector3d moment = moment_A_m2_ + moment_rate_A_m2_per_yr_ * (year - epoch_year_);
    return in_both_bases(dipole_field_nT(moment, position), position);
  }

  [[nodiscard]] FieldWithRate field_with_rate(double year,
                                              const geo::Geodetic& position) const override {
    // The field is linear in the moment, so the rate is the field of the moment's rate.
    return {field(year, position),
            in_both_bases(dipole_field_nT(moment_rate_A_m2_per_yr_, position), position)};
  }

 private:
  [[nodiscard]] Eigen::Vector3d dipole_field_nT(const Eigen::Vector3d& moment_A_m2,
                                                const geo::Geodetic& position) const {
    const Eigen::Vector3d r = geo::geodetic_to_ecef(position) - centre_ecef_m_;
    const double distance = r.norm();
    const Eigen::Vector3d direction = r / distance;
    const Eigen::Vector3d field_T = mu0_over_4pi_T_m_per_A *
                                    (3 * moment_A_m2.dot(direction) * direction - moment_A_m2) /
                                    (distance * distance * distance);
    return field_T * units::nT_per_T;
  }

  static FieldVector in_both_bases(const Eigen::Vector3d& ecef_nT, const geo::Geodetic& position) {
    return {geo::ned_to_ecef(position).transpose() * ecef_nT, ecef_nT};
  }

  Eigen::Vector3d moment_A_m2_;
  Eigen::Vector3d moment_rate_A_m2_per_yr_;
  double epoch_year_;
  Eigen::Vector3d centre_ecef_m_;
};

}  // namespace

class Dipole final : public Stage {
 public:
  Output<FieldModel> model{this, "model", "the dipole field model"};

  Param<double> g10{this,
                    {.name = "g10_nT",
                     .unit = "nT",
                     .doc = "Gauss coefficient g(1,0) (default IGRF 1975)",
                     .default_value = -30186.0}};
  Param<double> g11{this,
                    {.name = "g11_nT",
                     .unit = "nT",
                     .doc = "Gauss coefficient g(1,1) (default IGRF 1975)",
                     .default_value = -2036.0}};
  Param<double> h11{this,
                    {.name = "h11_nT",
                     .unit = "nT",
                     .doc = "Gauss coefficient h(1,1) (default IGRF 1975)",
                     .default_value = 5735.0}};
  Param<double> reference_radius{this,
                                 {.name = "reference_radius_km",
                                  .unit = "km",
                                  .doc = "reference radius a of the Gauss coefficients",
                                  .default_value = 6371.2,
                                  .min = 1.0}};
  Param<double> offset_x{this,
                         {.name = "offset_x_km",
                          .unit = "km",
                          .doc = "ECEF x of the dipole centre (0: centred dipole)",
                          .default_value = 0.0}};
  Param<double> offset_y{this,
                         {.name = "offset_y_km",
                          .unit = "km",
                          .doc = "ECEF y of the dipole centre",
                          .default_value = 0.0}};
  Param<double> offset_z{this,
                         {.name = "offset_z_km",
                          .unit = "km",
                          .doc = "ECEF z of the dipole centre",
                          .default_value = 0.0}};
  Param<double> g10_dot{this,
                        {.name = "g10_dot_nT_per_yr",
                         .unit = "nT/yr",
                         .doc = "secular variation of g(1,0)",
                         .default_value = 0.0}};
  Param<double> g11_dot{this,
                        {.name = "g11_dot_nT_per_yr",
                         .unit = "nT/yr",
                         .doc = "secular variation of g(1,1)",
                         .default_value = 0.0}};
  Param<double> h11_dot{this,
                        {.name = "h11_dot_nT_per_yr",
                         .unit = "nT/yr",
                         .doc = "secular variation of h(1,1)",
                         .default_value = 0.0}};
  Param<double> epoch{this,
                      {.name = "epoch_year",
                       .unit = "yr",
                       .doc = "decimal year at which the coefficients hold (secular variation)",
                       .default_value = 1975.0}};
  Param<double> first_year{this,
                           {.name = "first_year",
                            .unit = "yr",
                            .doc = "first decimal year of validity",
                            .default_value = 1900.0}};
  Param<double> last_year{this,
                          {.name = "last_year",
                           .unit = "yr",
                           .doc = "last decimal year of validity",
                           .default_value = 2100.0}};
  Param<bool> strict{this,
                     {.name = "strict",
                      .doc = "use outside the validity years is an error, not a warning",
                      .default_value = false}};

  void run(StageContext& context) override {
    const Eigen::Vector3d gauss_nT(g11(), h11(), g10());
    const Eigen::Vector3d gauss_rate_nT_per_yr(g11_dot(), h11_dot(), g10_dot());
    if (gauss_nT.norm() == 0)
      throw DataError("g10_nT, g11_nT and h11_nT are all 0: expected a non-zero dipole");
    if (last_year() < first_year())
      throw DataError(
          fmt::format("last_year ({}) is before first_year ({}): expected "
                      "first_year <= last_year",
                      last_year(), first_year()));
    const Eigen::Vector3d centre_ecef_m = 1e3 * Eigen::Vector3d(offset_x(), offset_y(), offset_z());
    // Every position a flight reaches must stay far from the dipole's singular centre.
    const double largest_offset_m = 0.5 * geo::wgs84_polar_radius();
    if (centre_ecef_m.norm() > largest_offset_m)
      throw DataError(fmt::format(
          "offset_x_km, offset_y_km, offset_z_km put the dipole {:.1f} km from the Earth's "
          "centre: expected at most {:.1f} km",
          centre_ecef_m.norm() / 1e3, largest_offset_m / 1e3));

    const double a_m = reference_radius() * 1e3;
    const double moment_per_gauss_nT =
        a_m * a_m * a_m / units::nT_per_T / mu0_over_4pi_T_m_per_A;  // A m^2 per nT
    if (!std::isfinite(moment_per_gauss_nT * (gauss_nT.norm() + gauss_rate_nT_per_yr.norm())))
      throw DataError(
          "g10_nT, g11_nT, h11_nT and their rates make an infinite moment: expected "
          "geomagnetic values (tens of thousands of nT)");
    const bool eccentric = centre_ecef_m.norm() > 0;
    const bool has_rate = gauss_rate_nT_per_yr.norm() > 0;

    FieldModelInfo info;
    info.name =
        fmt::format("{} dipole (g10 {} g11 {} h11 {} nT{})", eccentric ? "eccentric" : "centred",
                    g10(), g11(), h11(), has_rate ? fmt::format(" at {}", epoch()) : "");
    info.source = "fieldmodels.dipole parameters";
    info.first_year = first_year();
    info.last_year = last_year();
    info.degree = 1;
    info.has_secular_variation = has_rate;
    info.strict = strict();
    auto product = std::make_shared<DipoleModel>(info, moment_per_gauss_nT * gauss_nT,
                                                 moment_per_gauss_nT * gauss_rate_nT_per_yr,
                                                 epoch(), centre_ecef_m);
    product->metadata["moment_A_m2"] = fmt::format("{:.6e}", moment_per_gauss_nT * gauss_nT.norm());
    product->metadata["centre_ecef_km"] =
        fmt::format("[{}, {}, {}]", offset_x(), offset_y(), offset_z());
    context.info("{}: moment {:.4e} A m^2", info.name, moment_per_gauss_nT * gauss_nT.norm());
    model.put(std::move(product));
  }
};

}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::Dipole,
             "fieldmodels.dipole",
             "Centred or eccentric dipole field from g10, g11, h11 (tests and teaching)");
