// Shared pieces of the coning stages (physics.md sec. 4.3): the theta(t) model, reading the
// per-spin series, small weighted least-squares fits, and the layout of the `parameters`
// product every coning stage writes and magnetometer.theta_c reads.
//
// Model: cos theta = cos theta_c cos rho - sin theta_c sin rho cos(omega_c (t - t_0)),
// theta_c(t) and rho(t) linear in t, omega_c constant. theta is at a maximum
// (theta = theta_c + rho) where omega_c (t - t_0) = 0 mod 2 pi, at a minimum
// (theta_c - rho) half a period later. Inside the code: radians, rad/s, seconds.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "larmor/flight/coning.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::magnetometer::coning {

using larmor::units::degree;
inline constexpr double two_pi = 2 * std::numbers::pi;

// theta from theta_c, rho and the coning phase psi = omega_c (t - t_0), all rad.
template <class T>
T theta_of(const T& theta_c, const T& rho, const T& psi) {
  using std::acos, std::cos, std::sin;
  return acos(cos(theta_c) * cos(rho) - sin(theta_c) * sin(rho) * cos(psi));
}

// The fitted coning parameters, referred to t = 0 s (flight time) as the products report them.
struct Parameters {
  double omega_c = 0;       // rad/s
  double rho0 = 0;          // rho(0), rad
  double rho_rate = 0;      // rad/s
  double t0 = 0;            // s: first maximum at or after the first spin used
  double theta_c0 = 0;      // theta_c(0), rad
  double theta_c_rate = 0;  // rad/s
  // One-sigma uncertainties, same units.
  double sigma_omega_c = 0, sigma_rho0 = 0, sigma_rho_rate = 0, sigma_t0 = 0;
  double sigma_theta_c0 = 0, sigma_theta_c_rate = 0;

  [[nodiscard]] double rho(double t) const { return rho0 + rho_rate * t; }
  [[nodiscard]] double theta_c(double t) const { return theta_c0 + theta_c_rate * t; }
  [[nodiscard]] double theta(double t) const {
    return theta_of(theta_c(t), rho(t), omega_c * (t - t0));
  }
};

// The per-spin theta series the coning stages use (theta in rad), in time order.
struct Series {
  std::vector<std::int64_t> spin;
  std::vector<double> t;      // spin midpoint t_mid_s
  std::vector<double> theta;  // rad
  [[nodiscard]] std::size_t size() const { return t.size(); }
};

// Reads spin, t_mid_s and theta_deg of a PerSpinField, leaving out rows with any flag bit of
// `skip_flag_mask`. DataError when a column is missing, times do not increase, or fewer than
// `min_spins` rows remain (the message says what is missing).
inline Series read_series(const Table& per_spin,
                          std::uint32_t skip_flag_mask,
                          std::size_t min_spins,
                          const std::string& what) {
  for (const char* name : {"spin", "t_mid_s", "theta_deg"})
    if (!per_spin.has_column(name))
      throw DataError(
          fmt::format("input 'per_spin' has no {} column (expected the product of "
                      "magnetometer.per_spin_elliptic)",
                      name));
  const auto spin = per_spin.integers("spin");
  const auto t = per_spin.doubles("t_mid_s");
  const auto theta = per_spin.doubles("theta_deg");
  const auto flags = per_spin.flags();
  Series s;
  for (std::size_t i = 0; i < per_spin.rows(); ++i) {
    if ((flags[i] & skip_flag_mask) != 0) continue;
    if (!std::isfinite(t[i]) || !std::isfinite(theta[i])) continue;
    if (!s.t.empty() && t[i] <= s.t.back())
      throw DataError(
          fmt::format("input 'per_spin': t_mid_s does not increase at spin {} ({} s "
                      "after {} s)",
                      spin[i], t[i], s.t.back()));
    s.spin.push_back(spin[i]);
    s.t.push_back(t[i]);
    s.theta.push_back(theta[i] * degree);
  }
  if (s.size() < min_spins)
    throw DataError(fmt::format("input 'per_spin' has {} usable spins; {} needs at least {}",
                                s.size(), what, min_spins));
  return s;
}

// Weighted linear least squares: minimises sum w_i (A_i x - b_i)^2. Returns x and, in
// `covariance`, (A^T W A)^-1 scaled by the weighted residual variance (sum w r^2 / (n - p)),
// i.e. the uncertainty the scatter implies.
struct LinearFit {
  Eigen::VectorXd x;
  Eigen::MatrixXd covariance;
  double residual_rms = 0;  // unweighted RMS of b - A x
};
inline LinearFit weighted_least_squares(const Eigen::MatrixXd& A,
                                        const Eigen::VectorXd& b,
                                        const Eigen::VectorXd& w) {
  const Eigen::VectorXd sw = w.cwiseSqrt();
  const Eigen::MatrixXd Aw = sw.asDiagonal() * A;
  const Eigen::VectorXd bw = sw.asDiagonal() * b;
  LinearFit fit;
  const auto qr = Aw.colPivHouseholderQr();
  fit.x = qr.solve(bw);
  const Eigen::VectorXd r = b - A * fit.x;
  const auto n = static_cast<double>(A.rows()), p = static_cast<double>(A.cols());
  const double variance = n > p ? (sw.asDiagonal() * r).squaredNorm() / (n - p) : 0.0;
  fit.covariance = (Aw.transpose() * Aw).inverse() * variance;
  fit.residual_rms = std::sqrt(r.squaredNorm() / n);
  return fit;
}

// Straight line y = c0 + c1 (t - t_ref), with t_ref the mean time for conditioning; returned
// referred to t = 0 (value, rate and their sigmas).
struct Line {
  double value0 = 0, rate = 0, sigma_value0 = 0, sigma_rate = 0, rms = 0;
};
inline Line fit_line(const std::vector<double>& t, const std::vector<double>& y) {
  const auto n = static_cast<Eigen::Index>(t.size());
  double t_ref = 0;
  for (double v : t) t_ref += v / static_cast<double>(n);
  Eigen::MatrixXd A(n, 2);
  Eigen::VectorXd b(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    A(i, 0) = 1;
    A(i, 1) = t[static_cast<std::size_t>(i)] - t_ref;
    b(i) = y[static_cast<std::size_t>(i)];
  }
  const auto fit = weighted_least_squares(A, b, Eigen::VectorXd::Ones(n));
  // value0 = c0 - c1 t_ref
  const Eigen::Vector2d J(1, -t_ref);
  return {fit.x(0) - fit.x(1) * t_ref, fit.x(1), std::sqrt(J.dot(fit.covariance * J)),
          std::sqrt(fit.covariance(1, 1)), fit.residual_rms};
}

// The first time >= t_first at which omega_c (t - t0) = 0 mod 2 pi.
inline double first_maximum_at_or_after(double t0, double omega_c, double t_first) {
  const double period = two_pi / omega_c;
  return t0 + std::ceil((t_first - t0) / period - 1e-12) * period;
}

// The one-row `parameters` table (degrees, seconds) with the method in the metadata.
// BRIDGE (helper a2, until helper a1's typed coning stages land): writes the ConingParameters
// kind so that the coning-center and spin-phase stages can read it.
inline std::shared_ptr<ConingParameters> parameters_table(const Parameters& p,
                                                          double residual_rms,
                                                          std::size_t n_spins,
                                                          const std::string& method) {
  auto table = std::make_shared<ConingParameters>();
  table->set(ConingParameters::status, {std::string(coning_status::measured)});
  auto add = [&](const std::string& name, const std::string& unit, double value) {
    table->add_column(name, unit, std::vector<double>{value});
  };
  add("omega_theta_deg_per_s", "deg/s", p.omega_c / degree);
  add("rho_deg", "deg", p.rho0 / degree);
  add("rho_rate_deg_per_s", "deg/s", p.rho_rate / degree);
  add("t0_s", "s", p.t0);
  add("theta_c_deg", "deg", p.theta_c0 / degree);
  add("theta_c_rate_deg_per_s", "deg/s", p.theta_c_rate / degree);
  add("sigma_omega_theta_deg_per_s", "deg/s", p.sigma_omega_c / degree);
  add("sigma_rho_deg", "deg", p.sigma_rho0 / degree);
  add("sigma_rho_rate_deg_per_s", "deg/s", p.sigma_rho_rate / degree);
  add("sigma_t0_s", "s", p.sigma_t0);
  add("sigma_theta_c_deg", "deg", p.sigma_theta_c0 / degree);
  add("sigma_theta_c_rate_deg_per_s", "deg/s", p.sigma_theta_c_rate / degree);
  add("residual_rms_deg", "deg", residual_rms / degree);
  table->add_column("n_spins", "", std::vector<std::int64_t>{static_cast<std::int64_t>(n_spins)});
  table->metadata["method"] = method;
  table->metadata["model"] =
      "cos theta = cos theta_c cos rho - sin theta_c sin rho cos(omega_c (t - t0)); "
      "rho, theta_c linear in t (values at t = 0 s)";
  return table;
}

// Reads a `parameters` table back (the first row). DataError naming a missing column.
inline Parameters read_parameters(const Table& table) {
  if (table.rows() < 1) throw DataError("input 'parameters' has no row");
  auto get = [&](const char* name) {
    if (!table.has_column(name))
      throw DataError(
          fmt::format("input 'parameters' has no {} column (expected the product of "
                      "magnetometer.coning_fit or magnetometer.coning_extrema)",
                      name));
    return table.doubles(name)[0];
  };
  Parameters p;
  p.omega_c = get("omega_theta_deg_per_s") * degree;  // BRIDGE (a2)
  p.rho0 = get("rho_deg") * degree;
  p.rho_rate = get("rho_rate_deg_per_s") * degree;
  p.t0 = get("t0_s");
  p.theta_c0 = get("theta_c_deg") * degree;
  p.theta_c_rate = get("theta_c_rate_deg_per_s") * degree;
  if (!(p.omega_c > 0) || !std::isfinite(p.omega_c))
    throw DataError(fmt::format("input 'parameters': omega_theta_deg_per_s = {} must be positive",
                                p.omega_c / degree));
  return p;
}

// Per-spin residuals of theta against a model (spin, t_mid_s, theta_deg, theta_model_deg,
// residual_deg = theta - model), `model_theta(i)` being the model's theta (rad) for row i of
// the series. Returns the table; `rms` receives the RMS residual (rad).
template <class Model>
std::shared_ptr<Table> residuals_table(const Series& s, const Model& model_theta, double& rms) {
  std::vector<double> t, theta, model, residual;
  double sum = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double m = model_theta(i);
    t.push_back(s.t[i]);
    theta.push_back(s.theta[i] / degree);
    model.push_back(m / degree);
    residual.push_back((s.theta[i] - m) / degree);
    sum += (s.theta[i] - m) * (s.theta[i] - m);
  }
  rms = std::sqrt(sum / static_cast<double>(s.size()));
  auto table = std::make_shared<Table>();
  table->add_column("spin", "", std::vector<std::int64_t>(s.spin));
  table->add_column("t_mid_s", "s", std::move(t));
  table->add_column("theta_deg", "deg", std::move(theta));
  table->add_column("theta_model_deg", "deg", std::move(model));
  table->add_column("residual_deg", "deg", std::move(residual));
  return table;
}

// The same against a parameter set.
inline std::shared_ptr<Table> residuals_table(const Series& s, const Parameters& p, double& rms) {
  return residuals_table(
      s, [&](std::size_t i) { return p.theta(s.t[i]); }, rms);
}

}  // namespace larmor::magnetometer::coning
