#include "larmor/physics/polynomial.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace larmor::physics {

PolynomialFit fit_polynomial(std::span<const double> t, std::span<const double> y, int degree) {
  const auto n = Eigen::Index(t.size()), m = Eigen::Index(degree + 1);
  if (degree < 0 || t.size() != y.size() || n <= m)
    throw std::invalid_argument("fit_polynomial: need more points than coefficients");
  double scale = 0;
  for (double v : t) scale = std::max(scale, std::abs(v));
  if (scale == 0) scale = 1;
  Eigen::MatrixXd A(n, m);
  Eigen::VectorXd b(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double x = t[std::size_t(i)] / scale;
    double p = 1;
    for (Eigen::Index j = 0; j < m; ++j, p *= x) A(i, j) = p;
    b(i) = y[std::size_t(i)];
  }
  const Eigen::VectorXd c = A.colPivHouseholderQr().solve(b);
  const Eigen::VectorXd residual = A * c - b;
  const double variance = residual.squaredNorm() / double(n - m);
  const Eigen::MatrixXd covariance = variance * (A.transpose() * A).inverse();
  PolynomialFit fit;
  fit.rms = std::sqrt(residual.squaredNorm() / double(n));
  for (Eigen::Index j = 0; j < m; ++j) {
    const double unscale = std::pow(scale, -double(j));
    fit.coefficients.push_back(c(j) * unscale);
    fit.sigmas.push_back(std::sqrt(covariance(j, j)) * unscale);
  }
  return fit;
}

double polynomial_value(std::span<const double> coefficients, double t) {
  double value = 0;
  for (auto it = coefficients.rbegin(); it != coefficients.rend(); ++it) value = value * t + *it;
  return value;
}

std::vector<double> polynomial_derivative(std::span<const double> coefficients) {
  std::vector<double> derivative;
  for (std::size_t k = 1; k < coefficients.size(); ++k)
    derivative.push_back(double(k) * coefficients[k]);
  return derivative;
}

}  // namespace larmor::physics
