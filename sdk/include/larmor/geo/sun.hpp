// The Sun's direction seen from the Earth's centre, for instruments that need it (sun sensors,
// eclipse flags, a spacecraft's spin-to-Sun angle) and for telling which equatorial frame a data
// set's "GEI" is in.
//
// Geometric direction (no aberration, no light time: the Sun's apparent place differs by about
// 20 arcsec), from ERFA's eraEpv00 (the Earth's heliocentric position, accuracy a few km) at
// TT, taken as TDB (they differ by < 2 ms). The axes are those of the inertial frame I (BCRS
// axes, identified with GCRS/J2000 as in earth_rotation.hpp); EarthRotation turns it of date.
#pragma once

#include <Eigen/Core>

#include "larmor/geo/time.hpp"

namespace larmor::geo {

/// Unit vector from the Earth's centre to the Sun in the inertial frame I at flight time t.
/// Throws std::invalid_argument for a non-finite t.
Eigen::Vector3d sun_direction_inertial(const FlightClock& clock, double t);

/// True when a point at `position_m` (any geocentric frame, metres) is in the Earth's shadow,
/// taken as a cylinder of radius `earth_radius_m` behind the Earth along -sun_direction (the
/// same frame): the model most spacecraft eclipse flags use, good to a few seconds of orbit.
bool in_cylindrical_shadow(const Eigen::Vector3d& position_m,
                           const Eigen::Vector3d& sun_direction,
                           double earth_radius_m = 6378137.0);

}  // namespace larmor::geo
