// magnetometer.theta_c: the angle theta_c between the field's tail and the coning center, per
// spin, by inverting the coning model with fitted rho(t), omega_c and t_0 (physics.md sec. 4.3),
// then a straight-line fit theta_c(t) and the sensitivity check of the thesis: wrong rho,
// omega_c or t_0 leave a modulation at the coning rate in theta_c, measured here as the
// amplitude of a sinusoid at omega_c fitted (with the line) to theta_c.
//
// Inversion. With A = cos rho and B = sin rho cos(omega_c (t - t_0)), the model
// cos theta = A cos theta_c - B sin theta_c = R cos(theta_c + delta), R = hypot(A, B),
// delta = atan2(B, A), so theta_c = -delta +- acos(cos theta / R). Of the two roots the one
// nearer the fitted theta_c trend is taken (the other is near -theta_c, far from it).

#include <cmath>

#include "coning_model.hpp"

namespace larmor::magnetometer {

using coning::degree;

// Flag bits of the theta_c table.
namespace theta_c_flag {
// |cos theta / R| > 1: no real root (theta closer to the coning center's axis than rho
// allows); clamped to the nearest root and left out of the fit.
inline constexpr std::uint32_t no_root = 1u << 0;
}  // namespace theta_c_flag

class ThetaC final : public Stage {
 public:
  Input<PerSpinField> per_spin{this, "per_spin",
                               "per-spin theta_deg at t_mid_s (magnetometer.per_spin_elliptic)"};
  Input<Table> parameters{this, "parameters",
                          "coning parameters (magnetometer.coning_fit or coning_extrema): "
                          "omega_c_deg_per_s, rho_deg, rho_rate_deg_per_s, t0_s, theta_c_deg, "
                          "theta_c_rate_deg_per_s"};
  Output<ThetaCSeries> theta_c{
      this, "theta_c",  // BRIDGE (a2)
      "per spin: spin, t_mid_s, theta_c_deg, residual_deg (from the line), "
      "flag (1: no real root, clamped)"};
  Output<ThetaCFit> fit{this, "fit",  // BRIDGE (a2)
                        "one row: theta_c0_deg (t = 0), theta_c_rate_deg_per_s, their sigma_, "
                        "rms_deg, modulation_deg at omega_c with sigma_modulation_deg and "
                        "modulation_phase_deg, n_spins"};

  Param<std::int64_t> skip_flags{
      this,
      {.name = "skip_flag_mask",
       .doc = "per-spin rows with any of these flag bits are left out (1 no solution, 2 drift "
              "uncorrected, 4 branch ambiguous)",
       .default_value = 1,
       .min = 0,
       .max = 7}};

  void run(StageContext& context) override;
};

void ThetaC::run(StageContext& context) {
  const auto s = coning::read_series(per_spin.get(), std::uint32_t(skip_flags()), 5,
                                     "magnetometer.theta_c (a line plus a sinusoid)");
  const auto p = coning::read_parameters(parameters.get());

  std::vector<double> values(s.size());
  std::vector<std::uint32_t> flags(s.size(), 0);
  std::size_t clamped = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double t = s.t[i], rho = p.rho(t);
    const double A = std::cos(rho), B = std::sin(rho) * std::cos(p.omega_c * (t - p.t0));
    const double R = std::hypot(A, B), delta = std::atan2(B, A);
    double ratio = std::cos(s.theta[i]) / R;
    if (std::abs(ratio) > 1) {
      ratio = std::copysign(1.0, ratio);
      flags[i] |= theta_c_flag::no_root;
      ++clamped;
    }
    const double alpha = std::acos(ratio);
    const double trend = p.theta_c(t);
    // Both roots, each brought to within pi of the trend.
    const double plus = trend + std::remainder(-delta + alpha - trend, coning::two_pi);
    const double minus = trend + std::remainder(-delta - alpha - trend, coning::two_pi);
    values[i] = std::abs(plus - trend) <= std::abs(minus - trend) ? plus : minus;
  }
  if (clamped > 0)
    context.warn("{} spins with no real theta_c root (clamped, flag bit {}, not fitted)", clamped,
                 theta_c_flag::no_root);

  // Straight line, and line plus a sinusoid at the coning rate, both with the mean time as
  // reference for conditioning.
  std::vector<std::size_t> used;
  double t_ref = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (flags[i] == 0) {
      used.push_back(i);
      t_ref += s.t[i];
    }
  if (used.size() < 5)
    throw DataError(fmt::format("theta_c has {} spins with a real root; the fit needs at least 5",
                                used.size()));
  t_ref /= double(used.size());
  const auto n = Eigen::Index(used.size());
  Eigen::MatrixXd A(n, 4);
  Eigen::VectorXd y(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto i = used[std::size_t(k)];
    const double psi = p.omega_c * (s.t[i] - p.t0);
    A(k, 0) = 1;
    A(k, 1) = s.t[i] - t_ref;
    A(k, 2) = std::cos(psi);
    A(k, 3) = std::sin(psi);
    y(k) = values[i];
  }
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(n);
  const auto line = coning::weighted_least_squares(A.leftCols(2), y, ones);
  const auto modulated = coning::weighted_least_squares(A, y, ones);
  const Eigen::Vector2d J0(1, -t_ref);  // theta_c(0) = c0 - c1 t_ref
  const double theta_c0 = line.x(0) - line.x(1) * t_ref;
  const double sigma_theta_c0 = std::sqrt(J0.dot(line.covariance.topLeftCorner<2, 2>() * J0));
  const double amplitude = std::hypot(modulated.x(2), modulated.x(3));
  // Uncertainty of the amplitude along the fitted direction; with no modulation the amplitude
  // is Rayleigh-distributed with this scale.
  Eigen::Vector2d direction(modulated.x(2), modulated.x(3));
  if (amplitude > 0) direction /= amplitude;
  const Eigen::Matrix2d c2 = modulated.covariance.bottomRightCorner<2, 2>();
  const double sigma_amplitude =
      amplitude > 0 ? std::sqrt(direction.dot(c2 * direction)) : std::sqrt(c2.trace() / 2);
  // Phase of the modulation: theta_c - line ~ m cos(psi - phase).
  const double phase = std::atan2(modulated.x(3), modulated.x(2));

  context.info(
      "theta_c = {:.4f} +- {:.4f} + ({:.6f} +- {:.6f}) t deg over {} spins, RMS {:.4f} deg; "
      "modulation at omega_c {:.4f} +- {:.4f} deg",
      theta_c0 / degree, sigma_theta_c0 / degree, line.x(1) / degree,
      std::sqrt(line.covariance(1, 1)) / degree, used.size(), line.residual_rms / degree,
      amplitude / degree, sigma_amplitude / degree);

  auto per_spin_table = theta_c.make();
  std::vector<double> t(s.t), theta_c_deg(s.size()), residual(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    theta_c_deg[i] = values[i] / degree;
    residual[i] = (values[i] - (theta_c0 + line.x(1) * s.t[i])) / degree;
  }
  per_spin_table->add_column("spin", "", std::vector<std::int64_t>(s.spin));
  per_spin_table->add_column("t_mid_s", "s", std::move(t));
  per_spin_table->add_column("theta_c_deg", "deg", std::move(theta_c_deg));
  per_spin_table->add_column("residual_deg", "deg", std::move(residual));
  per_spin_table->set_flags(std::move(flags));
  per_spin_table->always_write_flags = true;
  per_spin_table->metadata["parameters_method"] =
      parameters->metadata.contains("method") ? parameters->metadata.at("method") : "unknown";
  theta_c.put(std::move(per_spin_table));

  auto fit_table = fit.make();
  auto add = [&](const std::string& name, const std::string& unit, double value) {
    fit_table->add_column(name, unit, std::vector<double>{value});
  };
  add("theta_c0_deg", "deg", theta_c0 / degree);
  add("theta_c_rate_deg_per_s", "deg/s", line.x(1) / degree);
  add("sigma_theta_c0_deg", "deg", sigma_theta_c0 / degree);
  add("sigma_theta_c_rate_deg_per_s", "deg/s", std::sqrt(line.covariance(1, 1)) / degree);
  add("rms_deg", "deg", line.residual_rms / degree);
  add("modulation_deg", "deg", amplitude / degree);
  add("sigma_modulation_deg", "deg", sigma_amplitude / degree);
  add("modulation_phase_deg", "deg", phase / degree);
  fit_table->add_column("n_spins", "", std::vector<std::int64_t>{std::int64_t(used.size())});
  fit_table->metadata["method"] =
      "theta_c per spin by inverting the coning model; line fit; modulation = amplitude of a "
      "sinusoid at omega_c fitted together with the line";
  fit.put(std::move(fit_table));
}

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::ThetaC,
             "magnetometer.theta_c",
             "theta_c per spin from theta and the coning parameters; its trend and the "
             "coning-rate modulation left in it");
