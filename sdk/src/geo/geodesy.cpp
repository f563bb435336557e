#include "larmor/geo/geodesy.hpp"

#include <GeographicLib/Geocentric.hpp>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace larmor::geo {
namespace {

using std::numbers::pi;

// Dividing by pi first makes +-pi/2 come out as exactly +-90 deg; GeographicLib returns NaN
// for |lat| > 90 deg, and pi/2 * (180/pi) rounds just above 90.
double to_degrees(double radians) {
  return radians / pi * 180.0;
}
double to_radians(double degrees) {
  return degrees / 180.0 * pi;
}

const GeographicLib::Geocentric& wgs84() {
  return GeographicLib::Geocentric::WGS84();
}

double checked_latitude_deg(const Geodetic& p, const char* caller) {
  if (!std::isfinite(p.latitude) || !std::isfinite(p.longitude) || !std::isfinite(p.height)) {
    throw std::invalid_argument(
        std::string(caller) + ": geodetic position must be finite, got latitude " +
        std::to_string(p.latitude) + " rad, longitude " + std::to_string(p.longitude) +
        " rad, height " + std::to_string(p.height) + " m");
  }
  // A few ulp of slack so that a latitude computed as pi/2 by other code still works.
  constexpr double kSlack = 1e-12;
  if (std::abs(p.latitude) > pi / 2 + kSlack) {
    throw std::invalid_argument(std::string(caller) + ": latitude " + std::to_string(p.latitude) +
                                " rad is outside [-pi/2, pi/2] (radians expected, not degrees?)");
  }
  const double deg = to_degrees(p.latitude);
  return std::clamp(deg, -90.0, 90.0);
}

}  // namespace

double wgs84_equatorial_radius() {
  return wgs84().EquatorialRadius();
}

double wgs84_polar_radius() {
  return wgs84().EquatorialRadius() * (1.0 - wgs84().Flattening());
}

Eigen::Vector3d geodetic_to_ecef(const Geodetic& position) {
  const double lat = checked_latitude_deg(position, "geodetic_to_ecef");
  Eigen::Vector3d r;
  wgs84().Forward(lat, to_degrees(position.longitude), position.height, r.x(), r.y(), r.z());
  return r;
}

Geodetic ecef_to_geodetic(const Eigen::Vector3d& ecef) {
  if (!ecef.allFinite()) {
    throw std::invalid_argument("ecef_to_geodetic: ECEF position must be finite, got (" +
                                std::to_string(ecef.x()) + ", " + std::to_string(ecef.y()) + ", " +
                                std::to_string(ecef.z()) + ") m");
  }
  double lat = 0.0;
  double lon = 0.0;
  double h = 0.0;
  wgs84().Reverse(ecef.x(), ecef.y(), ecef.z(), lat, lon, h);
  return {to_radians(lat), to_radians(lon), h};
}

Eigen::Matrix3d ned_to_ecef(const Geodetic& position) {
  const double lat = checked_latitude_deg(position, "ned_to_ecef");
  // Geocentric::Forward hands out its rotation only through a std::vector; one per thread,
  // allocated once, keeps this free of per-call allocation (field models call it per sample).
  thread_local std::vector<double> m(9);  // row-major, columns east, north, up
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
  wgs84().Forward(lat, to_degrees(position.longitude), position.height, x, y, z, m);
  Eigen::Matrix3d ned;
  for (int row = 0; row < 3; ++row) {
    ned(row, 0) = m[3 * row + 1];   // north
    ned(row, 1) = m[3 * row + 0];   // east
    ned(row, 2) = -m[3 * row + 2];  // down
  }
  return ned;
}

double straight_line_distance(const Geodetic& a, const Geodetic& b) {
  return (geodetic_to_ecef(a) - geodetic_to_ecef(b)).norm();
}

LocalDirection local_direction(const Geodetic& site, const Eigen::Vector3d& direction_ecef) {
  const double length = direction_ecef.norm();
  if (!std::isfinite(length) || length == 0.0) {
    throw std::invalid_argument("local_direction: direction must be finite and non-zero, got (" +
                                std::to_string(direction_ecef.x()) + ", " +
                                std::to_string(direction_ecef.y()) + ", " +
                                std::to_string(direction_ecef.z()) + ")");
  }
  const Eigen::Vector3d ned = ned_to_ecef(site).transpose() * (direction_ecef / length);
  // atan2 keeps full precision near the zenith and the horizon, where acos would not.
  LocalDirection d;
  d.zenith_angle = std::atan2(std::hypot(ned.x(), ned.y()), -ned.z());
  d.azimuth = std::atan2(ned.y(), ned.x());
  if (d.azimuth < 0.0) d.azimuth += 2.0 * pi;
  if (d.azimuth >= 2.0 * pi) d.azimuth = 0.0;
  return d;
}

Eigen::Vector3d ecef_direction(const Geodetic& site, const LocalDirection& direction) {
  if (!std::isfinite(direction.zenith_angle) || !std::isfinite(direction.azimuth)) {
    throw std::invalid_argument("ecef_direction: zenith angle and azimuth must be finite, got " +
                                std::to_string(direction.zenith_angle) + " and " +
                                std::to_string(direction.azimuth) + " rad");
  }
  const double s = std::sin(direction.zenith_angle);
  const Eigen::Vector3d ned(s * std::cos(direction.azimuth), s * std::sin(direction.azimuth),
                            -std::cos(direction.zenith_angle));
  return ned_to_ecef(site) * ned;
}

}  // namespace larmor::geo

namespace larmor::geo {

Eigen::Vector3d geocentric_to_ecef(double latitude_rad, double longitude_rad, double radius_m) {
  if (!std::isfinite(latitude_rad) || !std::isfinite(longitude_rad) || !std::isfinite(radius_m) ||
      std::abs(latitude_rad) > std::numbers::pi / 2 || radius_m <= 0.0) {
    throw std::invalid_argument(
        "geocentric_to_ecef: expected a finite latitude within +-pi/2 rad, a finite longitude "
        "and a radius > 0 m, got latitude " +
        std::to_string(latitude_rad) + " rad, longitude " + std::to_string(longitude_rad) +
        " rad, radius " + std::to_string(radius_m) + " m");
  }
  const double c = std::cos(latitude_rad);
  return radius_m * Eigen::Vector3d(c * std::cos(longitude_rad), c * std::sin(longitude_rad),
                                    std::sin(latitude_rad));
}

Eigen::Matrix3d nec_to_ecef(double latitude_rad, double longitude_rad) {
  const double slat = std::sin(latitude_rad);
  const double clat = std::cos(latitude_rad);
  const double slon = std::sin(longitude_rad);
  const double clon = std::cos(longitude_rad);
  Eigen::Matrix3d nec;
  nec.col(0) << -slat * clon, -slat * slon, clat;   // north
  nec.col(1) << -slon, clon, 0.0;                   // east
  nec.col(2) << -clat * clon, -clat * slon, -slat;  // centre (down, toward the centre)
  return nec;
}

}  // namespace larmor::geo
