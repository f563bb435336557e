// Round trip through the exact forward model: attitude (no coning) -> body field -> scalar
// sensor with bias -> RLCD counts -> per-spin inversion, for the 1978 bias calibration.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <numbers>
#include <random>
#include <string>

#include "larmor/physics/attitude.hpp"
#include "larmor/physics/inversion.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/physics/rlcd.hpp"
#include "larmor/units.hpp"

namespace larmor::physics {
namespace {

constexpr double kPi = std::numbers::pi;
using larmor::units::degree;
constexpr double kSpinRate_rev_per_s = 2.48;
constexpr double kSpinPeriod_s = 1.0 / kSpinRate_rev_per_s;
constexpr double kReferenceFrequency_Hz = 1e6;

// A payload spinning at 2.48 rev/s about a fixed C (rho = 0, so the apparent and Euler spin
// rates coincide), in a steady field whose tail is at theta from C = z_B.
struct SteadyPayload {
  ConingAttitude attitude;
  ScalarMagnetometer sensor{kCesiumScaleFactor_Hz_per_nT, bias_1978_preflight()};
  Eigen::Vector3d field_inertial_nT;

  SteadyPayload(double Bg_nT, double theta, double tail_azimuth_in_K, double spin_rotation_ref) {
    attitude.coning_center_ra_ref = 243.75 * degree;
    attitude.coning_center_de_ref = 73.30 * degree;
    attitude.coning_rotation_ref = 348.29 * degree;
    attitude.spin_rotation_ref = spin_rotation_ref;
    attitude.spin_rate_coefficients = {2.0 * kPi * kSpinRate_rev_per_s};
    const Eigen::Vector3d tail_in_K(std::sin(theta) * std::cos(tail_azimuth_in_K),
                                    std::sin(theta) * std::sin(tail_azimuth_in_K), std::cos(theta));
    field_inertial_nT = -Bg_nT * (attitude.coning_to_inertial(0.0) * tail_in_K);
  }
  double frequency_Hz(double t) const {
    return sensor.frequency_Hz(attitude.body_to_inertial(t).transpose() * field_inertial_nT);
  }
};

InversionSetup setup_1978() {
  const BiasField bias = bias_1978_preflight();
  return {kReferenceFrequency_Hz, kCesiumScaleFactor_Hz_per_nT, bias.B0_nT, bias.gamma};
}

RlcdSettings settings_for(
    double Bg_nT, double theta, double larmor_phase, double reference_phase, double t_end) {
  // Level mid-way between the extremes of f, from the closed form's min and max.
  const BiasField bias = bias_1978_preflight();
  const double peak = kCesiumScaleFactor_Hz_per_nT * std::sqrt(peak_X_nT2(Bg_nT, theta, bias));
  const double minimum = peak * std::sqrt(1.0 - modulus_k2(Bg_nT, theta, bias));
  RlcdSettings s;
  s.level_Hz = 0.5 * (peak + minimum);
  s.reference_frequency_Hz = kReferenceFrequency_Hz;
  s.larmor_phase_cycles = larmor_phase;
  s.reference_phase_cycles = reference_phase;
  s.search_step_s = kSpinPeriod_s / 64.0;
  s.t_begin_s = 0.0;
  s.t_end_s = t_end;
  return s;
}

TEST(RoundTrip, RealValuedCountsInvertExactly) {
  double worst_Bg = 0.0;
  double worst_theta_deg = 0.0;
  double worst_peak_time = 0.0;
  int spins_checked = 0;
  for (double Bg = 20000.0; Bg <= 60000.0; Bg += 10000.0) {
    for (double theta_deg = 10.0; theta_deg <= 80.0; theta_deg += 10.0) {
      const double theta = theta_deg * degree;
      const SteadyPayload payload(Bg, theta, 0.3 + theta, 1.0 + 0.01 * Bg / 1000.0);
      const auto spins = count_spins([&](double t) { return payload.frequency_Hz(t); },
                                     settings_for(Bg, theta, 0.0, 0.0, 2.2 * kSpinPeriod_s));
      ASSERT_GE(spins.size(), 1u);
      for (const SpinRecord& s : spins) {
        const SpinInversion r =
            invert_spin({s.R1_real, s.R2_real, s.C1_real, s.C2_real}, setup_1978());
        ASSERT_EQ(r.status, InversionStatus::ok);
        worst_Bg = std::max(worst_Bg, std::abs(r.plus.Bg_nT - Bg));
        worst_theta_deg = std::max(worst_theta_deg, std::abs(r.plus.theta / degree - theta_deg));
        // T_n = t1 + R1/(2 f_R) must be where the field head's body azimuth meets the bias's.
        const double t_n = s.t1_s + s.R1_real / (2.0 * kReferenceFrequency_Hz);
        const Eigen::Vector3d body =
            payload.attitude.body_to_inertial(t_n).transpose() * payload.field_inertial_nT;
        const double mismatch =
            std::remainder(azimuth(body) - payload.sensor.bias.azimuth(), 2.0 * kPi);
        EXPECT_NEAR(mismatch, 0.0, 1e-10);
        worst_peak_time = std::max(worst_peak_time, std::abs(s.t_peak_s - t_n));
        ++spins_checked;
      }
    }
  }
  std::cout << "[round trip, real-valued counts] " << spins_checked
            << " spins: max |dBg| = " << worst_Bg << " nT, max |dtheta| = " << worst_theta_deg
            << " deg, max |t_peak(Brent) - T_n| = " << worst_peak_time << " s\n";
  RecordProperty("max_Bg_error_nT", std::to_string(worst_Bg));
  RecordProperty("max_theta_error_deg", std::to_string(worst_theta_deg));
  EXPECT_LE(worst_Bg, 1e-6);
  EXPECT_LE(worst_theta_deg, 1e-8);
  EXPECT_LE(worst_peak_time, 1e-7);
}

TEST(RoundTrip, IntegerCountsErrorBudget) {
  // Random fields, spin phases, Larmor and reference phases from a fixed seed; one spin each.
  std::mt19937_64 random(19780309);
  std::uniform_real_distribution<double> field(20000.0, 60000.0);
  std::uniform_real_distribution<double> angle_deg(10.0, 80.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  constexpr int kCases = 3200;
  constexpr int kBins = 7;  // theta 10-20, ..., 70-80 deg
  double sum_Bg2 = 0.0, sum_theta2 = 0.0, max_Bg = 0.0, max_theta = 0.0;
  double bin_sum_Bg2[kBins] = {}, bin_sum_theta2[kBins] = {};
  int bin_count[kBins] = {};
  int failures = 0;
  for (int i = 0; i < kCases; ++i) {
    const double Bg = field(random);
    const double theta_deg = angle_deg(random);
    const double tail_azimuth = 2.0 * kPi * unit(random);
    const double spin_rotation = 2.0 * kPi * unit(random);
    const double larmor_phase = unit(random);
    const double reference_phase = unit(random);
    const SteadyPayload payload(Bg, theta_deg * degree, tail_azimuth, spin_rotation);
    const auto spins = count_spins(
        [&](double t) { return payload.frequency_Hz(t); },
        settings_for(Bg, theta_deg * degree, larmor_phase, reference_phase, 2.05 * kSpinPeriod_s));
    if (spins.empty()) {
      ++failures;
      continue;
    }
    const SpinRecord& s = spins.front();
    const SpinInversion r = invert_spin({static_cast<double>(s.R1), static_cast<double>(s.R2),
                                         static_cast<double>(s.C1), static_cast<double>(s.C2)},
                                        setup_1978());
    if (r.status != InversionStatus::ok) {
      ++failures;
      continue;
    }
    const double error_Bg = r.plus.Bg_nT - Bg;
    const double error_theta = r.plus.theta / degree - theta_deg;
    sum_Bg2 += error_Bg * error_Bg;
    sum_theta2 += error_theta * error_theta;
    max_Bg = std::max(max_Bg, std::abs(error_Bg));
    max_theta = std::max(max_theta, std::abs(error_theta));
    const int bin = std::clamp(static_cast<int>((theta_deg - 10.0) / 10.0), 0, kBins - 1);
    bin_sum_Bg2[bin] += error_Bg * error_Bg;
    bin_sum_theta2[bin] += error_theta * error_theta;
    ++bin_count[bin];
  }
  const int used = kCases - failures;
  const double rms_Bg = std::sqrt(sum_Bg2 / used);
  const double rms_theta = std::sqrt(sum_theta2 / used);
  std::cout << "[round trip, integer counts] " << used << " cases: RMS dBg = " << rms_Bg
            << " nT, RMS dtheta = " << rms_theta << " deg, max |dBg| = " << max_Bg
            << " nT, max |dtheta| = " << max_theta << " deg\n";
  for (int b = 0; b < kBins; ++b) {
    std::cout << "    theta " << 10 + 10 * b << "-" << 20 + 10 * b
              << " deg: RMS dBg = " << std::sqrt(bin_sum_Bg2[b] / bin_count[b])
              << " nT, RMS dtheta = " << std::sqrt(bin_sum_theta2[b] / bin_count[b]) << " deg ("
              << bin_count[b] << " cases)\n";
  }
  RecordProperty("rms_Bg_nT", std::to_string(rms_Bg));
  RecordProperty("rms_theta_deg", std::to_string(rms_theta));
  RecordProperty("max_Bg_nT", std::to_string(max_Bg));
  RecordProperty("max_theta_deg", std::to_string(max_theta));
  EXPECT_EQ(failures, 0);
  EXPECT_GE(used, 3000);
  EXPECT_LE(rms_Bg, 0.6);
  EXPECT_LE(rms_theta, 0.02);
  EXPECT_LE(max_Bg, 2.0);
  EXPECT_LE(max_theta, 0.07);
}

}  // namespace
}  // namespace larmor::physics
