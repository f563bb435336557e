// Analysis stages of the magnetometer plugin: the no-coning approximation error (Sandel's
// method) and the sensitivity to bias-field errors, checked against the exact model without
// coning, against their scaling with the coning angle, and against the sec. 4.2 closed form
// written out independently here.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <span>
#include <string>

#include "flight_fixtures.hpp"
#include "harness.hpp"
#include "larmor/flight/coning.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/spin.hpp"

using namespace larmor;

namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

// The 1978 flight's values (physics.md sec. 4, 5): the stages take a flight's own from its
// products; standalone they are given as parameters.
const std::map<std::string, std::string> flight_1978{{"Bg_nT", "50000"},
                                                     {"theta_c_deg", "45.2"},
                                                     {"rho_deg", "0.22"},
                                                     {"omega_c_deg_per_s", "44.32"},
                                                     {"omega_s_deg_per_s", "847.97"},
                                                     {"B0_nT", "9957"},
                                                     {"gamma_deg", "7.78"},
                                                     {"psi0_deg", "22.6"},
                                                     {"K_Hz_per_nT", "3.49854"},
                                                     {"f_R_Hz", "1e6"}};

harness::Products run(const std::string& type,
                      std::map<std::string, std::string> params,
                      const harness::Products& inputs = {}) {
  harness::RecordingContext context;
  if (inputs.empty()) params.merge(std::map<std::string, std::string>(flight_1978));
  if (type == "magnetometer.bias_sensitivity" && inputs.empty())
    params.emplace("scan_theta_c2_deg", "41");
  auto out = harness::run_stage(type, params, inputs, context);
  std::cout << context.text() << "\n";
  return out;
}

void print(const harness::Products& out, const std::string& name) {
  std::cout << "--- " << name << "\n";
  harness::product<Table>(out, name).write(std::cout);
}

double largest_abs(std::span<const double> v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

// The sec. 4.2 equations, written out from physics.md (not the SDK): X and k^2 of a field
// (Bg, theta) with bias (B0, gamma), then the plus-branch (Bg, theta) of those (X, k^2) with
// another bias.
struct Field {
  double Bg_nT, theta;
};
Field reinvert(Field truth, double B0, double gamma, double B0_trial, double gamma_trial) {
  const double X =
      truth.Bg_nT * truth.Bg_nT + B0 * B0 + 2 * truth.Bg_nT * B0 * std::sin(truth.theta + gamma);
  const double k2 = 4 * truth.Bg_nT * B0 * std::sin(truth.theta) * std::cos(gamma) / X;
  // X = (Bg cos theta + B0' sin gamma')^2 + (Bg sin theta + B0' cos gamma')^2 and
  // k^2 X = 4 (Bg sin theta) B0' cos gamma'.
  const double S = k2 * X / (4 * B0_trial * std::cos(gamma_trial));
  const double C = std::sqrt(X - std::pow(S + B0_trial * std::cos(gamma_trial), 2)) -
                   B0_trial * std::sin(gamma_trial);
  return {std::hypot(S, C), std::atan2(S, C)};
}

}  // namespace

// --- magnetometer.approximation_error ---------------------------------------------------------

TEST(ApproximationError, VanishesWithoutConing) {
  // Without coning f(t) is exactly the elliptic form, so unfloored counts invert back to the
  // truth: only the quadrature and root-finding tolerances remain.
  const auto out = run("magnetometer.approximation_error", {{"rho_deg", "0"}});
  const auto& errors = harness::product<Table>(out, "errors");
  ASSERT_EQ(errors.rows(), 24u);
  EXPECT_LT(largest_abs(errors.doubles("dBg_peak_nT")), 1e-6);
  EXPECT_LT(largest_abs(errors.doubles("dBg_mid_nT")), 1e-6);
  EXPECT_LT(largest_abs(errors.doubles("dtheta_peak_deg")), 1e-8);
  EXPECT_LT(largest_abs(errors.doubles("dtheta_mid_deg")), 1e-8);
  EXPECT_LT(largest_abs(errors.doubles("dtheta_t_max_deg")), 1e-8);
}

TEST(ApproximationError, Flight1978) {
  const auto out = run("magnetometer.approximation_error", {});
  print(out, "errors");
  print(out, "summary");
  const auto& summary = harness::product<Table>(out, "summary");
  const double dBg = summary.doubles("max_abs_dBg_peak_nT")[0];
  const double dtheta_peak = summary.doubles("max_abs_dtheta_peak_deg")[0];
  const double dtheta_mid = summary.doubles("max_abs_dtheta_mid_deg")[0];
  // Thesis: about 1 nT and 0.03 deg; independent: 1.3 nT, 0.021 deg (peak), 0.002-0.010 deg
  // (midpoint). Bounds wide enough for either, tight enough to catch a wrong model.
  EXPECT_GT(dBg, 0.5);
  EXPECT_LT(dBg, 3.0);
  EXPECT_GT(dtheta_peak, 0.01);
  EXPECT_LT(dtheta_peak, 0.04);
  EXPECT_GT(dtheta_mid, 0.001);
  EXPECT_LT(dtheta_mid, 0.012);
  // The inversion represents the midpoint better than the peak (sec. 4.2).
  EXPECT_LT(dtheta_mid, 0.5 * dtheta_peak);
  // Largest where theta changes fastest, 90 or 270 deg (one step either side allowed).
  const double at = summary.doubles("phase_of_max_dtheta_peak_deg")[0];
  EXPECT_TRUE(std::abs(at - 90) <= 15 || std::abs(at - 270) <= 15) << at;
  const double at_Bg = summary.doubles("phase_of_max_dBg_peak_deg")[0];
  EXPECT_TRUE(std::abs(at_Bg - 90) <= 15 || std::abs(at_Bg - 270) <= 15) << at_Bg;
}

TEST(ApproximationError, ScalesLinearlyWithConingAngle) {
  // To first order the error comes from theta changing within a spin, at rho omega_c sin(phase):
  // linear in rho (the second-order terms are rho/theta ~ 1% smaller at these angles).
  auto largest_errors = [](const std::string& rho) {
    const auto out = run("magnetometer.approximation_error", {{"rho_deg", rho}});
    const auto& s = harness::product<Table>(out, "summary");
    return std::pair{s.doubles("max_abs_dBg_peak_nT")[0], s.doubles("max_abs_dtheta_peak_deg")[0]};
  };
  const auto [Bg1, theta1] = largest_errors("0.22");
  const auto [Bg2, theta2] = largest_errors("0.44");
  const auto [Bg4, theta4] = largest_errors("0.88");
  EXPECT_NEAR(Bg2 / Bg1, 2.0, 0.05);
  EXPECT_NEAR(Bg4 / Bg1, 4.0, 0.1);
  EXPECT_NEAR(theta2 / theta1, 2.0, 0.05);
  EXPECT_NEAR(theta4 / theta1, 4.0, 0.1);
}

TEST(ApproximationError, EarlierFlightConing) {
  // Earlier flights: coning angle 15 times larger, coning rate 5 times lower (thesis sec. 3.2.1).
  const auto slow =
      run("magnetometer.approximation_error", {{"rho_deg", "3"}, {"omega_c_deg_per_s", "9"}});
  print(slow, "summary");
  const auto fast = run("magnetometer.approximation_error", {{"rho_deg", "3"}});
  const auto& s = harness::product<Table>(slow, "summary");
  const auto& f = harness::product<Table>(fast, "summary");
  // The theta drift within a spin scales with omega_c / (omega_s + omega_c): 9 vs 44.32 deg/s.
  const double expected = (9.0 / (847.97 + 9.0)) / (44.32 / (847.97 + 44.32));
  const double ratio =
      s.doubles("max_abs_dtheta_peak_deg")[0] / f.doubles("max_abs_dtheta_peak_deg")[0];
  EXPECT_NEAR(ratio, expected, 0.2 * expected);
}

TEST(ApproximationError, DependsOnTheReferenceLevel) {
  // f_ref sets where t1, t2 fall and so which part of the spin each half integrates: the
  // midpoint error moves within about 0.001-0.010 deg (the independent evaluation's
  // 0.002-0.010 deg), while theta at the peak of f stays off by the spin's own drift.
  std::cout << "f_ref_fraction,max_abs_dBg_nT,max_abs_dtheta_peak_deg,max_abs_dtheta_mid_deg\n";
  double smallest_mid = 1, largest_mid = 0;
  for (const char* fraction : {"0.05", "0.25", "0.5", "0.75", "0.95"}) {
    const auto out = run("magnetometer.approximation_error", {{"f_ref_fraction", fraction}});
    const auto& s = harness::product<Table>(out, "summary");
    const double dBg = s.doubles("max_abs_dBg_peak_nT")[0];
    const double peak = s.doubles("max_abs_dtheta_peak_deg")[0];
    const double mid = s.doubles("max_abs_dtheta_mid_deg")[0];
    std::cout << fraction << "," << dBg << "," << peak << "," << mid << "\n";
    EXPECT_LT(dBg, 4.0) << fraction;
    EXPECT_LT(peak, 0.035) << fraction;
    EXPECT_LT(mid, 0.012) << fraction;
    smallest_mid = std::min(smallest_mid, mid);
    largest_mid = std::max(largest_mid, mid);
  }
  EXPECT_GT(largest_mid, 3 * smallest_mid);  // it does depend on f_ref
}

// --- magnetometer.bias_sensitivity ------------------------------------------------------------

TEST(BiasSensitivity, MatchesTheClosedForm) {
  const auto out = run("magnetometer.bias_sensitivity", {});
  print(out, "sensitivity");
  print(out, "recovered_bias");
  const auto& t = harness::product<Table>(out, "sensitivity");
  ASSERT_EQ(t.rows(), 4u);
  const double B0 = 9957, gamma = 7.78 * kDegree;
  const Field truth{50000, 45.2 * kDegree};
  const Field by_B0 = reinvert(truth, B0, gamma, B0 + 50, gamma);
  const Field by_gamma = reinvert(truth, B0, gamma, B0, gamma + 1 * kDegree);
  const double cf[2][2] = {
      {by_B0.Bg_nT - truth.Bg_nT, (by_B0.theta - truth.theta) / kDegree},
      {by_gamma.Bg_nT - truth.Bg_nT, (by_gamma.theta - truth.theta) / kDegree}};
  // The independent evaluation's first-order values (rounded): +50 nT B0 -> -18 nT, -0.26 deg;
  // +1 deg gamma -> -116 nT, +0.27 deg.
  const double quoted[2][2] = {{-18, -0.26}, {-116, 0.27}};
  for (std::size_t row = 0; row < 2; ++row) {  // rows 0, 1: rho 0.22 deg
    EXPECT_NEAR(t.doubles("rho_deg")[row], 0.22, 1e-12);
    const double dBg = t.doubles("dBg_nT")[row], dtheta = t.doubles("dtheta_deg")[row];
    EXPECT_NEAR(dBg, cf[row][0], 0.01 * std::abs(cf[row][0])) << t.strings("quantity")[row];
    EXPECT_NEAR(dtheta, cf[row][1], 0.01 * std::abs(cf[row][1])) << t.strings("quantity")[row];
    EXPECT_NEAR(dBg, quoted[row][0], 0.06 * std::abs(quoted[row][0]));
    EXPECT_NEAR(dtheta, quoted[row][1], 0.06 * std::abs(quoted[row][1]));
    EXPECT_NEAR(t.doubles("closed_form_dBg_nT")[row], cf[row][0], 1e-6);
    EXPECT_NEAR(t.doubles("closed_form_dtheta_deg")[row], cf[row][1], 1e-9);
  }
  // The thesis: with rho = 0.2 deg the modulation is below 1 nT, so the pre-flight bias stands.
  EXPECT_LT(std::abs(t.doubles("modulation_Bg_nT")[0]), 1.0);
  EXPECT_LT(std::abs(t.doubles("modulation_Bg_nT")[1]), 1.0);
  // With rho = 3 deg a 1 deg gamma error shows: rho * d(dBg)/d(theta), about 2.3 nT per deg of
  // theta per deg of gamma error from the closed form.
  const Field up = reinvert({50000, 45.3 * kDegree}, B0, gamma, B0, gamma + 1 * kDegree);
  const Field down = reinvert({50000, 45.1 * kDegree}, B0, gamma, B0, gamma + 1 * kDegree);
  const double slope = ((up.Bg_nT - 50000) - (down.Bg_nT - 50000)) / 0.2;  // nT per deg
  EXPECT_NEAR(t.doubles("modulation_Bg_nT")[3], 3.0 * slope, 0.05 * std::abs(3.0 * slope));
  // In phase with the theta extremes: the quadrature part is much smaller.
  EXPECT_LT(std::abs(t.doubles("quadrature_Bg_nT")[3]),
            0.05 * std::abs(t.doubles("modulation_Bg_nT")[3]));
}

TEST(BiasSensitivity, ModulationScanRecoversTheTrueBias) {
  const auto out = run("magnetometer.bias_sensitivity", {{"scan_rho_deg", "3"}});
  const auto& r = harness::product<Table>(out, "recovered_bias");
  ASSERT_EQ(r.rows(), 3u);
  for (std::size_t i = 0; i < r.rows(); ++i) {
    // The assumed bias is off by 50 nT and 1 deg: its modulation is clearly visible.
    EXPECT_GT(std::abs(r.doubles("start_modulation_Bg_nT")[i]), 0.3) << r.strings("method")[i];
  }
  // 1-D scans: the grid minimum is within one step of the truth.
  EXPECT_NEAR(r.doubles("gamma_deg")[0], 7.78, r.doubles("gamma_resolution_deg")[0] + 1e-9);
  EXPECT_NEAR(r.doubles("B0_nT")[1], 9957, r.doubles("B0_resolution_nT")[1] + 1e-9);
  // 2-D from two epochs (theta_c 45.2 and 41 deg): noise-free, so it lands on the truth up to
  // what the approximation-error correction leaves (about 0.1 nT, 0.0005 deg), although its
  // stated resolution (per 0.1 nT of modulation error) is poor, the two valleys being nearly
  // parallel.
  EXPECT_NEAR(r.doubles("B0_nT")[2], 9957, 1.0);
  EXPECT_NEAR(r.doubles("gamma_deg")[2], 7.78, 0.002);
  EXPECT_GT(r.doubles("B0_resolution_nT")[2], 10.0);
}
TEST(BiasSensitivity, ScanWorksFromTheOtherSide) {
  // Start below the truth in both: -100 nT, -0.5 deg.
  const auto out =
      run("magnetometer.bias_sensitivity", {{"dB0_nT", "-100"}, {"dgamma_deg", "-0.5"}});
  print(out, "recovered_bias");
  const auto& r = harness::product<Table>(out, "recovered_bias");
  ASSERT_EQ(r.rows(), 3u);
  EXPECT_NEAR(r.doubles("gamma_deg")[0], 7.78, r.doubles("gamma_resolution_deg")[0] + 1e-9);
  EXPECT_NEAR(r.doubles("B0_nT")[1], 9957, r.doubles("B0_resolution_nT")[1] + 1e-9);
  EXPECT_NEAR(r.doubles("B0_nT")[2], 9957, 1.0);
  EXPECT_NEAR(r.doubles("gamma_deg")[2], 7.78, 0.002);
}

TEST(BiasSensitivity, ApproximationErrorPullsTheScanWithoutCorrection) {
  // At rho = 3 deg the no-coning approximation error has a cos(phase) part of its own; left in,
  // it shifts the zero of the B0 scan (whose sensitivity is only about 0.009 nT of modulation
  // per nT of B0) by several nT.
  const auto out = run("magnetometer.bias_sensitivity", {{"correct_approximation_error", "false"}});
  print(out, "recovered_bias");
  const auto& r = harness::product<Table>(out, "recovered_bias");
  EXPECT_GT(std::abs(r.doubles("B0_nT")[1] - 9957), 3 * r.doubles("B0_resolution_nT")[1]);
}

namespace {

// A flight that is not 1978 (issue 8, sec. 5): another bias, field, coning and spin, given as
// products the way reduce-flight.yaml connects them.
harness::Products other_flight() {
  auto meta = test_fixtures::flight_1978();
  meta->magnetometer =
      FlightMeta::Magnetometer{3.49854, 2e6, std::nullopt, {8000, 5.0, 10.0, 0, 0}};
  auto per_spin = std::make_shared<PerSpinField>();
  std::vector<double> t, Bg;
  for (int i = 0; i <= 100; ++i) {
    t.push_back(100 + 4.0 * i);
    Bg.push_back(47000 + 10.0 * i);  // median 47500 nT, at 300 s
  }
  per_spin->set(PerSpinField::t_mid_s, t).set(PerSpinField::Bg_nT, Bg);
  auto coning = std::make_shared<ConingParameters>();
  coning->set(ConingParameters::status, {std::string(coning_status::measured)})
      .set(ConingParameters::rho, {2.9})
      .set(ConingParameters::rho_rate, {1e-3 / 3})  // 3 deg at 300 s
      .set(ConingParameters::theta_c, {41.0})
      .set(ConingParameters::theta_c_rate, {-0.01});  // 38 deg at 300 s
  auto center = std::make_shared<ConingCenter>();
  center->set(ConingCenter::omega_c, {9.0});
  auto fit = std::make_shared<SpinFit>();
  fit->set(SpinFit::rate, {std::string(spin_rate::omega_s)})
      .set(SpinFit::degree, {std::int64_t(1)})
      .set(SpinFit::a0, {600.0})
      .set(SpinFit::a1, {0.1});  // 630 deg/s at 300 s
  return {{"flight", meta},
          {"per_spin", per_spin},
          {"coning", coning},
          {"center", center},
          {"spin_fit", fit}};
}

const std::map<std::string, std::string> other_flight_values{
    {"Bg_nT", "47500"},         {"theta_c_deg", "38"},        {"rho_deg", "3"},
    {"omega_c_deg_per_s", "9"}, {"omega_s_deg_per_s", "630"}, {"B0_nT", "8000"},
    {"gamma_deg", "5"},         {"psi0_deg", "10"},           {"K_Hz_per_nT", "3.49854"},
    {"f_R_Hz", "2e6"}};

TEST(ApproximationError, TakesTheFlightsOwnValues) {
  const auto from_products = run("magnetometer.approximation_error", {}, other_flight());
  const auto given = run("magnetometer.approximation_error", other_flight_values);
  const auto flight_1978_run = run("magnetometer.approximation_error", {});
  const auto& a = harness::product<Table>(from_products, "summary");
  const auto& b = harness::product<Table>(given, "summary");
  const auto& c = harness::product<Table>(flight_1978_run, "summary");
  EXPECT_EQ(a.metadata.at("from_B0_nT"), "flight.yaml magnetometer.bias.B0_nT");
  EXPECT_EQ(a.metadata.at("from_omega_c_deg_per_s"), "the coning center's inertial omega_c");
  for (const char* column : {"max_abs_dBg_peak_nT", "max_abs_dtheta_peak_deg"}) {
    EXPECT_NEAR(a.doubles(column)[0], b.doubles(column)[0], 1e-9 * std::abs(b.doubles(column)[0]))
        << column;
    EXPECT_GT(std::abs(a.doubles(column)[0] - c.doubles(column)[0]),
              0.1 * std::abs(c.doubles(column)[0]))
        << column << ": the 1978 values would give nearly the same";
  }
  // A parameter still overrides the flight's value.
  const auto overridden =
      run("magnetometer.approximation_error", {{"rho_deg", "1.5"}}, other_flight());
  EXPECT_EQ(harness::product<Table>(overridden, "summary").metadata.at("from_rho_deg"),
            "parameter");
}

TEST(BiasSensitivity, TakesTheFlightsOwnValues) {
  const auto from_products = run("magnetometer.bias_sensitivity", {}, other_flight());
  // The epochs of the 2-D estimate: theta_c at the first and last spins (41 - 0.01 t).
  auto given_values = other_flight_values;
  given_values["theta_c_deg"] = "40";
  given_values["scan_theta_c2_deg"] = "36";
  given_values["rho_deg"] = "3";
  const auto given = run("magnetometer.bias_sensitivity", given_values);
  const auto& a = harness::product<Table>(from_products, "sensitivity");
  const auto& b = harness::product<Table>(given, "sensitivity");
  ASSERT_EQ(a.rows(), b.rows());
  // The closed form depends on Bg, theta_c and the bias only: the flight's, not 1978's.
  for (std::size_t k = 0; k < a.rows(); ++k)
    EXPECT_NEAR(a.doubles("closed_form_dBg_nT")[k], b.doubles("closed_form_dBg_nT")[k], 1e-9);
  EXPECT_EQ(harness::product<Table>(from_products, "recovered_bias").metadata.at("true_B0_nT"),
            "8000");
}

// Without measured coning there is no coning phase to scan: the stage runs and says so.
TEST(ApproximationError, WithoutConingWritesNoRows) {
  auto inputs = other_flight();
  auto coning = std::make_shared<ConingParameters>();
  coning->set(ConingParameters::status, {std::string(coning_status::upper_limit)})
      .set(ConingParameters::rho, {0.05})
      .set(ConingParameters::rho_rate, {std::nan("")})
      .set(ConingParameters::theta_c, {41.0})
      .set(ConingParameters::theta_c_rate, {-0.01});
  auto center = std::make_shared<ConingCenter>();
  center->set(ConingCenter::omega_c, {std::nan("")});
  inputs["coning"] = coning;
  inputs["center"] = center;
  const auto out = run("magnetometer.approximation_error", {}, inputs);
  EXPECT_EQ(harness::product<Table>(out, "errors").rows(), 0u);
  const auto bias = run("magnetometer.bias_sensitivity", {}, inputs);
  EXPECT_EQ(harness::product<Table>(bias, "sensitivity").rows(), 0u);
}

}  // namespace
