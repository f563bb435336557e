#pragma once
// The field of an infinite field-aligned current sheet that the payload crosses between two
// flight times (physics.md sec. 6): the forward model a stage that simulates a sheet and a
// fit that estimates one both use.
//
// Geometry, all in ECEF and fixed for the sheet: b = the main field's unit vector at the
// midpoint of the payload's positions at entry and exit (at the crossing's year); u = +-b,
// whichever points up (the current's positive direction, out of the ionosphere); e = the
// horizontal elongation direction, at azimuth D + 90 deg + orientation (magnetic east for
// orientation 0; clockwise seen from above is increasing azimuth); n = unit(b x e) signed to
// point from the entry face to the exit face; w = n . (r_exit - r_entry), the thickness.
//
// Field. With s(r) = clamp(n . (r - r_entry) / w, 0, 1), the perturbation is
//     dB(r) = mu0 J w s(r) (u x n).
// Ampere's law fixes the direction: curl(f(n . r) v) = f' n x v, and inside the sheet
// f' = mu0 J, so curl dB = mu0 J n x (u x n) = mu0 J u (as u is perpendicular to n): a current
// density J along u, that is upward for J > 0. Outside, f' = 0 and there is no current.
// div dB = f' n . (u x n) = 0 everywhere. u x n is perpendicular to both the field and the
// normal; for orientation 0 it is magnetic east-west, so the crossing turns the declination;
// a rotated sheet tilts it out of the horizontal and part of the change shows in the dip
// angle (the ratio of the dip part to the declination part is sin(I) tan(orientation)).

#include <Eigen/Core>
#include <string>

#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"

namespace larmor::physics {

// Where and how strongly the payload crosses the sheet.
struct SheetCrossing {
  Eigen::Vector3d entry_ecef_m = Eigen::Vector3d::Zero();  // payload position entering it
  Eigen::Vector3d exit_ecef_m = Eigen::Vector3d::Zero();   // payload position leaving it
  double year = 0;                      // decimal year (UTC) of the main field's direction
  double current_density_A_per_m2 = 0;  // along the field, positive upward
  double orientation_rad = 0;           // elongation from magnetic east-west, clockwise from above
};

// A sheet's geometry and its field.
struct SheetCurrent {
  Eigen::Vector3d entry_ecef_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_ecef = Eigen::Vector3d::Zero();          // n, entry face -> exit face
  Eigen::Vector3d upward_ecef = Eigen::Vector3d::Zero();          // u
  double thickness_m = 0;                                         // w
  double jump_nT = 0;                                             // mu0 J w (signed with J)
  Eigen::Vector3d full_change_ecef_nT = Eigen::Vector3d::Zero();  // mu0 J w (u x n)
  geo::Geodetic middle;                                           // where b was taken
  Eigen::Vector3d main_field_ned_nT = Eigen::Vector3d::Zero();    // the main field there

  // dB at an ECEF position (m), ECEF components in nT.
  [[nodiscard]] Eigen::Vector3d change_ecef_nT(const Eigen::Vector3d& position_ecef_m) const;
};

// The sheet of a crossing in `main`'s field. Throws DataError (naming the model where it is
// the cause) when the main field at the middle is zero or not finite, within 1 deg of
// horizontal or vertical (no upward direction or no magnetic east), when the payload crosses
// less than 1 m of the sheet (it moves along it), or when the field would be infinite.
SheetCurrent sheet_current(const FieldModel& main, const SheetCrossing& crossing);

// The sheet as a field-model perturbation (static in the Earth frame).
class SheetCurrentField final : public FieldPerturbation {
 public:
  SheetCurrentField(std::string description, SheetCurrent sheet)
      : FieldPerturbation(std::move(description)), sheet_(std::move(sheet)) {}

  using FieldPerturbation::ecef_nT;
  [[nodiscard]] Eigen::Vector3d ecef_nT(const EarthFixedPoint& point) const override {
    return sheet_.change_ecef_nT(point.ecef_m);
  }
  [[nodiscard]] const SheetCurrent& sheet() const { return sheet_; }

 private:
  SheetCurrent sheet_;
};

}  // namespace larmor::physics
