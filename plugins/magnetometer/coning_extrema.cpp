// magnetometer.coning_extrema: coning parameters from the extremes of theta(t), the thesis's
// method (physics.md sec. 4.3, thesis sec. 3.2.4).
//
// Each maximum and minimum of theta(t) is located by a local quadratic fitted around it, with
// weights that favour the points nearest the extreme; then, per maximum i with a minimum on
// each side,
//   rho_i     = (thmax_i - thmin_i)/4 + (thmax_i - thmin_{i+1})/4,
//   theta_c,i = thmax_i/2 + (thmin_i + thmin_{i+1})/4,
//   omega_c,i = 2 pi / (tmax_i - tmax_{i-1}),
// and rho(t), theta_c(t) are straight lines through the rho_i, theta_c,i. omega_c is one
// constant: 2 pi over the period of a straight line through all extreme times (maxima at whole,
// minima at half periods), which is the mean of the omega_c,i weighted sensibly and survives a
// missed extreme; t_0 is that line's first maximum at or after the first spin.
//
// The extremes are found on theta minus a smooth trend (a low-degree polynomial over the whole
// series) so that the slow drift of theta_c does not move them: with theta_c drifting at b, the
// extremes of theta itself sit b / (rho omega_c^2) away from the phase-0 / phase-pi points that
// define t_0 (0.06 s in 1978). The trend is added back to the extreme values.

#include <algorithm>
#include <cmath>
#include <optional>

#include "coning_model.hpp"

namespace larmor::magnetometer {

using coning::degree;
using coning::two_pi;

class ConingExtrema final : public Stage {
 public:
  Input<PerSpinField> per_spin{this, "per_spin",
                               "per-spin theta_deg at t_mid_s (magnetometer.per_spin_elliptic)"};
  Output<ConingParameters> parameters{
      this, "parameters",  // BRIDGE (a2)
      "one row: omega_c_deg_per_s, rho_deg, rho_rate_deg_per_s, t0_s, "
      "theta_c_deg, theta_c_rate_deg_per_s, sigma_* of each, "
      "residual_rms_deg, n_spins"};
  Output<Table> residuals{this, "residuals",
                          "per spin: spin, t_mid_s, theta_deg, theta_model_deg, residual_deg"};
  Output<Table> extrema{this, "extrema",
                        "per extreme: kind (max/min), half_cycle, t_s, theta_deg, and per "
                        "maximum with both minima rho_deg, theta_c_deg, omega_c_deg_per_s"};

  Param<std::int64_t> trend_degree{
      this,
      {.name = "trend_degree",
       .doc = "degree of the polynomial trend removed before locating the extremes",
       .default_value = 2,
       .min = 0,
       .max = 6}};
  Param<double> hysteresis{
      this,
      {.name = "hysteresis_fraction",
       .doc = "the detrended theta must pass +-this fraction of the coning amplitude to start a "
              "new maximum or minimum (rejects noise wiggles)",
       .default_value = 0.5,
       .min = 0.05,
       .max = 0.95}};
  Param<double> half_width{
      this,
      {.name = "fit_half_width_fraction",
       .doc = "half-width of each local polynomial fit as a fraction of half a coning period "
              "(1/3 = +-60 deg of coning phase)",
       .default_value = 1.0 / 3.0,
       .min = 0.1,
       .max = 0.9}};
  Param<std::int64_t> min_cycles{
      this,
      {.name = "min_cycles",
       .doc = "fewest complete coning cycles (a maximum with a minimum on each side) accepted",
       .default_value = 3,
       .min = 2,
       .max = 1000}};
  Param<std::int64_t> skip_flags{
      this,
      {.name = "skip_flag_mask",
       .doc = "per-spin rows with any of these flag bits are left out (1 no solution, 2 drift "
              "uncorrected, 4 branch ambiguous)",
       .default_value = 1,
       .min = 0,
       .max = 7}};

  void run(StageContext& context) override;

 private:
  struct Extreme {
    bool is_max;
    double t;      // s
    double theta;  // rad, trend added back
    std::int64_t half_cycle = 0;
  };
};

namespace {

// Polynomial trend in x = (t - t_mid) / half_span, by least squares.
struct Trend {
  Eigen::VectorXd c;
  double t_mid = 0, half_span = 1;
  [[nodiscard]] double operator()(double t) const {
    const double x = (t - t_mid) / half_span;
    double y = 0, p = 1;
    for (Eigen::Index k = 0; k < c.size(); ++k, p *= x) y += c(k) * p;
    return y;
  }
};

Trend fit_trend(const coning::Series& s, int degree_) {
  Trend trend;
  trend.t_mid = 0.5 * (s.t.front() + s.t.back());
  trend.half_span = std::max(0.5 * (s.t.back() - s.t.front()), 1e-9);
  const auto n = static_cast<Eigen::Index>(s.size());
  Eigen::MatrixXd A(n, degree_ + 1);
  Eigen::VectorXd b(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double x = (s.t[std::size_t(i)] - trend.t_mid) / trend.half_span;
    double p = 1;
    for (int k = 0; k <= degree_; ++k, p *= x) A(i, k) = p;
    b(i) = s.theta[std::size_t(i)];
  }
  trend.c = coning::weighted_least_squares(A, b, Eigen::VectorXd::Ones(n)).x;
  return trend;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Vertex of a weighted local quadratic d = a + b x + c x^2 (x = t - centre) over
// |x| <= half_width; weights 1 - (x / (1.2 half_width))^2 favour the extreme. Returns
// the vertex, or nothing if the fit has the wrong curvature, too few points, or a
// vertex outside the window.
struct Vertex {
  double t, value;
  double residual_rms;  // of the local fit: the noise plus the quadratic's misfit
};
std::optional<Vertex> local_vertex(const coning::Series& s,
                                   const std::vector<double>& d,
                                   double centre,
                                   double half_width,
                                   bool is_max) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (std::abs(s.t[i] - centre) <= half_width) idx.push_back(i);
  if (idx.size() < 5) return std::nullopt;
  const auto n = static_cast<Eigen::Index>(idx.size());
  Eigen::MatrixXd A(n, 3);
  Eigen::VectorXd b(n), w(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double x = s.t[idx[std::size_t(k)]] - centre;
    A(k, 0) = 1;
    A(k, 1) = x;
    A(k, 2) = x * x;
    b(k) = d[idx[std::size_t(k)]];
    const double u = x / (1.2 * half_width);
    w(k) = 1 - u * u;
  }
  const auto fit = coning::weighted_least_squares(A, b, w);
  const Eigen::VectorXd& c = fit.x;
  if (is_max ? c(2) >= 0 : c(2) <= 0) return std::nullopt;
  const double x = -c(1) / (2 * c(2));
  if (std::abs(x) > half_width) return std::nullopt;
  return Vertex{centre + x, c(0) + c(1) * x + c(2) * x * x, fit.residual_rms};
}

}  // namespace

void ConingExtrema::run(StageContext& context) {
  const auto s = coning::read_series(per_spin.get(), std::uint32_t(skip_flags()), 20,
                                     "magnetometer.coning_extrema");
  const Trend trend = fit_trend(s, int(trend_degree()));
  std::vector<double> d(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) d[i] = s.theta[i] - trend(s.t[i]);

  // Coning amplitude from the spread of the detrended series: for A cos(psi) the median
  // absolute value is A sin(45 deg).
  std::vector<double> absolute(d.size());
  std::transform(d.begin(), d.end(), absolute.begin(), [](double v) { return std::abs(v); });
  const double amplitude = median(absolute) / std::sin(std::numbers::pi / 4);
  const double level = hysteresis() * amplitude;

  // Runs above +level and below -level alternate; each complete run holds one extreme. Runs
  // touching either end of the series are incomplete (the extreme may lie outside) and dropped.
  struct Run {
    bool is_max;
    std::size_t first, last, peak;
  };
  std::vector<Run> runs;
  std::optional<Run> current;
  for (std::size_t i = 0; i < d.size(); ++i) {
    const bool high = d[i] > level, low = d[i] < -level;
    if (current && ((current->is_max && low) || (!current->is_max && high))) {
      runs.push_back(*current);
      current.reset();
    }
    if (!current && (high || low)) current = Run{high, i, i, i};
    if (current && (current->is_max ? d[i] > level : d[i] < -level)) {
      current->last = i;
      if (current->is_max ? d[i] > d[current->peak] : d[i] < d[current->peak]) current->peak = i;
    }
  }
  if (current) runs.push_back(*current);
  if (!runs.empty() && runs.front().first == 0) runs.erase(runs.begin());
  if (!runs.empty() && runs.back().last + 1 >= d.size()) runs.pop_back();
  if (runs.size() < 3)
    throw DataError(fmt::format(
        "no coning extrema in theta(t): {} complete excursions beyond +-{:.4f} deg around the "
        "trend over {:.1f} s ({} spins); need a series several coning periods long with a "
        "coning amplitude above the noise",
        runs.size(), level / degree, s.t.back() - s.t.front(), s.size()));

  // Half a coning period from the spacing of alternating runs.
  std::vector<double> spacing;
  for (std::size_t k = 1; k < runs.size(); ++k)
    spacing.push_back(s.t[runs[k].peak] - s.t[runs[k - 1].peak]);
  const double half_period = median(spacing);
  const double window = half_width() * half_period;

  std::vector<Extreme> found;
  std::vector<double> extreme_size, local_noise;  // rad
  std::size_t rejected = 0;
  for (const auto& run : runs) {
    // Fit twice: the second time centred on the first vertex.
    auto vertex = local_vertex(s, d, s.t[run.peak], window, run.is_max);
    if (vertex) vertex = local_vertex(s, d, vertex->t, window, run.is_max);
    if (!vertex) {
      ++rejected;
      continue;
    }
    found.push_back({run.is_max, vertex->t, vertex->value + trend(vertex->t)});
    extreme_size.push_back(std::abs(vertex->value));
    local_noise.push_back(vertex->residual_rms);
  }

  // Number the extremes in half cycles (maxima even, minima odd), then fit the straight line
  // t = tau + (P / 2) j through all of them.
  if (found.size() < 3)
    throw DataError(fmt::format(
        "no coning extrema in theta(t): of {} excursions beyond +-{:.4f} deg around the trend "
        "(every {:.3f} s), {} allowed a local polynomial (5 or more spins within +-{:.3f} s of "
        "the extreme, the right curvature); is the coning amplitude above the noise?",
        runs.size(), level / degree, half_period, found.size(), window));
  // Noise wiggles can pass the hysteresis when there is no coning; real extremes stand well
  // clear of the scatter about the local fits.
  const double size = median(extreme_size), noise = median(local_noise);
  if (size < 3 * noise)
    throw DataError(fmt::format(
        "no coning extrema in theta(t): the extremes found ({:.4f} deg from the trend, "
        "median) are not clear of the scatter about the local fits ({:.4f} deg RMS); the "
        "coning amplitude is below the noise",
        size / degree, noise / degree));
  const double t_first_max = found.front().is_max ? found.front().t : found.front().t - half_period;
  Eigen::Vector2d line(t_first_max, 2 * half_period);  // tau (a maximum), P
  Eigen::Matrix2d line_covariance = Eigen::Matrix2d::Zero();
  for (int pass = 0; pass < 2; ++pass) {
    for (auto& e : found) {
      const double j = (e.t - line(0)) / (line(1) / 2);
      auto k = std::int64_t(std::llround(j));
      if (((k % 2) != 0) == e.is_max) k += (j > double(k)) ? 1 : -1;  // parity = kind
      e.half_cycle = k;
    }
    std::vector<double> j, t;
    for (const auto& e : found) {
      j.push_back(double(e.half_cycle) / 2);
      t.push_back(e.t);
    }
    // t = tau + P * (j/2): a line in the cycle number, reported at cycle 0.
    const auto n = Eigen::Index(found.size());
    Eigen::MatrixXd A(n, 2);
    Eigen::VectorXd b(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      A(k, 0) = 1;
      A(k, 1) = j[std::size_t(k)];
      b(k) = t[std::size_t(k)];
    }
    const auto fit = coning::weighted_least_squares(A, b, Eigen::VectorXd::Ones(n));
    line = fit.x;
    line_covariance = fit.covariance;
  }

  // Per-cycle numbers for every maximum with the minima on both sides.
  std::vector<double> cycle_t, cycle_rho, cycle_theta_c;
  std::vector<double> out_rho(found.size(), std::nan("")), out_theta_c(found.size(), std::nan(""));
  std::vector<double> out_omega(found.size(), std::nan(""));
  std::size_t n_max = 0, n_min = 0;
  for (std::size_t k = 0; k < found.size(); ++k) {
    (found[k].is_max ? n_max : n_min)++;
    if (!found[k].is_max) continue;
    for (std::size_t m = k; m-- > 0;)
      if (found[m].is_max) {
        if (found[k].half_cycle - found[m].half_cycle == 2)
          out_omega[k] = two_pi / (found[k].t - found[m].t);
        break;
      }
    if (k == 0 || k + 1 >= found.size()) continue;
    const auto& before = found[k - 1];
    const auto& after = found[k + 1];
    if (before.half_cycle != found[k].half_cycle - 1 || after.half_cycle != found[k].half_cycle + 1)
      continue;
    const double thmax = found[k].theta;
    out_rho[k] = (thmax - before.theta) / 4 + (thmax - after.theta) / 4;
    out_theta_c[k] = thmax / 2 + (before.theta + after.theta) / 4;
    cycle_t.push_back(found[k].t);
    cycle_rho.push_back(out_rho[k]);
    cycle_theta_c.push_back(out_theta_c[k]);
  }
  if (cycle_t.size() < std::size_t(min_cycles()))
    throw DataError(fmt::format(
        "theta(t) has {} maxima and {} minima ({} rejected by the local fits) but only {} "
        "complete coning cycles (a maximum with a minimum on each side); need at least {}",
        n_max, n_min, rejected, cycle_t.size(), min_cycles()));

  const auto rho_line = coning::fit_line(cycle_t, cycle_rho);
  const auto theta_c_line = coning::fit_line(cycle_t, cycle_theta_c);

  coning::Parameters p;
  const double period = line(1);
  p.omega_c = two_pi / period;
  p.sigma_omega_c = two_pi * std::sqrt(line_covariance(1, 1)) / (period * period);
  // First maximum at or after the first spin: cycle number c = ceil((t_first - tau) / P).
  const double c = std::ceil((s.t.front() - line(0)) / period - 1e-12);
  p.t0 = line(0) + c * period;
  const Eigen::Vector2d J(1, c);
  p.sigma_t0 = std::sqrt(J.dot(line_covariance * J));
  p.rho0 = rho_line.value0;
  p.rho_rate = rho_line.rate;
  p.sigma_rho0 = rho_line.sigma_value0;
  p.sigma_rho_rate = rho_line.sigma_rate;
  p.theta_c0 = theta_c_line.value0;
  p.theta_c_rate = theta_c_line.rate;
  p.sigma_theta_c0 = theta_c_line.sigma_value0;
  p.sigma_theta_c_rate = theta_c_line.sigma_rate;

  double rms = 0;
  auto residual_product = coning::residuals_table(s, p, rms);
  context.info(
      "{} maxima, {} minima ({} rejected), {} complete cycles: omega_c = {:.4f} +- {:.4f} deg/s, "
      "rho = {:.4f} + {:.3g} t deg, t0 = {:.4f} s, theta_c = {:.4f} + {:.5f} t deg, residual RMS "
      "{:.4f} deg",
      n_max, n_min, rejected, cycle_t.size(), p.omega_c / degree, p.sigma_omega_c / degree,
      p.rho0 / degree, p.rho_rate / degree, p.t0, p.theta_c0 / degree, p.theta_c_rate / degree,
      rms / degree);

  auto table = coning::parameters_table(p, rms, s.size(), "extremum polynomials (thesis 3.2.4)");
  table->metadata["n_maxima"] = fmt::format("{}", n_max);
  table->metadata["n_minima"] = fmt::format("{}", n_min);
  table->metadata["n_cycles"] = fmt::format("{}", cycle_t.size());
  parameters.put(std::move(table));
  residuals.put(std::move(residual_product));

  auto extreme_table = std::make_shared<Table>();
  std::vector<std::string> kind;
  std::vector<std::int64_t> half_cycle;
  std::vector<double> t, theta;
  for (const auto& e : found) {
    kind.emplace_back(e.is_max ? "max" : "min");
    half_cycle.push_back(e.half_cycle);
    t.push_back(e.t);
    theta.push_back(e.theta / degree);
  }
  for (auto* v : {&out_rho, &out_theta_c, &out_omega})
    for (double& x : *v) x /= degree;
  extreme_table->add_column("kind", "", std::move(kind));
  extreme_table->add_column("half_cycle", "", std::move(half_cycle));
  extreme_table->add_column("t_s", "s", std::move(t));
  extreme_table->add_column("theta_deg", "deg", std::move(theta));
  extreme_table->add_column("rho_deg", "deg", std::move(out_rho));
  extreme_table->add_column("theta_c_deg", "deg", std::move(out_theta_c));
  extreme_table->add_column("omega_c_deg_per_s", "deg/s", std::move(out_omega));
  extrema.put(std::move(extreme_table));
}

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::ConingExtrema,
             "magnetometer.coning_extrema",
             "Coning parameters (rho, omega_c, t0, theta_c trend) from the extremes of theta(t)");
