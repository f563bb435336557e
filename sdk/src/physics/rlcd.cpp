#include "larmor/physics/rlcd.hpp"

#include <algorithm>
#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <boost/math/tools/minima.hpp>
#include <boost/math/tools/toms748_solve.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace larmor::physics {
namespace {

using Frequency = std::function<double(double)>;

// Crossing times are wanted to ~1e-13 s, but late in a flight a double only resolves ~1e-13 s
// itself, so the tolerance never drops below a few ulp of t.
constexpr double kCrossingTolerance_s = 1e-13;
constexpr double kIntegralRelativeTolerance = 1e-13;
constexpr unsigned kIntegralMaxDepth = 10;

struct Crossing {
  double t_s;
  bool upward;
};

// Phase as whole cycles plus a fraction in [0, 1): a double alone would lose the fraction's
// low bits after ~1e8 cycles, and the floors are the whole point of the counter.
class CyclePhase {
 public:
  void advance(double cycles) {
    fraction_ += cycles;
    const double whole = std::floor(fraction_);
    whole_ += static_cast<std::int64_t>(whole);
    fraction_ -= whole;
  }
  std::int64_t floor() const { return whole_; }

 private:
  std::int64_t whole_ = 0;
  double fraction_ = 0.0;
};

double refine_crossing(
    const Frequency& f, double level_Hz, double a, double b, double above_a, double above_b) {
  if (above_a == 0.0) return a;
  if (above_b == 0.0) return b;
  const auto above = [&](double t) { return f(t) - level_Hz; };
  const auto converged = [](double lo, double hi) {
    const double tolerance =
        std::max(kCrossingTolerance_s, 4.0 * std::numeric_limits<double>::epsilon() *
                                           std::max(std::abs(lo), std::abs(hi)));
    return std::abs(hi - lo) <= tolerance;
  };
  std::uintmax_t max_iterations = 200;
  const auto bracket =
      boost::math::tools::toms748_solve(above, a, b, above_a, above_b, converged, max_iterations);
  return 0.5 * (bracket.first + bracket.second);
}

double integrate(const Frequency& f, double a, double b) {
  // Boost 1.74 compares the error of the integral mapped to [-1, 1] (unscaled) with a tolerance
  // on the scaled one, so on short intervals it never converges and recurses to full depth
  // (4 million evaluations for a 10 ms interval). Mapping to [-1, 1] ourselves keeps the top
  // level, where these smooth integrands converge, consistent.
  const double mean = 0.5 * (a + b);
  const double half_width = 0.5 * (b - a);
  const auto integrand = [&](double x) { return f(mean + half_width * x); };
  return half_width * boost::math::quadrature::gauss_kronrod<double, 61>::integrate(
                          integrand, -1.0, 1.0, kIntegralMaxDepth, kIntegralRelativeTolerance);
}

std::int64_t reference_count_floor(double t_s, const RlcdSettings& settings) {
  return static_cast<std::int64_t>(
      std::floor(settings.reference_frequency_Hz * t_s + settings.reference_phase_cycles));
}

std::vector<Crossing> find_crossings(const Frequency& f, const RlcdSettings& settings) {
  std::vector<Crossing> crossings;
  const double span = settings.t_end_s - settings.t_begin_s;
  const auto steps = static_cast<std::int64_t>(std::ceil(span / settings.search_step_s));
  double t_previous = settings.t_begin_s;
  double above_previous = f(t_previous) - settings.level_Hz;
  for (std::int64_t i = 1; i <= steps; ++i) {
    // Grid points are computed, not accumulated, so the grid does not drift over a flight.
    const double t = std::min(settings.t_begin_s + static_cast<double>(i) * settings.search_step_s,
                              settings.t_end_s);
    const double above = f(t) - settings.level_Hz;
    const bool was_high = above_previous >= 0.0;
    const bool is_high = above >= 0.0;
    if (was_high != is_high) {
      crossings.push_back(
          {refine_crossing(f, settings.level_Hz, t_previous, t, above_previous, above), is_high});
    }
    t_previous = t;
    above_previous = above;
  }
  return crossings;
}

}  // namespace

std::vector<SpinRecord> count_spins(const Frequency& larmor_frequency_Hz,
                                    const RlcdSettings& settings) {
  if (!(settings.search_step_s > 0.0) || !(settings.t_end_s > settings.t_begin_s)) {
    throw std::invalid_argument("count_spins: needs a positive search step and a non-empty span");
  }
  const Frequency& f = larmor_frequency_Hz;
  const std::vector<Crossing> crossings = find_crossings(f, settings);

  std::vector<SpinRecord> spins;
  // Crossings alternate in direction by construction; start at the first upward one.
  std::size_t first = 0;
  while (first < crossings.size() && !crossings[first].upward) ++first;
  if (first + 2 >= crossings.size()) return spins;

  CyclePhase phase;
  phase.advance(settings.larmor_phase_cycles);
  phase.advance(integrate(f, settings.t_begin_s, crossings[first].t_s));
  std::int64_t larmor_floor_t1 = phase.floor();
  std::int64_t reference_floor_t1 = reference_count_floor(crossings[first].t_s, settings);

  spins.reserve((crossings.size() - first) / 2);
  for (std::size_t k = first; k + 2 < crossings.size(); k += 2) {
    SpinRecord spin;
    spin.t1_s = crossings[k].t_s;
    spin.t2_s = crossings[k + 1].t_s;
    spin.t3_s = crossings[k + 2].t_s;

    spin.C1_real = integrate(f, spin.t1_s, spin.t2_s);
    spin.C2_real = integrate(f, spin.t2_s, spin.t3_s);
    spin.R1_real = settings.reference_frequency_Hz * (spin.t2_s - spin.t1_s);
    spin.R2_real = settings.reference_frequency_Hz * (spin.t3_s - spin.t2_s);

    phase.advance(spin.C1_real);
    const std::int64_t larmor_floor_t2 = phase.floor();
    phase.advance(spin.C2_real);
    const std::int64_t larmor_floor_t3 = phase.floor();
    const std::int64_t reference_floor_t2 = reference_count_floor(spin.t2_s, settings);
    const std::int64_t reference_floor_t3 = reference_count_floor(spin.t3_s, settings);
    spin.C1 = larmor_floor_t2 - larmor_floor_t1;
    spin.C2 = larmor_floor_t3 - larmor_floor_t2;
    spin.R1 = reference_floor_t2 - reference_floor_t1;
    spin.R2 = reference_floor_t3 - reference_floor_t2;
    larmor_floor_t1 = larmor_floor_t3;
    reference_floor_t1 = reference_floor_t3;

    // Searching in the offset from t1 keeps Brent's relative tolerance meaningful late in flight.
    const auto negative_f = [&](double offset) { return -f(spin.t1_s + offset); };
    std::uintmax_t max_iterations = 200;
    const auto peak = boost::math::tools::brent_find_minima(negative_f, 0.0, spin.t2_s - spin.t1_s,
                                                            std::numeric_limits<double>::digits / 2,
                                                            max_iterations);
    spin.t_peak_s = spin.t1_s + peak.first;
    spin.f_peak_Hz = -peak.second;
    spins.push_back(spin);
  }
  return spins;
}

double SteadySpinFrequency::operator()(double t) const {
  const double psi = psi_at_zero - 2.0 * std::numbers::pi * t / spin_period_s;
  const double s = std::sin(0.5 * psi);
  return peak_frequency_Hz * std::sqrt(1.0 - k2 * s * s);
}

double SteadySpinFrequency::next_peak_time(double t) const {
  // Peaks at psi = -2 pi n, i.e. t_n = (psi_at_zero / (2 pi) + n) T; take the first >= t.
  const double turns_at_zero = psi_at_zero / (2.0 * std::numbers::pi);
  const double n = std::ceil(t / spin_period_s - turns_at_zero);
  return (turns_at_zero + n) * spin_period_s;
}

double SteadySpinFrequency::min_frequency_Hz() const {
  return peak_frequency_Hz * std::sqrt(1.0 - k2);
}

SteadySpinFrequency steady_no_coning_frequency(double Bg_nT,
                                               double theta,
                                               const BiasField& bias,
                                               double K_Hz_per_nT,
                                               double spin_period_s,
                                               double psi_at_zero) {
  SteadySpinFrequency f;
  f.peak_frequency_Hz = K_Hz_per_nT * std::sqrt(peak_X_nT2(Bg_nT, theta, bias));
  f.k2 = modulus_k2(Bg_nT, theta, bias);
  f.spin_period_s = spin_period_s;
  f.psi_at_zero = psi_at_zero;
  return f;
}

}  // namespace larmor::physics
