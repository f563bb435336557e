// Per-spin inversion of the magnetometer counts (docs/physics.md sec. 4.2): from one spin's
// reference and Larmor counts to the field magnitude and its angle to the spin axis, neglecting
// coning and field changes within the spin.
//
// Units: magnetic fields in nT (X in nT^2), frequencies in Hz, K in Hz/nT, angles in rad,
// times in s; counts are in cycles (doubles, so real-valued simulator counts can be passed).
//
// Model: f = K sqrt(X) sqrt(1 - m sin^2 xi), m = k^2, xi = half the spin phase from the peak.
// With T = (R1 + R2)/f_R and phi1 = pi R1 / (2 (R1 + R2)):
//   C1 / (C1 + C2) = E(phi1 | m) / E(m)           -> m   (safeguarded Newton)
//   C1 + C2 = (2 T K sqrt(X) / pi) E(m)           -> X
//   m X = 4 Bg B0 sin(theta) cos(gamma),  X = Bg^2 + B0^2 + 2 Bg B0 sin(theta + gamma)
// Writing S = Bg sin(theta) = m X / (4 B0 cos gamma) and P = Bg cos(theta), the second line is a
// quadratic in P with discriminant disc = X - (S + B0 cos gamma)^2 (the squared axial part of
// field plus bias), hence two branches:
//   plus:  P = -B0 sin(gamma) + sqrt(disc)  (field + bias axial part along -z_B; theta < 90 deg
//                                            for any field whose tail is in the nose hemisphere)
//   minus: P = -B0 sin(gamma) - sqrt(disc)
// theta is the angle from z_B to the field's TAIL, as everywhere in the project.
//
// Timing (done by the caller): the peak of f, where this result belongs in spin phase, is the
// middle of the high half, T_n = t1 + R1 / (2 f_R) (payload time); the field values best
// represent the spin's midpoint (t1 + t3) / 2.
#pragma once

#include <optional>
#include <string_view>

namespace larmor::physics {

struct SpinCounts {
  double R1;  // reference cycles in the high half [t1, t2]
  double R2;  // reference cycles in the low half [t2, t3]
  double C1;  // Larmor cycles in the high half
  double C2;  // Larmor cycles in the low half
};

struct InversionSetup {
  double reference_frequency_Hz;  // f_R
  double K_Hz_per_nT;             // sensor scale factor
  double B0_nT;                   // bias magnitude
  double gamma;                   // bias elevation towards -z_B, rad
};

enum class InversionStatus {
  ok,
  invalid_input,          // non-positive or non-finite counts or setup (or cos gamma <= 0)
  ratio_out_of_range,     // C1/(C1+C2) outside [R1/(R1+R2), sin phi1): no m in [0, 1) fits
  no_convergence,         // Newton/bisection did not settle (not expected; reported, not hidden)
  negative_discriminant,  // m and X found, but no real (Bg, theta): disc < 0
};
std::string_view to_string(InversionStatus status);

struct FieldBranch {
  double Bg_nT;  // field magnitude
  double theta;  // angle between z_B and the field's tail, rad in [0, pi]
};

// Fields that a status leaves undetermined are NaN; k2 and X are set whenever the status is ok
// or negative_discriminant, the branches only when ok.
struct SpinInversion {
  InversionStatus status = InversionStatus::invalid_input;
  double k2 = 0.0;             // m = k^2
  double X_nT2 = 0.0;          // squared peak field |B + b|^2, nT^2
  double spin_period_s = 0.0;  // T = (R1 + R2) / f_R
  double phi1 = 0.0;           // half-width of the high half in xi, rad
  FieldBranch plus{};
  FieldBranch minus{};
  int iterations = 0;  // elliptic-integral evaluations spent on m
};

// warm_start_k2: m of a neighbouring spin (or an extrapolation); it only changes the iteration
// count, not the result. Values outside (0, 1) are ignored.
SpinInversion invert_spin(const SpinCounts& counts,
                          const InversionSetup& setup,
                          std::optional<double> warm_start_k2 = std::nullopt);

}  // namespace larmor::physics
