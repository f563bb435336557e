// WGS84 geodesy: geodetic <-> ECEF, the local north-east-down basis, local directions.
//
// Frames: ECEF is the WGS84 Earth-centred, Earth-fixed frame (x to latitude 0 / longitude 0,
// z to the conventional north pole), metres; identified with ERFA's ITRS, with polar motion
// ignored when rotating to the inertial frame (see earth_rotation.hpp).
// Units: metres and radians. All ellipsoid arithmetic is GeographicLib's (Geocentric::WGS84).
// Thread-safe: free functions without state.

#pragma once

#include <Eigen/Core>

namespace larmor::geo {

/// A WGS84 geodetic position.
struct Geodetic {
  double latitude = 0.0;   ///< rad, geodetic, in [-pi/2, pi/2], north positive
  double longitude = 0.0;  ///< rad, east positive (any finite value; wrapped as needed)
  double height = 0.0;     ///< m above the WGS84 ellipsoid
};

/// A direction seen from a site, relative to the local geodetic vertical.
struct LocalDirection {
  double zenith_angle = 0.0;  ///< rad in [0, pi], from geodetic up
  double azimuth = 0.0;       ///< rad in [0, 2pi), from geodetic north through east
};

/// WGS84 equatorial radius a and polar radius b, metres (GeographicLib's values).
double wgs84_equatorial_radius();
double wgs84_polar_radius();

/// Geodetic -> ECEF position, metres. Throws std::invalid_argument for a non-finite field or
/// |latitude| > pi/2.
Eigen::Vector3d geodetic_to_ecef(const Geodetic& position);

/// ECEF position (metres) -> geodetic; longitude in (-pi, pi]. Throws std::invalid_argument
/// for a non-finite component.
Geodetic ecef_to_geodetic(const Eigen::Vector3d& ecef);

/// Local geodetic basis at `position` as a rotation matrix whose columns are the unit
/// vectors north, east, down expressed in ECEF: v_ecef = ned_to_ecef(p) * v_ned.
Eigen::Matrix3d ned_to_ecef(const Geodetic& position);

/// Geocentric spherical position (latitude and longitude in radians, radius in metres, as
/// satellite products such as Swarm's give them) -> ECEF, metres. Throws
/// std::invalid_argument for a non-finite value, |latitude| > pi/2 or a radius <= 0.
Eigen::Vector3d geocentric_to_ecef(double latitude_rad, double longitude_rad, double radius_m);

/// Local geocentric North-East-Centre basis (C toward the Earth's centre) at a geocentric
/// latitude and longitude: columns N, E, C in ECEF, v_ecef = nec_to_ecef(lat, lon) * v_nec.
/// It differs from the geodetic NED basis by a turn about East of (geodetic - geocentric
/// latitude), up to 0.19 deg.
Eigen::Matrix3d nec_to_ecef(double latitude_rad, double longitude_rad);

/// Straight-line (chord) distance in metres between two positions, through ECEF: the
/// light path length for the telemetry light-time correction (refraction ignored).
double straight_line_distance(const Geodetic& a, const Geodetic& b);

/// Zenith angle and azimuth of the ECEF direction `direction_ecef` (any non-zero length) at
/// `site`. At the zenith or nadir the azimuth is undefined and returned as 0. Throws
/// std::invalid_argument for a zero or non-finite direction.
LocalDirection local_direction(const Geodetic& site, const Eigen::Vector3d& direction_ecef);

/// Inverse of local_direction: unit vector in ECEF.
Eigen::Vector3d ecef_direction(const Geodetic& site, const LocalDirection& direction);

}  // namespace larmor::geo
