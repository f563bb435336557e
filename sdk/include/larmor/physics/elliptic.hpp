// Elliptic integrals for the per-spin magnetometer inversion (docs/physics.md sec. 4.2).
//
// Units: the amplitude phi is in radians; every other quantity here is dimensionless (the
// project's nT / Hz exceptions do not arise in this header).
//
// Parameter convention: every function takes the PARAMETER m = k^2, not the modulus k that the
// C++17 special functions use (std::ellint_2(k, phi) == elliptic_e(phi, k * k)). The inversion
// solves for k^2 directly, and m is the variable in which its Newton iteration is smooth.
//
//   F(phi | m) = integral_0^phi dt / sqrt(1 - m sin^2 t)
//   E(phi | m) = integral_0^phi sqrt(1 - m sin^2 t) dt
//   K(m) = F(pi/2 | m),  E(m) = E(pi/2 | m)
//
// Why hand-written: the inversion needs F, E and dE/dm at the same (phi, m), many million times.
// Through Carlson's symmetric forms, F = s R_F(c^2, 1 - m s^2, 1) and
// E = F - (m/3) s^3 R_D(c^2, 1 - m s^2, 1) (s = sin phi, c = cos phi): R_F and R_D share their
// arguments, so one duplication loop yields both, and dE/dm = (E - F) / (2m) = -(s^3/6) R_D
// follows without the cancellation the quotient form has at small m. The std functions compute
// R_F and R_D separately (two loops) and give no derivative.
//
// Domain: m <= 1 and m sin^2 phi < 1 (m may be negative); outside it the functions return a
// quiet NaN rather than throw, because they sit on the hot path. F and E are odd in phi and
// quasi-periodic: F(phi + n pi) = F(phi) + 2 n K.
#pragma once

namespace larmor::physics {

// Carlson's R_F(x, y, z) and R_D(x, y, z) from one shared duplication loop.
// x, y, z >= 0, at most one of them zero; R_D additionally needs z > 0 and is NaN otherwise.
struct CarlsonRfRd {
  double rf;
  double rd;
};
CarlsonRfRd carlson_rf_rd(double x, double y, double z);

// F(phi|m), E(phi|m) and the derivative dE(phi|m)/dm at fixed phi, evaluated together.
// The derivative (E - F)/(2m) is finite at m = 0, where it is -(phi/2 - sin(2 phi)/4)/2.
struct IncompleteElliptic {
  double first_kind;      // F(phi | m)
  double second_kind;     // E(phi | m)
  double second_kind_dm;  // dE(phi | m)/dm
};
IncompleteElliptic incomplete_elliptic(double phi, double m);
// The same for |phi| <= pi/2 given sin(phi) and cos(phi) (cos_phi >= 0): a Newton iteration in m
// at a fixed amplitude then pays for the trigonometry once.
IncompleteElliptic incomplete_elliptic_sin_cos(double sin_phi, double cos_phi, double m);

// K(m), E(m) and dE(m)/dm = (E - K) / (2m), by the arithmetic-geometric mean (quadratically
// convergent, about four iterations for the m of a spinning magnetometer). The derivative is
// accumulated from the AGM's own sequence, so it too is free of cancellation at small m.
// m = 1 gives K = +inf, E = 1, dE/dm = -inf.
struct CompleteElliptic {
  double first_kind;      // K(m)
  double second_kind;     // E(m)
  double second_kind_dm;  // dE(m)/dm; -pi/8 at m = 0
};
CompleteElliptic complete_elliptic(double m);

// Convenience wrappers (one evaluation each; prefer the structs above when both are needed).
double elliptic_f(double phi, double m);
double elliptic_e(double phi, double m);
double complete_elliptic_k(double m);
double complete_elliptic_e(double m);

}  // namespace larmor::physics
