// magnetometer.theta_c: the angle theta_c between the field's tail and the coning center, per
// spin, by inverting the coning model with fitted rho(t), omega_theta and t_0 (physics.md sec.
// 4.3), then a straight-line fit theta_c(t) and the sensitivity check of the thesis: wrong rho,
// omega_theta or t_0 leave a modulation at the coning rate in theta_c, measured here as the
// amplitude of a sinusoid at omega_theta fitted (with the line) to theta_c.
//
// Without a measured coning (coning_status upper_limit) rho is taken as 0, so theta_c = theta,
// and the modulation is not defined (NaN).
//
// Inversion. With A = cos rho and B = sin rho cos(omega_theta (t - t_0)), the model
// cos theta = A cos theta_c - B sin theta_c = R cos(theta_c + delta), R = hypot(A, B),
// delta = atan2(B, A), so theta_c = -delta +- acos(cos theta / R). Of the two roots the one
// nearer the fitted theta_c trend is taken (the other is near -theta_c, far from it).

#include <cmath>

#include "coning_model.hpp"

namespace larmor::magnetometer {

using coning::degree;

class ThetaC final : public Stage {
 public:
  Input<PerSpinField> per_spin{this, "per_spin",
                               "per-spin theta_deg at t_mid_s (magnetometer.per_spin_elliptic)",
                               coning::series_columns()};
  Input<ConingParameters> parameters{
      this, "parameters", "coning parameters (magnetometer.coning_fit or coning_extrema)"};
  // |cos theta / R| > 1 (theta closer to the coning center's axis than rho allows): the row is
  // clamped to the nearest root, flagged theta_c_flag::no_root and left out of the fit.
  Output<ThetaCSeries> theta_c{this, "theta_c",
                               "per spin: spin, t_mid_s, theta_c_deg, residual_deg (from the "
                               "line), flag (no_root: clamped)"};
  Output<ThetaCFit> fit{this, "fit",
                        "one row: theta_c0_deg (t = 0), theta_c_rate_deg_per_s, their sigma_, "
                        "rms_deg, modulation_deg at omega_theta with sigma_modulation_deg and "
                        "modulation_phase_deg, n_spins"};
  Output<Quantities> quantities{this, "quantities", "theta_c_0, theta_c_rate"};

  coning::SeriesParams series{this};

  void run(StageContext& context) override;
};

void ThetaC::run(StageContext& context) {
  const auto s = coning::read_series(per_spin.get(), std::uint32_t(series.skip_flags()), 5,
                                     "magnetometer.theta_c (a line plus a sinusoid)");
  const auto p = coning::read_parameters(parameters.get());

  std::vector<double> values(s.size());
  std::vector<std::uint32_t> flags(s.size(), 0);
  std::size_t clamped = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double t = s.t[i], rho = p.rho(t);
    const double A = std::cos(rho), B = std::sin(rho) * std::cos(p.psi(t));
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

  // The line through the spins with a real root, and (with a measured coning) the line plus a
  // sinusoid at the coning rate.
  std::vector<double> t_used, theta_c_used;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (flags[i] == 0) {
      t_used.push_back(s.t[i]);
      theta_c_used.push_back(values[i]);
    }
  if (t_used.size() < 5)
    throw DataError(fmt::format("theta_c has {} spins with a real root; the fit needs at least 5",
                                t_used.size()));
  const auto line = coning::fit_line(t_used, theta_c_used);
  double amplitude = coning::nan, sigma_amplitude = coning::nan, phase = coning::nan;
  if (p.measured) {
    const double t_ref = 0.5 * (t_used.front() + t_used.back());  // conditioning
    const auto n = Eigen::Index(t_used.size());
    Eigen::MatrixXd A(n, 4);
    Eigen::VectorXd y(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      const auto i = std::size_t(k);
      const double psi = p.psi(t_used[i]);
      A.row(k) << 1, t_used[i] - t_ref, std::cos(psi), std::sin(psi);
      y(k) = theta_c_used[i];
    }
    const auto modulated = coning::weighted_least_squares(A, y, Eigen::VectorXd::Ones(n));
    amplitude = std::hypot(modulated.x(2), modulated.x(3));
    // Uncertainty of the amplitude along the fitted direction; with no modulation the
    // amplitude is Rayleigh-distributed with this scale.
    Eigen::Vector2d direction(modulated.x(2), modulated.x(3));
    if (amplitude > 0) direction /= amplitude;
    const Eigen::Matrix2d c2 = modulated.covariance.bottomRightCorner<2, 2>();
    sigma_amplitude =
        amplitude > 0 ? std::sqrt(direction.dot(c2 * direction)) : std::sqrt(c2.trace() / 2);
    // Phase of the modulation: theta_c - line ~ m cos(psi - phase).
    phase = std::atan2(modulated.x(3), modulated.x(2));
  }

  context.info(
      "theta_c = {:.4f} +- {:.4f} + ({:.6f} +- {:.6f}) t deg over {} spins, RMS {:.4f} deg; "
      "modulation at omega_theta {:.4f} +- {:.4f} deg",
      line.value0 / degree, line.sigma_value0 / degree, line.rate / degree,
      line.sigma_rate / degree, t_used.size(), line.rms / degree, amplitude / degree,
      sigma_amplitude / degree);

  auto per_spin_table = theta_c.make();
  std::vector<double> theta_c_deg(s.size()), residual(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    theta_c_deg[i] = values[i] / degree;
    residual[i] = (values[i] - (line.value0 + line.rate * s.t[i])) / degree;
  }
  per_spin_table->set(ThetaCSeries::spin, s.spin);
  per_spin_table->set(ThetaCSeries::t_mid_s, s.t);
  per_spin_table->set(ThetaCSeries::theta_c, std::move(theta_c_deg));
  per_spin_table->set(ThetaCSeries::residual, std::move(residual));
  per_spin_table->set_flags(std::move(flags));
  per_spin_table->always_write_flags = true;
  per_spin_table->metadata["parameters_method"] =
      parameters->metadata.contains("method") ? parameters->metadata.at("method") : "unknown";
  theta_c.put(std::move(per_spin_table));

  using F = ThetaCFit;
  auto fit_table = fit.make();
  auto set = [&](const RealColumn& key, double value) {
    fit_table->set(key, std::vector<double>{value});
  };
  set(F::theta_c0, line.value0 / degree);
  set(F::theta_c_rate, line.rate / degree);
  set(F::sigma_theta_c0, line.sigma_value0 / degree);
  set(F::sigma_theta_c_rate, line.sigma_rate / degree);
  set(F::rms, line.rms / degree);
  set(F::modulation, amplitude / degree);
  set(F::sigma_modulation, sigma_amplitude / degree);
  set(F::modulation_phase, phase / degree);
  fit_table->set(F::n_spins, std::vector<std::int64_t>{std::int64_t(t_used.size())});
  fit_table->metadata["method"] =
      "theta_c per spin by inverting the coning model; line fit; modulation = amplitude of a "
      "sinusoid at omega_theta fitted together with the line";
  fit.put(std::move(fit_table));

  QuantitiesBuilder q("magnetometer.theta_c");
  q.measured("theta_c_0", line.value0 / degree, line.sigma_value0 / degree, "deg");
  q.measured("theta_c_rate", line.rate / degree, line.sigma_rate / degree, "deg/s");
  quantities.put(q.build());
}

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::ThetaC,
             "magnetometer.theta_c",
             "theta_c per spin from theta and the coning parameters; its trend and the "
             "coning-rate modulation left in it");
