#include "coning_model.hpp"

#include <algorithm>

namespace larmor::magnetometer::coning {

Series read_series(const PerSpinField& per_spin,
                   std::uint32_t skip_flag_mask,
                   std::size_t min_spins,
                   const std::string& what) {
  const auto spin = per_spin[PerSpinField::spin];
  const auto t = per_spin[PerSpinField::t_mid_s];
  const auto theta = per_spin[PerSpinField::theta_deg];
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

LinearFit weighted_least_squares(const Eigen::MatrixXd& A,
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

Line fit_line(std::span<const double> t, std::span<const double> y) {
  const auto fit = physics::fit_polynomial(t, y, 1);
  return {fit.coefficients[0], fit.coefficients[1], fit.sigmas[0], fit.sigmas[1], fit.rms};
}

double first_maximum_at_or_after(double t0, double omega, double t_first) {
  const double period = two_pi / omega;
  return t0 + std::ceil((t_first - t0) / period - 1e-12) * period;
}

Parameters upper_limit_parameters(const Series& s, int trend_degree) {
  Parameters p;
  p.measured = false;
  const auto trend = physics::fit_polynomial(s.t, s.theta, trend_degree);
  p.rho0 = std::sqrt(2.0) * trend.rms;
  const auto line = fit_line(s.t, s.theta);
  p.theta_c0 = line.value0;
  p.theta_c_rate = line.rate;
  p.sigma_theta_c0 = line.sigma_value0;
  p.sigma_theta_c_rate = line.sigma_rate;
  p.omega_theta = p.rho_rate = p.t0 = nan;
  p.sigma_omega_theta = p.sigma_rho0 = p.sigma_rho_rate = p.sigma_t0 = nan;
  return p;
}

namespace {
// The real columns of ConingParameters and the member each holds, in degrees (scale degree) or
// seconds (scale 1): one list for writing and reading.
struct ParameterColumn {
  const RealColumn* key;
  double Parameters::*member;
  double scale;
};
using K = ConingParameters;
const ParameterColumn parameter_columns[] = {
    {&K::omega_theta, &Parameters::omega_theta, degree},
    {&K::rho, &Parameters::rho0, degree},
    {&K::rho_rate, &Parameters::rho_rate, degree},
    {&K::t0, &Parameters::t0, 1.0},
    {&K::theta_c, &Parameters::theta_c0, degree},
    {&K::theta_c_rate, &Parameters::theta_c_rate, degree},
    {&K::sigma_omega_theta, &Parameters::sigma_omega_theta, degree},
    {&K::sigma_rho, &Parameters::sigma_rho0, degree},
    {&K::sigma_rho_rate, &Parameters::sigma_rho_rate, degree},
    {&K::sigma_t0, &Parameters::sigma_t0, 1.0},
    {&K::sigma_theta_c, &Parameters::sigma_theta_c0, degree},
    {&K::sigma_theta_c_rate, &Parameters::sigma_theta_c_rate, degree},
};
}  // namespace

std::shared_ptr<ConingParameters> parameters_table(const Output<ConingParameters>& output,
                                                   const Parameters& p,
                                                   double residual_rms,
                                                   std::size_t n_spins,
                                                   const std::string& method) {
  auto table = output.make();
  table->set(K::status, std::vector<std::string>{std::string(
                            p.measured ? coning_status::measured : coning_status::upper_limit)});
  for (const auto& column : parameter_columns)
    table->set(*column.key, std::vector<double>{p.*column.member / column.scale});
  table->set(K::residual_rms, std::vector<double>{residual_rms / degree});
  table->set(K::n_spins, std::vector<std::int64_t>{std::int64_t(n_spins)});
  table->metadata["method"] = method;
  table->metadata["model"] =
      "cos theta = cos theta_c cos rho - sin theta_c sin rho cos(omega_theta (t - t0)); "
      "rho, theta_c linear in t (values at t = 0 s)";
  if (!p.measured)
    table->metadata["upper_limit_rule"] = "rho_deg = sqrt(2) * RMS(theta - polynomial trend)";
  return table;
}

std::shared_ptr<Quantities> quantities_table(const Parameters& p, const std::string& source) {
  QuantitiesBuilder q(source);
  if (p.measured) {
    q.measured("omega_theta", p.omega_theta / degree, p.sigma_omega_theta / degree, "deg/s");
    q.measured("rho_0", p.rho0 / degree, p.sigma_rho0 / degree, "deg");
    q.measured("rho_rate", p.rho_rate / degree, p.sigma_rho_rate / degree, "deg/s");
    q.measured("t_0", p.t0, p.sigma_t0, "s");
  } else {
    q.upper_limit("rho_0", p.rho0 / degree, "deg");
    q.undetermined("omega_theta", "deg/s");
    q.undetermined("omega_c", "deg/s");
    q.undetermined("rho_rate", "deg/s");
    q.undetermined("t_0", "s");
  }
  q.measured("theta_c_0", p.theta_c0 / degree, p.sigma_theta_c0 / degree, "deg");
  q.measured("theta_c_rate", p.theta_c_rate / degree, p.sigma_theta_c_rate / degree, "deg/s");
  return q.build();
}

Parameters read_parameters(const ConingParameters& table) {
  Parameters p;
  p.measured = table.coning_measured();
  for (const auto& column : parameter_columns)
    p.*column.member = table.value(*column.key) * column.scale;
  if (p.measured && (!(p.omega_theta > 0) || !std::isfinite(p.omega_theta)))
    throw DataError(fmt::format("input 'parameters': {} = {} must be positive", K::omega_theta.name,
                                p.omega_theta / degree));
  if (!std::isfinite(p.theta_c0) || !std::isfinite(p.theta_c_rate))
    throw DataError(fmt::format("input 'parameters': {} and {} must be numbers", K::theta_c.name,
                                K::theta_c_rate.name));
  return p;
}

const Schema& residuals_schema() {
  static const Schema schema{
      .name = "ConingResiduals",
      .doc = "per-spin theta against the fitted coning model",
      .columns = {PerSpinField::spin, PerSpinField::t_mid_s, PerSpinField::theta_deg,
                  residual_columns::theta_model, residual_columns::residual},
      .flags = {},
      .pass_through = false};
  return schema;
}

std::shared_ptr<Table> residuals_table(const Output<Table>& output,
                                       const Series& s,
                                       const std::vector<double>& model_theta,
                                       double& rms) {
  std::vector<double> theta, model, residual;
  double sum = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double m = model_theta[i];
    theta.push_back(s.theta[i] / degree);
    model.push_back(m / degree);
    residual.push_back((s.theta[i] - m) / degree);
    sum += (s.theta[i] - m) * (s.theta[i] - m);
  }
  rms = std::sqrt(sum / static_cast<double>(s.size()));
  auto table = output.make();
  table->set(PerSpinField::spin, s.spin);
  table->set(PerSpinField::t_mid_s, s.t);
  table->set(PerSpinField::theta_deg, std::move(theta));
  table->set(residual_columns::theta_model, std::move(model));
  table->set(residual_columns::residual, std::move(residual));
  return table;
}

std::shared_ptr<Table> residuals_table(const Output<Table>& output,
                                       const Series& s,
                                       const Parameters& p,
                                       double& rms) {
  std::vector<double> model(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) model[i] = p.theta(s.t[i]);
  return residuals_table(output, s, model, rms);
}

ConingPorts::ConingPorts(Stage* owner, std::string source_, std::string method_)
    : per_spin{owner, "per_spin", "per-spin theta_deg at t_mid_s (magnetometer.per_spin_elliptic)",
               series_columns()},
      parameters{owner, "parameters", "one row: the coning parameters (ConingParameters)"},
      residuals{owner, "residuals",
                "per spin: spin, t_mid_s, theta_deg, theta_model_deg, residual_deg",
                residuals_schema()},
      quantities{owner, "quantities", "omega_theta, rho_0, rho_rate, t_0, theta_c_0, theta_c_rate"},
      source(std::move(source_)),
      method(std::move(method_)) {}

void ConingPorts::put(const Parameters& p,
                      std::shared_ptr<Table> residual_table,
                      double rms,
                      std::size_t n_spins,
                      const std::map<std::string, std::string>& metadata) {
  auto table = parameters_table(parameters, p, rms, n_spins, method);
  for (const auto& [key, value] : metadata) table->metadata[key] = value;
  parameters.put(std::move(table));
  residuals.put(std::move(residual_table));
  quantities.put(quantities_table(p, source));
}

Parameters ConingPorts::put_upper_limit(StageContext& context,
                                        const Series& s,
                                        int trend_degree,
                                        const std::string& why) {
  const auto p = upper_limit_parameters(s, trend_degree);
  context.warn("no measurable coning: {}; reporting rho <= {:.4f} deg, no coning rate", why,
               p.rho0 / degree);
  double rms = 0;
  auto residual_table = residuals_table(residuals, s, p, rms);
  put(p, std::move(residual_table), rms, s.size(), {{"no_coning_reason", why}});
  return p;
}

}  // namespace larmor::magnetometer::coning
