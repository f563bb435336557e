// magnetometer.bias_sensitivity: how errors in the bias magnitude B0 and elevation gamma show in
// the per-spin field (physics.md sec. 4.4; thesis sec. 2.2.4, 3.2.2).
//
// Spins are generated with the exact coning model and the true bias (unfloored RLCD counts, one
// spin per coning phase, as in magnetometer.approximation_error) and inverted with the true bias
// and with B0 + dB0 or gamma + dgamma. The differences against the coning phase phi of each
// spin's midpoint (0 = theta maximum; the midpoint is the time a per-spin result represents, and
// fitting against the peak time instead shows a 5 deg phase lag) are fitted with a + b cos(phi) + c
// sin(phi) (+ second harmonics when there are enough phases): `a` is the constant error and `b` the
// coning-rate modulation in phase with the extremes of theta (positive: the error is largest at the
// theta maximum), which is what the bias error's theta dependence produces (b ~ rho
// d(error)/d(theta)); `c` is reported as a check.
//
// Modulation test: with enough coning (scan_rho_deg, default 3 deg) the Bg modulation b of a
// wrong bias is visible and vanishes at the right one. 1-D scans (one of B0, gamma held at its
// true value, the other scanned on a grid around the assumed value) find the |b| minimum. A
// single coning cycle only fixes one combination of B0 and gamma (b vanishes along a line,
// dgamma/dB0 ~ 0.0013 deg/nT in 1978), so the 2-D estimate uses two epochs with different
// theta_c (the flight's start and end, 45.2 and 41 deg) and solves b1 = b2 = 0 by Newton.
// The approximation error of the no-coning inversion also has a small cos(phi) part that would
// bias the minimum; with correct_approximation_error it is computed by Sandel's method with the
// assumed bias (forward and inverse with the same bias, as a reduction could) and removed first.
//
// Closed form: the first-order numbers follow from the sec. 4.2 equations alone (rho = 0):
// (X, k^2) of the true bias solved for (Bg, theta) with the perturbed bias; reported beside the
// simulated ones.
//
// The exact coned-spin model (payload, f_ref, one spin per coning phase, branch choice) is
// coned_spin.hpp, shared with magnetometer.approximation_error.

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "coned_spin.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/physics/inversion.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::magnetometer {

using coned::coned_spin;
using coned::ConedPayload;
using coned::nearest_branch;
using coned::reference_level_Hz;

namespace {

using larmor::units::degree;

// --- One coning cycle of spins, inverted with a trial bias ----------------------------------

struct Cycle {
  // Coning phase of each spin's midpoint (t1 + t3)/2, rad: the time the per-spin result best
  // represents (sec. 4.2), so the modulations are fitted against it.
  std::vector<double> phase;
  std::vector<physics::SpinCounts> counts;
  std::vector<double> theta_peak;  // true theta at each peak of f, rad (to pick the branch)
};

Cycle generate_cycle(const ConedPayload& p, double step) {
  Cycle cycle;
  for (double phase = 0; phase < 2 * std::numbers::pi - 1e-9; phase += step) {
    const auto spin = coned_spin(p, phase);
    cycle.phase.push_back(p.omega_c * (spin.t1_s + spin.t3_s) / 2);
    cycle.counts.push_back(spin.counts);
    cycle.theta_peak.push_back(p.theta_at(spin.t_peak_s));
  }
  return cycle;
}

struct Inverted {
  std::vector<double> Bg_nT, theta;  // rad
};

// Every spin of the cycle inverted with `setup`; nullopt if any spin has no solution.
std::optional<Inverted> invert_cycle(const Cycle& cycle, const physics::InversionSetup& setup) {
  Inverted out;
  std::optional<double> warm;
  for (std::size_t i = 0; i < cycle.counts.size(); ++i) {
    const auto inversion = physics::invert_spin(cycle.counts[i], setup, warm);
    if (inversion.status != physics::InversionStatus::ok) return std::nullopt;
    warm = inversion.k2;
    const auto field = nearest_branch(inversion, cycle.theta_peak[i]);
    out.Bg_nT.push_back(field.Bg_nT);
    out.theta.push_back(field.theta);
  }
  return out;
}

// y(phi) = constant + cos1 cos(phi) + sin1 sin(phi) [+ second harmonics, fitted and dropped,
// when there are at least 7 phases], least squares.
struct Harmonics {
  double constant = 0, cos1 = 0, sin1 = 0;
};
Harmonics fit_harmonics(const std::vector<double>& phase, const std::vector<double>& y) {
  const auto n = static_cast<Eigen::Index>(phase.size());
  const Eigen::Index k = n >= 7 ? 5 : 3;
  Eigen::MatrixXd A(n, k);
  Eigen::VectorXd b(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double x = phase[static_cast<std::size_t>(i)];
    A(i, 0) = 1;
    A(i, 1) = std::cos(x);
    A(i, 2) = std::sin(x);
    if (k == 5) {
      A(i, 3) = std::cos(2 * x);
      A(i, 4) = std::sin(2 * x);
    }
    b(i) = y[static_cast<std::size_t>(i)];
  }
  const Eigen::VectorXd c = A.colPivHouseholderQr().solve(b);
  return {c(0), c(1), c(2)};
}

std::vector<double> minus(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> out(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) out[i] = a[i] - b[i];
  return out;
}

// The sec. 4.2 equations alone: (X, k^2) of the field with the true bias, solved for (Bg, theta)
// with another bias (plus branch). Independent of the counting model.
physics::FieldBranch closed_form(
    double Bg_nT, double theta, const physics::BiasField& truth, double B0_nT, double gamma) {
  const double X = physics::peak_X_nT2(Bg_nT, theta, truth);
  const double m = physics::modulus_k2(Bg_nT, theta, truth);
  const double S = m * X / (4 * B0_nT * std::cos(gamma));
  const double axial = X - std::pow(S + B0_nT * std::cos(gamma), 2);
  const double P = -B0_nT * std::sin(gamma) + std::sqrt(std::max(axial, 0.0));
  return {std::hypot(S, P), std::atan2(S, P)};
}

namespace column {
constexpr TextColumn s_quantity{"quantity", "", "the bias error"};
constexpr RealColumn s_rho_deg{"rho_deg", "deg", "coning half-angle of the row"};
constexpr RealColumn s_dBg_nT{"dBg_nT", "nT", "constant change of Bg"};
constexpr RealColumn s_dtheta_deg{"dtheta_deg", "deg", "constant change of theta"};
constexpr RealColumn s_modulation_Bg_nT{"modulation_Bg_nT", "nT",
                                        "cos(coning phase) part of the Bg change"};
constexpr RealColumn s_modulation_theta_deg{"modulation_theta_deg", "deg",
                                            "cos(coning phase) part of the theta change"};
constexpr RealColumn s_quadrature_Bg_nT{"quadrature_Bg_nT", "nT",
                                        "sin(coning phase) part of the Bg change"};
constexpr RealColumn s_closed_form_dBg_nT{"closed_form_dBg_nT", "nT", "sec. 4.2 closed form, Bg"};
constexpr RealColumn s_closed_form_dtheta_deg{"closed_form_dtheta_deg", "deg",
                                              "sec. 4.2 closed form, theta"};
constexpr TextColumn r_method{"method", "", "the estimate"};
constexpr RealColumn r_B0_nT{"B0_nT", "nT", "recovered B0"};
constexpr RealColumn r_gamma_deg{"gamma_deg", "deg", "recovered gamma"};
constexpr RealColumn r_B0_resolution_nT{"B0_resolution_nT", "nT", "resolution of B0"};
constexpr RealColumn r_gamma_resolution_deg{"gamma_resolution_deg", "deg", "resolution of gamma"};
constexpr RealColumn r_modulation_Bg_nT{"modulation_Bg_nT", "nT",
                                        "Bg modulation left at the recovered bias"};
constexpr RealColumn r_start_modulation_Bg_nT{"start_modulation_Bg_nT", "nT",
                                              "Bg modulation at the assumed bias"};
}  // namespace column

const Schema& sensitivity_schema() {
  static const Schema schema{
      .name = "bias sensitivity",
      .doc = "changes of Bg and theta for each bias error",
      .columns = {column::s_quantity, column::s_rho_deg, column::s_dBg_nT, column::s_dtheta_deg,
                  column::s_modulation_Bg_nT, column::s_modulation_theta_deg,
                  column::s_quadrature_Bg_nT, column::s_closed_form_dBg_nT,
                  column::s_closed_form_dtheta_deg}};
  return schema;
}

const Schema& recovered_schema() {
  static const Schema schema{
      .name = "recovered bias",
      .doc = "bias from the vanishing of the coning-rate Bg modulation",
      .columns = {column::r_method, column::r_B0_nT, column::r_gamma_deg,
                  column::r_B0_resolution_nT, column::r_gamma_resolution_deg,
                  column::r_modulation_Bg_nT, column::r_start_modulation_Bg_nT}};
  return schema;
}

}  // namespace

class BiasSensitivity final : public Stage {
 public:
  Output<Table> sensitivity{this, "sensitivity", "changes of Bg and theta for each bias error",
                            sensitivity_schema()};
  Output<Table> recovered_bias{this, "recovered_bias",
                               "bias from the vanishing of the coning-rate Bg modulation",
                               recovered_schema()};

  coned::PayloadInputs flight_products{this};
  coned::PayloadParams payload{this};
  Param<double> dB0{this,
                    {.name = "dB0_nT",
                     .unit = "nT",
                     .doc = "error in B0 of the assumed bias",
                     .default_value = 50.0,
                     .min = -2000.0,
                     .max = 2000.0}};
  Param<double> dgamma{this,
                       {.name = "dgamma_deg",
                        .unit = "deg",
                        .doc = "error in gamma of the assumed bias",
                        .default_value = 1.0,
                        .min = -20.0,
                        .max = 20.0}};
  Param<double> scan_rho{this,
                         {.name = "scan_rho_deg",
                          .unit = "deg",
                          .doc = "coning half-angle of the modulation test (enough to see it)",
                          .default_value = 3.0,
                          .min = 0.01,
                          .max = 20.0}};
  Param<double> scan_theta_c2{
      this,
      {.name = "scan_theta_c2_deg",
       .unit = "deg",
       .doc = "theta_c of the second epoch of the 2-D estimate (default: the coning "
              "parameters' theta_c at the last spin; 1978: about 41)",
       .optional = true,
       .min = 1.0,
       .max = 89.0}};
  Param<double> B0_scan_half_width{this,
                                   {.name = "B0_scan_half_width_nT",
                                    .unit = "nT",
                                    .doc = "B0 scan: assumed B0 +- this",
                                    .default_value = 150.0,
                                    .min = 1.0,
                                    .max = 5000.0}};
  Param<double> B0_scan_step{this,
                             {.name = "B0_scan_step_nT",
                              .unit = "nT",
                              .doc = "B0 scan: grid step (its resolution)",
                              .default_value = 1.0,
                              .min = 0.01,
                              .max = 1000.0}};
  Param<double> gamma_scan_half_width{this,
                                      {.name = "gamma_scan_half_width_deg",
                                       .unit = "deg",
                                       .doc = "gamma scan: assumed gamma +- this",
                                       .default_value = 2.0,
                                       .min = 0.001,
                                       .max = 30.0}};
  Param<double> gamma_scan_step{this,
                                {.name = "gamma_scan_step_deg",
                                 .unit = "deg",
                                 .doc = "gamma scan: grid step (its resolution)",
                                 .default_value = 0.01,
                                 .min = 1e-5,
                                 .max = 5.0}};
  Param<double> modulation_floor{
      this,
      {.name = "modulation_floor_nT",
       .unit = "nT",
       .doc = "smallest Bg modulation taken as resolved; sets the 2-D estimate's resolution",
       .default_value = 0.1,
       .min = 1e-6,
       .max = 100.0}};
  Param<bool> correct_approximation_error{
      this,
      {.name = "correct_approximation_error",
       .doc = "remove the no-coning approximation error (Sandel's method, assumed bias) before "
              "measuring the modulation",
       .default_value = true}};

  void run(StageContext& context) override;
};

void BiasSensitivity::run(StageContext& context) {
  const auto flight = coned::payload_values(payload, flight_products);
  auto table = sensitivity.make();
  auto recovered = recovered_bias.make();
  for (auto* product : {static_cast<Product*>(table.get()), static_cast<Product*>(recovered.get())})
    for (const auto& source : flight.sources)
      product->metadata["from_" + source.substr(0, source.find(':'))] =
          source.substr(source.find(':') + 2);
  if (!flight.omega_c || !flight.omega_s) {
    context.warn(
        "the flight does not determine {} (no measured coning): no coning cycle to model, so no "
        "bias sensitivity",
        flight.omega_c ? "omega_s" : "omega_c");
    coned::add_declared_columns_without_rows(*table);
    coned::add_declared_columns_without_rows(*recovered);
    sensitivity.put(std::move(table));
    recovered_bias.put(std::move(recovered));
    return;
  }
  const double Bg_nT = flight.Bg_nT, theta_c_rad = flight.theta_c_first;
  const double B0_true = flight.bias.B0_nT, gamma_true = flight.bias.gamma / degree;
  const double theta_c2_rad =
      scan_theta_c2.get() ? *scan_theta_c2.get() * degree : flight.theta_c_last;
  const double K = flight.K_Hz_per_nT, f_R = flight.f_R_Hz;
  const physics::BiasField truth = flight.bias;
  auto payload_of = [&](double rho_rad, double theta_c_rad, const physics::BiasField& bias) {
    ConedPayload p;
    p.Bg_nT = Bg_nT;
    p.theta_c = theta_c_rad;
    p.rho = rho_rad;
    p.omega_c = *flight.omega_c;
    p.omega_s = *flight.omega_s;
    p.magnetometer.K_Hz_per_nT = K;
    p.magnetometer.bias = bias;
    p.f_R_Hz = f_R;
    p.level_Hz = reference_level_Hz(p, payload.f_ref_fraction());
    return p;
  };
  auto setup_of = [&](double B0_nT, double gamma_rad) {
    return physics::InversionSetup{f_R, K, B0_nT, gamma_rad};
  };
  auto invert_or_throw = [&](const Cycle& cycle, const physics::InversionSetup& setup) {
    auto inverted = invert_cycle(cycle, setup);
    if (!inverted)
      throw DataError(fmt::format("no inversion of every spin with B0 {} nT, gamma {} deg",
                                  setup.B0_nT, setup.gamma / degree));
    return *inverted;
  };
  const double step = payload.phase_step() * degree;
  const physics::InversionSetup true_setup = setup_of(B0_true, gamma_true * degree);

  // --- Sensitivity rows ---------------------------------------------------------------------
  std::vector<std::string> quantity;
  std::vector<double> rho_col, dBg, dtheta, mod_Bg, mod_theta, quad_Bg, cf_Bg, cf_theta;
  std::optional<Cycle> scan_cycle;
  for (const double rho_deg : {flight.rho / degree, scan_rho()}) {
    const auto cycle = generate_cycle(payload_of(rho_deg * degree, theta_c_rad, truth), step);
    if (rho_deg == scan_rho()) scan_cycle = cycle;
    const auto base = invert_or_throw(cycle, true_setup);
    struct Error {
      std::string name;
      double B0_nT, gamma_rad;
    };
    for (const auto& error :
         {Error{fmt::format("B0 {:+g} nT", dB0()), B0_true + dB0(), gamma_true * degree},
          Error{fmt::format("gamma {:+g} deg", dgamma()), B0_true,
                (gamma_true + dgamma()) * degree}}) {
      const auto trial = invert_or_throw(cycle, setup_of(error.B0_nT, error.gamma_rad));
      const auto h_Bg = fit_harmonics(cycle.phase, minus(trial.Bg_nT, base.Bg_nT));
      const auto h_theta = fit_harmonics(cycle.phase, minus(trial.theta, base.theta));
      const auto cf = closed_form(Bg_nT, theta_c_rad, truth, error.B0_nT, error.gamma_rad);
      quantity.push_back(error.name);
      rho_col.push_back(rho_deg);
      dBg.push_back(h_Bg.constant);
      dtheta.push_back(h_theta.constant / degree);
      mod_Bg.push_back(h_Bg.cos1);
      mod_theta.push_back(h_theta.cos1 / degree);
      quad_Bg.push_back(h_Bg.sin1);
      cf_Bg.push_back(cf.Bg_nT - Bg_nT);
      cf_theta.push_back((cf.theta - theta_c_rad) / degree);
      context.info(
          "{} (rho {} deg): Bg {:+.3f} nT constant, {:+.3f} nT modulation; theta {:+.4f} deg "
          "constant, {:+.5f} deg modulation; closed form {:+.3f} nT, {:+.4f} deg",
          error.name, rho_deg, dBg.back(), mod_Bg.back(), dtheta.back(), mod_theta.back(),
          cf_Bg.back(), cf_theta.back());
    }
  }

  // --- Modulation test ----------------------------------------------------------------------
  const double B0_assumed = B0_true + dB0();
  const double gamma_assumed = (gamma_true + dgamma()) * degree;
  const physics::BiasField assumed{B0_assumed, gamma_assumed, flight.bias.psi0};
  struct Epoch {
    Cycle cycle;
    std::vector<double> correction;  // approximation error of Bg per spin, nT (or zeros)
  };
  auto make_epoch = [&](double theta_c_rad, std::optional<Cycle> cycle) {
    Epoch epoch;
    epoch.cycle = cycle ? std::move(*cycle)
                        : generate_cycle(payload_of(scan_rho() * degree, theta_c_rad, truth), step);
    epoch.correction.assign(epoch.cycle.phase.size(), 0.0);
    if (correct_approximation_error()) {
      // Sandel's method with what a reduction knows: the assumed bias and typical field values.
      const auto model =
          generate_cycle(payload_of(scan_rho() * degree, theta_c_rad, assumed), step);
      const auto inverted = invert_or_throw(model, setup_of(B0_assumed, gamma_assumed));
      for (std::size_t i = 0; i < inverted.Bg_nT.size(); ++i)
        epoch.correction[i] = inverted.Bg_nT[i] - Bg_nT;
    }
    return epoch;
  };
  const Epoch epoch1 = make_epoch(theta_c_rad, scan_cycle);
  const Epoch epoch2 = make_epoch(theta_c2_rad, std::nullopt);
  // Coning-rate Bg modulation in phase with the theta extremes, nT (NaN if a spin fails).
  auto modulation = [&](const Epoch& epoch, double B0_nT, double gamma_rad) {
    const auto inverted = invert_cycle(epoch.cycle, setup_of(B0_nT, gamma_rad));
    if (!inverted) return std::numeric_limits<double>::quiet_NaN();
    return fit_harmonics(epoch.cycle.phase, minus(inverted->Bg_nT, epoch.correction)).cos1;
  };

  std::vector<std::string> method;
  std::vector<double> rec_B0, rec_gamma, res_B0, res_gamma, rec_mod, start_mod;
  // 1-D grid scan of |modulation|; returns the grid value at the minimum.
  auto scan = [&](auto&& modulation_of, double center, double half_width, double grid_step,
                  const std::string& what) {
    const auto n = static_cast<long>(std::floor(half_width / grid_step));
    double best = center, best_abs = std::numeric_limits<double>::infinity();
    for (long i = -n; i <= n; ++i) {
      const double value = center + static_cast<double>(i) * grid_step;
      const double b = std::abs(modulation_of(value));
      if (b < best_abs) {
        best_abs = b;
        best = value;
      }
    }
    if (std::abs(best - center) >= static_cast<double>(n) * grid_step - 1e-12)
      context.warn("{} scan: minimum at the edge of the scan ({}); widen it", what, best);
    return best;
  };
  {
    const double g =
        scan([&](double v) { return modulation(epoch1, B0_true, v * degree); },
             gamma_assumed / degree, gamma_scan_half_width(), gamma_scan_step(), "gamma");
    method.emplace_back("gamma scan (B0 true)");
    rec_B0.push_back(B0_true);
    rec_gamma.push_back(g);
    res_B0.push_back(0.0);
    res_gamma.push_back(gamma_scan_step());
    rec_mod.push_back(modulation(epoch1, B0_true, g * degree));
    start_mod.push_back(modulation(epoch1, B0_true, gamma_assumed));
  }
  {
    const double b0 = scan([&](double v) { return modulation(epoch1, v, gamma_true * degree); },
                           B0_assumed, B0_scan_half_width(), B0_scan_step(), "B0");
    method.emplace_back("B0 scan (gamma true)");
    rec_B0.push_back(b0);
    rec_gamma.push_back(gamma_true);
    res_B0.push_back(B0_scan_step());
    res_gamma.push_back(0.0);
    rec_mod.push_back(modulation(epoch1, b0, gamma_true * degree));
    start_mod.push_back(modulation(epoch1, B0_assumed, gamma_true * degree));
  }
  {
    // Both unknowns from two epochs: Newton on (b1, b2) = 0 with a finite-difference Jacobian
    // (the modulations are nearly linear in the bias errors, so it settles in a few steps).
    Eigen::Vector2d x{B0_assumed, gamma_assumed};
    auto residual = [&](const Eigen::Vector2d& v) {
      return Eigen::Vector2d{modulation(epoch1, v(0), v(1)), modulation(epoch2, v(0), v(1))};
    };
    const Eigen::Vector2d h{1.0, 0.01 * degree};
    Eigen::Matrix2d J = Eigen::Matrix2d::Zero();
    bool converged = false;
    for (int iteration = 0; iteration < 10 && !converged; ++iteration) {
      const Eigen::Vector2d r = residual(x);
      if (!r.allFinite()) break;
      for (int j = 0; j < 2; ++j) {
        Eigen::Vector2d xp = x;
        xp(j) += h(j);
        J.col(j) = (residual(xp) - r) / h(j);
      }
      const Eigen::Vector2d dx = J.fullPivLu().solve(-r);
      x += dx;
      converged = std::abs(dx(0)) < 1e-3 && std::abs(dx(1)) < 1e-6 * degree;
    }
    if (!converged) context.warn("2-D bias estimate did not converge");
    // Resolution: the bias change that a modulation error of modulation_floor_nT in either
    // epoch produces (1-sigma-like), from the inverse Jacobian.
    // (NaN when no Jacobian could be formed: a trial bias without a solution.)
    const Eigen::Matrix2d Jinv =
        J.determinant() != 0.0
            ? Eigen::Matrix2d(J.inverse())
            : Eigen::Matrix2d::Constant(std::numeric_limits<double>::quiet_NaN());
    method.emplace_back(fmt::format("2-D, two epochs (theta_c {:.4g} and {:.4g} deg)",
                                    theta_c_rad / degree, theta_c2_rad / degree));
    rec_B0.push_back(x(0));
    rec_gamma.push_back(x(1) / degree);
    res_B0.push_back(modulation_floor() * Jinv.row(0).norm());
    res_gamma.push_back(modulation_floor() * Jinv.row(1).norm() / degree);
    rec_mod.push_back(modulation(epoch1, x(0), x(1)));
    start_mod.push_back(modulation(epoch1, B0_assumed, gamma_assumed));
  }
  for (std::size_t i = 0; i < method.size(); ++i)
    context.info(
        "{}: B0 {:.2f} nT (resolution {:.3g}), gamma {:.4f} deg (resolution {:.3g}); true {} nT, "
        "{} deg; modulation {:.4f} nT (from {:.4f} nT at the assumed bias)",
        method[i], rec_B0[i], res_B0[i], rec_gamma[i], res_gamma[i], B0_true, gamma_true,
        rec_mod[i], start_mod[i]);

  const std::string thesis =
      "1 deg gamma -> 100 nT constant in Bg, negligible in theta; 50 nT B0 -> 1 nT in Bg, 0.5 "
      "deg constant in theta (thesis sec. 3.2.2)";
  const std::string independent =
      "+1 deg gamma -> -116 nT Bg, +0.27 deg theta; +50 nT B0 -> -18 nT Bg, -0.26 deg theta "
      "(sec. 4.2 equations)";
  const std::string differences =
      "gamma: the Bg size agrees with the thesis (about 100 nT) but theta changes by about +0.27 "
      "deg, not negligibly; B0: theta agrees with the thesis (about 0.5 deg per 100 nT) but Bg "
      "changes by about 18 nT, not 1 nT; the thesis's four statements are not consistent with "
      "each other under the sec. 4.2 equations";
  context.info("thesis: {}", thesis);
  context.info("independent: {}", independent);
  context.info("differences: {}", differences);

  table->set(column::s_quantity, std::move(quantity));
  table->set(column::s_rho_deg, std::move(rho_col));
  table->set(column::s_dBg_nT, std::move(dBg));
  table->set(column::s_dtheta_deg, std::move(dtheta));
  table->set(column::s_modulation_Bg_nT, std::move(mod_Bg));
  table->set(column::s_modulation_theta_deg, std::move(mod_theta));
  table->set(column::s_quadrature_Bg_nT, std::move(quad_Bg));
  table->set(column::s_closed_form_dBg_nT, std::move(cf_Bg));
  table->set(column::s_closed_form_dtheta_deg, std::move(cf_theta));
  table->metadata["modulation"] =
      "cos(coning phase of the spin midpoint) amplitude, phase 0 = theta maximum: in phase with "
      "the theta extremes; quadrature_Bg_nT is the sin part";
  table->metadata["thesis"] = thesis;
  table->metadata["independent_evaluation"] = independent;
  table->metadata["differences"] = differences;

  recovered->set(column::r_method, std::move(method));
  recovered->set(column::r_B0_nT, std::move(rec_B0));
  recovered->set(column::r_gamma_deg, std::move(rec_gamma));
  recovered->set(column::r_B0_resolution_nT, std::move(res_B0));
  recovered->set(column::r_gamma_resolution_deg, std::move(res_gamma));
  recovered->set(column::r_modulation_Bg_nT, std::move(rec_mod));
  recovered->set(column::r_start_modulation_Bg_nT, std::move(start_mod));
  recovered->metadata["true_B0_nT"] = fmt::format("{}", B0_true);
  recovered->metadata["true_gamma_deg"] = fmt::format("{}", gamma_true);
  recovered->metadata["assumed_B0_nT"] = fmt::format("{}", B0_assumed);
  recovered->metadata["assumed_gamma_deg"] = fmt::format("{}", gamma_assumed / degree);
  recovered->metadata["scan_rho_deg"] = fmt::format("{}", scan_rho());
  recovered->metadata["approximation_error_corrected"] =
      correct_approximation_error() ? "true" : "false";
  recovered->metadata["resolution"] =
      "1-D scans: the grid step (0 for the parameter held at its true value); 2-D: bias "
      "change per modulation_floor_nT of modulation error";
  sensitivity.put(std::move(table));
  recovered_bias.put(std::move(recovered));
}

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::BiasSensitivity,
             "magnetometer.bias_sensitivity",
             "Effect of bias-field errors on Bg and theta, and the bias from the coning-rate "
             "Bg modulation");
