#pragma once
// Unit conversions and physical constants. Code works in SI and radians (physics.md);
// files, parameters and reports use degrees, nT, seconds: convert at the boundary.

#include <numbers>

namespace larmor::units {

inline constexpr double degree = std::numbers::pi / 180.0;  // radians per degree
inline constexpr double speed_of_light_m_per_s = 299'792'458.0;
inline constexpr double mu0_T_m_per_A = 4e-7 * std::numbers::pi;  // vacuum permeability
inline constexpr double nT_per_T = 1e9;

}  // namespace larmor::units
