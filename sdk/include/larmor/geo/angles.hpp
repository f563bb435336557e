#pragma once
// Angle wrapping, one home for it (radians and degrees).

#include <cmath>
#include <numbers>

namespace larmor::geo {

// a wrapped to (-pi, pi].
inline double wrap_pi(double a) {
  const double w = std::remainder(a, 2 * std::numbers::pi);
  return w <= -std::numbers::pi ? w + 2 * std::numbers::pi : w;
}

// a wrapped to [0, 2 pi).
inline double wrap_2pi(double a) {
  const double w = std::fmod(a, 2 * std::numbers::pi);
  const double wrapped = w < 0 ? w + 2 * std::numbers::pi : w;
  return wrapped >= 2 * std::numbers::pi ? 0.0 : wrapped;  // -tiny + 2 pi rounds to 2 pi
}

// a (degrees) wrapped to [0, 360).
inline double wrap_360(double a_deg) {
  const double w = std::fmod(a_deg, 360.0);
  const double wrapped = w < 0 ? w + 360.0 : w;
  return wrapped >= 360.0 ? 0.0 : wrapped;
}

// a (degrees) wrapped to (-180, 180].
inline double wrap_180(double a_deg) {
  const double w = std::remainder(a_deg, 360.0);
  return w <= -180.0 ? w + 360.0 : w;
}

}  // namespace larmor::geo
