#include "larmor/geo/sun.hpp"

#include <erfa.h>

#include <cmath>
#include <stdexcept>
#include <string>

namespace larmor::geo {

Eigen::Vector3d sun_direction_inertial(const FlightClock& clock, double t) {
  if (!std::isfinite(t)) {
    throw std::invalid_argument("sun_direction_inertial: flight time must be finite, got " +
                                std::to_string(t));
  }
  const JulianDate tt = clock.tt(t);
  double heliocentric[2][3];
  double barycentric[2][3];
  // The status only warns of dates outside 1900-2100, where the series degrades slowly.
  (void)eraEpv00(tt.jd1, tt.jd2, heliocentric, barycentric);
  const Eigen::Vector3d earth_from_sun(heliocentric[0][0], heliocentric[0][1], heliocentric[0][2]);
  return -earth_from_sun.normalized();
}

bool in_cylindrical_shadow(const Eigen::Vector3d& position_m,
                           const Eigen::Vector3d& sun_direction,
                           double earth_radius_m) {
  const Eigen::Vector3d sun = sun_direction.normalized();
  const double along_sun = position_m.dot(sun);
  if (along_sun >= 0.0) return false;  // on the day side of the terminator plane
  return (position_m - along_sun * sun).norm() < earth_radius_m;
}

}  // namespace larmor::geo
