// Coning stages (physics.md sec. 4.3) against synthetic theta(t) made from the exact attitude
// geometry, independently of the fitted model: the SDK's ConingAttitude gives z_B(t), a field
// tail u(t) is placed at a known angle theta_c(t) from the coning center C (moving along the
// meridian of K through C, so its azimuth phi_c in K stays fixed), and theta = angle(u, z_B) at
// the spin midpoints (2.48 rev/s) plus 0.01 deg RMS noise (the per-spin inversion's).
//
// Truth: rho(t) from the attitude, theta_c(t) by construction, and since
// u . z_B = cos theta_c cos rho + sin theta_c sin rho sin(phi_c - CRA), theta is at a maximum
// where CRA - phi_c - 90 deg = 0 mod 360 deg; omega_c = dCRA/dt.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>
#include <random>
#include <type_traits>
#include <variant>

#include "harness.hpp"
#include "larmor/flight/coning.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/units.hpp"

using namespace larmor;
using larmor::units::degree;

namespace {

constexpr double two_pi = 2 * std::numbers::pi;

struct Scenario {
  physics::ConingAttitude attitude = physics::star_sensor_attitude_1978();
  double theta_c0_deg = 45.206;          // theta_c(0), the thesis's magnetometer-only value
  double theta_c_rate_deg_s = -0.00801;  // d theta_c / dt
  double phi_c_deg = 30.0;               // azimuth of u in K (fixed)
  double t_begin_s = 70, t_end_s = 520;
  double spin_rate_Hz = 2.48;  // apparent spin rate: one theta per spin
  double noise_deg = 0.01;
  unsigned seed = 1;

  [[nodiscard]] double theta_c(double t) const {
    return (theta_c0_deg + theta_c_rate_deg_s * t) * degree;
  }
  [[nodiscard]] double rho(double t) const { return attitude.angles(t).coning_angle; }
  [[nodiscard]] double omega_c() const { return attitude.coning_rate; }
  [[nodiscard]] double period() const { return two_pi / omega_c(); }
  // First time >= t_begin at which CRA - phi_c - 90 deg = 0 mod 360 deg.
  [[nodiscard]] double t0() const {
    const double psi_ref = attitude.coning_rotation_ref - phi_c_deg * degree - std::numbers::pi / 2;
    const double t_max = attitude.t_ref_s - psi_ref / omega_c();
    return t_max + std::ceil((t_begin_s - t_max) / period()) * period();
  }
  // u in I at time t.
  [[nodiscard]] Eigen::Vector3d tail(double t) const {
    const double tc = theta_c(t), pc = phi_c_deg * degree;
    const Eigen::Vector3d u_K(std::sin(tc) * std::cos(pc), std::sin(tc) * std::sin(pc),
                              std::cos(tc));
    return attitude.coning_to_inertial(t) * u_K;
  }
};

struct Synthetic {
  std::shared_ptr<PerSpinField> per_spin;
  std::vector<double> t, theta_c_true;  // rad
};

Synthetic make_series(const Scenario& sc) {
  std::mt19937 random(sc.seed);
  std::normal_distribution<double> noise(0.0, sc.noise_deg);
  std::vector<std::int64_t> spin;
  std::vector<double> t_max, t_mid, period, Bg, theta;
  std::vector<std::string> branch;
  Synthetic out;
  const double T = 1 / sc.spin_rate_Hz;
  for (std::int64_t n = 0;; ++n) {
    const double t = sc.t_begin_s + (double(n) + 0.5) * T;
    if (t > sc.t_end_s) break;
    const Eigen::Vector3d u = sc.tail(t);
    const Eigen::Vector3d z_B = sc.attitude.body_to_inertial(t).col(2);
    spin.push_back(n);
    t_max.push_back(t - 0.1 * T);
    t_mid.push_back(t);
    period.push_back(T);
    Bg.push_back(50000);
    theta.push_back(physics::angle_between(u, z_B) / degree + noise(random));
    branch.emplace_back("plus");
    out.t.push_back(t);
    out.theta_c_true.push_back(physics::angle_between(u, sc.attitude.coning_center(t)));
  }
  auto table = std::make_shared<PerSpinField>();
  table->add_column("spin", "", std::move(spin));
  table->add_column("t_max_s", "s", std::move(t_max));
  table->add_column("t_mid_s", "s", std::move(t_mid));
  table->add_column("period_s", "s", std::move(period));
  table->add_column("Bg_nT", "nT", std::move(Bg));
  table->add_column("theta_deg", "deg", std::move(theta));
  table->add_column("branch", "", std::move(branch));
  table->set_flags(std::vector<std::uint32_t>(table->rows(), 0));
  out.per_spin = table;
  return out;
}

Scenario rice_like() {
  Scenario sc;
  sc.attitude.coning_angle_ref = 3.0 * degree;
  sc.attitude.coning_angle_rate = 0;
  sc.attitude.coning_rate = 9.0 * degree;
  sc.theta_c0_deg = 45.0;
  return sc;
}

struct Recovered {
  double omega_c, rho, rho_rate, t0, theta_c, theta_c_rate;  // deg, deg/s, s
  double s_omega_c, s_rho, s_rho_rate, s_t0, s_theta_c, s_theta_c_rate;
  double rms;
  std::int64_t n_spins;
};

Recovered read(const Table& table) {
  using K = ConingParameters;
  const auto& p = dynamic_cast<const ConingParameters&>(table);
  EXPECT_TRUE(p.coning_measured());
  return {p.value(K::omega_theta),       p.value(K::rho),
          p.value(K::rho_rate),          p.value(K::t0),
          p.value(K::theta_c),           p.value(K::theta_c_rate),
          p.value(K::sigma_omega_theta), p.value(K::sigma_rho),
          p.value(K::sigma_rho_rate),    p.value(K::sigma_t0),
          p.value(K::sigma_theta_c),     p.value(K::sigma_theta_c_rate),
          p.value(K::residual_rms),      p.value(K::n_spins)};
}

struct Errors {
  double omega_c, rho, rho_rate, t0, theta_c, theta_c_rate;
};

Errors errors(const Recovered& r, const Scenario& sc) {
  double dt0 = r.t0 - sc.t0();
  return {r.omega_c - sc.omega_c() / degree,
          r.rho - sc.rho(0) / degree,
          r.rho_rate - sc.attitude.coning_angle_rate / degree,
          dt0,
          r.theta_c - sc.theta_c0_deg,
          r.theta_c_rate - sc.theta_c_rate_deg_s};
}

void print(const std::string& label, const Recovered& r, const Errors& e) {
  std::cout << label << " (" << r.n_spins << " spins, residual RMS " << r.rms << " deg):\n"
            << "  omega_c " << r.omega_c << " +- " << r.s_omega_c << " deg/s (error " << e.omega_c
            << ")\n"
            << "  rho(0) " << r.rho << " +- " << r.s_rho << " deg (error " << e.rho << "), rate "
            << r.rho_rate << " +- " << r.s_rho_rate << " deg/s (error " << e.rho_rate << ")\n"
            << "  t0 " << r.t0 << " +- " << r.s_t0 << " s (error " << e.t0 << ")\n"
            << "  theta_c(0) " << r.theta_c << " +- " << r.s_theta_c << " deg (error " << e.theta_c
            << "), rate " << r.theta_c_rate << " +- " << r.s_theta_c_rate << " deg/s (error "
            << e.theta_c_rate << ")\n";
}

harness::Products run(const std::string& type,
                      const std::map<std::string, std::string>& params,
                      const harness::Products& inputs) {
  harness::RecordingContext context;
  auto out = harness::run_stage(type, params, inputs, context);
  std::cout << "  [" << type << "] " << context.text() << "\n";
  return out;
}

// The parameters product written by hand (the contract's column layout), for truth or
// deliberately wrong values.
std::shared_ptr<Table> parameters_of(double omega_theta_deg_s,
                                     double rho_deg,
                                     double rho_rate,
                                     double t0_s,
                                     double theta_c_deg,
                                     double theta_c_rate) {
  using K = ConingParameters;
  auto p = std::make_shared<ConingParameters>();
  auto set = [&](const RealColumn& key, double v) { p->set(key, std::vector<double>{v}); };
  p->set(K::status, std::vector<std::string>{std::string(coning_status::measured)});
  set(K::omega_theta, omega_theta_deg_s);
  set(K::rho, rho_deg);
  set(K::rho_rate, rho_rate);
  set(K::t0, t0_s);
  set(K::theta_c, theta_c_deg);
  set(K::theta_c_rate, theta_c_rate);
  for (const auto* key : {&K::sigma_omega_theta, &K::sigma_rho, &K::sigma_rho_rate, &K::sigma_t0,
                          &K::sigma_theta_c, &K::sigma_theta_c_rate, &K::residual_rms})
    set(*key, no_value);
  p->set(K::n_spins, std::vector<std::int64_t>{0});
  return p;
}

std::shared_ptr<Table> truth_parameters(const Scenario& sc) {
  return parameters_of(sc.omega_c() / degree, sc.rho(0) / degree,
                       sc.attitude.coning_angle_rate / degree, sc.t0(), sc.theta_c0_deg,
                       sc.theta_c_rate_deg_s);
}

// --- The generator itself -----------------------------------------------------------------

TEST(ConingSynthetic, TruthIsConsistentWithTheGeometry) {
  Scenario sc;
  sc.noise_deg = 0;
  const auto s = make_series(sc);
  // theta_c by construction equals angle(u, C), and at t0 theta = theta_c + rho.
  for (std::size_t i = 0; i < s.t.size(); i += 97)
    EXPECT_NEAR(s.theta_c_true[i], sc.theta_c(s.t[i]), 1e-12);
  const double t0 = sc.t0();
  const Eigen::Vector3d z_B = sc.attitude.body_to_inertial(t0).col(2);
  EXPECT_NEAR(physics::angle_between(sc.tail(t0), z_B), sc.theta_c(t0) + sc.rho(t0), 1e-9);
  EXPECT_GE(t0, sc.t_begin_s);
  EXPECT_LT(t0, sc.t_begin_s + sc.period());
  EXPECT_GT(s.t.size(), 1100u);  // ~1115 spins, as in 1978
}

// --- Ceres fit ----------------------------------------------------------------------------

TEST(ConingFit, Recovers1978LikeConing) {
  Scenario sc;
  const auto s = make_series(sc);
  const auto out = run("magnetometer.coning_fit", {}, {{"per_spin", s.per_spin}});
  const auto& table = harness::product<Table>(out, "parameters");
  ASSERT_EQ(table.rows(), 1u);
  EXPECT_NE(table.metadata.at("method").find("Ceres"), std::string::npos);
  const auto r = read(table);
  const auto e = errors(r, sc);
  print("1978-like, Ceres fit", r, e);
  EXPECT_LT(std::abs(e.omega_c), 0.01);
  EXPECT_LT(std::abs(e.rho), 0.01);
  EXPECT_LT(std::abs(e.rho_rate), 3e-5);
  EXPECT_LT(std::abs(e.t0), 0.01 * sc.period());
  EXPECT_LT(std::abs(e.theta_c), 0.01);
  EXPECT_LT(std::abs(e.theta_c_rate), 3e-5);
  EXPECT_NEAR(r.rms, sc.noise_deg, 0.001);  // the model is exact: only the noise is left
  EXPECT_EQ(r.n_spins, std::int64_t(s.t.size()));

  const auto& residuals = harness::product<Table>(out, "residuals");
  EXPECT_EQ(residuals.rows(), s.t.size());
  for (const char* c : {"t_mid_s", "theta_deg", "theta_model_deg", "residual_deg"})
    EXPECT_TRUE(residuals.has_column(c)) << c;
}

TEST(ConingFit, RecoversRiceLikeConingOverTheWholeSpanAndInThreePeriodWindows) {
  Scenario sc = rice_like();
  const auto s = make_series(sc);
  for (const std::string window : {"", "120"}) {  // the coning period is 40 s
    std::map<std::string, std::string> params;
    if (!window.empty()) params["window_length_s"] = window;
    const auto out = run("magnetometer.coning_fit", params, {{"per_spin", s.per_spin}});
    const auto r = read(harness::product<Table>(out, "parameters"));
    const auto e = errors(r, sc);
    print("Rice-like, Ceres fit, window " + (window.empty() ? "whole span" : window + " s"), r, e);
    EXPECT_LT(std::abs(e.rho), 0.05);
    EXPECT_LT(std::abs(e.omega_c), 0.1);
    EXPECT_LT(std::abs(e.t0), 0.01 * sc.period());
    EXPECT_LT(std::abs(e.theta_c), 0.05);
    EXPECT_NEAR(r.rms, sc.noise_deg, 0.001);
    const auto& windows = harness::product<Table>(out, "windows");
    EXPECT_EQ(windows.rows(), window.empty() ? 1u : 4u);
  }
}

TEST(ConingFit, RecoversRiceLikeConingFromOnlyThreePeriods) {
  Scenario sc = rice_like();
  sc.t_end_s = sc.t_begin_s + 3 * sc.period();  // 120 s, 3 coning periods, ~300 spins
  const auto s = make_series(sc);
  const auto out = run("magnetometer.coning_fit", {}, {{"per_spin", s.per_spin}});
  const auto r = read(harness::product<Table>(out, "parameters"));
  const auto e = errors(r, sc);
  print("Rice-like, 3 coning periods only", r, e);
  EXPECT_LT(std::abs(e.rho), 0.05);
  EXPECT_LT(std::abs(e.omega_c), 0.1);
  EXPECT_LT(std::abs(e.t0), 0.01 * sc.period());
  EXPECT_NEAR(r.rms, sc.noise_deg, 0.002);
}

TEST(ConingFit, RobustLossIgnoresOutliers) {
  // Ten spins 1 deg off (a wrong branch, say): the plain fit is pulled, the Huber fit is not.
  Scenario sc;
  auto s = make_series(sc);
  auto table = std::make_shared<PerSpinField>(*s.per_spin);
  auto theta = table->doubles("theta_deg");
  std::vector<double> spoiled(theta.begin(), theta.end());
  for (std::size_t i = 50; i < spoiled.size(); i += 100) spoiled[i] += 1.0;
  auto rebuilt = std::make_shared<PerSpinField>();
  for (const auto& column : table->columns())
    rebuilt->add_column(column.name == "theta_deg" ? Column{"theta_deg", "deg", spoiled} : column);
  rebuilt->set_flags(std::vector<std::uint32_t>(rebuilt->rows(), 0));
  const auto plain = read(harness::product<Table>(
      run("magnetometer.coning_fit", {}, {{"per_spin", rebuilt}}), "parameters"));
  const auto robust = read(harness::product<Table>(
      run("magnetometer.coning_fit", {{"loss", "huber"}, {"loss_scale_deg", "0.03"}},
          {{"per_spin", rebuilt}}),
      "parameters"));
  const auto e_plain = errors(plain, sc), e_robust = errors(robust, sc);
  print("1978-like with 11 outliers, no robust loss", plain, e_plain);
  print("1978-like with 11 outliers, Huber loss", robust, e_robust);
  EXPECT_LT(std::abs(e_robust.rho), 0.003);
  EXPECT_LT(std::abs(e_robust.omega_c), 0.003);
  EXPECT_LT(std::abs(e_robust.theta_c), std::abs(e_plain.theta_c));
}

TEST(ConingFit, SigmasMatchTheScatterOverNoiseSeeds) {
  // Every error within 3 sigma for each of 6 seeds, and the RMS of error/sigma near 1 (it is a
  // chi-like statistic over 36 numbers; 0.5-1.6 excludes a factor-2 mistake either way).
  double sum_z2 = 0;
  int count = 0;
  for (unsigned seed = 11; seed < 17; ++seed) {
    Scenario sc;
    sc.seed = seed;
    const auto s = make_series(sc);
    harness::RecordingContext context;
    const auto out =
        harness::run_stage("magnetometer.coning_fit", {}, {{"per_spin", s.per_spin}}, context);
    const auto r = read(harness::product<Table>(out, "parameters"));
    const auto e = errors(r, sc);
    const double z[] = {e.omega_c / r.s_omega_c,   e.rho / r.s_rho,
                        e.rho_rate / r.s_rho_rate, e.t0 / r.s_t0,
                        e.theta_c / r.s_theta_c,   e.theta_c_rate / r.s_theta_c_rate};
    std::cout << "seed " << seed << ": error/sigma omega_c " << z[0] << ", rho " << z[1]
              << ", rho_rate " << z[2] << ", t0 " << z[3] << ", theta_c " << z[4]
              << ", theta_c_rate " << z[5] << " (sigma omega_c " << r.s_omega_c << " deg/s, rho "
              << r.s_rho << " deg, t0 " << r.s_t0 << " s)\n";
    for (double v : z) {
      EXPECT_LT(std::abs(v), 3.0);
      sum_z2 += v * v;
      ++count;
    }
  }
  const double rms_z = std::sqrt(sum_z2 / count);
  std::cout << "RMS error/sigma over " << count << " numbers: " << rms_z << "\n";
  EXPECT_GT(rms_z, 0.5);
  EXPECT_LT(rms_z, 1.6);
}

// --- Extremum method ----------------------------------------------------------------------

TEST(ConingExtrema, Recovers1978LikeConing) {
  Scenario sc;
  const auto s = make_series(sc);
  const auto out = run("magnetometer.coning_extrema", {}, {{"per_spin", s.per_spin}});
  const auto& table = harness::product<Table>(out, "parameters");
  EXPECT_NE(table.metadata.at("method").find("extremum"), std::string::npos);
  const auto r = read(table);
  const auto e = errors(r, sc);
  print("1978-like, extremum polynomials", r, e);
  EXPECT_LT(std::abs(e.omega_c), 0.01);
  EXPECT_LT(std::abs(e.rho), 0.01);
  EXPECT_LT(std::abs(e.t0), 0.01 * sc.period());
  EXPECT_LT(std::abs(e.theta_c), 0.02);
  EXPECT_LT(std::abs(e.theta_c_rate), 5e-5);
  // The sigmas are the scatter's: the errors stay within 4 of them.
  EXPECT_LT(std::abs(e.omega_c), 4 * r.s_omega_c);
  EXPECT_LT(std::abs(e.rho), 4 * r.s_rho);
  // ~55 coning periods: 54-56 maxima.
  const auto& extrema = harness::product<Table>(out, "extrema");
  std::size_t maxima = 0;
  for (const auto& k : extrema.strings("kind")) maxima += k == "max";
  std::cout << "  " << maxima << " maxima, " << extrema.rows() - maxima << " minima\n";
  EXPECT_GE(maxima, 53u);
  EXPECT_LE(maxima, 57u);
  EXPECT_LT(r.rms, 0.013);
}

TEST(ConingExtrema, RiceLikeConingGivesUsableStartValues) {
  Scenario sc = rice_like();
  const auto s = make_series(sc);
  const auto r = read(harness::product<Table>(
      run("magnetometer.coning_extrema", {}, {{"per_spin", s.per_spin}}), "parameters"));
  const auto e = errors(r, sc);
  print("Rice-like, extremum polynomials", r, e);
  EXPECT_LT(std::abs(e.rho), 0.1);
  EXPECT_LT(std::abs(e.omega_c), 0.1);
  EXPECT_LT(std::abs(e.t0), 0.02 * sc.period());
}

// --- theta_c ------------------------------------------------------------------------------

TEST(ThetaC, RecoversTheTruthFromFittedParameters) {
  Scenario sc;
  const auto s = make_series(sc);
  const auto fitted = run("magnetometer.coning_fit", {}, {{"per_spin", s.per_spin}});
  const auto out = run("magnetometer.theta_c", {},
                       {{"per_spin", s.per_spin}, {"parameters", fitted.at("parameters")}});
  const auto& per_spin = harness::product<Table>(out, "theta_c");
  ASSERT_EQ(per_spin.rows(), s.t.size());
  const auto theta_c = per_spin.doubles("theta_c_deg");
  double sum = 0;
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    const double d = theta_c[i] - s.theta_c_true[i] / degree;
    sum += d * d;
  }
  const double rms = std::sqrt(sum / double(s.t.size()));
  const auto& fit = harness::product<Table>(out, "fit");
  const double c0 = fit.doubles("theta_c0_deg")[0], rate = fit.doubles("theta_c_rate_deg_per_s")[0];
  const double modulation = fit.doubles("modulation_deg")[0];
  const double sigma_modulation = fit.doubles("sigma_modulation_deg")[0];
  std::cout << "theta_c per spin vs truth: RMS " << rms << " deg; line " << c0 << " +- "
            << fit.doubles("sigma_theta_c0_deg")[0] << " + (" << rate << " +- "
            << fit.doubles("sigma_theta_c_rate_deg_per_s")[0] << ") t deg (truth "
            << sc.theta_c0_deg << " + " << sc.theta_c_rate_deg_s << " t); modulation " << modulation
            << " +- " << sigma_modulation << " deg\n";
  EXPECT_LT(rms, 0.013);  // the 0.01 deg noise passes through about one to one
  EXPECT_NEAR(c0, sc.theta_c0_deg, 0.005);
  EXPECT_NEAR(rate, sc.theta_c_rate_deg_s, 2e-5);
  EXPECT_LT(modulation, 4 * sigma_modulation + 1e-4);
}

TEST(ThetaC, WrongConingParametersLeaveAModulation) {
  // physics.md sec. 4.3: errors of 0.03 deg in rho, 2 deg/s in omega_c or 0.1 s in t_0 are
  // visible in 1978-like data; the right values leave none.
  Scenario sc;
  const auto s = make_series(sc);
  const double w = sc.omega_c() / degree, rho = sc.rho(0) / degree,
               rate = sc.attitude.coning_angle_rate / degree, t0 = sc.t0();
  struct Case {
    std::string label;
    std::shared_ptr<Table> parameters;
    bool wrong;
  };
  const std::vector<Case> cases{
      {"truth", truth_parameters(sc), false},
      {"rho + 0.03 deg",
       parameters_of(w, rho + 0.03, rate, t0, sc.theta_c0_deg, sc.theta_c_rate_deg_s), true},
      {"omega_c + 2 deg/s",
       parameters_of(w + 2, rho, rate, t0, sc.theta_c0_deg, sc.theta_c_rate_deg_s), true},
      {"t0 + 0.1 s", parameters_of(w, rho, rate, t0 + 0.1, sc.theta_c0_deg, sc.theta_c_rate_deg_s),
       true},
  };
  for (const auto& c : cases) {
    harness::RecordingContext context;
    const auto out =
        harness::run_stage("magnetometer.theta_c", {},
                           {{"per_spin", s.per_spin}, {"parameters", c.parameters}}, context);
    const auto& fit = harness::product<Table>(out, "fit");
    const double m = fit.doubles("modulation_deg")[0], sm = fit.doubles("sigma_modulation_deg")[0];
    std::cout << c.label << ": modulation " << m << " +- " << sm << " deg (" << m / sm
              << " sigma), theta_c RMS " << fit.doubles("rms_deg")[0] << " deg\n";
    if (c.wrong) {
      EXPECT_GT(m, 10 * sm) << c.label;
      EXPECT_GT(m, 0.01) << c.label;
    } else {
      EXPECT_LT(m, 4 * sm) << c.label;
    }
  }
}

// --- Bad input ----------------------------------------------------------------------------

template <class F>
std::string data_error_of(F&& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  }
  return "(no DataError)";
}
// Any exception's message (typed access reports a missing column as std::out_of_range).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no exception)";
}

TEST(ConingBadInput, TooFewSpins) {
  Scenario sc;
  sc.t_end_s = sc.t_begin_s + 3.5;  // 8 spins
  const auto s = make_series(sc);
  for (const char* type : {"magnetometer.coning_fit", "magnetometer.coning_extrema"}) {
    harness::RecordingContext context;
    const auto message = data_error_of([&] {
      harness::run_stage(type, {}, {{"per_spin", s.per_spin}}, context);
    });
    std::cout << type << ": " << message << "\n";
    EXPECT_NE(message.find("usable spins"), std::string::npos) << message;
  }
}

// The row of `quantity` in a Quantities table (fails the test when absent).
struct QuantityCells {
  std::string status;
  double value, limit;
};
QuantityCells quantity_of(const harness::Products& out, const std::string& quantity) {
  const auto& q = harness::product<Quantities>(out, "quantities");
  const auto names = q[Quantities::quantity];
  for (std::size_t i = 0; i < q.rows(); ++i)
    if (names[i] == quantity)
      return {q[Quantities::status][i], q[Quantities::number][i], q[Quantities::limit][i]};
  ADD_FAILURE() << "no quantity " << quantity;
  return {"", no_value, no_value};
}

// rho = 0 (and a coning of 0.001 deg, below the detection threshold of about 0.002 deg): both
// coning stages still report, with rho as an upper limit that holds (at or above the true rho and
// of the size of the theta scatter), the rates undetermined, and theta_c then runs with theta_c =
// theta and recovers its true line.
TEST(ConingNone, UpperLimitOnRhoAndThetaCEqualToTheta) {
  for (const double true_rho_deg : {0.0, 0.001}) {
    Scenario sc;
    sc.attitude.coning_angle_ref = true_rho_deg * degree;
    sc.attitude.coning_angle_rate = 0;
    const auto s = make_series(sc);
    for (const char* type : {"magnetometer.coning_extrema", "magnetometer.coning_fit"}) {
      SCOPED_TRACE(fmt::format("{} at rho = {} deg", type, true_rho_deg));
      const auto out = run(type, {}, {{"per_spin", s.per_spin}});
      const auto& p = harness::product<ConingParameters>(out, "parameters");
      using K = ConingParameters;
      EXPECT_EQ(p.value(K::status), coning_status::upper_limit);
      const double limit = p.value(K::rho);
      std::cout << "  rho <= " << limit << " deg (true " << true_rho_deg << ")\n";
      EXPECT_GE(limit, true_rho_deg);
      // sqrt(2) times the 0.01 deg noise, plus what a quadratic leaves of the slow trend.
      EXPECT_GT(limit, 0.8 * std::sqrt(2.0) * sc.noise_deg);
      EXPECT_LT(limit, 3 * sc.noise_deg);
      EXPECT_TRUE(std::isnan(p.value(K::omega_theta)));
      EXPECT_TRUE(std::isnan(p.value(K::t0)));
      EXPECT_NEAR(p.value(K::theta_c), sc.theta_c0_deg, 0.005);
      EXPECT_NEAR(p.value(K::theta_c_rate), sc.theta_c_rate_deg_s, 2e-5);

      const auto rho = quantity_of(out, "rho_0");
      EXPECT_EQ(rho.status, quantity_status::upper_limit);
      EXPECT_DOUBLE_EQ(rho.limit, limit);
      for (const char* name : {"omega_theta", "omega_c", "t_0", "rho_rate"})
        EXPECT_EQ(quantity_of(out, name).status, quantity_status::undetermined) << name;
      EXPECT_EQ(quantity_of(out, "theta_c_0").status, quantity_status::measured);

      const auto theta_c_out =
          run("magnetometer.theta_c", {},
              {{"per_spin", s.per_spin}, {"parameters", out.at("parameters")}});
      if (true_rho_deg == 0) {
        const auto& series = harness::product<ThetaCSeries>(theta_c_out, "theta_c");
        const auto theta = s.per_spin->doubles("theta_deg");
        ASSERT_EQ(series.rows(), theta.size());
        for (std::size_t i = 0; i < theta.size(); ++i)
          ASSERT_NEAR(series[ThetaCSeries::theta_c][i], theta[i], 1e-9) << "row " << i;
      }
      const auto& fit = harness::product<ThetaCFit>(theta_c_out, "fit");
      EXPECT_NEAR(fit.value(ThetaCFit::theta_c0), sc.theta_c0_deg, 0.005);
      EXPECT_TRUE(std::isnan(fit.value(ThetaCFit::modulation)));
      EXPECT_EQ(quantity_of(theta_c_out, "theta_c_0").status, quantity_status::measured);
    }
  }
}

TEST(ConingBadInput, TooShortForCompleteCycles) {
  Scenario sc;
  sc.t_end_s = sc.t_begin_s + 1.6 * sc.period();  // at most one maximum between two minima
  const auto s = make_series(sc);
  harness::RecordingContext context;
  const auto message = data_error_of([&] {
    harness::run_stage("magnetometer.coning_extrema", {}, {{"per_spin", s.per_spin}}, context);
  });
  std::cout << message << "\n";
  EXPECT_TRUE(message.find("coning cycles") != std::string::npos ||
              message.find("no coning extrema") != std::string::npos)
      << message;
}

// The default skip_flag_mask leaves out rows whose drift could not be corrected and rows whose
// branch was a tie: spoiled rows carrying those flags change nothing (the result is exactly
// that of the series without them), while a mask of 1 (no_solution, rows the per-spin product
// never holds: the old default) lets them in.
TEST(ConingParameters, DefaultSkipFlagMaskExcludesDriftUncorrectedAndAmbiguousRows) {
  Scenario sc;
  const auto s = make_series(sc);
  const auto& clean = *s.per_spin;
  std::vector<std::uint32_t> flags(clean.rows(), 0);
  for (std::size_t i = 0; i < clean.rows(); ++i) {
    if (i % 7 == 3) flags[i] = per_spin_flag::drift_uncorrected;
    if (i % 11 == 5) flags[i] = per_spin_flag::branch_jump;
  }
  // Spoiled: flagged rows 1 deg off. Kept: the clean rows without the flagged ones.
  auto spoiled = std::make_shared<PerSpinField>();
  auto kept = std::make_shared<PerSpinField>();
  for (const auto& column : clean.columns()) {
    std::visit(
        [&](const auto& values) {
          using V = std::decay_t<decltype(values)>;
          V bad = values, good;
          for (std::size_t i = 0; i < values.size(); ++i) {
            if constexpr (std::is_same_v<V, std::vector<double>>)
              if (flags[i] != 0 && column.name == "theta_deg") bad[i] += 1.0;
            if (flags[i] == 0) good.push_back(values[i]);
          }
          spoiled->add_column(column.name, column.unit, std::move(bad));
          kept->add_column(column.name, column.unit, std::move(good));
        },
        column.data);
  }
  spoiled->set_flags(flags);
  kept->set_flags(std::vector<std::uint32_t>(kept->rows(), 0));
  for (const char* type : {"magnetometer.coning_fit", "magnetometer.coning_extrema"}) {
    SCOPED_TRACE(type);
    const auto with_default =
        read(harness::product<Table>(run(type, {}, {{"per_spin", spoiled}}), "parameters"));
    const auto without =
        read(harness::product<Table>(run(type, {}, {{"per_spin", kept}}), "parameters"));
    EXPECT_EQ(with_default.rho, without.rho);
    EXPECT_EQ(with_default.theta_c, without.theta_c);
    EXPECT_EQ(with_default.n_spins, std::int64_t(kept->rows()));
    // With the old mask the spoiled rows are fitted: the coning is lost or theta_c moves.
    const auto old_out = run(type, {{"skip_flag_mask", "1"}}, {{"per_spin", spoiled}});
    const auto& old_default = harness::product<ConingParameters>(old_out, "parameters");
    EXPECT_EQ(old_default.value(ConingParameters::n_spins), std::int64_t(clean.rows()));
    EXPECT_TRUE(!old_default.coning_measured() ||
                std::abs(old_default.value(ConingParameters::theta_c) - without.theta_c) > 0.05);
  }
}

// A table that lacks a column its kind declares is caught by typed access, naming it.
TEST(ConingBadInput, MissingColumns) {
  auto table = std::make_shared<PerSpinField>();
  table->add_column("spin", "", std::vector<std::int64_t>{0, 1, 2});
  table->add_column("t_mid_s", "s", std::vector<double>{0, 1, 2});
  harness::RecordingContext context;
  auto message = error_of([&] {
    harness::run_stage("magnetometer.coning_fit", {}, {{"per_spin", table}}, context);
  });
  EXPECT_NE(message.find("theta_deg"), std::string::npos) << message;

  Scenario sc;
  const auto s = make_series(sc);
  auto parameters = std::make_shared<ConingParameters>();
  parameters->set(ConingParameters::omega_theta, std::vector<double>{44.32});
  message = error_of([&] {
    harness::run_stage("magnetometer.theta_c", {},
                       {{"per_spin", s.per_spin}, {"parameters", parameters}}, context);
  });
  std::cout << message << "\n";
  EXPECT_NE(message.find("coning_status"), std::string::npos) << message;
}

}  // namespace
