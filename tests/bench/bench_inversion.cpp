// Throughput of the per-spin inversion on a 1978-like count sequence, and of the elliptic
// integrals it rests on compared with the C++17 special functions.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <optional>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/physics/elliptic.hpp"
#include "larmor/physics/inversion.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/units.hpp"

namespace larmor::physics {
namespace {

constexpr double kPi = std::numbers::pi;
using larmor::units::degree;

struct CountSequence {
  std::vector<SpinCounts> spins;
  std::vector<double> k2;    // true parameter of each spin
  std::vector<double> phi1;  // true half-width of the high half
  InversionSetup setup{};
};

// Integer counts of a payload spinning at 2.48 rev/s through a slowly varying field of about
// 50,000 nT whose angle to the spin axis is modulated by 0.22 deg of coning (8.1 s period)
// around 45 deg; the counters run continuously, so each spin's floors depend on the last.
CountSequence make_1978_like_sequence(int spin_count) {
  const BiasField bias = bias_1978_preflight();
  const double K = kCesiumScaleFactor_Hz_per_nT;
  const double f_R = 1e6;
  const double period = 1.0 / 2.48;
  CountSequence sequence;
  sequence.setup = {f_R, K, bias.B0_nT, bias.gamma};
  const double typical_peak = K * std::sqrt(peak_X_nT2(50000.0, 45.0 * degree, bias));
  const double level =
      0.5 * typical_peak * (1.0 + std::sqrt(1.0 - modulus_k2(50000.0, 45.0 * degree, bias)));
  long double larmor_phase = 0.37L;
  long double reference_phase = 0.61L + f_R * 70.0L;
  for (int n = 0; n < spin_count; ++n) {
    const double t = 70.0 + n * period;
    const double Bg = 50000.0 + 2000.0 * std::sin(2.0 * kPi * t / 2000.0);
    const double theta =
        (45.0 + 0.22 * std::sin(2.0 * kPi * t / 8.1) + 0.5 * std::sin(2.0 * kPi * t / 3000.0)) *
        degree;
    const double m = modulus_k2(Bg, theta, bias);
    const double peak = K * std::sqrt(peak_X_nT2(Bg, theta, bias));
    const double phi1 = std::asin(std::sqrt((1.0 - (level / peak) * (level / peak)) / m));
    const double scale = 2.0 * period * peak / kPi;
    const double high = scale * std::ellint_2(std::sqrt(m), phi1);
    const double low = scale * std::comp_ellint_2(std::sqrt(m)) - high;
    const double reference_high = f_R * period * 2.0 * phi1 / kPi;
    const long double larmor_t1 = larmor_phase;
    const long double larmor_t2 = larmor_t1 + high;
    const long double larmor_t3 = larmor_t2 + low;
    const long double reference_t2 = reference_phase + reference_high;
    const long double reference_t3 = reference_phase + f_R * period;
    sequence.spins.push_back(
        {static_cast<double>(std::floor(reference_t2) - std::floor(reference_phase)),
         static_cast<double>(std::floor(reference_t3) - std::floor(reference_t2)),
         static_cast<double>(std::floor(larmor_t2) - std::floor(larmor_t1)),
         static_cast<double>(std::floor(larmor_t3) - std::floor(larmor_t2))});
    sequence.k2.push_back(m);
    sequence.phi1.push_back(phi1);
    larmor_phase = larmor_t3;
    reference_phase = reference_t3;
  }
  return sequence;
}

const CountSequence& sequence() {
  static const CountSequence s = make_1978_like_sequence(3000);
  return s;
}

void report(benchmark::State& state, long long evaluations) {
  const auto spins =
      static_cast<long long>(state.iterations()) * static_cast<long long>(sequence().spins.size());
  state.SetItemsProcessed(spins);
  state.counters["evaluations_per_spin"] =
      static_cast<double>(evaluations) / static_cast<double>(spins);
}

// How each spin's Newton iteration starts.
enum class Start {
  cold,          // no guess
  previous,      // m of the previous spin (what magnetometer.per_spin_elliptic does)
  extrapolated,  // linear extrapolation from the two previous spins (follows the coning)
};

void invert_sequence(benchmark::State& state, Start start) {
  const CountSequence& s = sequence();
  long long evaluations = 0;
  for (auto _ : state) {
    double k2_1 = 0.0;  // m of the previous spin, 0 before the first
    double k2_2 = 0.0;  // m of the spin before that
    for (const SpinCounts& counts : s.spins) {
      std::optional<double> guess;
      if (start == Start::previous) guess = k2_1;
      if (start == Start::extrapolated) guess = k2_2 > 0.0 ? 2.0 * k2_1 - k2_2 : k2_1;
      const SpinInversion r = invert_spin(counts, s.setup, guess);
      k2_2 = k2_1;
      k2_1 = r.k2;
      evaluations += r.iterations;
      benchmark::DoNotOptimize(r);
    }
  }
  report(state, evaluations);
}

void BM_InvertSequenceWarmStart(benchmark::State& state) {
  invert_sequence(state, Start::previous);
}
BENCHMARK(BM_InvertSequenceWarmStart);
void BM_InvertSequenceExtrapolatedStart(benchmark::State& state) {
  invert_sequence(state, Start::extrapolated);
}
BENCHMARK(BM_InvertSequenceExtrapolatedStart);
void BM_InvertSequenceColdStart(benchmark::State& state) {
  invert_sequence(state, Start::cold);
}
BENCHMARK(BM_InvertSequenceColdStart);

// One incomplete E(phi|m) per spin of the sequence: ours (which also yields F and dE/dm) ...
void BM_IncompleteEllipticLarmor(benchmark::State& state) {
  const CountSequence& s = sequence();
  for (auto _ : state) {
    for (std::size_t i = 0; i < s.k2.size(); ++i) {
      benchmark::DoNotOptimize(incomplete_elliptic(s.phi1[i], s.k2[i]));
    }
  }
  state.SetItemsProcessed(static_cast<long long>(state.iterations()) *
                          static_cast<long long>(s.k2.size()));
}
BENCHMARK(BM_IncompleteEllipticLarmor);

// ... against std::ellint_2 (modulus k), which gives E alone.
void BM_StdEllint2(benchmark::State& state) {
  const CountSequence& s = sequence();
  std::vector<double> modulus;
  for (double m : s.k2) modulus.push_back(std::sqrt(m));
  for (auto _ : state) {
    for (std::size_t i = 0; i < modulus.size(); ++i) {
      benchmark::DoNotOptimize(std::ellint_2(modulus[i], s.phi1[i]));
    }
  }
  state.SetItemsProcessed(static_cast<long long>(state.iterations()) *
                          static_cast<long long>(modulus.size()));
}
BENCHMARK(BM_StdEllint2);

void BM_CompleteEllipticLarmor(benchmark::State& state) {
  const CountSequence& s = sequence();
  for (auto _ : state) {
    for (double m : s.k2) benchmark::DoNotOptimize(complete_elliptic(m));
  }
  state.SetItemsProcessed(static_cast<long long>(state.iterations()) *
                          static_cast<long long>(s.k2.size()));
}
BENCHMARK(BM_CompleteEllipticLarmor);

void BM_StdCompEllint2(benchmark::State& state) {
  const CountSequence& s = sequence();
  std::vector<double> modulus;
  for (double m : s.k2) modulus.push_back(std::sqrt(m));
  for (auto _ : state) {
    for (double k : modulus) benchmark::DoNotOptimize(std::comp_ellint_2(k));
  }
  state.SetItemsProcessed(static_cast<long long>(state.iterations()) *
                          static_cast<long long>(modulus.size()));
}
BENCHMARK(BM_StdCompEllint2);

}  // namespace
}  // namespace larmor::physics
