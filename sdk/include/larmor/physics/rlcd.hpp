// The reference-level crossing detector and its counters (docs/physics.md sec. 4.1), modelled
// exactly for any continuous Larmor frequency f(t), so a simulator with coning, field gradients
// or currents produces the counts the flight electronics would have produced.
//
// Units: times in seconds (payload flight time), frequencies in Hz, phases in cycles, fields
// in nT, angles in rad.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "larmor/physics/magnetometer.hpp"

namespace larmor::physics {

struct RlcdSettings {
  double level_Hz = 0.0;                // f_ref: the fixed reference level the detector compares
  double reference_frequency_Hz = 1e6;  // f_R of the reference oscillator
  double larmor_phase_cycles = 0.0;     // Phi_0 = Larmor phase at t_begin_s, in [0, 1)
  double reference_phase_cycles = 0.0;  // phi_R: the reference count is floor(f_R t + phi_R)
  // Grid step for bracketing the crossings, e.g. spin period / 64. Two crossings inside one
  // step are missed, so it must be well below the time f spends on either side of the level.
  double search_step_s = 0.0;
  double t_begin_s = 0.0;  // span searched; only spins with t1 >= t_begin and t3 <= t_end
  double t_end_s = 0.0;    // are returned
};

// One spin's record. t1 = upward crossing of the level, t2 = next downward, t3 = next upward
// (= t1 of the following spin, the same double). The high half is [t1, t2].
struct SpinRecord {
  double t1_s = 0.0;
  double t2_s = 0.0;
  double t3_s = 0.0;
  double t_peak_s = 0.0;   // max of f in [t1, t2] (Brent; ~1e-9 s, limited by flatness)
  double f_peak_Hz = 0.0;  // f(t_peak_s)

  // Unfloored counts: C = integral of f over each half (Larmor cycles), R = f_R * duration.
  double C1_real = 0.0;  // Larmor cycles in [t1, t2]
  double C2_real = 0.0;  // Larmor cycles in [t2, t3]
  double R1_real = 0.0;  // f_R (t2 - t1)
  double R2_real = 0.0;  // f_R (t3 - t2)

  // What telemetry delivers: C1 = floor(Phi(t2)) - floor(Phi(t1)), C2 = floor(Phi(t3)) -
  // floor(Phi(t2)), R1 = floor(f_R t2 + phi_R) - floor(f_R t1 + phi_R), R2 likewise.
  std::int64_t C1 = 0;
  std::int64_t C2 = 0;
  std::int64_t R1 = 0;
  std::int64_t R2 = 0;
};

// Finds every complete spin in [t_begin_s, t_end_s] of the Larmor frequency f (Hz, a function of
// flight time, s). Crossings are bracketed on the search grid and refined with TOMS 748 to
// about 1e-13 s (or 4 ulp of t if larger); the half-spin integrals use adaptive Gauss-Kronrod
// (61 points) to 1e-13 relative, and the Larmor phase is carried as integer plus fraction so
// floors stay exact over a whole flight. Throws std::invalid_argument on a non-positive step or
// an empty span.
std::vector<SpinRecord> count_spins(const std::function<double(double)>& larmor_frequency_Hz,
                                    const RlcdSettings& settings);

// Larmor frequency of a steady field seen by a payload spinning without coning (closed form of
// sec. 4.2), as a callable for count_spins. The payload spins positively about z_B, so the
// field's body azimuth decreases: psi(t) = psi_at_zero - 2 pi t / T, with psi the body azimuth
// of the field head's transverse part minus the bias azimuth, and
// f(t) = K sqrt(X) sqrt(1 - k^2 sin^2(psi(t) / 2)).
struct SteadySpinFrequency {
  double peak_frequency_Hz = 0.0;  // K sqrt(X)
  double k2 = 0.0;                 // elliptic parameter m = k^2
  double spin_period_s = 0.0;      // apparent spin period T
  double psi_at_zero = 0.0;        // psi(0), rad

  double operator()(double t) const;
  // First time >= t at which f peaks (psi = 0 mod 2 pi).
  double next_peak_time(double t) const;
  double min_frequency_Hz() const;  // K sqrt(X (1 - k^2)), at psi = pi
};

SteadySpinFrequency steady_no_coning_frequency(double Bg_nT,
                                               double theta,
                                               const BiasField& bias,
                                               double K_Hz_per_nT,
                                               double spin_period_s,
                                               double psi_at_zero);

}  // namespace larmor::physics
