// fieldmodels.sheet_current: the field of an infinite field-aligned current sheet that the
// payload crosses between two flight times (physics.md sec. 6).
//
// Geometry, all in ECEF and fixed for the sheet: b = the main field's unit vector at the
// midpoint of the payload's positions at t_enter and t_exit (at the middle time); u = +-b,
// whichever points up (the current's positive direction, out of the ionosphere); e = the
// horizontal elongation direction, at azimuth D + 90 deg + orientation (magnetic east for
// orientation 0; clockwise seen from above is increasing azimuth); n = unit(b x e) signed to
// point from the entry face to the exit face; w = n . (r_exit - r_enter), the thickness.
//
// Field. With s(r) = clamp(n . (r - r_enter) / w, 0, 1), the perturbation is
//     dB(r) = mu0 J w s(r) (u x n).
// Ampere's law fixes the direction: curl(f(n . r) v) = f' n x v, and inside the sheet
// f' = mu0 J, so curl dB = mu0 J n x (u x n) = mu0 J u (as u is perpendicular to n): a current
// density J along u, that is upward for J > 0. Outside, f' = 0 and there is no current.
// div dB = f' n . (u x n) = 0 everywhere. u x n is perpendicular to both the field and the
// normal; for orientation 0 it is magnetic east-west, so the crossing turns the declination;
// a rotated sheet tilts it out of the horizontal and part of the change shows in the dip
// angle (the ratio of the dip part to the declination part is sin(I) tan(orientation)).

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "larmor/flight/flight.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::fieldmodels {

namespace {

using units::degree;
constexpr double mu0_T_m_per_A = 4e-7 * std::numbers::pi;
constexpr double nT_per_tesla = 1e9;
// Below this the faces coincide: the payload moved along the sheet.
constexpr double smallest_thickness_m = 1.0;
// Closer to horizontal than this, "upward along the field" has no robust meaning; closer to
// vertical, magnetic east (the elongation) has none.
const double smallest_field_angle = 1.0 * degree;

class SheetCurrentField final : public FieldPerturbation {
 public:
  SheetCurrentField(std::string description,
                    Eigen::Vector3d entry_ecef_m,
                    Eigen::Vector3d normal_ecef,
                    double thickness_m,
                    Eigen::Vector3d full_change_ecef_nT)
      : FieldPerturbation(std::move(description)),
        entry_ecef_m_(std::move(entry_ecef_m)),
        normal_ecef_(std::move(normal_ecef)),
        thickness_m_(thickness_m),
        full_change_ecef_nT_(std::move(full_change_ecef_nT)) {}

  [[nodiscard]] Eigen::Vector3d ecef_nT(const Eigen::Vector3d& position_ecef_m) const override {
    const double depth = normal_ecef_.dot(position_ecef_m - entry_ecef_m_) / thickness_m_;
    return std::clamp(depth, 0.0, 1.0) * full_change_ecef_nT_;
  }

 private:
  Eigen::Vector3d entry_ecef_m_;
  Eigen::Vector3d normal_ecef_;
  double thickness_m_;
  Eigen::Vector3d full_change_ecef_nT_;
};

geo::Geodetic geodetic_of(const Trajectory::Point& point) {
  return {point.lat_deg * degree, point.lon_deg * degree, point.height_m};
}

}  // namespace

class SheetCurrent final : public Stage {
 public:
  Input<FieldModel> main{this, "main", "main field (gives the field direction at the sheet)"};
  Input<Trajectory> trajectory{this, "trajectory", "payload track (the faces pass through it)"};
  Input<FlightMeta> flight{this, "flight", "flight metadata (launch_utc, for the model's year)"};
  Output<FieldPerturbation> perturbation{this, "perturbation",
                                         "the sheet's field, ECEF, static in the Earth frame"};

  Param<double> t_enter{this,
                        {.name = "t_enter_s",
                         .unit = "s",
                         .doc = "flight time at which the payload enters the sheet"}};
  Param<double> t_exit{this,
                       {.name = "t_exit_s",
                        .unit = "s",
                        .doc = "flight time at which the payload leaves the sheet"}};
  Param<double> current_density{
      this,
      {.name = "J_A_per_m2",
       .unit = "A/m^2",
       .doc = "current density along the field, positive upward (out of the ionosphere)"}};
  Param<double> orientation{this,
                            {.name = "orientation_deg",
                             .unit = "deg",
                             .doc = "elongation from magnetic east-west, positive clockwise "
                                    "seen from above",
                             .default_value = 0.0,
                             .min = -180.0,
                             .max = 180.0}};

  void run(StageContext& context) override {
    const auto& track = trajectory.get();
    check_times(track);
    const geo::FlightClock clock = flight_clock();

    const Eigen::Vector3d entry_m = geo::geodetic_to_ecef(geodetic_of(track.at(t_enter())));
    const Eigen::Vector3d exit_m = geo::geodetic_to_ecef(geodetic_of(track.at(t_exit())));
    const geo::Geodetic middle = geo::ecef_to_geodetic(0.5 * (entry_m + exit_m));
    const double year = clock.decimal_year_utc(0.5 * (t_enter() + t_exit()));
    main->check_years(year, year, context);
    const Eigen::Vector3d field_ned_nT = main->field(year, middle).ned_nT;
    const auto elements = field_elements(field_ned_nT);
    if (!std::isfinite(elements.F_nT) || elements.F_nT == 0)
      throw DataError(
          fmt::format("main field '{}' is {} nT at the sheet: expected a finite, "
                      "non-zero field",
                      main->info().name, elements.F_nT));
    if (std::abs(elements.I_rad) < smallest_field_angle ||
        std::abs(elements.I_rad) > std::numbers::pi / 2 - smallest_field_angle)
      throw DataError(fmt::format(
          "main field at the sheet has dip {:.3f} deg: expected at least {} deg from horizontal "
          "(for the upward current direction) and from vertical (for magnetic east)",
          elements.I_rad / degree, smallest_field_angle / degree));

    const Eigen::Matrix3d ned_to_ecef = geo::ned_to_ecef(middle);
    const Eigen::Vector3d field_dir = ned_to_ecef * field_ned_nT.normalized();
    const Eigen::Vector3d down = ned_to_ecef.col(2);
    const Eigen::Vector3d upward =
        field_dir.dot(down) > 0 ? Eigen::Vector3d(-field_dir) : field_dir;
    const double elongation_azimuth =
        elements.D_rad + std::numbers::pi / 2 + orientation() * degree;
    const Eigen::Vector3d elongation =
        ned_to_ecef *
        Eigen::Vector3d(std::cos(elongation_azimuth), std::sin(elongation_azimuth), 0);
    Eigen::Vector3d normal = field_dir.cross(elongation).normalized();
    double thickness_m = normal.dot(exit_m - entry_m);
    if (thickness_m < 0) {
      normal = -normal;
      thickness_m = -thickness_m;
    }
    if (thickness_m < smallest_thickness_m)
      throw DataError(fmt::format(
          "t_enter_s ({} s) and t_exit_s ({} s): the payload moves along the sheet (it crosses "
          "{:.3f} m of it in {:.3f} km of flight), so the faces coincide: expected a window in "
          "which the payload crosses the sheet",
          t_enter(), t_exit(), thickness_m, (exit_m - entry_m).norm() / 1e3));

    const double jump_nT = mu0_T_m_per_A * current_density() * thickness_m * nT_per_tesla;
    if (!std::isfinite(jump_nT))
      throw DataError(
          fmt::format("J_A_per_m2 ({:g}) over {:.3f} km makes an infinite field: "
                      "expected a physical current density",
                      current_density(), thickness_m / 1e3));
    const Eigen::Vector3d full_change_ecef_nT = jump_nT * upward.cross(normal);

    const Eigen::Vector3d change_ned_nT = ned_to_ecef.transpose() * full_change_ecef_nT;
    const auto perturbed = field_elements(field_ned_nT + change_ned_nT);
    const double change_D_deg =
        std::remainder(perturbed.D_rad - elements.D_rad, 2 * std::numbers::pi) / degree;
    const double change_I_deg = (perturbed.I_rad - elements.I_rad) / degree;
    const auto description = fmt::format(
        "sheet current {:g} A/m^2 ({}), {}-{} s, orientation {:g} deg, thickness {:.3f} km, "
        "mu0 J w {:.2f} nT",
        current_density(), current_density() >= 0 ? "upward" : "downward", t_enter(), t_exit(),
        orientation(), thickness_m / 1e3, jump_nT);
    auto product = std::make_shared<SheetCurrentField>(description, entry_m, normal, thickness_m,
                                                       full_change_ecef_nT);
    product->metadata["main_field"] = main->info().name;
    product->metadata["thickness_m"] = fmt::format("{:.3f}", thickness_m);
    product->metadata["jump_nT"] = fmt::format("{:.4f}", jump_nT);
    product->metadata["jump_ned_nT_at_middle"] = fmt::format(
        "[{:.4f}, {:.4f}, {:.4f}]", change_ned_nT.x(), change_ned_nT.y(), change_ned_nT.z());
    product->metadata["normal_ecef"] =
        fmt::format("[{:.9f}, {:.9f}, {:.9f}]", normal.x(), normal.y(), normal.z());
    product->metadata["entry_ecef_m"] =
        fmt::format("[{:.3f}, {:.3f}, {:.3f}]", entry_m.x(), entry_m.y(), entry_m.z());
    context.info(
        "{}; beyond it D changes by {:+.4f} deg and I by {:+.4f} deg (main field '{}' "
        "with dip {:.3f} deg at the sheet)",
        description, change_D_deg, change_I_deg, main->info().name, elements.I_rad / degree);
    perturbation.put(std::move(product));
  }

 private:
  void check_times(const Trajectory& track) const {
    const double first = track.first_time_s(), last = track.last_time_s();
    for (const auto* param : {&t_enter, &t_exit}) {
      const double t = (*param)();
      if (!(t >= first && t <= last))
        throw DataError(
            fmt::format("{} ({} s) is outside the trajectory: expected a flight time "
                        "in [{}, {}] s",
                        (*param).spec().name, t, first, last));
    }
    if (t_exit() <= t_enter())
      throw DataError(
          fmt::format("t_exit_s ({} s) is not after t_enter_s ({} s): expected "
                      "t_enter_s < t_exit_s",
                      t_exit(), t_enter()));
  }

  geo::FlightClock flight_clock() const {
    try {
      return geo::FlightClock(flight->launch_utc);
    } catch (const std::invalid_argument& error) {
      throw DataError(fmt::format("flight '{}': launch_utc: {}", flight->name, error.what()));
    }
  }
};

}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::SheetCurrent,
             "fieldmodels.sheet_current",
             "Field of an infinite field-aligned current sheet crossed between two flight times");
