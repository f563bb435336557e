// Per-spin inversion against the independent Python vectors and against closed-form counts
// built with the std elliptic integrals.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/physics/inversion.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/units.hpp"

namespace larmor::physics {
namespace {

constexpr double kPi = std::numbers::pi;
using larmor::units::degree;

struct VectorRow {
  SpinCounts counts;
  InversionSetup setup;
  double k2, X_nT2, Bg_plus_nT, theta_plus_deg, Bg_minus_nT, theta_minus_deg;
};

std::vector<VectorRow> read_vectors() {
  std::ifstream in(std::string(LARMOR_SHARED_DATA_DIR) +
                   "/examples/per-spin-inversion-vectors.csv");
  std::vector<VectorRow> rows;
  std::string line;
  bool header_seen = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header_seen) {
      header_seen = true;  // R1,R2,C1,C2,f_R_Hz,K_Hz_per_nT,B0_nT,gamma_deg,k2,X_nT2,...
      continue;
    }
    std::stringstream fields(line);
    std::vector<double> v;
    std::string cell;
    while (std::getline(fields, cell, ',')) v.push_back(std::stod(cell));
    if (v.size() != 14) continue;
    rows.push_back({{v[0], v[1], v[2], v[3]},
                    {v[4], v[5], v[6], v[7] * degree},
                    v[8],
                    v[9],
                    v[10],
                    v[11],
                    v[12],
                    v[13]});
  }
  return rows;
}

TEST(Inversion, ReproducesIndependentVectors) {
  const std::vector<VectorRow> rows = read_vectors();
  ASSERT_EQ(rows.size(), 4u) << "per-spin-inversion-vectors.csv not found or changed";
  for (const VectorRow& row : rows) {
    const SpinInversion r = invert_spin(row.counts, row.setup);
    ASSERT_EQ(r.status, InversionStatus::ok) << to_string(r.status);
    EXPECT_NEAR(r.k2, row.k2, 1e-11);
    EXPECT_NEAR(r.X_nT2, row.X_nT2, 1e-10 * row.X_nT2);
    EXPECT_NEAR(r.plus.Bg_nT, row.Bg_plus_nT, 1e-3);
    EXPECT_NEAR(r.plus.theta / degree, row.theta_plus_deg, 1e-6);
    EXPECT_NEAR(r.minus.Bg_nT, row.Bg_minus_nT, 1e-3);
    EXPECT_NEAR(r.minus.theta / degree, row.theta_minus_deg, 1e-6);
    EXPECT_GT(r.iterations, 0);
  }
}

TEST(Inversion, WarmStartChangesOnlyTheIterationCount) {
  for (const VectorRow& row : read_vectors()) {
    const SpinInversion cold = invert_spin(row.counts, row.setup);
    for (double warm : {0.01, row.k2 + 1e-4, 0.95}) {
      const SpinInversion w = invert_spin(row.counts, row.setup, warm);
      ASSERT_EQ(w.status, InversionStatus::ok);
      EXPECT_NEAR(w.k2, cold.k2, 1e-14);
      EXPECT_NEAR(w.plus.Bg_nT, cold.plus.Bg_nT, 1e-8);
    }
    EXPECT_LE(invert_spin(row.counts, row.setup, row.k2 + 1e-4).iterations, 3);
  }
}

// Real-valued counts of the closed-form model, via std::ellint_2 (modulus k = sqrt(m)) in long
// double: libstdc++'s double versions are only good to ~3e-14, which would show in k2.
SpinCounts closed_form_counts(double Bg_nT,
                              double theta,
                              const BiasField& bias,
                              double phi1,
                              double period_s,
                              double K,
                              double f_R) {
  const double x = peak_X_nT2(Bg_nT, theta, bias);
  const long double k = std::sqrt(static_cast<long double>(modulus_k2(Bg_nT, theta, bias)));
  const double scale = 2.0 * period_s * K * std::sqrt(x) / kPi;
  const double high = static_cast<double>(scale * std::ellint_2(k, static_cast<long double>(phi1)));
  const double whole = static_cast<double>(scale * std::comp_ellint_2(k));
  const double reference_high = f_R * period_s * 2.0 * phi1 / kPi;
  return {reference_high, f_R * period_s - reference_high, high, whole - high};
}

TEST(Inversion, ExactOnClosedFormCounts) {
  const BiasField bias = bias_1978_preflight();
  const InversionSetup setup{1e6, kCesiumScaleFactor_Hz_per_nT, bias.B0_nT, bias.gamma};
  for (double Bg : {20000.0, 41000.0, 60000.0}) {
    for (double theta_deg : {0.5, 10.0, 45.0, 80.0, 89.0}) {
      for (double phi1 : {0.3, 0.9, 1.3}) {
        const SpinCounts counts = closed_form_counts(Bg, theta_deg * degree, bias, phi1, 1.0 / 2.48,
                                                     setup.K_Hz_per_nT, 1e6);
        const SpinInversion r = invert_spin(counts, setup);
        ASSERT_EQ(r.status, InversionStatus::ok) << Bg << " " << theta_deg << " " << phi1;
        EXPECT_NEAR(r.plus.Bg_nT, Bg, 1e-6);
        EXPECT_NEAR(r.plus.theta / degree, theta_deg, 1e-8);
        EXPECT_NEAR(r.k2, modulus_k2(Bg, theta_deg * degree, bias), 1e-13);
      }
    }
  }
}

TEST(Inversion, FieldAlongTheSpinAxisGivesZeroParameter) {
  // theta = 0: no modulation (m = 0), the high half's share of counts equals its share of time.
  const SpinInversion r = invert_spin({200000.0, 200000.0, 39000.0, 39000.0},
                                      {1e6, kCesiumScaleFactor_Hz_per_nT, 9957.0, 7.78 * degree});
  ASSERT_EQ(r.status, InversionStatus::ok);
  EXPECT_EQ(r.k2, 0.0);
  EXPECT_EQ(r.plus.theta, 0.0);
  // f = K sqrt(X) throughout: 78000 cycles in 0.4 s.
  EXPECT_NEAR(std::sqrt(r.X_nT2), 78000.0 / 0.4 / kCesiumScaleFactor_Hz_per_nT, 1e-8);
}

TEST(Inversion, ReportsImpossibleCountsWithoutNaNSurprises) {
  const InversionSetup setup{1e6, kCesiumScaleFactor_Hz_per_nT, 9957.0, 7.78 * degree};
  // High half has a smaller share of Larmor cycles than of time: f would peak in the low half.
  const SpinInversion low = invert_spin({236485, 167012, 40000, 38000}, setup);
  EXPECT_EQ(low.status, InversionStatus::ratio_out_of_range);
  EXPECT_TRUE(std::isnan(low.plus.Bg_nT));
  // Share above sin(phi1), unreachable even at m -> 1.
  EXPECT_EQ(invert_spin({236485, 167012, 78000, 100}, setup).status,
            InversionStatus::ratio_out_of_range);
  EXPECT_EQ(invert_spin({0, 167012, 48789, 29450}, setup).status, InversionStatus::invalid_input);
  EXPECT_EQ(invert_spin({236485, 167012, 48789, NAN}, setup).status,
            InversionStatus::invalid_input);
  EXPECT_EQ(invert_spin({236485, 167012, 48789, 29450}, {1e6, 3.49854, 9957.0, 2.0}).status,
            InversionStatus::invalid_input);  // cos(gamma) < 0: bias leaning the wrong way
}

TEST(Inversion, NegativeDiscriminantIsReported) {
  // A deep modulation (m = 0.9) needs Bg sin(theta) ~ B0; a peak field 10 times B0 cannot have
  // it: (S + B0 cos g)^2 = (0.9 * 100 B0^2 / (4 B0 cos g) + B0 cos g)^2 > X = 100 B0^2.
  const double b0 = 9957.0;
  const double gamma = 7.78 * degree;
  const double m = 0.9;
  const double sqrt_x = 10.0 * b0;
  const double period = 0.4;
  const double phi1 = 0.8;
  const double scale = 2.0 * period * kCesiumScaleFactor_Hz_per_nT * sqrt_x / kPi;
  const double k = std::sqrt(m);
  const double high = scale * std::ellint_2(k, phi1);
  const double low = scale * std::comp_ellint_2(k) - high;
  const double reference_high = 1e6 * period * 2.0 * phi1 / kPi;
  const SpinInversion r = invert_spin({reference_high, 1e6 * period - reference_high, high, low},
                                      {1e6, kCesiumScaleFactor_Hz_per_nT, b0, gamma});
  EXPECT_EQ(r.status, InversionStatus::negative_discriminant);
  EXPECT_NEAR(r.k2, m, 1e-12);
  EXPECT_NEAR(std::sqrt(r.X_nT2), sqrt_x, 1e-6);
  EXPECT_TRUE(std::isnan(r.plus.Bg_nT));
}

}  // namespace
}  // namespace larmor::physics
