// magnetometer.coning_fit: coning parameters by a least-squares fit of the exact model to
// theta(t) with Ceres (physics.md sec. 4.3):
//
//   cos theta = cos theta_c cos rho - sin theta_c sin rho cos(omega_theta (t - t_0)),
//   rho(t) = rho0 + rho_rate t, omega_theta constant, and per window k
//   theta_c(t) = theta_c,k + theta_c_rate,k (t - t_k)   (window length a parameter).
//
// omega_theta is the rate of the theta modulation, omega_c - dphi_c/dt (coning.hpp).
// Start values come from a periodogram: for each trial omega_theta, a quadratic trend plus a
// sinusoid at omega_theta is fitted linearly and the omega_theta that explains the most variance
// wins (refined by a parabola through the peak); its amplitude and phase start rho and t_0. This
// needs no extremum detection, so it works when a window holds only a few coning periods and
// when rho is several degrees (where theta(t) is visibly non-sinusoidal).
//
// Internally the phase is psi(t) = omega_c (t - t_ref) + phi with t_ref the middle of the data,
// and rho is referred to t_ref too, so the fitted parameters are nearly uncorrelated; the
// products refer everything to t = 0 (t_0 to the first maximum at or after the first spin) and
// propagate the covariance through that linear map. Uncertainties: Ceres's covariance of the
// parameters (J^T J)^-1, scaled by the residual variance sum r^2 / (n - p), i.e. assuming
// independent per-spin errors of the size the residuals show.
//
// No measurable coning: the fitted rho below the detection threshold (z sigma for a false-alarm
// probability of 1e-3 among the rates searched). The stage still reports, with coning_status =
// upper_limit and rho_deg <= sqrt(2) RMS(theta - quadratic trend) (coning_model.hpp), theta_c
// the line through theta (and through theta in each window), the rates and t_0 NaN and
// undetermined in `quantities`.

#include <ceres/ceres.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "coning_model.hpp"
#include "stop_callback.hpp"

namespace larmor::magnetometer {

using coning::degree;
using coning::two_pi;

// The columns of the `windows` product.
namespace window_columns {
inline constexpr IntegerColumn window{"window", "", "window number from 0"};
inline constexpr RealColumn t_begin{"t_begin_s", "s", "window start"};
inline constexpr RealColumn t_end{"t_end_s", "s", "window end"};
inline constexpr IntegerColumn n_spins{"n_spins", "", "spins in the window"};
inline constexpr RealColumn t_ref{"t_ref_s", "s", "reference time of the window's line"};
inline constexpr RealColumn theta_c_ref{"theta_c_ref_deg", "deg", "theta_c at t_ref_s"};
inline constexpr RealColumn theta_c_rate{"theta_c_rate_deg_per_s", "deg/s", "rate of theta_c"};
inline constexpr RealColumn sigma_theta_c_ref{"sigma_theta_c_ref_deg", "deg",
                                              "sigma of theta_c_ref"};
inline constexpr RealColumn sigma_theta_c_rate{"sigma_theta_c_rate_deg_per_s", "deg/s",
                                               "sigma of theta_c_rate"};
const Schema schema{.name = "ConingWindows",
                    .doc = "the theta_c line of each window of the coning fit",
                    .columns = {window, t_begin, t_end, n_spins, t_ref, theta_c_ref, theta_c_rate,
                                sigma_theta_c_ref, sigma_theta_c_rate},
                    .flags = {},
                    .pass_through = false};
}  // namespace window_columns

class ConingFit final : public Stage {
 public:
  coning::ConingPorts ports{this, "magnetometer.coning_fit", "Ceres least-squares fit of theta(t)"};
  Output<Table> windows{this, "windows",
                        "per theta_c window: window, t_begin_s, t_end_s, n_spins, t_ref_s, "
                        "theta_c_ref_deg, theta_c_rate_deg_per_s and their sigma_",
                        window_columns::schema};

  Param<double> window_length{
      this,
      {.name = "window_length_s",
       .unit = "s",
       .doc = "length of the windows with their own theta_c trend (the span is split into "
              "round(span / length) equal windows); default: the whole span, one trend",
       .optional = true,
       .min = 1.0,
       .max = 1e6}};
  Param<double> omega_c_min{this,
                            {.name = "omega_c_min_deg_per_s",
                             .unit = "deg/s",
                             .doc = "lowest coning rate the periodogram searches (default: 1.5 "
                                    "periods over the span)",
                             .optional = true,
                             .min = 0.0,
                             .max = 1e4}};
  Param<double> omega_c_max{this,
                            {.name = "omega_c_max_deg_per_s",
                             .unit = "deg/s",
                             .doc = "highest coning rate the periodogram searches (default: "
                                    "the spin sampling's Nyquist rate)",
                             .optional = true,
                             .min = 0.0,
                             .max = 1e5}};
  Param<std::string> loss{this,
                          {.name = "loss",
                           .doc = "robust loss on the theta residuals",
                           .default_value = "none",
                           .choices = {"none", "huber", "cauchy"}}};
  Param<double> loss_scale{this,
                           {.name = "loss_scale_deg",
                            .unit = "deg",
                            .doc = "residual beyond which the robust loss down-weights a spin",
                            .default_value = 0.05,
                            .min = 1e-6,
                            .max = 10.0}};
  Param<std::int64_t> max_iterations{this,
                                     {.name = "max_iterations",
                                      .doc = "Levenberg-Marquardt iterations",
                                      .default_value = 200,
                                      .min = 1,
                                      .max = 100000}};
  coning::SeriesParams series{this};

  void run(StageContext& context) override;

 private:
  // One window's theta_c line (rad, rad/s at t_window) with its sigmas.
  struct WindowLine {
    double t_begin, t_end, t_ref, value, rate, sigma_value, sigma_rate;
    std::size_t n_spins;
  };
  void put_windows(const std::vector<WindowLine>& lines);
};

namespace {

// Minimum spins: 4 + 2 per window parameters need clearly more data than that.
constexpr std::size_t min_spins = 12;
constexpr std::size_t min_spins_per_window = 6;

// One spin's residual in degrees (so the loss scale reads in degrees).
struct ThetaResidual {
  double t, theta, t_ref, t_window;
  template <class T>
  bool operator()(const T* omega, const T* phi, const T* rho, const T* theta_c, T* r) const {
    const T psi = omega[0] * (t - t_ref) + phi[0];
    const T rho_t = rho[0] + rho[1] * (t - t_ref);
    const T theta_c_t = theta_c[0] + theta_c[1] * (t - t_window);
    r[0] = (coning::theta_of(theta_c_t, rho_t, psi) - theta) / degree;
    return true;
  }
};

// Quadratic trend plus a sinusoid at omega, by linear least squares: returns the variance the
// sinusoid explains and its cos/sin coefficients (about t_ref).
struct SinusoidFit {
  double power = 0, a_cos = 0, a_sin = 0;
};
SinusoidFit fit_sinusoid(const coning::Series& s, double omega, double t_ref, double half_span) {
  Eigen::Matrix<double, 5, 5> N = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 5, 1> b = Eigen::Matrix<double, 5, 1>::Zero();
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double x = (s.t[i] - t_ref) / half_span;
    const double psi = omega * (s.t[i] - t_ref);
    Eigen::Matrix<double, 5, 1> a;
    a << 1, x, x * x, std::cos(psi), std::sin(psi);
    N.noalias() += a * a.transpose();
    b.noalias() += a * s.theta[i];
  }
  const auto ldlt = N.ldlt();
  const Eigen::Matrix<double, 5, 1> c = ldlt.solve(b);
  // c.b is the sum of squares the whole model explains; the trend's share hardly depends on
  // omega, so the ranking is the sinusoid's.
  return {c.dot(b), c(3), c(4)};
}

}  // namespace

void ConingFit::run(StageContext& context) {
  const auto s = coning::read_series(ports.per_spin.get(), std::uint32_t(series.skip_flags()),
                                     min_spins, "magnetometer.coning_fit");
  const std::size_t n = s.size();
  const double t_first = s.t.front(), t_last = s.t.back(), span = t_last - t_first;
  const double t_ref = 0.5 * (t_first + t_last);

  // --- Start values: periodogram ------------------------------------------------------------
  std::vector<double> steps;
  for (std::size_t i = 1; i < n; ++i) steps.push_back(s.t[i] - s.t[i - 1]);
  std::nth_element(steps.begin(), steps.begin() + std::ptrdiff_t(steps.size() / 2), steps.end());
  const double dt = steps[steps.size() / 2];
  const double w_lo = omega_c_min.get() ? *omega_c_min.get() * degree : 1.5 * two_pi / span;
  const double w_hi =
      omega_c_max.get() ? *omega_c_max.get() * degree : 0.98 * std::numbers::pi / dt;
  if (!(w_hi > w_lo))
    throw DataError(fmt::format(
        "coning rate search range {:.4g}-{:.4g} deg/s is empty: the {:.1f} s of data hold fewer "
        "than 1.5 periods of any coning rate the spin sampling resolves",
        w_lo / degree, w_hi / degree, span));
  const double dw = two_pi / span / 8;  // 8 trial rates per periodogram resolution element
  const auto n_trials = std::size_t(std::ceil((w_hi - w_lo) / dw)) + 1;
  std::vector<double> power(n_trials);
  std::size_t best = 0;
  for (std::size_t k = 0; k < n_trials; ++k) {
    context.throw_if_stopped();
    power[k] = fit_sinusoid(s, w_lo + double(k) * dw, t_ref, span / 2).power;
    if (power[k] > power[best]) best = k;
  }
  double omega_start = w_lo + double(best) * dw;
  if (best > 0 && best + 1 < n_trials) {
    const double y0 = power[best - 1], y1 = power[best], y2 = power[best + 1];
    const double denominator = y0 - 2 * y1 + y2;
    if (denominator < 0) omega_start += 0.5 * dw * (y0 - y2) / denominator;
  }
  const auto start = fit_sinusoid(s, omega_start, t_ref, span / 2);
  const double amplitude = std::hypot(start.a_cos, start.a_sin);
  // theta ~ theta_c + rho cos(psi): A cos(omega (t - t_ref) - delta) has psi(t_ref) = -delta.
  double phi_start = -std::atan2(start.a_sin, start.a_cos);
  context.debug("periodogram: omega_theta {:.4f} deg/s, amplitude {:.4f} deg ({} trial rates)",
                omega_start / degree, amplitude / degree, n_trials);

  // --- Windows for theta_c --------------------------------------------------------------------
  std::size_t n_windows = 1;
  if (window_length.get())
    n_windows = std::max<std::size_t>(1, std::size_t(std::llround(span / *window_length.get())));
  const double window_span = span / double(n_windows);
  std::vector<std::size_t> window_of(n);
  std::vector<std::size_t> window_count(n_windows, 0);
  for (std::size_t i = 0; i < n; ++i) {
    window_of[i] =
        std::min(n_windows - 1, std::size_t(std::floor((s.t[i] - t_first) / window_span)));
    ++window_count[window_of[i]];
  }
  for (std::size_t k = 0; k < n_windows; ++k)
    if (window_count[k] < min_spins_per_window)
      throw DataError(fmt::format(
          "theta_c window {} ({:.1f}-{:.1f} s) holds {} spins; need at least {} (lengthen "
          "window_length_s or fill the gap)",
          k, t_first + double(k) * window_span, t_first + double(k + 1) * window_span,
          window_count[k], min_spins_per_window));

  // Parameter blocks; theta_c per window starts from a line through theta - rho cos(psi).
  double omega = omega_start, phi = phi_start;
  double rho[2] = {amplitude, 0.0};
  std::vector<std::array<double, 2>> theta_c(n_windows);
  std::vector<double> t_window(n_windows);
  for (std::size_t k = 0; k < n_windows; ++k) {
    std::vector<double> t, y;
    for (std::size_t i = 0; i < n; ++i)
      if (window_of[i] == k) {
        t.push_back(s.t[i]);
        y.push_back(s.theta[i] - amplitude * std::cos(omega * (s.t[i] - t_ref) + phi));
      }
    t_window[k] = 0.5 * (t.front() + t.back());
    const auto line = coning::fit_line(t, y);
    theta_c[k] = {line.value0 + line.rate * t_window[k], line.rate};
  }

  // --- Fit ------------------------------------------------------------------------------------
  ceres::Problem problem;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = window_of[i];
    auto* cost = new ceres::AutoDiffCostFunction<ThetaResidual, 1, 1, 1, 2, 2>(
        new ThetaResidual{s.t[i], s.theta[i], t_ref, t_window[k]});
    ceres::LossFunction* robust = nullptr;
    if (loss() == "huber") robust = new ceres::HuberLoss(loss_scale());
    if (loss() == "cauchy") robust = new ceres::CauchyLoss(loss_scale());
    problem.AddResidualBlock(cost, robust, &omega, &phi, rho, theta_c[k].data());
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = int(max_iterations());
  options.function_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  options.gradient_tolerance = 1e-16;
  options.logging_type = ceres::SILENT;
  options.num_threads = 1;
  plugin::StopCallback stop(context);
  options.callbacks.push_back(&stop);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  context.throw_if_stopped();
  if (!summary.IsSolutionUsable())
    throw DataError(fmt::format("coning fit failed: {}", summary.message));
  if (summary.termination_type == ceres::NO_CONVERGENCE)
    context.warn("coning fit stopped after {} iterations without converging",
                 summary.iterations.size());

  // --- Covariance -----------------------------------------------------------------------------
  std::vector<const double*> blocks{&omega, &phi, rho};
  for (auto& w : theta_c) blocks.push_back(w.data());
  const auto n_params = Eigen::Index(4 + 2 * n_windows);
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Zero(n_params, n_params);
  {
    ceres::Covariance::Options covariance_options;
    covariance_options.algorithm_type = ceres::DENSE_SVD;
    covariance_options.null_space_rank = -1;  // pseudo-inverse of a degenerate fit, not failure
    ceres::Covariance estimator(covariance_options);
    if (!estimator.Compute(blocks, &problem))
      throw DataError("coning fit: the parameter covariance could not be computed");
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(n_params, n_params);
    estimator.GetCovarianceMatrix(blocks, c.data());
    covariance = c;
  }
  double sum_sq = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = window_of[i];
    const double psi = omega * (s.t[i] - t_ref) + phi;
    const double model = coning::theta_of(theta_c[k][0] + theta_c[k][1] * (s.t[i] - t_window[k]),
                                          rho[0] + rho[1] * (s.t[i] - t_ref), psi);
    sum_sq += (s.theta[i] - model) * (s.theta[i] - model);
  }
  const double dof = double(n) - double(n_params);
  if (dof < 1)
    throw DataError(
        fmt::format("coning fit: {} spins for {} parameters; need more spins", n, n_params));
  // Residuals were in degrees inside Ceres; the covariance is in the parameters' own units.
  const double variance_deg2 = sum_sq / (degree * degree) / dof;
  covariance *= variance_deg2;

  // rho < 0 with the phase shifted by pi is the same model: report rho > 0.
  if (rho[0] < 0) {
    rho[0] = -rho[0];
    rho[1] = -rho[1];
    phi += std::numbers::pi;
    covariance.row(2) *= -1;
    covariance.col(2) *= -1;
    covariance.row(3) *= -1;
    covariance.col(3) *= -1;
  }
  phi = std::remainder(phi, two_pi);
  // Without a detectable coning the phase and rate are noise: report the upper limit instead.
  // The periodogram picks the largest of ~n independent noise peaks, whose amplitude exceeds
  // z sigma with probability n exp(-z^2 / 2); z is set for a false-alarm probability of 1e-3.
  const double n_independent = std::max(1.0, (w_hi - w_lo) * span / two_pi);
  const double z_detect = std::sqrt(2 * std::log(n_independent / 1e-3));
  // A fit that leaves the searched range of rates follows the slow trend of theta (less than
  // 1.5 periods over the span) or the sampling, not a coning.
  const double sigma_rho_ref = std::sqrt(covariance(2, 2));
  const bool rate_in_range = omega >= w_lo && omega <= w_hi;
  if (rho[0] < z_detect * sigma_rho_ref || !rate_in_range) {
    const auto why =
        rate_in_range
            ? fmt::format(
                  "the fitted coning angle {:.4f} +- {:.4f} deg at {:.1f} s is below the {:.1f} "
                  "sigma a detection needs among the {:.0f} coning rates searched",
                  rho[0] / degree, sigma_rho_ref / degree, t_ref, z_detect, n_independent)
            : fmt::format(
                  "the fit's modulation rate {:.4f} deg/s left the searched range {:.4f}-{:.4f} "
                  "deg/s (it follows the trend of theta, not a coning)",
                  omega / degree, w_lo / degree, w_hi / degree);
    ports.put_upper_limit(context, s, 2, why);
    // Without coning theta_c is theta: each window's line is the line through its theta.
    std::vector<WindowLine> lines;
    for (std::size_t k = 0; k < n_windows; ++k) {
      std::vector<double> t, y;
      for (std::size_t i = 0; i < n; ++i)
        if (window_of[i] == k) {
          t.push_back(s.t[i] - t_window[k]);
          y.push_back(s.theta[i]);
        }
      const auto line = coning::fit_line(t, y);
      lines.push_back({t_first + double(k) * window_span, t_first + double(k + 1) * window_span,
                       t_window[k], line.value0, line.rate, line.sigma_value0, line.sigma_rate,
                       window_count[k]});
    }
    put_windows(lines);
    return;
  }

  // --- Referred to t = 0 ----------------------------------------------------------------------
  // Reported y = (omega, rho0, rho_rate, t0, theta_c0, theta_c_rate) = f(x), linear in x apart
  // from t0; J = df/dx propagates the covariance.
  coning::Parameters p;
  p.omega_theta = omega;
  p.rho0 = rho[0] - rho[1] * t_ref;
  p.rho_rate = rho[1];
  // t0 = t_ref - (phi - 2 pi c) / omega, with c the whole number of periods that puts it at the
  // first maximum at or after the first spin.
  const double t0_raw = t_ref - phi / omega;
  p.t0 = coning::first_maximum_at_or_after(t0_raw, omega, t_first);
  const double phase_total = (t_ref - p.t0) * omega;  // phi - 2 pi c
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(6, n_params);
  J(0, 0) = 1;
  J(1, 2) = 1;
  J(1, 3) = -t_ref;
  J(2, 3) = 1;
  J(3, 0) = phase_total / (omega * omega);
  J(3, 1) = -1 / omega;
  // theta_c: the straight line through every spin's model theta_c (exactly the window's line
  // when there is one window); as a linear map of the window parameters.
  {
    const auto nn = Eigen::Index(n);
    Eigen::MatrixXd A(nn, 2), B = Eigen::MatrixXd::Zero(nn, n_params);
    for (Eigen::Index i = 0; i < nn; ++i) {
      const auto ii = std::size_t(i);
      const auto k = Eigen::Index(window_of[ii]);
      A(i, 0) = 1;
      A(i, 1) = s.t[ii];
      B(i, 4 + 2 * k) = 1;
      B(i, 5 + 2 * k) = s.t[ii] - t_window[std::size_t(k)];
    }
    Eigen::VectorXd x(n_params);
    x << omega, phi, rho[0], rho[1], Eigen::VectorXd::Zero(2 * Eigen::Index(n_windows));
    for (std::size_t k = 0; k < n_windows; ++k) {
      x(Eigen::Index(4 + 2 * k)) = theta_c[k][0];
      x(Eigen::Index(5 + 2 * k)) = theta_c[k][1];
    }
    // Centre the time column for conditioning, then refer back to t = 0.
    Eigen::MatrixXd Ac = A;
    Ac.col(1).array() -= t_ref;
    const Eigen::MatrixXd G = (Ac.transpose() * Ac).ldlt().solve(Ac.transpose() * B);
    const Eigen::Vector2d line = G * x;  // value at t_ref, rate
    p.theta_c0 = line(0) - line(1) * t_ref;
    p.theta_c_rate = line(1);
    J.row(4) = G.row(0) - t_ref * G.row(1);
    J.row(5) = G.row(1);
  }
  const Eigen::MatrixXd reported = J * covariance * J.transpose();
  p.sigma_omega_theta = std::sqrt(reported(0, 0));
  p.sigma_rho0 = std::sqrt(reported(1, 1));
  p.sigma_rho_rate = std::sqrt(reported(2, 2));
  p.sigma_t0 = std::sqrt(reported(3, 3));
  p.sigma_theta_c0 = std::sqrt(reported(4, 4));
  p.sigma_theta_c_rate = std::sqrt(reported(5, 5));

  // Residuals against the per-window model (the one-line theta_c in `p` differs from the
  // windows' lines when there are several). The reported RMS is the fit's own, from sum_sq.
  std::vector<double> model_theta(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = window_of[i];
    model_theta[i] = coning::theta_of(theta_c[k][0] + theta_c[k][1] * (s.t[i] - t_window[k]),
                                      p.rho(s.t[i]), omega * (s.t[i] - p.t0));
  }
  double table_rms = 0;
  auto residual_table = coning::residuals_table(ports.residuals, s, model_theta, table_rms);
  const double rms = std::sqrt(sum_sq / double(n));
  context.info(
      "{} spins, {} theta_c window(s), {} iterations: omega_theta = {:.4f} +- {:.4f} deg/s, rho = "
      "{:.4f} +- {:.4f} deg + {:.3g} t, t0 = {:.4f} +- {:.4f} s, theta_c = {:.4f} + {:.6f} t deg, "
      "residual RMS {:.4f} deg",
      n, n_windows, summary.iterations.size(), p.omega_theta / degree, p.sigma_omega_theta / degree,
      p.rho0 / degree, p.sigma_rho0 / degree, p.rho_rate / degree, p.t0, p.sigma_t0,
      p.theta_c0 / degree, p.theta_c_rate / degree, rms / degree);

  ports.put(p, std::move(residual_table), rms, n,
            {{"n_windows", fmt::format("{}", n_windows)},
             {"loss", loss()},
             {"start_omega_theta_deg_per_s", fmt::format("{}", omega_start / degree)},
             {"start_rho_deg", fmt::format("{}", amplitude / degree)},
             {"iterations", fmt::format("{}", summary.iterations.size())}});

  std::vector<WindowLine> lines;
  for (std::size_t k = 0; k < n_windows; ++k) {
    const auto a = Eigen::Index(4 + 2 * k);
    lines.push_back({t_first + double(k) * window_span, t_first + double(k + 1) * window_span,
                     t_window[k], theta_c[k][0], theta_c[k][1], std::sqrt(covariance(a, a)),
                     std::sqrt(covariance(a + 1, a + 1)), window_count[k]});
  }
  put_windows(lines);
}

void ConingFit::put_windows(const std::vector<WindowLine>& lines) {
  namespace w = window_columns;
  std::vector<std::int64_t> index, count;
  std::vector<double> begin, end, ref, value, rate, sigma_value, sigma_rate;
  for (const auto& line : lines) {
    index.push_back(std::int64_t(index.size()));
    count.push_back(std::int64_t(line.n_spins));
    begin.push_back(line.t_begin);
    end.push_back(line.t_end);
    ref.push_back(line.t_ref);
    value.push_back(line.value / degree);
    rate.push_back(line.rate / degree);
    sigma_value.push_back(line.sigma_value / degree);
    sigma_rate.push_back(line.sigma_rate / degree);
  }
  auto table = windows.make();
  table->set(w::window, std::move(index));
  table->set(w::t_begin, std::move(begin));
  table->set(w::t_end, std::move(end));
  table->set(w::n_spins, std::move(count));
  table->set(w::t_ref, std::move(ref));
  table->set(w::theta_c_ref, std::move(value));
  table->set(w::theta_c_rate, std::move(rate));
  table->set(w::sigma_theta_c_ref, std::move(sigma_value));
  table->set(w::sigma_theta_c_rate, std::move(sigma_rate));
  windows.put(std::move(table));
}

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::ConingFit,
             "magnetometer.coning_fit",
             "Coning parameters (rho, omega_theta, t0, theta_c trend) by a Ceres fit of theta(t)");
