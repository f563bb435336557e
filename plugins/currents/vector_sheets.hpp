#pragma once
// The fit behind currents.vector_sheets (its file says what is measured, predicted and fitted):
// the per-spin data and geometry, and the Ceres fit of sheets and bias to them.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/sdk.hpp"

namespace larmor::currents::vector_fit {

// Where a sheet's fit starts.
struct SheetStart {
  double t_enter_s = 0, t_exit_s = 0;
  double J_A_per_m2 = 0;
  double orientation_deg = 0;
};
// "95:170, 170:220" -> two starts with J 0 and orientation 0. DataError naming `what` and the
// item when an item is not two numbers `a:b` with a < b.
std::vector<SheetStart> parse_sheet_windows(const std::string& text, const std::string& what);

// One spin: what it measured and where it was, precomputed for the fit.
struct SpinGeometry {
  std::int64_t number = 0;
  double t_mid = 0, t_max = 0;
  Eigen::Vector3d position_mid_ecef_m, position_max_ecef_m;
  Eigen::Vector3d main_mid_ecef_nT, main_max_ecef_nT;  // the main field model
  Eigen::Matrix3d precessing_from_ecef_mid, precessing_from_ecef_max;
  Eigen::Matrix3d ned_from_ecef_max;
  double largest_nT = 0, smallest_nT = 0;  // measured F_max, F_min (flight.yaml's bias)
  double lambda = 0;                       // measured azimuth in P at T_n (flight.yaml's psi0)
  bool used = true;
};

struct Problem {
  std::vector<SpinGeometry> spins;
  const FieldModel* main = nullptr;
  const Trajectory* trajectory = nullptr;
  std::optional<geo::FlightClock> clock;
  double preflight_B0_nT = 0, preflight_gamma = 0, preflight_psi0 = 0;  // rad for angles
  double preflight_sigma_B0_nT = 0, preflight_sigma_gamma = 0, preflight_sigma_psi0 = 0;
  double first_spin_s = 0, last_spin_s = 0;
};

// The spins of the vector-field table with finite values inside the trajectory.
Problem make_problem(const Table& vector_field,
                     const physics::ConingAttitude& attitude,
                     const FieldModel& main,
                     const Trajectory& trajectory,
                     const FlightMeta& flight,
                     StageContext& context);

struct Settings {
  bool fit_bias = true;
  bool priors = false;
  double edge_margin_s = 2;
  bool hold_edge_faces = false;  // hold a face within edge_margin_s of the data's edge
  double clip_sigma = 5;
  double max_clipped_fraction = 0.05;
  int max_iterations = 100;
  std::array<double, 3> limit_sigma{5.0, 0.05, 0.1};  // B0 nT, gamma deg, psi0 deg
  double max_psi0_correlation = 0.95;
  // Model selection between neighbouring sheets: a pair that shares a face (the entry of the
  // next at most merge_face_tolerance_s or 3 sigma after the exit of one; overlaps included) is
  // refitted as one sheet and merged when the Bayesian information criterion prefers it.
  bool merge_adjacent = true;
  double merge_face_tolerance_s = 2;
  int merge_max_iterations = 30;  // per refit of a merged pair; beyond it the pair stays apart
  // The star attitude's sigma of CRA + SRA (deg; 0 when unknown): the body's orientation about
  // the spin axis, which psi0 inherits one to one; added to psi0's sigma in quadrature.
  double attitude_phase_sigma_deg = 0;
};

struct SheetResult {
  SheetStart start;
  double t_enter_s = 0, sigma_t_enter_s = 0, t_exit_s = 0, sigma_t_exit_s = 0;
  double J_A_per_m2 = 0, sigma_J_A_per_m2 = 0;
  double orientation_deg = 0, sigma_orientation_deg = 0;
  std::uint32_t flags = 0;
  std::string reason;
};
struct BiasResult {
  double value = 0, sigma = 0;  // nT or deg
  std::string status;           // measured, undetermined, fixed
  std::string reason;
};
struct Result {
  std::string status;  // "converged" or why not
  std::vector<SheetResult> sheets;
  std::array<BiasResult, 3> bias;  // B0 (nT), gamma (deg), psi0 (deg)
  // Per spin of the problem, after the fit.
  std::vector<double> residual_largest_nT, residual_smallest_nT, residual_azimuth_rad;
  std::vector<Eigen::Vector3d> sheets_ned_nT;
  std::array<double, 3> scatter_nT{0, 0, 0};  // robust sigma of each residual kind
  int iterations = 0;
  double correlation_spins = 1;  // the covariance's inflation for correlated residuals
};

// The fit; `problem.spins[i].used` is updated by the clipping.
Result fit(Problem& problem,
           const std::vector<SheetStart>& starts,
           const Settings& settings,
           StageContext& context);

}  // namespace larmor::currents::vector_fit
