#pragma once
// The canonical truth quantities of a simulated flight, computed from its per-spin truth table.
//
// BRIDGE: the issue puts this function in Larmor::flight (`larmor/flight/truth.hpp`, helper C),
// used by both simulation.flight and report.truth_quantities. Until that lands, the report
// plugin holds the one copy, with the same declaration; replacing this header by the SDK's is
// then a one-line change in truth_quantities.cpp and per_spin_scores.cpp.

#include <memory>
#include <span>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"

namespace larmor {

// Rows with source `truth` and value = truth = the simulator's value: the flight-wide
// quantities (omega_c, rho_0, rho_rate, theta_c_0, theta_c_rate) once, and the timed ones
// (RA_C, DE_C, CRA, SRA, CRA_plus_SRA, omega_s, omega_s_plus_omega_c) at each of `times_s`.
// A table with fewer than three spins (a real flight: no truth) gives no rows.
std::shared_ptr<Quantities> truth_quantities(const TruthSpins& truth,
                                             std::span<const double> times_s);

}  // namespace larmor
