// fieldmodels.sheet_current: the field of an infinite field-aligned current sheet that the
// payload crosses between two flight times (physics.md sec. 6). The geometry and the field
// are the SDK's forward model (larmor/physics/sheet_current.hpp); this stage takes the
// crossing from the trajectory and the parameters.

#include "larmor/physics/sheet_current.hpp"

#include <cmath>
#include <numbers>

#include "larmor/flight/flight.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::fieldmodels {

using units::degree;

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
    const double year = flight->clock().decimal_year_utc(0.5 * (t_enter() + t_exit()));
    main->check_years(year, year, context);
    track.warn_interpolation_across_gaps(context, std::array{t_enter(), t_exit()}, "sheet faces");
    const physics::SheetCrossing crossing{
        .entry_ecef_m = geo::geodetic_to_ecef(track.geodetic_at(t_enter())),
        .exit_ecef_m = geo::geodetic_to_ecef(track.geodetic_at(t_exit())),
        .year = year,
        .current_density_A_per_m2 = current_density(),
        .orientation_rad = orientation() * degree};
    physics::SheetCurrent sheet;
    try {
      sheet = physics::sheet_current(main.get(), crossing);
    } catch (const DataError& error) {
      throw DataError(fmt::format("t_enter_s ({} s), t_exit_s ({} s), J_A_per_m2 ({:g}): {}",
                                  t_enter(), t_exit(), current_density(), error.what()));
    }

    const auto before = field_elements(sheet.main_field_ned_nT);
    const Eigen::Vector3d change_ned_nT =
        geo::ned_to_ecef(sheet.middle).transpose() * sheet.full_change_ecef_nT;
    const auto after = field_elements(sheet.main_field_ned_nT + change_ned_nT);
    const double change_D_deg = geo::wrap_pi(after.D_rad - before.D_rad) / degree;
    const double change_I_deg = (after.I_rad - before.I_rad) / degree;
    const auto description = fmt::format(
        "sheet current {:g} A/m^2 ({}), {}-{} s, orientation {:g} deg, thickness {:.3f} km, "
        "mu0 J w {:.2f} nT",
        current_density(), current_density() >= 0 ? "upward" : "downward", t_enter(), t_exit(),
        orientation(), sheet.thickness_m / 1e3, sheet.jump_nT);
    auto product = std::make_shared<physics::SheetCurrentField>(description, sheet);
    product->truth_kind = "sheet_current";
    product->truth_parameters = {
        {"t_enter_s", t_enter()},           {"t_exit_s", t_exit()},
        {"J_A_per_m2", current_density()},  {"orientation_deg", orientation()},
        {"thickness_m", sheet.thickness_m}, {"jump_nT", sheet.jump_nT}};
    product->metadata["main_field"] = main->info().name;
    product->metadata["thickness_m"] = fmt::format("{:.3f}", sheet.thickness_m);
    product->metadata["jump_nT"] = fmt::format("{:.4f}", sheet.jump_nT);
    product->metadata["jump_ned_nT_at_middle"] = fmt::format(
        "[{:.4f}, {:.4f}, {:.4f}]", change_ned_nT.x(), change_ned_nT.y(), change_ned_nT.z());
    const auto& n = sheet.normal_ecef;
    product->metadata["normal_ecef"] = fmt::format("[{:.9f}, {:.9f}, {:.9f}]", n.x(), n.y(), n.z());
    const auto& entry = sheet.entry_ecef_m;
    product->metadata["entry_ecef_m"] =
        fmt::format("[{:.3f}, {:.3f}, {:.3f}]", entry.x(), entry.y(), entry.z());
    context.info(
        "{}; beyond it D changes by {:+.4f} deg and I by {:+.4f} deg (main field '{}' "
        "with dip {:.3f} deg at the sheet)",
        description, change_D_deg, change_I_deg, main->info().name, before.I_rad / degree);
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
};

}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::SheetCurrent,
             "fieldmodels.sheet_current",
             "Field of an infinite field-aligned current sheet crossed between two flight times");
