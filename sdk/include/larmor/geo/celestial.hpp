// Right ascension / declination and unit vectors in an equatorial frame.
//
// The frame is named by the caller: the inertial frame I (mean equator and equinox of J2000,
// GCRS-aligned) or the true equator and equinox of date (see earth_rotation.hpp).
// Units: radians; unit vectors are dimensionless with x to RA 0, z to the frame's pole.

#pragma once

#include <Eigen/Core>

namespace larmor::geo {

/// An equatorial direction.
struct RaDec {
  double right_ascension = 0.0;  ///< rad, in [0, 2pi) when returned by this library
  double declination = 0.0;      ///< rad, in [-pi/2, pi/2]
};

/// Unit vector (cos d cos a, cos d sin a, sin d). Throws std::invalid_argument for a
/// non-finite angle.
Eigen::Vector3d unit_vector(const RaDec& direction);

/// RA/DE of a vector of any non-zero length; RA in [0, 2pi), 0 at the poles. Throws
/// std::invalid_argument for a zero or non-finite vector.
RaDec radec_of(const Eigen::Vector3d& vector);

}  // namespace larmor::geo
