// Elliptic integrals against the C++17 special functions in long double (an independent
// implementation with 11 more bits), published values, and their defining properties.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "larmor/physics/elliptic.hpp"

namespace larmor::physics {
namespace {

constexpr double kPi = std::numbers::pi;

// std takes the modulus k; ours take m = k^2.
long double reference_f(double phi, double m) {
  return std::ellint_1(std::sqrt(static_cast<long double>(m)), static_cast<long double>(phi));
}
long double reference_e(double phi, double m) {
  return std::ellint_2(std::sqrt(static_cast<long double>(m)), static_cast<long double>(phi));
}

double relative_error(double value, long double reference) {
  if (reference == 0.0L) return std::abs(value);
  return static_cast<double>(std::abs((static_cast<long double>(value) - reference) / reference));
}

std::vector<double> parameter_grid() {
  std::vector<double> grid = {0.0, 1e-300, 1e-16, 1e-12, 1e-8, 1e-4, 1e-3, 0.999, 0.9999, 0.99999};
  for (int i = 1; i < 100; ++i) grid.push_back(0.01 * i);
  grid.push_back(-0.5);  // negative parameters are in the domain too
  grid.push_back(-5.0);
  return grid;
}

TEST(Elliptic, IncompleteMatchesStdOverGrid) {
  double worst_f = 0.0;
  double worst_e = 0.0;
  for (double m : parameter_grid()) {
    for (int j = 0; j <= 64; ++j) {
      const double phi = 0.5 * kPi * j / 64.0;
      if (m * std::sin(phi) * std::sin(phi) >= 0.99999999) continue;  // F diverges at m = 1
      // std rejects |k| > 1 and imaginary k; negative m has no std reference.
      if (m < 0.0) continue;
      const IncompleteElliptic value = incomplete_elliptic(phi, m);
      worst_f = std::max(worst_f, relative_error(value.first_kind, reference_f(phi, m)));
      worst_e = std::max(worst_e, relative_error(value.second_kind, reference_e(phi, m)));
      ASSERT_LE(relative_error(value.first_kind, reference_f(phi, m)), 1e-14)
          << "F phi=" << phi << " m=" << m;
      ASSERT_LE(relative_error(value.second_kind, reference_e(phi, m)), 1e-14)
          << "E phi=" << phi << " m=" << m;
    }
  }
  RecordProperty("worst_relative_error_F", std::to_string(worst_f));
  RecordProperty("worst_relative_error_E", std::to_string(worst_e));
}

TEST(Elliptic, DoublePrecisionStdAgreesToo) {
  // std in double precision (modulus k). libstdc++'s double versions are themselves only good
  // to a few 1e-14 (e.g. comp_ellint_2(sqrt(0.9)) is 3.4e-14 high against the long-double value
  // and against the 40-digit E(0.9) = 1.1047747327040733), so the 1e-14 check above uses long
  // double and this one allows 1e-13.
  for (double m : {0.0, 0.1, 0.387659278150, 0.5, 0.9}) {
    const double k = std::sqrt(m);
    for (double phi : {0.0, 0.3, 0.9186, 1.2, 0.5 * kPi}) {
      const IncompleteElliptic value = incomplete_elliptic(phi, m);
      EXPECT_NEAR(value.first_kind, std::ellint_1(k, phi), 1e-13 * std::max(1.0, value.first_kind));
      EXPECT_NEAR(value.second_kind, std::ellint_2(k, phi),
                  1e-13 * std::max(1.0, value.second_kind));
    }
    EXPECT_NEAR(complete_elliptic_k(m), std::comp_ellint_1(k), 1e-13 * std::comp_ellint_1(k));
    EXPECT_NEAR(complete_elliptic_e(m), std::comp_ellint_2(k), 1e-13 * std::comp_ellint_2(k));
  }
}

TEST(Elliptic, AmplitudeOutsideThePrincipalRange) {
  for (double m : {0.0, 0.3, 0.8}) {
    for (double phi : {-7.0, -2.0, -0.4, 1.6, 2.5, 3.2, 4.71238898038469, 9.0}) {
      EXPECT_LE(relative_error(elliptic_f(phi, m), reference_f(phi, m)), 1e-14) << phi << " " << m;
      EXPECT_LE(relative_error(elliptic_e(phi, m), reference_e(phi, m)), 1e-14) << phi << " " << m;
    }
  }
}

TEST(Elliptic, CompleteMatchesStd) {
  for (double m : parameter_grid()) {
    if (m < 0.0) continue;
    const long double k = std::sqrt(static_cast<long double>(m));
    const CompleteElliptic value = complete_elliptic(m);
    EXPECT_LE(relative_error(value.first_kind, std::comp_ellint_1(k)), 1e-14) << m;
    EXPECT_LE(relative_error(value.second_kind, std::comp_ellint_2(k)), 1e-14) << m;
  }
}

TEST(Elliptic, PublishedValues) {
  // Abramowitz & Stegun table 17.1 / DLMF: K(1/2) and E(1/2) for parameter m = 1/2.
  EXPECT_NEAR(complete_elliptic_k(0.5), 1.8540746773013719, 4e-16);
  // E(0.9) from a 40-digit AGM (Python decimal): 1.10477473270407332609...
  EXPECT_NEAR(complete_elliptic_e(0.9), 1.1047747327040733, 4e-16);
  EXPECT_NEAR(complete_elliptic_e(0.5), 1.3506438810476755, 4e-16);
  // Carlson (1995), sec. 3 test values.
  EXPECT_NEAR(carlson_rf_rd(1.0, 2.0, 0.0).rf, 1.3110287771461, 1e-13);
  EXPECT_NEAR(carlson_rf_rd(2.0, 3.0, 4.0).rf, 0.58408284167715, 1e-13);
  EXPECT_NEAR(carlson_rf_rd(0.0, 2.0, 1.0).rd, 1.7972103521034, 1e-13);
  EXPECT_NEAR(carlson_rf_rd(2.0, 3.0, 4.0).rd, 0.16510527294261, 1e-13);
}

TEST(Elliptic, DegenerateArgumentsGiveNoNaN) {
  const IncompleteElliptic at_zero_amplitude = incomplete_elliptic(0.0, 0.4);
  EXPECT_EQ(at_zero_amplitude.first_kind, 0.0);
  EXPECT_EQ(at_zero_amplitude.second_kind, 0.0);
  EXPECT_EQ(at_zero_amplitude.second_kind_dm, 0.0);
  const IncompleteElliptic at_zero_parameter = incomplete_elliptic(1.1, 0.0);
  EXPECT_NEAR(at_zero_parameter.first_kind, 1.1, 1e-15);
  EXPECT_NEAR(at_zero_parameter.second_kind, 1.1, 1e-15);
  // dE/dm at m = 0 is -(1/2) integral_0^phi sin^2 = -(phi/2 - sin(2 phi)/4)/2.
  EXPECT_NEAR(at_zero_parameter.second_kind_dm, -(0.55 - 0.25 * std::sin(2.2)) / 2.0, 1e-15);
  const CompleteElliptic complete_at_zero = complete_elliptic(0.0);
  EXPECT_NEAR(complete_at_zero.first_kind, 0.5 * kPi, 1e-15);
  EXPECT_NEAR(complete_at_zero.second_kind, 0.5 * kPi, 1e-15);
  EXPECT_NEAR(complete_at_zero.second_kind_dm, -kPi / 8.0, 1e-15);
  EXPECT_TRUE(std::isnan(elliptic_f(0.3, 1.5)));  // outside the domain: NaN, documented
  EXPECT_TRUE(std::isinf(complete_elliptic_k(1.0)));
  EXPECT_EQ(complete_elliptic_e(1.0), 1.0);
}

TEST(Elliptic, ParameterDerivativesMatchFiniteDifferences) {
  // Central differences of the long-double std functions: an independent derivative.
  for (double m : {1e-3, 0.05, 0.387, 0.7, 0.95}) {
    const double h = 1e-5 * std::min(m, 1.0 - m);
    for (double phi : {0.2, 0.9186, 1.4, 0.5 * kPi}) {
      const long double difference = (reference_e(phi, m + h) - reference_e(phi, m - h)) / (2 * h);
      EXPECT_LE(relative_error(incomplete_elliptic(phi, m).second_kind_dm, difference), 1e-8)
          << phi << " " << m;
    }
    const long double k_plus = std::sqrt(static_cast<long double>(m + h));
    const long double k_minus = std::sqrt(static_cast<long double>(m - h));
    const long double complete_difference =
        (std::comp_ellint_2(k_plus) - std::comp_ellint_2(k_minus)) / (2 * h);
    EXPECT_LE(relative_error(complete_elliptic(m).second_kind_dm, complete_difference), 1e-8) << m;
  }
}

}  // namespace
}  // namespace larmor::physics
