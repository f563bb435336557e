// fluxgate.orbit_field: the model field at every raw sample, in GEI, and the sample's geodetic
// position and dipole latitude.
//
// For each sample: the 1 s GEI orbit interpolated to its time (cubic Hermite with the
// velocities, orbit.hpp), GEI -> ECEF through the SDK's Earth rotation (the `gei` parameter
// says which GEI, gei_frame.hpp), ECEF -> WGS84 geodetic, the field model's `field(year,
// geodetic)` in ECEF, and back to GEI. The dipole latitude is the angle of the position above
// the plane of the model's own centred dipole (its degree-1 part, so "auroral" is defined by the
// model, not by a fixed pole position).
#include <fmt/format.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "gei_frame.hpp"
#include "larmor/geo/earth_rotation.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"
#include "orbit.hpp"
#include "products.hpp"

namespace larmor_fluxgate {
namespace {

using larmor::Param;
using larmor::units::degree;

class OrbitField final : public larmor::Stage {
 public:
  larmor::Input<larmor::Table> counts{this, "counts", "the samples (their t_s and flags)", {t_s}};
  larmor::Input<larmor::Table> orbit{
      this,
      "orbit",
      "the GEI orbit (fluxgate.orbit)",
      {t_s, pos_gei_x_km, pos_gei_y_km, pos_gei_z_km, vel_gei_x_kms, vel_gei_y_kms, vel_gei_z_kms}};
  larmor::Input<larmor::FieldModel> model{this, "model", "the geomagnetic field model"};
  larmor::Output<larmor::Table> field{this, "field", "model field at each sample, in GEI",
                                      orbit_field_schema};
  Param<std::string> gei{
      this,
      {.name = "gei",
       .doc = "which frame the data's GEI is: of_date (true equator and "
              "equinox of date) or j2000 (fluxgate.gei_evidence tells; ELFIN's is j2000)",
       .default_value = std::string("j2000"),
       .choices = gei_frame_choices}};
  Param<double> max_orbit_step{this,
                               {.name = "max_orbit_step_s",
                                .unit = "s",
                                .doc = "longest orbit step interpolated across",
                                .default_value = 5.0,
                                .min = 0.0}};

  void run(larmor::StageContext& context) override {
    same_epoch(counts.get(), "counts", orbit.get(), "orbit");
    const larmor::geo::FlightClock clock(epoch_of(counts.get(), "counts"));
    const OrbitTrack track(orbit.get(), max_orbit_step());
    if (track.rows() < 2) throw larmor::DataError("the orbit has fewer than 2 good rows");
    const GeiFrame frame = parse_gei_frame(gei());
    const auto t = counts.get()[t_s];
    const auto in_flags = counts.get().flags();

    const larmor::geo::EarthRotation rotation(clock, track.times().front(), track.times().back(),
                                              60.0);
    const auto& field_model = model.get();
    field_model.check_years(clock.decimal_year_utc(track.times().front()),
                            clock.decimal_year_utc(track.times().back()), context);
    const Eigen::Vector3d pole =
        dipole_north_pole(field_model, clock.decimal_year_utc(track.times().front()));
    context.info("model {}: centred-dipole north pole at {:.2f} N, {:.2f} E; GEI taken as {}",
                 field_model.info().name, std::asin(pole.z()) / degree,
                 std::atan2(pole.y(), pole.x()) / degree, to_string(frame));

    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    const std::size_t n = t.size();
    std::vector<double> bx(n, nan), by(n, nan), bz(n, nan), F(n, nan), lat(n, nan), lon(n, nan),
        height(n, nan), mlat(n, nan);
    std::vector<std::uint32_t> flags(n, 0);
    std::size_t outside = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto position = in_flags[i] == 0 ? track.position_m(t[i]) : std::nullopt;
      if (!position) {
        flags[i] = outside_orbit_flag.mask;
        if (in_flags[i] == 0) ++outside;
        continue;
      }
      const Eigen::Matrix3d to_ecef = gei_to_ecef(rotation, frame, t[i]);
      const Eigen::Vector3d ecef = to_ecef * *position;
      const auto geodetic = larmor::geo::ecef_to_geodetic(ecef);
      const auto b = field_model.field(clock.decimal_year_utc(t[i]), geodetic);
      const Eigen::Vector3d b_gei = to_ecef.transpose() * b.ecef_nT;
      bx[i] = b_gei.x();
      by[i] = b_gei.y();
      bz[i] = b_gei.z();
      F[i] = b_gei.norm();
      lat[i] = geodetic.latitude / degree;
      lon[i] = geodetic.longitude / degree;
      height[i] = geodetic.height / 1e3;
      mlat[i] = std::asin(std::clamp(ecef.normalized().dot(pole), -1.0, 1.0)) / degree;
    }
    if (outside > 0)
      context.warn(
          "{} good samples lie outside the orbit's rows or in a step longer than {} s: "
          "flagged outside_orbit, no model",
          outside, max_orbit_step());

    auto table = field.make();
    table->set(t_s, std::vector<double>(t.begin(), t.end()));
    table->set(model_gei_x_nT, std::move(bx));
    table->set(model_gei_y_nT, std::move(by));
    table->set(model_gei_z_nT, std::move(bz));
    table->set(model_F_nT, std::move(F));
    table->set(latitude_deg, std::move(lat));
    table->set(longitude_deg, std::move(lon));
    table->set(height_km, std::move(height));
    table->set(dipole_latitude_deg, std::move(mlat));
    table->set_flags(std::move(flags));
    table->metadata["epoch_utc"] = epoch_of(counts.get(), "counts");
    table->metadata["gei"] = to_string(frame);
    table->metadata["model"] = field_model.info().name;
    field.put(std::move(table));
  }

 private:
  // The degree-1 part of the radial field on the sphere r = a: Br = 2 (g10 cos th + (g11 cos ph
  // + h11 sin ph) sin th). Least squares on an area-weighted grid; the north geomagnetic pole is
  // -(g11, h11, g10) normalised.
  static Eigen::Vector3d dipole_north_pole(const larmor::FieldModel& model, double year) {
    constexpr double reference_radius_m = 6371.2e3;
    constexpr int latitudes = 45, longitudes = 90;
    Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (int i = 0; i < latitudes; ++i) {
      const double latitude = (-90.0 + (i + 0.5) * 180.0 / latitudes) * degree;
      const double weight = std::cos(latitude);
      for (int j = 0; j < longitudes; ++j) {
        const double longitude = (j + 0.5) * 360.0 / longitudes * degree;
        const Eigen::Vector3d ecef =
            larmor::geo::geocentric_to_ecef(latitude, longitude, reference_radius_m);
        const Eigen::Vector3d radial = ecef.normalized();
        const double br =
            model.field(year, larmor::geo::ecef_to_geodetic(ecef)).ecef_nT.dot(radial);
        // Basis (cos th, sin th cos ph, sin th sin ph) = (z, x, y) of the radial unit vector.
        const Eigen::Vector3d basis = 2.0 * Eigen::Vector3d(radial.z(), radial.x(), radial.y());
        normal += weight * basis * basis.transpose();
        rhs += weight * br * basis;
      }
    }
    const Eigen::Vector3d g = normal.ldlt().solve(rhs);  // g10, g11, h11
    return -Eigen::Vector3d(g(1), g(2), g(0)).normalized();
  }
};

}  // namespace

LARMOR_STAGE(OrbitField,
             "fluxgate.orbit_field",
             "the model field at each sample in GEI (Hermite orbit, Earth rotation, field "
             "model), with the geodetic position and the dipole latitude");

}  // namespace larmor_fluxgate
