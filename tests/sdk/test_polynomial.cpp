// Least-squares polynomials: an exact cubic is recovered, and the sigmas follow the scatter.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "larmor/physics/polynomial.hpp"

namespace larmor::physics {
namespace {

TEST(Polynomial, ExactCubicIsRecoveredWithItsDerivative) {
  const std::vector<double> c{848.079, -0.5999e-3, 0.24e-6, -3e-10};
  std::vector<double> t, y;
  for (double s = 70; s <= 520; s += 0.4) {
    t.push_back(s);
    y.push_back(c[0] + c[1] * s + c[2] * s * s + c[3] * s * s * s);
  }
  const auto fit = fit_polynomial(t, y, 3);
  for (std::size_t k = 0; k < c.size(); ++k)
    EXPECT_NEAR(fit.coefficients[k], c[k], 1e-9 * std::pow(520.0, -double(k))) << k;
  EXPECT_LT(fit.rms, 1e-9);
  const auto d = polynomial_derivative(fit.coefficients);
  EXPECT_NEAR(polynomial_value(d, 200), c[1] + 2 * c[2] * 200 + 3 * c[3] * 200 * 200, 1e-10);
}

TEST(Polynomial, SigmaOfTheSlopeMatchesTheTextbookFormula) {
  // For a line with noise s, sigma_slope = s / sqrt(sum (t - mean)^2).
  std::mt19937 random(1978);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<double> t, y;
  for (int i = 0; i < 1000; ++i) {
    t.push_back(i * 0.5);
    y.push_back(2.0 + 0.003 * i * 0.5 + noise(random));
  }
  const auto fit = fit_polynomial(t, y, 1);
  double mean = 0, spread = 0;
  for (double v : t) mean += v / double(t.size());
  for (double v : t) spread += (v - mean) * (v - mean);
  EXPECT_NEAR(fit.sigmas[1], fit.rms * std::sqrt(1000.0 / 998.0) / std::sqrt(spread), 1e-12);
  EXPECT_THROW(fit_polynomial(std::vector<double>{1, 2}, std::vector<double>{1, 2}, 1),
               std::invalid_argument);
}

}  // namespace
}  // namespace larmor::physics
