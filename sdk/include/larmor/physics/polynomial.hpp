#pragma once
// Least-squares polynomials in one variable, c0 + c1 t + c2 t^2 + ..., for slowly varying
// flight quantities (omega_s(t), truth trends). Units are the caller's: coefficient k carries
// y's unit per t's unit to the power k.

#include <span>
#include <vector>

namespace larmor::physics {

struct PolynomialFit {
  std::vector<double> coefficients;  // c0, c1, ..., referred to t = 0
  std::vector<double> sigmas;        // from the residual scatter (n - degree - 1 dof)
  double rms = 0;                    // RMS of the residuals
};

// Fits a polynomial of `degree` by column-pivoting QR on t scaled to [-1, 1] (so the columns
// stay comparable), then converted back. Requires t.size() == y.size() > degree + 1.
PolynomialFit fit_polynomial(std::span<const double> t, std::span<const double> y, int degree);

// The polynomial's value at t (Horner).
double polynomial_value(std::span<const double> coefficients, double t);

// Coefficients of the derivative d/dt.
std::vector<double> polynomial_derivative(std::span<const double> coefficients);

}  // namespace larmor::physics
