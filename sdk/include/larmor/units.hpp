#pragma once
// Unit conversions and physical constants. Code works in SI and radians (physics.md);
// files, parameters and reports use degrees, nT, seconds: convert at the boundary.

#include <numbers>

namespace larmor::units {

inline constexpr double degree = std::numbers::pi / 180.0;  // radians per degree
inline constexpr double speed_of_light_m_per_s = 299'792'458.0;

}  // namespace larmor::units
