#include "larmor/geo/celestial.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace larmor::geo {

Eigen::Vector3d unit_vector(const RaDec& direction) {
  if (!std::isfinite(direction.right_ascension) || !std::isfinite(direction.declination)) {
    throw std::invalid_argument("unit_vector: RA and declination must be finite, got " +
                                std::to_string(direction.right_ascension) + " and " +
                                std::to_string(direction.declination) + " rad");
  }
  const double c = std::cos(direction.declination);
  return {c * std::cos(direction.right_ascension), c * std::sin(direction.right_ascension),
          std::sin(direction.declination)};
}

RaDec radec_of(const Eigen::Vector3d& vector) {
  if (!vector.allFinite() || vector.squaredNorm() == 0.0) {
    throw std::invalid_argument("radec_of: vector must be finite and non-zero, got (" +
                                std::to_string(vector.x()) + ", " + std::to_string(vector.y()) +
                                ", " + std::to_string(vector.z()) + ")");
  }
  constexpr double two_pi = 2.0 * std::numbers::pi;
  RaDec r;
  // atan2 forms stay accurate near the poles and need no normalisation.
  r.declination = std::atan2(vector.z(), std::hypot(vector.x(), vector.y()));
  r.right_ascension = std::atan2(vector.y(), vector.x());
  if (r.right_ascension < 0.0) r.right_ascension += two_pi;
  if (r.right_ascension >= two_pi) r.right_ascension = 0.0;
  return r;
}

}  // namespace larmor::geo
