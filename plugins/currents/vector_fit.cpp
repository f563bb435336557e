// The Ceres fit of currents.vector_sheets (the method is described at the top of
// vector_sheets.cpp).

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include "larmor/flight/currents.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/physics/sheet_current.hpp"
#include "larmor/units.hpp"
#include "vector_field.hpp"
#include "vector_sheets.hpp"

namespace larmor::currents::vector_fit {

namespace {

using units::degree;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// Parameter layout: the bias offsets from flight.yaml, then four per sheet.
constexpr int bias_B0 = 0, bias_gamma = 1, bias_psi0 = 2, bias_count = 3;
constexpr int per_sheet = 4;
constexpr int sheet_enter = 0, sheet_exit = 1, sheet_J = 2, sheet_orientation = 3;
constexpr double J_unit = 1e-6;  // J in the parameter vector is in uA/m^2
// Finite-difference steps, absolute (the bias offsets start at zero): small against what the
// data resolve, large against rounding of 5e4 nT fields.
constexpr double bias_steps[bias_count] = {0.05, 5e-4, 5e-4};        // nT, deg, deg
constexpr double sheet_steps[per_sheet] = {0.02, 0.02, 1e-3, 0.02};  // s, s, uA/m^2, deg
// Residual kinds.
constexpr int kinds = 3;  // F_max, F_min, azimuth (times the transverse field)
constexpr double shortest_sheet_s = 0.5;

double robust_sigma(std::vector<double> values) {
  if (values.size() < 3) return nan;
  const auto median_of = [](std::vector<double>& v) {
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const double median = median_of(values);
  for (auto& v : values) v = std::abs(v - median);
  return 1.4826 * median_of(values);
}

// The forward model on the problem's spins for a parameter vector.
class Model {
 public:
  Model(const Problem& problem, int sheet_count, bool priors)
      : problem_(problem), sheet_count_(sheet_count), priors_(priors) {}

  void set_sheet_count(int sheet_count) { sheet_count_ = sheet_count; }
  [[nodiscard]] int parameter_count() const { return bias_count + per_sheet * sheet_count_; }
  [[nodiscard]] int residual_count() const {
    return kinds * int(problem_.spins.size()) + (priors_ ? bias_count : 0);
  }
  std::array<double, kinds> weight_sigma{1.0, 1.0, 5.0};  // nT per residual kind

  // The sheets of parameter vector p; false when a sheet is impossible (reversed, outside the
  // trajectory, thinner than 1 m, an unusable field there).
  bool sheets(const double* p, std::vector<physics::SheetCurrent>& out) const {
    out.clear();
    const auto& track = *problem_.trajectory;
    for (int k = 0; k < sheet_count_; ++k) {
      const double* s = p + bias_count + per_sheet * k;
      const double te = s[sheet_enter], tx = s[sheet_exit];
      if (!(te >= track.first_time_s() && tx <= track.last_time_s() &&
            tx - te >= shortest_sheet_s && std::isfinite(s[sheet_J]) &&
            std::abs(s[sheet_orientation]) < 89.0))
        return false;
      const physics::SheetCrossing crossing{
          .entry_ecef_m = geo::geodetic_to_ecef(track.geodetic_at(te)),
          .exit_ecef_m = geo::geodetic_to_ecef(track.geodetic_at(tx)),
          .year = problem_.clock->decimal_year_utc(0.5 * (te + tx)),
          .current_density_A_per_m2 = s[sheet_J] * J_unit,
          .orientation_rad = s[sheet_orientation] * degree};
      try {
        out.push_back(physics::sheet_current(*problem_.main, crossing));
      } catch (const std::exception&) {
        return false;
      }
    }
    return true;
  }

  // Unweighted residuals of one spin (nT, nT, rad) and the sheets' field at T_n (ECEF, nT).
  struct SpinResidual {
    double largest_nT, smallest_nT, azimuth_rad, transverse_nT;
    Eigen::Vector3d sheets_max_ecef_nT;
  };
  [[nodiscard]] SpinResidual spin_residual(const double* p,
                                           const std::vector<physics::SheetCurrent>& sheets,
                                           const SpinGeometry& s) const {
    Eigen::Vector3d at_mid = s.main_mid_ecef_nT, change_max = Eigen::Vector3d::Zero();
    for (const auto& sheet : sheets) {
      at_mid += sheet.change_ecef_nT(s.position_mid_ecef_m);
      change_max += sheet.change_ecef_nT(s.position_max_ecef_m);
    }
    const Eigen::Vector3d mid_P = s.precessing_from_ecef_mid * at_mid;
    const auto extremes = vector::spin_extremes(std::hypot(mid_P.x(), mid_P.y()), mid_P.z(),
                                                problem_.preflight_B0_nT + p[bias_B0],
                                                problem_.preflight_gamma + p[bias_gamma] * degree);
    const Eigen::Vector3d max_P = s.precessing_from_ecef_max * (s.main_max_ecef_nT + change_max);
    const double azimuth = std::atan2(max_P.y(), max_P.x());
    return {extremes.largest_nT - s.largest_nT, extremes.smallest_nT - s.smallest_nT,
            geo::wrap_pi(azimuth - s.lambda - p[bias_psi0] * degree),
            std::hypot(max_P.x(), max_P.y()), change_max};
  }

  // Weighted residuals: per spin F_max, F_min and the azimuth times the transverse field, each
  // over its kind's sigma (zero for spins left out); then the priors.
  bool residuals(const double* p, double* out) const {
    std::vector<physics::SheetCurrent> built;
    if (!sheets(p, built)) return false;
    for (std::size_t i = 0; i < problem_.spins.size(); ++i) {
      const auto& s = problem_.spins[i];
      double* r = out + kinds * i;
      if (!s.used) {
        r[0] = r[1] = r[2] = 0;
        continue;
      }
      const auto spin = spin_residual(p, built, s);
      r[0] = spin.largest_nT / weight_sigma[0];
      r[1] = spin.smallest_nT / weight_sigma[1];
      r[2] = spin.azimuth_rad * spin.transverse_nT / weight_sigma[2];
    }
    if (priors_) {
      double* r = out + kinds * problem_.spins.size();
      r[0] = problem_.preflight_sigma_B0_nT > 0 ? p[bias_B0] / problem_.preflight_sigma_B0_nT : 0;
      r[1] = problem_.preflight_sigma_gamma > 0
                 ? p[bias_gamma] * degree / problem_.preflight_sigma_gamma
                 : 0;
      r[2] = problem_.preflight_sigma_psi0 > 0
                 ? p[bias_psi0] * degree / problem_.preflight_sigma_psi0
                 : 0;
    }
    return true;
  }

 private:
  const Problem& problem_;
  int sheet_count_;
  bool priors_;
};

// One residual block over every spin, its Jacobian by central differences over fixed steps.
class SheetsCost final : public ceres::CostFunction {
 public:
  SheetsCost(const Model& model, std::vector<double> steps, std::vector<bool> held)
      : model_(model), steps_(std::move(steps)), held_(std::move(held)) {
    set_num_residuals(model.residual_count());
    mutable_parameter_block_sizes()->push_back(model.parameter_count());
  }

  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    const int n = model_.parameter_count(), m = model_.residual_count();
    if (!model_.residuals(parameters[0], residuals)) return false;
    if (jacobians == nullptr || jacobians[0] == nullptr) return true;
    const auto count = static_cast<std::size_t>(m);
    std::vector<double> x(parameters[0], parameters[0] + n), plus(count), minus(count);
    for (int j = 0; j < n; ++j) {
      if (held_[std::size_t(j)]) {
        for (int r = 0; r < m; ++r) jacobians[0][r * n + j] = 0;
        continue;
      }
      const double h = steps_[std::size_t(j)], x0 = x[std::size_t(j)];
      x[std::size_t(j)] = x0 + h;
      const bool ok_plus = model_.residuals(x.data(), plus.data());
      x[std::size_t(j)] = x0 - h;
      const bool ok_minus = model_.residuals(x.data(), minus.data());
      x[std::size_t(j)] = x0;
      for (int r = 0; r < m; ++r) {
        const auto k = std::size_t(r);
        jacobians[0][r * n + j] = ok_plus && ok_minus ? (plus[k] - minus[k]) / (2 * h)
                                  : ok_plus           ? (plus[k] - residuals[r]) / h
                                  : ok_minus          ? (residuals[r] - minus[k]) / h
                                                      : 0.0;
      }
      if (!ok_plus && !ok_minus) return false;
    }
    return true;
  }

 private:
  const Model& model_;
  std::vector<double> steps_;
  std::vector<bool> held_;
};

// The Ceres problem: one residual block, the held parameters constant, sheet times inside the
// trajectory and orientations within +-80 deg.
std::unique_ptr<ceres::Problem> make_ceres_problem(const Model& model,
                                                   std::vector<double>& x,
                                                   const std::vector<bool>& held,
                                                   const std::vector<double>& steps,
                                                   const Problem& problem,
                                                   int sheet_count) {
  auto ceres_problem = std::make_unique<ceres::Problem>();
  ceres_problem->AddResidualBlock(new SheetsCost(model, steps, held), nullptr, x.data());
  std::vector<int> constant;
  for (std::size_t j = 0; j < held.size(); ++j)
    if (held[j]) constant.push_back(int(j));
  if (constant.size() == held.size()) {
    ceres_problem->SetParameterBlockConstant(x.data());
    return ceres_problem;
  }
  if (!constant.empty())
    ceres_problem->SetManifold(x.data(), new ceres::SubsetManifold(int(x.size()), constant));
  const double first = problem.trajectory->first_time_s(), last = problem.trajectory->last_time_s();
  for (int k = 0; k < sheet_count; ++k) {
    const int base = bias_count + per_sheet * k;
    for (int j : {sheet_enter, sheet_exit}) {
      if (held[std::size_t(base + j)]) continue;
      ceres_problem->SetParameterLowerBound(x.data(), base + j, first);
      ceres_problem->SetParameterUpperBound(x.data(), base + j, last);
    }
    if (!held[std::size_t(base + sheet_orientation)]) {
      ceres_problem->SetParameterLowerBound(x.data(), base + sheet_orientation, -80.0);
      ceres_problem->SetParameterUpperBound(x.data(), base + sheet_orientation, 80.0);
    }
  }
  return ceres_problem;
}

struct Solve {
  ceres::Solver::Summary summary;
  bool converged = false;
  std::string why;
};

Solve solve(const Model& model,
            std::vector<double>& x,
            const std::vector<bool>& held,
            const std::vector<double>& steps,
            const Problem& problem,
            int sheet_count,
            int max_iterations) {
  Solve out;
  if (std::all_of(held.begin(), held.end(), [](bool h) { return h; })) {
    out.converged = true;
    return out;
  }
  const auto ceres_problem = make_ceres_problem(model, x, held, steps, problem, sheet_count);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = max_iterations;
  options.function_tolerance = 1e-10;
  options.parameter_tolerance = 1e-10;
  options.gradient_tolerance = 1e-12;
  options.num_threads = 1;
  ceres::Solve(options, ceres_problem.get(), &out.summary);
  out.converged =
      out.summary.termination_type == ceres::CONVERGENCE && std::isfinite(out.summary.final_cost);
  if (!out.converged)
    out.why = out.summary.termination_type == ceres::NO_CONVERGENCE
                  ? fmt::format("no convergence in {} iterations (max_iterations)",
                                out.summary.iterations.size() - 1)
                  : fmt::format("the solver stopped: {}", out.summary.message);
  return out;
}

// The integrated correlation time, in spins, of each residual kind along the used spins:
// 1 + 2 sum of the autocorrelation up to its first non-positive lag (at most 200); the largest
// over the kinds, and at least 1.
double correlation_time(const Model& model, const std::vector<double>& x, const Problem& problem) {
  std::vector<physics::SheetCurrent> built;
  if (!model.sheets(x.data(), built)) return 1.0;
  std::array<std::vector<double>, kinds> series;
  for (const auto& s : problem.spins) {
    if (!s.used) continue;
    const auto r = model.spin_residual(x.data(), built, s);
    series[0].push_back(r.largest_nT);
    series[1].push_back(r.smallest_nT);
    series[2].push_back(r.azimuth_rad * r.transverse_nT);
  }
  double largest = 1.0;
  for (auto& v : series) {
    if (v.size() < 10) continue;
    double mean = 0;
    for (double r : v) mean += r;
    mean /= double(v.size());
    double power = 0;
    for (auto& r : v) {
      r -= mean;
      power += r * r;
    }
    if (!(power > 0)) continue;
    double tau = 1.0;
    for (std::size_t lag = 1; lag < std::min<std::size_t>(200, v.size() / 2); ++lag) {
      double sum = 0;
      for (std::size_t i = 0; i + lag < v.size(); ++i) sum += v[i] * v[i + lag];
      const double rho = sum / power;
      if (rho <= 0) break;
      tau += 2 * rho;
    }
    largest = std::max(largest, tau);
  }
  return largest;
}

// Flag at_data_edge, and say why, for a sheet whose entry (exit) is at or before the data's
// start (at or after its end): the data see that face only through the field offset it leaves
// inside the sheet, which rests on the main field model; or it was held there.
void describe_edge_faces(SheetResult& sheet,
                         double enter,
                         double exit,
                         bool enter_held,
                         bool exit_held,
                         const Problem& problem,
                         double margin_s) {
  sheet.flags &= ~sheet_flag::at_data_edge;
  sheet.reason.clear();
  const auto add = [&](const std::string& why) {
    sheet.flags |= sheet_flag::at_data_edge;
    sheet.reason += (sheet.reason.empty() ? "" : "; ") + why;
  };
  if (enter_held)
    add(fmt::format("entry held at {:.1f} s: at or before the data's start ({:.1f} s)", enter,
                    problem.first_spin_s));
  else if (enter <= problem.first_spin_s + margin_s)
    add(
        fmt::format("entry {:.1f} s at or before the data's start ({:.1f} s): seen only through "
                    "the field offset inside the sheet",
                    enter, problem.first_spin_s));
  if (exit_held)
    add(fmt::format("exit held at {:.1f} s: at or after the data's end ({:.1f} s)", exit,
                    problem.last_spin_s));
  else if (exit >= problem.last_spin_s - margin_s)
    add(
        fmt::format("exit {:.1f} s at or after the data's end ({:.1f} s): seen only through the "
                    "field offset inside the sheet",
                    exit, problem.last_spin_s));
}

// chi^2 of the weighted problem at x (NaN when the sheets are impossible).
double chi2_of(const Model& model, const std::vector<double>& x) {
  std::vector<double> r(static_cast<std::size_t>(model.residual_count()));
  if (!model.residuals(x.data(), r.data())) return nan;
  double sum = 0;
  for (double v : r) sum += v * v;
  return sum;
}

std::size_t used_spins(const Problem& problem) {
  std::size_t used = 0;
  for (const auto& s : problem.spins) used += s.used ? 1 : 0;
  return used;
}

std::size_t free_parameters(const std::vector<bool>& held) {
  return std::size_t(std::count(held.begin(), held.end(), false));
}

// The covariance of the weighted problem at x (ceres::Covariance, dense SVD), scaled by
// max(1, chi^2/dof) and by the residuals' correlation time in spins.
struct Covariance {
  Eigen::MatrixXd matrix;  // NaN where not computed
  bool computed = false;
  double chi2 = nan, dof = nan, correlation_spins = 1, scale = nan;
};
Covariance covariance_of(const Model& model,
                         const std::vector<double>& x,
                         const std::vector<bool>& held,
                         const std::vector<double>& steps,
                         const Problem& problem,
                         int sheet_count) {
  const int n = model.parameter_count();
  Covariance out;
  out.matrix = Eigen::MatrixXd::Constant(n, n, nan);
  out.chi2 = chi2_of(model, x);
  out.dof = double(kinds * used_spins(problem)) - double(free_parameters(held));
  // Residuals correlated from spin to spin (a model error, the attitude's) carry fewer
  // independent samples than spins: inflate by the largest integrated correlation time.
  out.correlation_spins = correlation_time(model, x, problem);
  out.scale = out.dof > 0 ? std::max(1.0, out.chi2 / out.dof) * out.correlation_spins : nan;
  std::vector<double> at = x;
  const auto final_problem = make_ceres_problem(model, at, held, steps, problem, sheet_count);
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::DENSE_SVD;
  options.min_reciprocal_condition_number = 1e-14;
  options.null_space_rank = 0;
  ceres::Covariance estimator(options);
  std::vector<std::pair<const double*, const double*>> blocks{{at.data(), at.data()}};
  if (estimator.Compute(blocks, final_problem.get())) {
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(n, n);
    estimator.GetCovarianceBlock(at.data(), at.data(), c.data());
    out.matrix = c * out.scale;
    out.computed = true;
  }
  return out;
}

// The parameter vector (and what is held, and the steps) with sheets k and k + 1 replaced by
// one from the entry of k to the exit of k + 1, J and orientation the averages of the two
// weighted by the time each covers; its SheetResult starts from both starts.
struct MergedPair {
  std::vector<double> x, steps;
  std::vector<bool> held;
  SheetResult sheet;
};
MergedPair merge_pair(const std::vector<double>& x,
                      const std::vector<bool>& held,
                      const std::vector<double>& steps,
                      const std::vector<SheetResult>& sheets,
                      int k) {
  MergedPair out{x, steps, held, {}};
  const auto first = std::size_t(bias_count + per_sheet * k);
  const auto second = first + per_sheet;
  const auto weighted = [](double a, double wa, double b, double wb) {
    return wa + wb > 0 ? (a * wa + b * wb) / (wa + wb) : 0.5 * (a + b);
  };
  const double w1 = x[first + sheet_exit] - x[first + sheet_enter];
  const double w2 = x[second + sheet_exit] - x[second + sheet_enter];
  out.x[first + sheet_exit] = x[second + sheet_exit];
  out.held[first + sheet_exit] = held[second + sheet_exit];
  for (int j : {sheet_J, sheet_orientation}) {
    out.x[first + std::size_t(j)] =
        weighted(x[first + std::size_t(j)], w1, x[second + std::size_t(j)], w2);
    out.held[first + std::size_t(j)] =
        held[first + std::size_t(j)] && held[second + std::size_t(j)];
  }
  const auto erase = [&](auto& v) {
    v.erase(v.begin() + std::ptrdiff_t(second), v.begin() + std::ptrdiff_t(second + per_sheet));
  };
  erase(out.x);
  erase(out.steps);
  erase(out.held);
  const auto& a = sheets[std::size_t(k)].start;
  const auto& b = sheets[std::size_t(k) + 1].start;
  const double s1 = a.t_exit_s - a.t_enter_s, s2 = b.t_exit_s - b.t_enter_s;
  out.sheet.start = {a.t_enter_s, b.t_exit_s, weighted(a.J_A_per_m2, s1, b.J_A_per_m2, s2),
                     weighted(a.orientation_deg, s1, b.orientation_deg, s2)};
  return out;
}

// Model selection between neighbours (the rule is stated at the top of vector_sheets.cpp):
// while a pair of neighbouring sheets that share a face is better described as one sheet by
// the Bayesian information criterion of the weighted residuals, counted in independent samples,
// merge the pair whose merge lowers it most. Updates x, held, steps, sheets and last; the
// weights and the spins used stay those of the fit.
void merge_adjacent_sheets(Model& model,
                           std::vector<double>& x,
                           std::vector<bool>& held,
                           std::vector<double>& steps,
                           std::vector<SheetResult>& sheets,
                           Solve& last,
                           const Problem& problem,
                           const Settings& settings,
                           StageContext& context,
                           int& iterations) {
  while (sheets.size() >= 2) {
    const int count = int(sheets.size());
    model.set_sheet_count(count);
    const auto covariance = covariance_of(model, x, held, steps, problem, count);
    const double chi2_split = covariance.chi2;
    const double noise = std::max(1.0, covariance.chi2 / covariance.dof);
    const double tau = covariance.correlation_spins;
    const double samples = double(kinds * used_spins(problem)) / tau;
    if (!std::isfinite(chi2_split) || !(samples > 1)) return;
    const auto sigma_of = [&](std::size_t j) {
      return held[j] || !covariance.computed
                 ? 0.0
                 : std::sqrt(std::max(0.0, covariance.matrix(Eigen::Index(j), Eigen::Index(j))));
    };
    struct Best {
      int k = -1;
      double delta_bic = 0;
      MergedPair merged;
      Solve solve;
    } best;
    for (int k = 0; k + 1 < count; ++k) {
      const auto exit_index = std::size_t(bias_count + per_sheet * k + sheet_exit);
      const auto enter_index = std::size_t(bias_count + per_sheet * (k + 1) + sheet_enter);
      // Overlapping neighbours (gap below zero) share a face too.
      const double gap = x[enter_index] - x[exit_index];
      const double limit = std::max(settings.merge_face_tolerance_s,
                                    3 * std::hypot(sigma_of(exit_index), sigma_of(enter_index)));
      const auto describe = [&](int index) {
        const auto base = std::size_t(bias_count + per_sheet * index);
        return fmt::format("{:.2f}-{:.2f} s J {:.4g} A/m^2 orientation {:.2f} deg",
                           x[base + sheet_enter], x[base + sheet_exit], x[base + sheet_J] * J_unit,
                           x[base + sheet_orientation]);
      };
      if (gap > limit) {
        context.info(
            "sheets {} ({}) and {} ({}): {:.2f} s between exit and entry (limit {:.2f} "
            "s): no common face, not a merge candidate",
            k + 1, describe(k), k + 2, describe(k + 1), gap, limit);
        continue;
      }
      // One sheet carries one current: neighbours whose J differ in sign by more than three
      // sigmas each are two sheets, and their merged refit would not converge anyway.
      const auto J_first = std::size_t(bias_count + per_sheet * k + sheet_J);
      const auto J_next = std::size_t(bias_count + per_sheet * (k + 1) + sheet_J);
      if (x[J_first] * x[J_next] < 0 && std::abs(x[J_first]) > 3 * sigma_of(J_first) &&
          std::abs(x[J_next]) > 3 * sigma_of(J_next)) {
        context.info("sheets {} ({}) and {} ({}): currents of opposite sign, not a merge candidate",
                     k + 1, describe(k), k + 2, describe(k + 1));
        continue;
      }
      auto merged = merge_pair(x, held, steps, sheets, k);
      model.set_sheet_count(count - 1);
      std::vector<bool> geometry_held = merged.held;
      for (int j : {sheet_enter, sheet_exit, sheet_orientation})
        geometry_held[std::size_t(bias_count + per_sheet * k + j)] = true;
      auto refit = solve(model, merged.x, geometry_held, merged.steps, problem, count - 1,
                         settings.merge_max_iterations);
      int refit_iterations = int(refit.summary.iterations.size());
      if (refit.converged) {
        refit = solve(model, merged.x, merged.held, merged.steps, problem, count - 1,
                      settings.merge_max_iterations);
        refit_iterations += int(refit.summary.iterations.size());
      }
      iterations += refit_iterations;
      const double chi2_last_iterate = chi2_of(model, merged.x);
      const double chi2_merged = refit.converged ? chi2_last_iterate : nan;
      model.set_sheet_count(count);
      const auto base = std::size_t(bias_count + per_sheet * k);
      const std::string as_one =
          fmt::format("{:.2f}-{:.2f} s J {:.4g} A/m^2 orientation {:.2f} deg",
                      merged.x[base + sheet_enter], merged.x[base + sheet_exit],
                      merged.x[base + sheet_J] * J_unit, merged.x[base + sheet_orientation]);
      if (!std::isfinite(chi2_merged)) {
        context.info(
            "sheets {} ({}) and {} ({}) share a face; refitted as one, the fit {}: kept apart",
            k + 1, describe(k), k + 2, describe(k + 1),
            refit.converged
                ? std::string("gives impossible sheets")
                : fmt::format("fails (merge_max_iterations {}): {}; chi^2 {:.1f} at its last "
                              "iterate, {:.1f} apart",
                              settings.merge_max_iterations, refit.why, chi2_last_iterate,
                              chi2_split));
        continue;
      }
      const double fewer = double(free_parameters(held)) - double(free_parameters(merged.held));
      const double delta_bic =
          (chi2_merged - chi2_split) / (noise * tau) - fewer * std::log(samples);
      context.info(
          "sheets {} ({}) and {} ({}) share a face ({:.2f} s from exit to entry, limit {:.2f} s); "
          "as one ({} iterations): {}: chi^2 {:.1f} -> {:.1f}, over chi^2/dof {:.3f} x correlation "
          "time {:.2f} spins: "
          "{:+.2f}; {} fewer parameters x ln({:.0f} independent samples) = {:.2f}; delta BIC "
          "{:+.2f}: {}",
          k + 1, describe(k), k + 2, describe(k + 1), gap, limit, refit_iterations, as_one,
          chi2_split, chi2_merged, noise, tau, (chi2_merged - chi2_split) / (noise * tau), fewer,
          samples, fewer * std::log(samples), delta_bic,
          delta_bic < 0 ? "one sheet preferred" : "kept apart");
      if (delta_bic < 0 && (best.k < 0 || delta_bic < best.delta_bic))
        best = {k, delta_bic, std::move(merged), std::move(refit)};
    }
    if (best.k < 0) break;
    context.info("sheets {} and {} merged (delta BIC {:+.2f})", best.k + 1, best.k + 2,
                 best.delta_bic);
    x = std::move(best.merged.x);
    held = std::move(best.merged.held);
    steps = std::move(best.merged.steps);
    sheets[std::size_t(best.k)] = best.merged.sheet;
    sheets.erase(sheets.begin() + best.k + 1);
    last = std::move(best.solve);
  }
  model.set_sheet_count(int(sheets.size()));
}

}  // namespace

std::vector<SheetStart> parse_sheet_windows(const std::string& text, const std::string& what) {
  std::vector<SheetStart> out;
  std::string item;
  std::istringstream items(text);
  while (std::getline(items, item, ',')) {
    const auto first = item.find_first_not_of(" \t");
    if (first == std::string::npos) continue;
    const auto colon = item.find(':');
    double a = nan, b = nan;
    try {
      if (colon == std::string::npos) throw std::invalid_argument("no colon");
      std::size_t used_a = 0, used_b = 0;
      a = std::stod(item.substr(0, colon), &used_a);
      b = std::stod(item.substr(colon + 1), &used_b);
      if (item.substr(colon + 1 + used_b).find_first_not_of(" \t") != std::string::npos)
        throw std::invalid_argument("trailing text");
    } catch (const std::exception&) {
      throw DataError(
          fmt::format("{}: '{}' is not a window: expected entry:exit in s, e.g. "
                      "\"95:170, 170:220\"",
                      what, item.substr(first)));
    }
    if (!(std::isfinite(a) && std::isfinite(b) && a < b))
      throw DataError(
          fmt::format("{}: window '{}' has entry {} s and exit {} s: expected "
                      "finite times with entry < exit",
                      what, item.substr(first), a, b));
    out.push_back({a, b, 0.0, 0.0});
  }
  return out;
}

Problem make_problem(const Table& data,
                     const physics::ConingAttitude& attitude,
                     const FieldModel& main,
                     const Trajectory& trajectory,
                     const FlightMeta& flight,
                     StageContext& context) {
  Problem problem;
  problem.main = &main;
  problem.trajectory = &trajectory;
  problem.clock = flight.clock();
  const auto& bias = flight.require_magnetometer().bias;
  problem.preflight_B0_nT = bias.B0_nT;
  problem.preflight_gamma = bias.gamma_deg * degree;
  problem.preflight_psi0 = bias.psi0_deg * degree;
  problem.preflight_sigma_B0_nT = bias.sigma_B0_nT;
  problem.preflight_sigma_gamma = bias.sigma_gamma_deg * degree;
  problem.preflight_sigma_psi0 = bias.sigma_psi0_deg * degree;

  const auto spin = data[vector::spin];
  const auto t_max = data[vector::t_max_s];
  const auto t_mid = data[vector::t_mid_s];
  const auto Bg = data[vector::Bg_nT];
  const auto theta = data[vector::theta_deg];
  const auto lambda = data[vector::lambda_deg];
  const double first = trajectory.first_time_s(), last = trajectory.last_time_s();
  std::vector<std::size_t> rows;
  std::size_t left_out = 0;
  for (std::size_t i = 0; i < data.rows(); ++i) {
    const bool ok = std::isfinite(t_max[i]) && std::isfinite(t_mid[i]) && Bg[i] > 0 &&
                    std::isfinite(Bg[i]) && std::isfinite(theta[i]) && std::isfinite(lambda[i]) &&
                    t_max[i] >= first && t_max[i] <= last && t_mid[i] >= first && t_mid[i] <= last;
    if (ok)
      rows.push_back(i);
    else
      ++left_out;
  }
  if (left_out > 0)
    context.warn(
        "{} spins of the vector field left out (a value not finite, or outside the "
        "trajectory {} to {} s)",
        left_out, first, last);
  if (rows.empty()) return problem;
  double t_begin = std::numeric_limits<double>::infinity(), t_end = -t_begin;
  for (std::size_t i : rows) {
    t_begin = std::min({t_begin, t_mid[i], t_max[i]});
    t_end = std::max({t_end, t_mid[i], t_max[i]});
  }
  const FlightField field(main, *problem.clock, t_begin, t_end, context);
  const auto position = trajectory.cursor();
  trajectory.warn_interpolation_across_gaps(context, t_begin, t_end, "spin midpoints and maxima");
  const auto precessing_from_ecef = [&](double t) {
    const Eigen::Matrix3d R_IP =
        attitude.coning_to_inertial(t) * physics::precessing_to_coning(attitude.angles(t));
    return Eigen::Matrix3d(R_IP.transpose() * field.rotation().ecef_to_inertial(t));
  };
  for (std::size_t i : rows) {
    SpinGeometry s;
    s.number = spin[i];
    s.t_mid = t_mid[i];
    s.t_max = t_max[i];
    const auto where_mid = position.geodetic_at(s.t_mid);
    const auto where_max = position.geodetic_at(s.t_max);
    s.position_mid_ecef_m = geo::geodetic_to_ecef(where_mid);
    s.position_max_ecef_m = geo::geodetic_to_ecef(where_max);
    s.main_mid_ecef_nT = field.at(s.t_mid, where_mid).field.ecef_nT;
    s.main_max_ecef_nT = field.at(s.t_max, where_max).field.ecef_nT;
    s.precessing_from_ecef_mid = precessing_from_ecef(s.t_mid);
    s.precessing_from_ecef_max = precessing_from_ecef(s.t_max);
    s.ned_from_ecef_max = geo::ned_to_ecef(where_max).transpose();
    const auto measured = vector::spin_extremes_of_inversion(
        Bg[i], theta[i] * degree, problem.preflight_B0_nT, problem.preflight_gamma);
    s.largest_nT = measured.largest_nT;
    s.smallest_nT = measured.smallest_nT;
    s.lambda = lambda[i] * degree;
    problem.spins.push_back(s);
  }
  problem.first_spin_s = problem.spins.front().t_mid;
  problem.last_spin_s = problem.spins.back().t_mid;
  for (const auto& s : problem.spins) {
    problem.first_spin_s = std::min({problem.first_spin_s, s.t_mid, s.t_max});
    problem.last_spin_s = std::max({problem.last_spin_s, s.t_mid, s.t_max});
  }
  return problem;
}

Result fit(Problem& problem,
           const std::vector<SheetStart>& starts,
           const Settings& settings,
           StageContext& context) {
  Result result;
  int sheet_count = int(starts.size());
  Model model(problem, sheet_count, settings.priors);
  const double first = problem.trajectory->first_time_s(), last = problem.trajectory->last_time_s();

  // --- Start and what is held ---------------------------------------------------------------
  const auto size = static_cast<std::size_t>(model.parameter_count());
  std::vector<double> x(size, 0.0), steps(size);
  std::vector<bool> held(size, false);
  for (int j = 0; j < bias_count; ++j) {
    steps[std::size_t(j)] = bias_steps[j];
    held[std::size_t(j)] = !settings.fit_bias;
  }
  std::vector<SheetResult> sheets(starts.size());
  for (int k = 0; k < sheet_count; ++k) {
    const auto& start = starts[std::size_t(k)];
    auto& sheet = sheets[std::size_t(k)];
    sheet.start = start;
    const std::size_t base = std::size_t(bias_count + per_sheet * k);
    x[base + sheet_enter] = std::max(start.t_enter_s, first);
    x[base + sheet_exit] = std::min(start.t_exit_s, last);
    x[base + sheet_J] = start.J_A_per_m2 / J_unit;
    x[base + sheet_orientation] = std::clamp(start.orientation_deg, -80.0, 80.0);
    for (int j = 0; j < per_sheet; ++j) steps[base + std::size_t(j)] = sheet_steps[j];
    // A face at the data's edge is seen only through the field offset it leaves inside the
    // sheet; it is fitted unless hold_edge_faces holds it.
    held[base + sheet_enter] =
        settings.hold_edge_faces &&
        x[base + sheet_enter] <= problem.first_spin_s + settings.edge_margin_s;
    held[base + sheet_exit] = settings.hold_edge_faces &&
                              x[base + sheet_exit] >= problem.last_spin_s - settings.edge_margin_s;
  }

  // --- The fits: J and bias with the geometry held; everything; clip and weight; again ------
  std::vector<bool> geometry_held = held;
  for (int k = 0; k < sheet_count; ++k)
    for (int j : {sheet_enter, sheet_exit, sheet_orientation})
      geometry_held[std::size_t(bias_count + per_sheet * k + j)] = true;

  std::vector<physics::SheetCurrent> built;
  const auto raw_residuals = [&](const std::vector<double>& p,
                                 std::array<std::vector<double>, kinds>& by_kind) {
    for (auto& v : by_kind) v.clear();
    if (!model.sheets(p.data(), built)) return false;
    for (const auto& s : problem.spins) {
      if (!s.used) continue;
      const auto r = model.spin_residual(p.data(), built, s);
      by_kind[0].push_back(r.largest_nT);
      by_kind[1].push_back(r.smallest_nT);
      by_kind[2].push_back(r.azimuth_rad * r.transverse_nT);
    }
    return true;
  };
  const auto reweight = [&](const std::vector<double>& p) {
    std::array<std::vector<double>, kinds> by_kind;
    if (!raw_residuals(p, by_kind)) return;
    for (int k = 0; k < kinds; ++k) {
      const double sigma = robust_sigma(by_kind[std::size_t(k)]);
      if (std::isfinite(sigma) && sigma > 1e-3) model.weight_sigma[std::size_t(k)] = sigma;
    }
  };

  if (!model.sheets(x.data(), built)) {
    result.status =
        "the starting sheets are impossible (reversed, outside the trajectory, or "
        "crossed along their faces)";
  }
  Solve last_solve;
  std::string misfit;
  if (result.status.empty()) {
    last_solve =
        solve(model, x, geometry_held, steps, problem, sheet_count, settings.max_iterations);
    result.iterations += int(last_solve.summary.iterations.size());
    reweight(x);
    last_solve = solve(model, x, held, steps, problem, sheet_count, settings.max_iterations);
    result.iterations += int(last_solve.summary.iterations.size());
    reweight(x);
    // Leave out spins beyond clip_sigma in any kind, weight by the rest, fit again; unless that
    // would be more than max_clipped_fraction of them: then the sheets do not describe the data
    // (one missing, or far off), and clipping would only hide it.
    std::vector<bool> keep(problem.spins.size(), true);
    std::size_t clipped = 0;
    if (model.sheets(x.data(), built))
      for (std::size_t i = 0; i < problem.spins.size(); ++i) {
        const auto r = model.spin_residual(x.data(), built, problem.spins[i]);
        const double values[kinds] = {r.largest_nT, r.smallest_nT, r.azimuth_rad * r.transverse_nT};
        for (int k = 0; k < kinds; ++k)
          keep[i] = keep[i] &&
                    std::abs(values[k]) <= settings.clip_sigma * model.weight_sigma[std::size_t(k)];
        if (!keep[i]) ++clipped;
      }
    const double clipped_fraction = double(clipped) / double(problem.spins.size());
    if (clipped_fraction > settings.max_clipped_fraction) {
      misfit = fmt::format(
          "the fit leaves {} of {} spins ({:.0f} %) beyond {} robust sigmas (more than "
          "max_clipped_fraction {}): the sheets do not describe the data (one missing or far "
          "off?)",
          clipped, problem.spins.size(), 100 * clipped_fraction, settings.clip_sigma,
          settings.max_clipped_fraction);
      context.warn("{}", misfit);
    } else {
      for (std::size_t i = 0; i < problem.spins.size(); ++i) problem.spins[i].used = keep[i];
      if (clipped > 0)
        context.info("{} of {} spins beyond {} robust sigmas left out of the final fit", clipped,
                     problem.spins.size(), settings.clip_sigma);
    }
    reweight(x);
    last_solve = solve(model, x, held, steps, problem, sheet_count, settings.max_iterations);
    result.iterations += int(last_solve.summary.iterations.size());
    result.status = !last_solve.converged ? last_solve.why : misfit.empty() ? "converged" : misfit;
  }
  // --- Model selection: neighbouring sheets that are one --------------------------------------
  if (result.status == "converged" && settings.merge_adjacent) {
    merge_adjacent_sheets(model, x, held, steps, sheets, last_solve, problem, settings, context,
                          result.iterations);
    sheet_count = int(sheets.size());
  }
  const bool converged = result.status == "converged";
  for (int k = 0; k < kinds; ++k)
    result.scatter_nT[std::size_t(k)] = model.weight_sigma[std::size_t(k)];

  // --- Covariance (ceres::Covariance of the final, weighted problem), scaled by chi^2/dof ------
  const int n = model.parameter_count();
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Constant(n, n, nan);
  std::string covariance_problem;
  if (converged) {
    const auto estimate = covariance_of(model, x, held, steps, problem, sheet_count);
    if (estimate.computed) {
      covariance = estimate.matrix;
      result.correlation_spins = estimate.correlation_spins;
      context.info(
          "chi^2/dof {:.3f} ({} spins used, {} parameters); residual correlation time {:.2f} "
          "spins: covariance scaled by {:.3f}",
          estimate.chi2 / estimate.dof, used_spins(problem), free_parameters(held),
          estimate.correlation_spins, estimate.scale);
    } else {
      covariance_problem = "the covariance is rank-deficient (a parameter the data do not fix)";
    }
  }
  const auto sigma_of = [&](int j) {
    return held[std::size_t(j)] ? nan : std::sqrt(std::max(0.0, covariance(j, j)));
  };
  const auto correlation = [&](int a, int b) {
    return covariance(a, b) / std::sqrt(covariance(a, a) * covariance(b, b));
  };

  // --- Sheets ---------------------------------------------------------------------------------
  for (int k = 0; k < sheet_count; ++k) {
    auto& sheet = sheets[std::size_t(k)];
    const int base = bias_count + per_sheet * k;
    sheet.t_enter_s = x[std::size_t(base + sheet_enter)];
    sheet.t_exit_s = x[std::size_t(base + sheet_exit)];
    sheet.J_A_per_m2 = x[std::size_t(base + sheet_J)] * J_unit;
    sheet.orientation_deg = x[std::size_t(base + sheet_orientation)];
    sheet.sigma_t_enter_s = sigma_of(base + sheet_enter);
    sheet.sigma_t_exit_s = sigma_of(base + sheet_exit);
    sheet.sigma_J_A_per_m2 = sigma_of(base + sheet_J) * J_unit;
    sheet.sigma_orientation_deg = sigma_of(base + sheet_orientation);
    describe_edge_faces(sheet, sheet.t_enter_s, sheet.t_exit_s,
                        held[std::size_t(base + sheet_enter)], held[std::size_t(base + sheet_exit)],
                        problem, settings.edge_margin_s);
    const auto add_reason = [&](const std::string& why) {
      sheet.reason += (sheet.reason.empty() ? "" : "; ") + why;
    };
    if (!converged) {
      sheet.flags |= sheet_flag::not_converged;
      add_reason("last iterate, no sigma: " + result.status);
    } else if (!covariance_problem.empty()) {
      add_reason("no sigma: " + covariance_problem);
    } else if (!(std::abs(sheet.J_A_per_m2) >= 3 * sheet.sigma_J_A_per_m2)) {
      sheet.flags |= sheet_flag::not_significant;
      add_reason(fmt::format("|J| {:.3g} A/m^2 below 3 sigma ({:.3g})", std::abs(sheet.J_A_per_m2),
                             3 * sheet.sigma_J_A_per_m2));
    }
  }
  result.sheets = sheets;

  // --- Bias -----------------------------------------------------------------------------------
  const double preflight[bias_count] = {problem.preflight_B0_nT, problem.preflight_gamma / degree,
                                        problem.preflight_psi0 / degree};
  const char* unit_of[bias_count] = {"nT", "deg", "deg"};
  bool entry_at_start = false;
  for (const auto& sheet : sheets)
    entry_at_start =
        entry_at_start || sheet.t_enter_s <= problem.first_spin_s + settings.edge_margin_s;
  for (int j = 0; j < bias_count; ++j) {
    auto& b = result.bias[std::size_t(j)];
    b.value = preflight[j] + x[std::size_t(j)];
    b.sigma = sigma_of(j);
    if (!settings.fit_bias) {
      b.status = "fixed";
      b.value = preflight[j];
      b.sigma = nan;
      b.reason = "fit_bias: false (flight.yaml's value)";
      continue;
    }
    if (!converged) {
      b.status = "undetermined";
      b.reason = result.status;
      continue;
    }
    if (!covariance_problem.empty()) {
      b.status = "undetermined";
      b.reason = covariance_problem;
      continue;
    }
    if (j == bias_psi0 && settings.attitude_phase_sigma_deg > 0)
      b.sigma = std::hypot(b.sigma, settings.attitude_phase_sigma_deg);
    b.status = "measured";
    if (!(b.sigma <= settings.limit_sigma[std::size_t(j)])) {
      b.status = "undetermined";
      b.reason = fmt::format("sigma {:.3g} {} above the limit {:.3g} {}", b.sigma, unit_of[j],
                             settings.limit_sigma[std::size_t(j)], unit_of[j]);
    }
  }
  if (settings.fit_bias && converged && covariance_problem.empty()) {
    auto& psi0 = result.bias[bias_psi0];
    std::string degenerate;
    if (entry_at_start)
      degenerate =
          "degenerate with a sheet's constant offset in the azimuth: the payload is inside a sheet "
          "from the data's start";
    for (int k = 0; k < sheet_count && degenerate.empty(); ++k)
      for (int j = 0; j < per_sheet; ++j) {
        const int index = bias_count + per_sheet * k + j;
        if (held[std::size_t(index)]) continue;
        const double c = correlation(bias_psi0, index);
        if (std::abs(c) > settings.max_psi0_correlation) {
          degenerate = fmt::format("correlation {:.3f} with sheet {}'s parameter {} (limit {})", c,
                                   k + 1, j, settings.max_psi0_correlation);
          break;
        }
      }
    if (!degenerate.empty()) {
      psi0.status = "undetermined";
      psi0.reason += (psi0.reason.empty() ? "" : "; ") + degenerate;
    }
  }

  // --- Per-spin residuals after the fit -------------------------------------------------------
  const std::size_t spins = problem.spins.size();
  result.residual_largest_nT.assign(spins, nan);
  result.residual_smallest_nT.assign(spins, nan);
  result.residual_azimuth_rad.assign(spins, nan);
  result.sheets_ned_nT.assign(spins, Eigen::Vector3d::Constant(nan));
  if (model.sheets(x.data(), built))
    for (std::size_t i = 0; i < spins; ++i) {
      const auto& s = problem.spins[i];
      const auto r = model.spin_residual(x.data(), built, s);
      result.residual_largest_nT[i] = r.largest_nT;
      result.residual_smallest_nT[i] = r.smallest_nT;
      result.residual_azimuth_rad[i] = r.azimuth_rad;
      result.sheets_ned_nT[i] = s.ned_from_ecef_max * r.sheets_max_ecef_nT;
    }

  std::string sheet_text;
  for (const auto& s : sheets)
    sheet_text += fmt::format(
        "; sheet {:.2f}-{:.2f} s J {:.4g} +- {:.2g} A/m^2 orientation "
        "{:.2f} +- {:.2f} deg",
        s.t_enter_s, s.t_exit_s, s.J_A_per_m2, s.sigma_J_A_per_m2, s.orientation_deg,
        s.sigma_orientation_deg);
  context.info(
      "vector fit {} ({} iterations, {} spins; scatter F_max {:.2f}, F_min {:.2f}, azimuth "
      "{:.2f} nT): B0 {:.2f} +- {:.2f} nT ({}), gamma {:.4f} +- {:.4f} deg ({}), psi0 {:.4f} +- "
      "{:.4f} deg ({}){}",
      result.status, result.iterations, spins, result.scatter_nT[0], result.scatter_nT[1],
      result.scatter_nT[2], result.bias[0].value, result.bias[0].sigma, result.bias[0].status,
      result.bias[1].value, result.bias[1].sigma, result.bias[1].status, result.bias[2].value,
      result.bias[2].sigma, result.bias[2].status, sheet_text);
  return result;
}

}  // namespace larmor::currents::vector_fit
