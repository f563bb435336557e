#pragma once
// The star sensor's fitted attitude (starsensor.attitude's `parameters` row) as the sec. 3
// attitude model, for every stage that turns magnetometer data into directions in I with it
// (magnetometer.star_spin_phase, currents.vector_field, currents.vector_sheets).
//
// Part of libLarmorPhysics (link Larmor::physics): it builds a physics::ConingAttitude.

#include <optional>
#include <vector>

#include "larmor/flight/star_attitude.hpp"
#include "larmor/physics/attitude.hpp"

namespace larmor {

// The attitude of the parameters' first row: C(t) linear in RA/DE, rho(t) linear (the row's
// rho_deg is at t = 0, as its schema says), CRA at t_ref_s advancing at omega_c, SRA at t_ref_s
// with omega_s(t) = a0 + a1 (t - t_ref) + a2 (t - t_ref)^2 (the finite coefficient columns
// present, in order, give the degree). nullopt when the table has no row or a value the model
// needs is absent or not finite. The status metadata is not looked at: callers decide.
std::optional<physics::ConingAttitude> star_coning_attitude(const StarAttitudeParameters& p);

// The columns star_coning_attitude reads, each optional (an undetermined attitude has no row and
// may lack them), for the inputs that take starsensor.attitude's parameters.
std::vector<ColumnSpec> star_coning_attitude_columns();

}  // namespace larmor
