#include "larmor/physics/sheet_current.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "larmor/context.hpp"
#include "larmor/units.hpp"

namespace larmor::physics {
namespace {

using units::degree;
// Below this the faces coincide: the payload moved along the sheet.
constexpr double smallest_thickness_m = 1.0;
// Closer to horizontal than this, "upward along the field" has no robust meaning; closer to
// vertical, magnetic east (the elongation) has none.
constexpr double smallest_field_angle = 1.0 * degree;

}  // namespace

Eigen::Vector3d SheetCurrent::change_ecef_nT(const Eigen::Vector3d& position_ecef_m) const {
  const double depth = normal_ecef.dot(position_ecef_m - entry_ecef_m) / thickness_m;
  return std::clamp(depth, 0.0, 1.0) * full_change_ecef_nT;
}

SheetCurrent sheet_current(const FieldModel& main, const SheetCrossing& crossing) {
  SheetCurrent sheet;
  sheet.entry_ecef_m = crossing.entry_ecef_m;
  sheet.middle = geo::ecef_to_geodetic(0.5 * (crossing.entry_ecef_m + crossing.exit_ecef_m));
  sheet.main_field_ned_nT = main.field(crossing.year, sheet.middle).ned_nT;
  const auto elements = field_elements(sheet.main_field_ned_nT);
  if (!std::isfinite(elements.F_nT) || elements.F_nT == 0)
    throw DataError(
        fmt::format("main field '{}' is {} nT at the sheet: expected a finite, non-zero field",
                    main.info().name, elements.F_nT));
  if (std::abs(elements.I_rad) < smallest_field_angle ||
      std::abs(elements.I_rad) > std::numbers::pi / 2 - smallest_field_angle)
    throw DataError(fmt::format(
        "main field '{}' at the sheet has dip {:.3f} deg: expected at least {} deg from "
        "horizontal (for the upward current direction) and from vertical (for magnetic east)",
        main.info().name, elements.I_rad / degree, smallest_field_angle / degree));

  const Eigen::Matrix3d ned_to_ecef = geo::ned_to_ecef(sheet.middle);
  const Eigen::Vector3d field_dir = ned_to_ecef * sheet.main_field_ned_nT.normalized();
  const Eigen::Vector3d down = ned_to_ecef.col(2);
  sheet.upward_ecef = field_dir.dot(down) > 0 ? Eigen::Vector3d(-field_dir) : field_dir;
  const double elongation_azimuth =
      elements.D_rad + std::numbers::pi / 2 + crossing.orientation_rad;
  const Eigen::Vector3d elongation =
      ned_to_ecef * Eigen::Vector3d(std::cos(elongation_azimuth), std::sin(elongation_azimuth), 0);
  sheet.normal_ecef = field_dir.cross(elongation).normalized();
  const Eigen::Vector3d across = crossing.exit_ecef_m - crossing.entry_ecef_m;
  sheet.thickness_m = sheet.normal_ecef.dot(across);
  if (sheet.thickness_m < 0) {
    sheet.normal_ecef = -sheet.normal_ecef;
    sheet.thickness_m = -sheet.thickness_m;
  }
  if (sheet.thickness_m < smallest_thickness_m)
    throw DataError(fmt::format(
        "the payload moves along the sheet (it crosses {:.3f} m of it in {:.3f} km of flight), "
        "so the faces coincide: expected a window in which the payload crosses the sheet",
        sheet.thickness_m, across.norm() / 1e3));

  sheet.jump_nT = units::mu0_T_m_per_A * crossing.current_density_A_per_m2 * sheet.thickness_m *
                  units::nT_per_T;
  if (!std::isfinite(sheet.jump_nT))
    throw DataError(fmt::format(
        "a current density of {:g} A/m^2 over {:.3f} km makes an infinite field: expected a "
        "physical current density",
        crossing.current_density_A_per_m2, sheet.thickness_m / 1e3));
  sheet.full_change_ecef_nT = sheet.jump_nT * sheet.upward_ecef.cross(sheet.normal_ecef);
  return sheet;
}

}  // namespace larmor::physics
