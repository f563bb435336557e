// Which equatorial frame a data set's "GEI" is, and the rotation from it to Earth-fixed through
// the SDK's Earth rotation (ERFA, larmor/geo/earth_rotation.hpp):
// - "j2000": GEI = the SDK's inertial frame I (mean equator and equinox of J2000, GCRS axes);
//   v_ECEF = inertial_to_ecef(t) v_GEI.
// - "of_date": GEI = the true equator and equinox of date; v_I = inertial_to_true_of_date(t)^T
//   v_GEI, then as above.
// The two differ by precession and nutation since 2000 (about 0.3 deg in 2022).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "larmor/geo/earth_rotation.hpp"

namespace larmor_fluxgate {

enum class GeiFrame { j2000, of_date };

inline const std::vector<std::string> gei_frame_choices{"of_date", "j2000"};

inline GeiFrame parse_gei_frame(const std::string& name) {
  return name == "j2000" ? GeiFrame::j2000 : GeiFrame::of_date;
}
inline const char* to_string(GeiFrame frame) {
  return frame == GeiFrame::j2000 ? "j2000" : "of_date";
}

// v_I = gei_to_inertial(...) v_GEI.
inline Eigen::Matrix3d gei_to_inertial(const larmor::geo::EarthRotation& rotation,
                                       GeiFrame frame,
                                       double t) {
  if (frame == GeiFrame::j2000) return Eigen::Matrix3d::Identity();
  return rotation.inertial_to_true_of_date(t).transpose();
}

// v_ECEF = gei_to_ecef(...) v_GEI.
inline Eigen::Matrix3d gei_to_ecef(const larmor::geo::EarthRotation& rotation,
                                   GeiFrame frame,
                                   double t) {
  return rotation.inertial_to_ecef(t) * gei_to_inertial(rotation, frame, t);
}

}  // namespace larmor_fluxgate
