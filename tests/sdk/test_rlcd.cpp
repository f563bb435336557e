// RLCD counting against closed-form elliptic integrals (std::ellint_2, independent of the SDK's
// own) and against an independently integrated Larmor phase.
#include <gtest/gtest.h>

#include <boost/math/quadrature/gauss.hpp>
#include <cmath>
#include <numbers>

#include "larmor/physics/attitude.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/physics/rlcd.hpp"
#include "larmor/units.hpp"

namespace larmor::physics {
namespace {

constexpr double kPi = std::numbers::pi;
using larmor::units::degree;
constexpr double kSpinPeriod_s = 1.0 / 2.48;

struct SteadyCase {
  SteadySpinFrequency f;
  RlcdSettings settings;
};

SteadyCase steady_case(double Bg, double theta_deg, double t_end, double phase, double ref_phase) {
  SteadyCase c;
  c.f = steady_no_coning_frequency(Bg, theta_deg * degree, bias_1978_preflight(),
                                   kCesiumScaleFactor_Hz_per_nT, kSpinPeriod_s, 1.234);
  c.settings.level_Hz = 0.5 * (c.f.peak_frequency_Hz + c.f.min_frequency_Hz());
  c.settings.reference_frequency_Hz = 1e6;
  c.settings.larmor_phase_cycles = phase;
  c.settings.reference_phase_cycles = ref_phase;
  c.settings.search_step_s = kSpinPeriod_s / 64.0;
  c.settings.t_begin_s = 0.0;
  c.settings.t_end_s = t_end;
  return c;
}

TEST(Rlcd, SteadyCountsMatchClosedFormIntegrals) {
  const SteadyCase c = steady_case(50000.0, 45.0, 3.0, 0.25, 0.5);
  const auto spins = count_spins(c.f, c.settings);
  ASSERT_GE(spins.size(), 6u);
  // High half: f >= level  <=>  sin^2 xi <= (1 - (level/peak)^2) / m, so it spans
  // xi in [-phi1, phi1] with phi1 = asin(sqrt(...)), i.e. 2 phi1 T / pi seconds around each peak.
  const double m = c.f.k2;
  const double ratio = c.settings.level_Hz / c.f.peak_frequency_Hz;
  const double phi1 = std::asin(std::sqrt((1.0 - ratio * ratio) / m));
  const double k = std::sqrt(m);
  const double scale = 2.0 * kSpinPeriod_s * c.f.peak_frequency_Hz / kPi;  // f = peak sqrt(...)
  const double high = scale * std::ellint_2(k, phi1);
  const double low = scale * std::comp_ellint_2(k) - high;
  const double high_duration = 2.0 * phi1 * kSpinPeriod_s / kPi;
  for (const SpinRecord& s : spins) {
    EXPECT_NEAR(s.C1_real, high, 1e-12 * high);
    EXPECT_NEAR(s.C2_real, low, 1e-12 * low);
    EXPECT_NEAR(s.t2_s - s.t1_s, high_duration, 1e-12);
    EXPECT_NEAR(s.t3_s - s.t1_s, kSpinPeriod_s, 1e-12);
    const double peak = c.f.next_peak_time(s.t1_s);
    EXPECT_NEAR(s.t1_s, peak - 0.5 * high_duration, 1e-12);
    EXPECT_NEAR(s.t_peak_s, peak, 1e-7);
    EXPECT_NEAR(s.f_peak_Hz, c.f.peak_frequency_Hz, 1e-9 * c.f.peak_frequency_Hz);
    // The floored counts differ from the real ones by less than one cycle.
    EXPECT_LT(std::abs(static_cast<double>(s.C1) - s.C1_real), 1.0);
    EXPECT_LT(std::abs(static_cast<double>(s.R2) - s.R2_real), 1.0);
  }
}

TEST(Rlcd, TotalsEqualFloorsOfTheClosedFormPhase) {
  const SteadyCase c = steady_case(38000.0, 62.0, 60.0, 0.731, 0.119);
  const auto spins = count_spins(c.f, c.settings);
  ASSERT_GE(spins.size(), 140u);
  std::int64_t larmor_total = 0;
  std::int64_t reference_total = 0;
  for (std::size_t n = 0; n < spins.size(); ++n) {
    if (n > 0) {
      EXPECT_EQ(spins[n].t1_s, spins[n - 1].t3_s);  // chaining: the same double
    }
    larmor_total += spins[n].C1 + spins[n].C2;
    reference_total += spins[n].R1 + spins[n].R2;
  }
  // Phi(t) = Phi0 + integral_0^t f: with xi = psi/2 and dxi/dt = -pi/T this is
  // Phi0 + (T/pi) peak (E(xi(0)) - E(xi(t))), E of any real amplitude via std (long double).
  const long double k = std::sqrt(static_cast<long double>(c.f.k2));
  const auto phase = [&](double t) {
    const long double xi0 = 0.5L * c.f.psi_at_zero;
    const long double xi = xi0 - kPi * static_cast<long double>(t) / kSpinPeriod_s;
    return c.settings.larmor_phase_cycles + static_cast<long double>(kSpinPeriod_s) / kPi *
                                                c.f.peak_frequency_Hz *
                                                (std::ellint_2(k, xi0) - std::ellint_2(k, xi));
  };
  const double first = spins.front().t1_s;
  const double last = spins.back().t3_s;
  EXPECT_EQ(larmor_total,
            static_cast<std::int64_t>(std::floor(phase(last)) - std::floor(phase(first))));
  const auto reference_floor = [&](double t) {
    return static_cast<std::int64_t>(std::floor(1e6 * t + c.settings.reference_phase_cycles));
  };
  EXPECT_EQ(reference_total, reference_floor(last) - reference_floor(first));
}

TEST(Rlcd, ChainsAndCountsWithConing) {
  // A strongly coning payload (rho = 3 deg, omega_s / omega_c = 19): f is no longer the closed
  // form, so the phase check integrates f with a fixed-panel Gauss rule of its own.
  ConingAttitude attitude;
  attitude.coning_center_ra_ref = 243.75 * degree;
  attitude.coning_center_de_ref = 73.30 * degree;
  attitude.coning_angle_ref = 3.0 * degree;
  attitude.coning_rotation_ref = 348.29 * degree;
  attitude.coning_rate = 44.32 * degree;
  attitude.spin_rotation_ref = 135.72 * degree;
  attitude.spin_rate_coefficients = {847.97 * degree};
  const ScalarMagnetometer sensor{kCesiumScaleFactor_Hz_per_nT, bias_1978_preflight()};
  const Eigen::Vector3d field_inertial =
      -52000.0 * geo::unit_vector({200.0 * degree, 50.0 * degree});
  const auto f = [&](double t) {
    return sensor.frequency_Hz(attitude.body_to_inertial(t).transpose() * field_inertial);
  };
  RlcdSettings settings;
  double f_min = 1e300;
  double f_max = 0.0;
  for (double t = 0.0; t < 10.0; t += 1e-3) {
    f_min = std::min(f_min, f(t));
    f_max = std::max(f_max, f(t));
  }
  settings.level_Hz = 0.5 * (f_min + f_max);
  settings.larmor_phase_cycles = 0.42;
  settings.reference_phase_cycles = 0.77;
  settings.search_step_s = kSpinPeriod_s / 64.0;
  settings.t_begin_s = 0.0;
  settings.t_end_s = 10.0;
  const auto spins = count_spins(f, settings);
  ASSERT_GE(spins.size(), 22u);

  std::int64_t larmor_total = 0;
  for (std::size_t n = 0; n < spins.size(); ++n) {
    const SpinRecord& s = spins[n];
    if (n > 0) {
      EXPECT_EQ(s.t1_s, spins[n - 1].t3_s);
    }
    EXPECT_LT(s.t1_s, s.t_peak_s);
    EXPECT_LT(s.t_peak_s, s.t2_s);
    EXPECT_LT(s.t2_s, s.t3_s);
    EXPECT_NEAR(f(s.t1_s), settings.level_Hz, 1e-13 * 3e5 * 4);  // |df/dt| < 3e5 Hz/s
    EXPECT_NEAR(f(s.t2_s), settings.level_Hz, 1e-13 * 3e5 * 4);
    larmor_total += s.C1 + s.C2;
  }
  // Independent phase: 20-point Gauss-Legendre on fixed 5 ms panels.
  const auto integral = [&](double a, double b) {
    const int panels = static_cast<int>(std::ceil((b - a) / 0.005));
    const double h = (b - a) / panels;
    double sum = 0.0;
    for (int i = 0; i < panels; ++i) {
      sum += boost::math::quadrature::gauss<double, 20>::integrate(f, a + i * h, a + (i + 1) * h);
    }
    return sum;
  };
  const double phase_first = settings.larmor_phase_cycles + integral(0.0, spins.front().t1_s);
  const double phase_last = phase_first + integral(spins.front().t1_s, spins.back().t3_s);
  EXPECT_EQ(larmor_total,
            static_cast<std::int64_t>(std::floor(phase_last) - std::floor(phase_first)));
  EXPECT_NEAR(spins[3].C1_real, integral(spins[3].t1_s, spins[3].t2_s), 1e-12 * spins[3].C1_real);
}

TEST(Rlcd, ShortIntervalsStayCheap) {
  // Regression: Boost 1.74's Gauss-Kronrod mis-scales its error estimate on short intervals and
  // then recursed to full depth (4 million evaluations) when t1 was a few ms after t_begin.
  SteadyCase c = steady_case(50000.0, 45.0, 1.0, 0.3, 0.3);
  const double first_t1 = count_spins(c.f, c.settings).front().t1_s;
  c.settings.t_begin_s = first_t1 - 0.003;
  c.settings.t_end_s = c.settings.t_begin_s + 2.05 * kSpinPeriod_s;
  long evaluations = 0;
  const auto counted = [&](double t) {
    ++evaluations;
    return c.f(t);
  };
  const auto spins = count_spins(counted, c.settings);
  ASSERT_EQ(spins.size(), 2u);
  EXPECT_NEAR(spins.front().t1_s, first_t1, 1e-12);
  EXPECT_LT(evaluations, 2000);
}

TEST(Rlcd, RejectsBadSettings) {
  RlcdSettings settings;
  settings.t_end_s = 1.0;
  EXPECT_THROW(count_spins([](double) { return 1.0; }, settings), std::invalid_argument);
  settings.search_step_s = 0.01;
  EXPECT_TRUE(count_spins([](double) { return 1.0; }, settings).empty());  // never crosses
}

}  // namespace
}  // namespace larmor::physics
