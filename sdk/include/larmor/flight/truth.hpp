#pragma once
// The true attitude quantities of a simulated flight, from its per-spin truth (truth_spins.csv),
// as a Quantities table (source `truth`, value = truth). One home for this computation: the
// simulator's own `quantities` output and the report family's stage for a flight folder read
// from disk both call it, so their truth rows agree.
//
// Part of libLarmorPhysics (link Larmor::physics): it fits with larmor/physics/polynomial.hpp.

#include <memory>
#include <span>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"

namespace larmor {

// The rows, with their canonical names (quantities.hpp):
// - once per flight, from least-squares lines through every truth spin (the same trends the
//   reductions fit): omega_c (the mean inertial dCRA/dt), omega_theta (the rate of the coning
//   modulation of theta, d(CRA - phi_c)/dt), rho_0 and rho_rate, theta_c_0 and theta_c_rate;
// - at each of `times_s` inside the truth's span (others give no rows), from a cubic through
//   the nine truth spins nearest that time: RA_C, DE_C, CRA, SRA, CRA_plus_SRA, phi_c, omega_s,
//   omega_s_plus_omega_c.
// Angles are unwrapped before fitting (SRA by whole turns per spin counter, as it advances by
// almost a turn between peaks) and wrapped to [0, 360) after. A table with no rows (a flight
// without truth) gives an empty table; one with fewer than five rows, or whose t_max_s do not
// increase, is a DataError.
std::shared_ptr<Quantities> truth_quantities(const TruthSpins& truth,
                                             std::span<const double> times_s);

}  // namespace larmor
