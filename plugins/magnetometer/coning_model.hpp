// Shared pieces of the coning stages (physics.md sec. 4.3): the theta(t) model, reading the
// per-spin series, small weighted least-squares fits, the parameters the stages share, the
// schemas of their per-spin residuals, and the `parameters` (ConingParameters) and
// `quantities` products every coning stage writes and magnetometer.theta_c reads.
//
// Model: cos theta = cos theta_c cos rho - sin theta_c sin rho cos(omega_theta (t - t_0)),
// theta_c(t) and rho(t) linear in t, omega_theta constant. omega_theta is the rate of the theta
// modulation, omega_c - dphi_c/dt (coning.hpp); the inertial omega_c needs the coning center
// and is reported by magnetometer.coning_center. theta is at a maximum (theta_c + rho) where
// omega_theta (t - t_0) = 0 mod 2 pi, at a minimum (theta_c - rho) half a period later.
// Inside the code: radians, rad/s, seconds.
//
// No measurable coning. When a stage cannot detect the coning it reports an upper limit on
// rho: rho <= sqrt(2) * RMS(theta - trend), the trend a low-degree polynomial through theta.
// Noise only adds to the scatter, and a coning of half-angle rho alone gives an RMS of
// rho / sqrt(2) about the trend, so the bound holds whatever the noise. theta_c is then theta
// itself (its line is the line through theta) and every rate and phase of the coning is NaN.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "larmor/flight/coning.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/physics/polynomial.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::magnetometer::coning {

using larmor::units::degree;
inline constexpr double two_pi = 2 * std::numbers::pi;
inline constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// theta from theta_c, rho and the coning phase psi = omega_theta (t - t_0), all rad.
template <class T>
T theta_of(const T& theta_c, const T& rho, const T& psi) {
  using std::acos, std::cos, std::sin;
  return acos(cos(theta_c) * cos(rho) - sin(theta_c) * sin(rho) * cos(psi));
}

// The parameters every stage that reads the per-spin theta series declares.
struct SeriesParams : ParamGroup {
  using ParamGroup::ParamGroup;
  // Rows without a solution are not in the per-spin product at all; the default leaves out
  // the rows whose drift could not be corrected (biased by the drift within the spin) and the
  // rows whose branch was a tie (possibly on the wrong branch).
  Param<std::int64_t> skip_flags{
      owner(),
      {.name = "skip_flag_mask",
       .doc = "per-spin rows with any of these flag bits are left out (1 no solution, 2 drift "
              "uncorrected, 4 branch ambiguous)",
       .default_value = std::int64_t(per_spin_flag::drift_uncorrected | per_spin_flag::branch_jump),
       .min = 0,
       .max = 7}};
};

// The fitted coning parameters, referred to t = 0 s (flight time) as the products report them.
// Without a measured coning (`measured` false) rho0 is the upper limit and the rates and
// t0 are NaN; rho(t) is then taken as 0 wherever the model is evaluated.
struct Parameters {
  bool measured = true;
  double omega_theta = 0;   // rad/s
  double rho0 = 0;          // rho(0), rad
  double rho_rate = 0;      // rad/s
  double t0 = 0;            // s: first maximum at or after the first spin used
  double theta_c0 = 0;      // theta_c(0), rad
  double theta_c_rate = 0;  // rad/s
  // One-sigma uncertainties, same units.
  double sigma_omega_theta = 0, sigma_rho0 = 0, sigma_rho_rate = 0, sigma_t0 = 0;
  double sigma_theta_c0 = 0, sigma_theta_c_rate = 0;

  [[nodiscard]] double rho(double t) const { return measured ? rho0 + rho_rate * t : 0.0; }
  [[nodiscard]] double psi(double t) const { return measured ? omega_theta * (t - t0) : 0.0; }
  [[nodiscard]] double theta_c(double t) const { return theta_c0 + theta_c_rate * t; }
  [[nodiscard]] double theta(double t) const { return theta_of(theta_c(t), rho(t), psi(t)); }
};

// The per-spin theta series the coning stages use (theta in rad), in time order.
struct Series {
  std::vector<std::int64_t> spin;
  std::vector<double> t;      // spin midpoint t_mid_s
  std::vector<double> theta;  // rad
  [[nodiscard]] std::size_t size() const { return t.size(); }
};

// The columns of a PerSpinField the coning stages read.
inline std::vector<ColumnSpec> series_columns() {
  return {PerSpinField::spin, PerSpinField::t_mid_s, PerSpinField::theta_deg};
}

// spin, t_mid_s and theta_deg of a PerSpinField, leaving out rows with any flag bit of
// `skip_flag_mask`. DataError when times do not increase or fewer than `min_spins` rows remain.
Series read_series(const PerSpinField& per_spin,
                   std::uint32_t skip_flag_mask,
                   std::size_t min_spins,
                   const std::string& what);

// Weighted linear least squares: minimises sum w_i (A_i x - b_i)^2. Returns x and, in
// `covariance`, (A^T W A)^-1 scaled by the weighted residual variance (sum w r^2 / (n - p)),
// i.e. the uncertainty the scatter implies.
struct LinearFit {
  Eigen::VectorXd x;
  Eigen::MatrixXd covariance;
  double residual_rms = 0;  // unweighted RMS of b - A x
};
LinearFit weighted_least_squares(const Eigen::MatrixXd& A,
                                 const Eigen::VectorXd& b,
                                 const Eigen::VectorXd& w);

// Straight line y = value0 + rate t by the SDK's least-squares polynomial; values at t = 0.
struct Line {
  double value0 = 0, rate = 0, sigma_value0 = 0, sigma_rate = 0, rms = 0;
};
Line fit_line(std::span<const double> t, std::span<const double> y);

// The first time >= t_first at which omega (t - t0) = 0 mod 2 pi.
double first_maximum_at_or_after(double t0, double omega, double t_first);

// The parameters when the coning is not measurable: rho0 the upper limit of the header
// comment (trend of `trend_degree`), theta_c the line through theta, everything else NaN.
Parameters upper_limit_parameters(const Series& s, int trend_degree);

// The one-row ConingParameters (degrees, seconds) with the method in the metadata.
std::shared_ptr<ConingParameters> parameters_table(const Output<ConingParameters>& output,
                                                   const Parameters& p,
                                                   double residual_rms,
                                                   std::size_t n_spins,
                                                   const std::string& method);

// The coning stage's quantities: omega_theta, rho_0, rho_rate, t_0, theta_c_0, theta_c_rate;
// without a measured coning rho_0 is an upper limit and the coning's rates, t_0 and omega_c
// are undetermined.
std::shared_ptr<Quantities> quantities_table(const Parameters& p, const std::string& source);

// Reads a ConingParameters row back.
Parameters read_parameters(const ConingParameters& table);

// The per-spin residuals of theta against a model: spin, t_mid_s, theta_deg,
// theta_model_deg, residual_deg = theta - model.
namespace residual_columns {
inline constexpr RealColumn theta_model{"theta_model_deg", "deg", "theta of the fitted model"};
inline constexpr RealColumn residual{"residual_deg", "deg", "theta minus the model"};
}  // namespace residual_columns
const Schema& residuals_schema();

// The residuals table, `model_theta(i)` being the model's theta (rad) for row i of the series;
// `rms` receives the RMS residual (rad).
std::shared_ptr<Table> residuals_table(const Output<Table>& output,
                                       const Series& s,
                                       const std::vector<double>& model_theta,
                                       double& rms);
// The same against a parameter set.
std::shared_ptr<Table> residuals_table(const Output<Table>& output,
                                       const Series& s,
                                       const Parameters& p,
                                       double& rms);

// The ports every coning stage has (per_spin in; parameters, residuals and quantities out)
// and the writing of its three products, measured or as an upper limit. A stage declares
// `coning::ConingPorts ports{this, "magnetometer.coning_fit", "method ..."};` and its own
// further outputs after it.
struct ConingPorts {
  ConingPorts(Stage* owner, std::string source, std::string method);
  Input<PerSpinField> per_spin;
  Output<ConingParameters> parameters;
  Output<Table> residuals;
  Output<Quantities> quantities;
  std::string source, method;

  // The three products of a fit: `p`, its residual table and RMS (rad) over `n_spins`, and
  // extra metadata of the parameters table.
  void put(const Parameters& p,
           std::shared_ptr<Table> residual_table,
           double rms,
           std::size_t n_spins,
           const std::map<std::string, std::string>& metadata = {});
  // No measurable coning (`why`): the upper limit of the header comment, with a warning.
  // Returns the parameters written.
  Parameters put_upper_limit(StageContext& context,
                             const Series& s,
                             int trend_degree,
                             const std::string& why);
};

}  // namespace larmor::magnetometer::coning
