// The attitude fit of attitude_fit.hpp: bootstrap, batch Ceres fit, covariance, history.

#include "attitude_fit.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numbers>
#include <numeric>
#include <optional>

#include "stop_callback.hpp"

namespace larmor::starsensor::attitude {

namespace {

constexpr double pi = std::numbers::pi;
constexpr double two_pi = 2 * pi;
constexpr double degree = pi / 180;

double wrap_pi(double a) {
  return std::remainder(a, two_pi);
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto mid = v.begin() + std::ptrdiff_t(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// ---- Bootstrap -----------------------------------------------------------------------------

// The apparent spin period: the median interval between consecutive transits of one star
// (missed transits give two periods and misidentifications odd intervals; the median ignores
// both when most transits are one period apart).
double apparent_spin_period(std::span<const Transit> transits) {
  std::map<std::int64_t, std::vector<double>> by_star;
  for (const auto& t : transits) by_star[t.star_id].push_back(t.t_s);
  std::vector<double> steps;
  for (auto& [id, times] : by_star) {
    std::sort(times.begin(), times.end());
    for (std::size_t i = 1; i < times.size(); ++i)
      if (times[i] > times[i - 1]) steps.push_back(times[i] - times[i - 1]);
  }
  return median(steps);
}

// A frame whose z axis is `axis` (any x, y).
Eigen::Matrix3d frame_about(const Eigen::Vector3d& axis) {
  const Eigen::Vector3d z = axis.normalized();
  const Eigen::Vector3d helper =
      std::abs(z.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d x = helper.cross(z).normalized();
  Eigen::Matrix3d f;
  f.col(0) = x;
  f.col(1) = z.cross(x);
  f.col(2) = z;
  return f;
}

// The spin axis as the normal of the plane that best fits the stars' unit vectors: the stars
// the slit sees lie on a band of polar angles about the axis, i.e. between two parallel planes.
Eigen::Vector3d plane_normal(std::span<const Transit> transits) {
  std::map<std::int64_t, Eigen::Vector3d> stars;
  for (const auto& t : transits) stars[t.star_id] = t.star;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& [id, s] : stars) mean += s;
  mean /= double(stars.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& [id, s] : stars) scatter += (s - mean) * (s - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  Eigen::Vector3d normal = solver.eigenvectors().col(0);
  if (normal.dot(mean) < 0) normal = -normal;
  return normal;
}

// A payload spinning about a fixed axis: a star transits when its azimuth about the axis is
// pi/2 + phase + rate (t - t_mid) (physics.md sec. 5: the untilted slit is the y_B-z_B plane).
struct SpinFit {
  bool ok = false;
  Eigen::Vector3d axis;
  double phase = 0, rate = 0, t_mid = 0, rms = 0;
  std::size_t used = 0;
};

SpinFit fit_fixed_axis(std::span<const Transit> window,
                       Eigen::Vector3d axis,
                       double phase,
                       double rate,
                       double t_mid,
                       double side) {
  SpinFit fit;
  const auto n = window.size();
  if (n < 8) return fit;
  std::vector<char> keep(n, 1);
  Eigen::Matrix3d frame = frame_about(axis);  // columns e1, e2, axis
  // A small rotation w = (w1, w2) of the frame moves a star's frame components by -w x s, so
  // its azimuth by w3_component (x w1 + y w2) / (x^2 + y^2): Gauss-Newton on (w1, w2, phase,
  // rate), rotating the frame after each step.
  std::vector<double> r(n);
  const auto residuals = [&]() {
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d s = frame.transpose() * window[i].star;
      r[i] = wrap_pi(std::atan2(s.y(), s.x()) - 0.5 * pi - phase - rate * (window[i].t_s - t_mid));
    }
  };
  for (int pass = 0; pass < 3; ++pass) {
    for (int iteration = 0; iteration < 10; ++iteration) {
      Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
      Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
      for (std::size_t i = 0; i < n; ++i) {
        if (!keep[i]) continue;
        const Eigen::Vector3d s = frame.transpose() * window[i].star;
        const double rr = s.x() * s.x() + s.y() * s.y();
        const double res =
            wrap_pi(std::atan2(s.y(), s.x()) - 0.5 * pi - phase - rate * (window[i].t_s - t_mid));
        const Eigen::Vector4d j(s.z() * s.x() / rr, s.z() * s.y() / rr, -1.0,
                                -(window[i].t_s - t_mid));
        normal += j * j.transpose();
        rhs += j * res;
      }
      Eigen::Vector4d step = -normal.ldlt().solve(rhs);
      if (!step.allFinite()) return fit;
      // A trust region of 0.1 rad on the axis: a long step can carry the axis over to its
      // mirror image (z_B -> -z_B with the spin reversed gives the same transit times).
      const double tilt = std::hypot(step[0], step[1]);
      if (tilt > 0.1) step *= 0.1 / tilt;
      const Eigen::Vector3d w = frame.col(0) * step[0] + frame.col(1) * step[1];
      if (w.norm() > 0)
        frame = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * frame;
      phase += step[2];
      rate += step[3];
      if (std::abs(step[0]) + std::abs(step[1]) + std::abs(step[2]) < 1e-10) break;
    }
    // Reject beyond 5 robust sigmas (at least 0.2 deg: the axis moves within a spin).
    residuals();
    std::vector<double> magnitudes;
    for (std::size_t i = 0; i < n; ++i) magnitudes.push_back(std::abs(r[i]));
    const double scale = std::max(1.4826 * median(magnitudes), 0.04 * degree);
    std::size_t changed = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const char k = magnitudes[i] < 5 * scale ? 1 : 0;
      changed += k != keep[i];
      keep[i] = k;
    }
    if (changed == 0) break;
  }
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i]) {
      sum += r[i] * r[i];
      ++fit.used;
    }
  if (fit.used < 6) return fit;
  // The slit looks to the side of +z_B when eta < 90 deg (side = sign of cos eta): an axis
  // whose stars lie on the other side is the mirror solution.
  double mean_cosine = 0;
  for (const auto& tr : window) mean_cosine += tr.star.dot(frame.col(2));
  if (mean_cosine * side < 0) return fit;
  fit.ok = true;
  fit.axis = frame.col(2);
  fit.phase = wrap_pi(phase);
  fit.rate = rate;
  fit.t_mid = t_mid;
  fit.rms = std::sqrt(sum / double(fit.used));
  return fit;
}

// A robust straight line y = a + b (t - t0) (two passes, rejecting beyond 5 robust sigmas).
std::pair<double, double> robust_line(const std::vector<double>& t,
                                      const std::vector<double>& y,
                                      double t0,
                                      double floor) {
  std::vector<char> keep(t.size(), 1);
  double a = 0, b = 0;
  for (int pass = 0; pass < 3; ++pass) {
    Eigen::Matrix2d n = Eigen::Matrix2d::Zero();
    Eigen::Vector2d r = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < t.size(); ++i)
      if (keep[i]) {
        const Eigen::Vector2d j(1, t[i] - t0);
        n += j * j.transpose();
        r += j * y[i];
      }
    const Eigen::Vector2d c = n.ldlt().solve(r);
    a = c[0];
    b = c[1];
    std::vector<double> magnitudes;
    for (std::size_t i = 0; i < t.size(); ++i)
      magnitudes.push_back(std::abs(y[i] - a - b * (t[i] - t0)));
    const double scale = std::max(1.4826 * median(magnitudes), floor);
    for (std::size_t i = 0; i < t.size(); ++i) keep[i] = magnitudes[i] < 5 * scale;
  }
  return {a, b};
}

}  // namespace

Bootstrap bootstrap_attitude(std::span<const Transit> transits, const FitOptions& options) {
  Bootstrap out;
  if (transits.size() < 30) {
    out.why =
        fmt::format("{} identified transits; the attitude needs at least 30", transits.size());
    return out;
  }
  const double period = apparent_spin_period(transits);
  if (!(period > 0) || !std::isfinite(period)) {
    out.why = "no star transits twice: the spin period is unknown";
    return out;
  }
  out.spin_period_s = period;
  const double t_first = transits.front().t_s, t_last = transits.back().t_s;
  out.t_ref = 0.5 * (t_first + t_last);

  // Single-spin fixed-axis fits, each starting from the one before.
  const double side = std::cos(options.sensor.optical_axis_angle) >= 0 ? 1.0 : -1.0;
  std::vector<SpinFit> spins;
  std::size_t begin = 0;
  SpinFit last;
  for (double t0 = t_first; t0 < t_last; t0 += period) {
    std::size_t end = begin;
    while (end < transits.size() && transits[end].t_s < t0 + period) ++end;
    const auto window = transits.subspan(begin, end - begin);
    begin = end;
    if (window.size() < 8) continue;
    const double t_mid = t0 + 0.5 * period;
    SpinFit fit;
    if (!last.ok) {
      // No spin yet: the axis from three spins' stars, both spin senses tried.
      std::size_t wide_end = end;
      while (wide_end < transits.size() && transits[wide_end].t_s < t0 + 3 * period) ++wide_end;
      const auto wide = transits.subspan(end - window.size(), wide_end - (end - window.size()));
      Eigen::Vector3d axis = plane_normal(wide);
      if (side < 0) axis = -axis;
      for (const double sense : {1.0, -1.0}) {
        const double rate = sense * two_pi / period;
        // Start the phase from the circular mean of what each transit implies.
        const Eigen::Matrix3d f = frame_about(axis);
        double c = 0, s = 0;
        for (const auto& tr : window) {
          const double az = std::atan2(tr.star.dot(f.col(1)), tr.star.dot(f.col(0)));
          const double phase = az - 0.5 * pi - rate * (tr.t_s - t_mid);
          c += std::cos(phase);
          s += std::sin(phase);
        }
        // The phase is measured in frame_about(axis), which fit_fixed_axis also uses.
        auto trial = fit_fixed_axis(window, axis, std::atan2(s, c), rate, t_mid, side);
        if (trial.ok && (!fit.ok || trial.rms < fit.rms)) fit = trial;
      }
      if (!fit.ok || fit.rms > 2 * degree) continue;
    } else {
      // The previous spin's frame differs from this one's by the re-centring; carry the phase
      // through the star azimuths instead: refit with the phase from the circular mean.
      const Eigen::Matrix3d f = frame_about(last.axis);
      double c = 0, s = 0;
      for (const auto& tr : window) {
        const double az = std::atan2(tr.star.dot(f.col(1)), tr.star.dot(f.col(0)));
        const double phase = az - 0.5 * pi - last.rate * (tr.t_s - t_mid);
        c += std::cos(phase);
        s += std::sin(phase);
      }
      fit = fit_fixed_axis(window, last.axis, std::atan2(s, c), last.rate, t_mid, side);
      if (!fit.ok || fit.rms > 2 * degree) continue;
    }
    spins.push_back(fit);
    last = fit;
  }
  out.windows = spins.size();
  if (spins.size() < 4) {
    out.why =
        fmt::format("only {} spins gave a spin axis; the attitude needs at least 4", spins.size());
    return out;
  }

  // C: the mean axis; then CRA and rho of each spin's axis about it, CRA unwrapped in time.
  Eigen::Vector3d c_mean = Eigen::Vector3d::Zero();
  for (const auto& s : spins) c_mean += s.axis;
  c_mean.normalize();
  const Eigen::Matrix3d r_ik = physics::coning_frame(c_mean);
  std::vector<double> t, cra, rho;
  double previous = 0;
  for (const auto& s : spins) {
    const Eigen::Vector3d z = r_ik.transpose() * s.axis;
    // z_B^K = (-sin rho sin CRA, sin rho cos CRA, cos rho)
    double angle = std::atan2(-z.x(), z.y());
    if (!t.empty()) angle = previous + wrap_pi(angle - previous);
    previous = angle;
    t.push_back(s.t_mid);
    cra.push_back(angle);
    rho.push_back(physics::angle_between(s.axis, c_mean));
  }
  const auto [cra_ref, omega_c] = robust_line(t, cra, out.t_ref, 1 * degree);
  const double rho_ref = median(rho);
  const double rate_app = median([&] {
    std::vector<double> r;
    for (const auto& s : spins) r.push_back(s.rate);
    return r;
  }());

  physics::ConingAttitude a;
  a.t_ref_s = out.t_ref;
  const auto radec = geo::radec_of(c_mean);
  a.coning_center_ra_ref = radec.right_ascension;
  a.coning_center_de_ref = radec.declination;
  a.coning_angle_ref = rho_ref;
  a.coning_rotation_ref = wrap_pi(cra_ref);
  a.coning_rate = omega_c;
  // The apparent rate is about omega_s + omega_c cos rho.
  const double omega_s = rate_app - omega_c * std::cos(rho_ref);
  a.spin_rate_coefficients = {omega_s};

  // SRA from every transit: az(s^P) - pi/2, unwrapped against omega_s, then a line.
  std::vector<double> ts, sra;
  double unwrapped = 0, t_previous = 0;
  bool started = false;
  for (const auto& tr : transits) {
    const auto angles = a.angles(tr.t_s);
    const Eigen::Vector3d q =
        (a.coning_to_inertial(tr.t_s) * physics::precessing_to_coning(angles)).transpose() *
        tr.star;
    const double value = std::atan2(q.y(), q.x()) - 0.5 * pi;
    if (!started) {
      unwrapped = value;
      started = true;
    } else {
      const double predicted = unwrapped + omega_s * (tr.t_s - t_previous);
      const double jump = wrap_pi(value - predicted);
      if (std::abs(jump) > 10 * degree) continue;  // a misidentified pulse: keep the chain
      unwrapped = predicted + jump;
    }
    t_previous = tr.t_s;
    ts.push_back(tr.t_s);
    sra.push_back(unwrapped);
  }
  const auto [sra_ref, omega_s_line] = robust_line(ts, sra, out.t_ref, 0.05 * degree);
  a.spin_rotation_ref = wrap_pi(sra_ref);
  a.spin_rate_coefficients = {omega_s_line};

  physics::SlitSensor sensor = options.sensor;
  out.p = to_parameters(a, sensor, options.spin_degree);
  out.ok = true;
  return out;
}

namespace {

// One transit's residual in sigmas: the cross-slit angle over its rate (held at the value of
// the pass's start, so residual and Jacobian agree) over the timing sigma. One residual per
// block, so that the robust loss acts on each transit.
class TransitCost final : public ceres::CostFunction {
 public:
  TransitCost(const Transit& transit, double t_ref, int n, double scale)
      : transit_(transit), t_ref_(t_ref), n_(n), scale_(scale) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(n);
  }
  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    double* gradient = jacobians && jacobians[0] ? jacobians[0] : nullptr;
    const auto e =
        evaluate_cross_slit(parameters[0], n_, t_ref_, transit_.star, transit_.t_s, gradient);
    residuals[0] = e.angle * scale_;
    if (gradient)
      for (int k = 0; k < n_; ++k) gradient[k] *= scale_;
    return true;
  }

 private:
  const Transit& transit_;
  double t_ref_;
  int n_;
  double scale_;  // 1 / (rate sigma)
};

// The same residuals for a group of transits in one block: after rejection no robust loss is
// needed, and a few thousand blocks cost Ceres far less than 300,000.
class TransitGroupCost final : public ceres::CostFunction {
 public:
  TransitGroupCost(std::span<const Transit> transits,
                   std::vector<std::size_t> members,
                   std::vector<double> scales,
                   double t_ref,
                   int n)
      : transits_(transits),
        members_(std::move(members)),
        scales_(std::move(scales)),
        t_ref_(t_ref),
        n_(n) {
    set_num_residuals(int(members_.size()));
    mutable_parameter_block_sizes()->push_back(n);
  }
  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    double* jacobian = jacobians && jacobians[0] ? jacobians[0] : nullptr;
    for (std::size_t k = 0; k < members_.size(); ++k) {
      const auto& tr = transits_[members_[k]];
      double* row = jacobian ? jacobian + k * std::size_t(n_) : nullptr;  // row-major
      const auto e = evaluate_cross_slit(parameters[0], n_, t_ref_, tr.star, tr.t_s, row);
      residuals[k] = e.angle * scales_[k];
      if (row)
        for (int c = 0; c < n_; ++c) row[c] *= scales_[k];
    }
    return true;
  }

 private:
  std::span<const Transit> transits_;
  std::vector<std::size_t> members_;
  std::vector<double> scales_;
  double t_ref_;
  int n_;
};

// Signed rate of the cross-slit angle at each transit for parameters p (rad/s).
std::vector<double> cross_rates(std::span<const Transit> transits,
                                const Eigen::VectorXd& p,
                                double t_ref) {
  std::vector<double> rates(transits.size());
  for (std::size_t i = 0; i < transits.size(); ++i)
    rates[i] = evaluate_cross_slit(p.data(), int(p.size()), t_ref, transits[i].star,
                                   transits[i].t_s, nullptr)
                   .rate;
  return rates;
}

// Normal matrix, its cluster "meat" and the residual sum over the used transits, for the free
// parameters, with residuals in sigmas.
struct Normal {
  Eigen::MatrixXd information, meat;
  Eigen::MatrixXd jackknife;  // delete-one-star covariance (CR3), see covariances()
  Eigen::MatrixXd offsets;    // random star offsets with pooled variances, see accumulate()
  Eigen::VectorXd gradient;   // J^T r
  double chi2 = 0;
  std::size_t n = 0, clusters = 0;
};

Normal accumulate(std::span<const Transit> transits,
                  const std::vector<char>& used,
                  const std::vector<double>& rates,
                  const Eigen::VectorXd& p,
                  double t_ref,
                  const std::vector<int>& free) {
  const int n = int(p.size());
  const auto m = Eigen::Index(free.size());
  Normal out;
  out.information = Eigen::MatrixXd::Zero(m, m);
  out.meat = Eigen::MatrixXd::Zero(m, m);
  out.gradient = Eigen::VectorXd::Zero(m);
  std::map<std::int64_t, Eigen::VectorXd> score;
  std::map<std::int64_t, Eigen::MatrixXd> star_information;
  // Per star, for the offset model (see below): transits, sum of sigmas and of 1 / sigma, and
  // for every basis function f_l of the shared error (an offset: f = 1; cos CRA, sin CRA and
  // t made the sigmas of CRA, SRA and omega_s two to three times their spread over 20
  // simulated skies): sum f_l f_k,
  // sum f_l r, sum f_l j (the Jacobian rows) and sum f_l j / sigma.
  constexpr int L = 1;
  struct StarSums {
    double n = 0, sigma = 0, inverse_sigma = 0;
    Eigen::Matrix<double, L, L> ff = Eigen::Matrix<double, L, L>::Zero();
    Eigen::Matrix<double, L, 1> fr = Eigen::Matrix<double, L, 1>::Zero();
    Eigen::MatrixXd fj, fj_per_sigma;  // L x m
  };
  std::map<std::int64_t, StarSums> sums;
  std::vector<double> slopes(static_cast<std::size_t>(n));
  Eigen::VectorXd j(m);
  for (std::size_t i = 0; i < transits.size(); ++i) {
    if (!used[i]) continue;
    const auto e =
        evaluate_cross_slit(p.data(), n, t_ref, transits[i].star, transits[i].t_s, slopes.data());
    const double scale = 1.0 / (rates[i] * transits[i].sigma_s);
    const double r = e.angle * scale;
    for (Eigen::Index k = 0; k < m; ++k) j[k] = slopes[std::size_t(free[std::size_t(k)])] * scale;
    out.information.noalias() += j * j.transpose();
    auto [it, inserted] = score.try_emplace(transits[i].star_id, Eigen::VectorXd::Zero(m));
    it->second.noalias() += j * r;
    auto [jt, fresh] =
        star_information.try_emplace(transits[i].star_id, Eigen::MatrixXd::Zero(m, m));
    jt->second.noalias() += j * j.transpose();
    auto [kt, first] = sums.try_emplace(transits[i].star_id);
    auto& x = kt->second;
    if (first) {
      x.fj = Eigen::MatrixXd::Zero(L, m);
      x.fj_per_sigma = Eigen::MatrixXd::Zero(L, m);
    }
    const Eigen::Matrix<double, L, 1> f = Eigen::Matrix<double, L, 1>::Ones();
    x.n += 1;
    x.sigma += transits[i].sigma_s;
    x.inverse_sigma += 1 / transits[i].sigma_s;
    x.ff.noalias() += f * f.transpose();
    x.fr.noalias() += f * r;
    x.fj.noalias() += f * j.transpose();
    x.fj_per_sigma.noalias() += f * (j.transpose() / transits[i].sigma_s);
    out.gradient.noalias() += j * r;
    out.chi2 += r * r;
    ++out.n;
  }
  for (const auto& [id, u] : score) out.meat.noalias() += u * u.transpose();
  out.clusters = score.size();
  // The delete-one-star jackknife: leaving star g out moves the solution by about
  // (H - H_g)^-1 u_g. Unlike the plain sandwich it is not biased low for a parameter that a
  // few stars dominate (the fit has already absorbed part of their shared errors).
  out.jackknife = Eigen::MatrixXd::Zero(m, m);
  std::vector<Eigen::VectorXd> shifts;
  if (out.clusters > 1) {
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(m);
    for (const auto& [id, u] : score) {
      const Eigen::MatrixXd rest = out.information - star_information.at(id);
      Eigen::VectorXd d = rest.ldlt().solve(u);
      if (!d.allFinite()) d = Eigen::VectorXd::Zero(m);
      mean += d;
      shifts.push_back(std::move(d));
    }
    mean /= double(shifts.size());
    for (const auto& d : shifts) out.jackknife.noalias() += (d - mean) * (d - mean).transpose();
    const double g = double(out.clusters);
    out.jackknife *= (g - 1) / g;
  }

  // Random star errors. The delete-one-star jackknife rests on the spread of a few shifts
  // when a few bright stars carry a parameter (Deneb, Vega, Arcturus: their sigma_t is 50
  // times a V 4 star's), and then it is often several times too small. Instead: every star's
  // transits share an error sum_l b_gl f_l(t) (s), here an offset (f = 1: faint neighbours
  // under the blend threshold, the detector's timing bias for the star's width and
  // brightness). b_gl has variance (k_l sigma_g)^2, sigma_g the star's mean timing sigma,
  // with k_l^2 pooled over stars of like sigma and estimated from each star's cross-validated
  // coefficients (its transits' residuals under the fit without the star, so that a dominant
  // star's error is not hidden by the fit's absorbing it). The meat is then
  // s^2 H + sum_g sum_l k_l^2 a_gl a_gl^T with a_gl = sum_i j_i f_l(t_i) sigma_g / sigma_i.
  out.offsets = Eigen::MatrixXd::Zero(m, m);
  if (out.clusters > 1 && out.n > L * out.clusters) {
    struct Star {
      double sigma = 0, scale = 0;
      Eigen::Matrix<double, L, 1> b2, noise;  // squared coefficients, their noise-only part
      Eigen::MatrixXd a;                      // L x m
    };
    std::vector<Star> stars;
    double within = out.chi2;  // chi^2 minus what the per-star basis fits take
    std::size_t k = 0;
    for (const auto& [id, u] : score) {
      const auto& x = sums.at(id);
      const Eigen::VectorXd& d = shifts[k++];
      Star star;
      star.sigma = x.sigma / x.n;
      star.scale = star.sigma * x.inverse_sigma / x.n;  // mean of sigma_g / sigma_i
      // ff is diagonal-dominant and tiny (L x L): a plain inverse, with a floor.
      Eigen::Matrix<double, L, L> inverse = Eigen::Matrix<double, L, L>::Zero();
      for (int l = 0; l < L; ++l) inverse(l, l) = 1.0 / std::max(x.ff(l, l), 1.0);
      const Eigen::Matrix<double, L, 1> fr_cv = x.fr + x.fj * d;
      const Eigen::Matrix<double, L, 1> b = inverse * fr_cv;
      star.b2 = b.cwiseProduct(b);
      star.noise = inverse.diagonal();
      star.a = x.fj_per_sigma * star.sigma;
      within -= x.fr.dot(inverse * x.fr);
      stars.push_back(std::move(star));
    }
    const double s2 =
        std::max(0.0, within) / std::max(1.0, double(out.n) - double(L * out.clusters));
    for (auto& star : stars) star.noise *= s2;
    // Classes of like sigma, at least 16 stars each.
    std::vector<std::size_t> order(stars.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return stars[a].sigma < stars[b].sigma; });
    const std::size_t classes =
        std::max<std::size_t>(1, std::min<std::size_t>(8, stars.size() / 16));
    out.offsets = s2 * out.information;
    for (std::size_t c = 0; c < classes; ++c) {
      const std::size_t lo = c * stars.size() / classes, hi = (c + 1) * stars.size() / classes;
      // Robust (a misidentified or half-blended star has coefficients of many sigmas): the
      // median of b^2 is 0.455 times its variance for a normal b.
      double norm = 0;
      for (std::size_t q = lo; q < hi; ++q) norm += stars[order[q]].scale * stars[order[q]].scale;
      norm /= double(hi - lo);
      for (int l = 0; l < L; ++l) {
        std::vector<double> b2, noise;
        for (std::size_t q = lo; q < hi; ++q) {
          b2.push_back(stars[order[q]].b2[l]);
          noise.push_back(stars[order[q]].noise[l]);
        }
        const double k2 =
            norm > 0 ? std::max(0.0, (median(b2) / 0.455 - median(noise)) / norm) : 0.0;
        for (std::size_t q = lo; q < hi; ++q) {
          const Eigen::VectorXd a = stars[order[q]].a.row(l).transpose();
          out.offsets.noalias() += k2 * a * a.transpose();
        }
      }
    }
  }
  return out;
}

// Covariances of the free parameters, embedded in the full parameter size (zero elsewhere).
void covariances(const Normal& normal,
                 const std::vector<int>& free,
                 int n,
                 CovarianceModel model,
                 Eigen::MatrixXd* reported,
                 Eigen::MatrixXd* independent) {
  const auto m = Eigen::Index(free.size());
  const Eigen::MatrixXd bread = normal.information.ldlt().solve(Eigen::MatrixXd::Identity(m, m));
  const double dof = std::max(1.0, double(normal.n) - double(m));
  const Eigen::MatrixXd plain = bread * (normal.chi2 / dof);
  // Grouped by star: the delete-one-star jackknife (the cluster-robust sandwich with the
  // leverage correction, CR3). The residuals are in sigmas, so no further scale.
  const double g = double(normal.clusters);
  const Eigen::MatrixXd& sandwich = normal.jackknife;
  // Too few stars to estimate the between-star scatter: fall back to independent transits.
  const bool clusters_usable = g >= 2.0 * double(m);
  // The star-offset model and the jackknife each miss what the other sees (the model: a
  // star's error that changes along the flight in a way its basis lacks; the jackknife: the
  // spread of a few dominant stars' shifts). Report the smallest matrix above both: the
  // jackknife plus the positive part of the difference.
  Eigen::MatrixXd offsets = bread * normal.offsets * bread;
  {
    const Eigen::MatrixXd difference = offsets - sandwich;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(0.5 *
                                                          (difference + difference.transpose()));
    const Eigen::VectorXd positive = solver.eigenvalues().cwiseMax(0.0);
    offsets = sandwich +
              solver.eigenvectors() * positive.asDiagonal() * solver.eigenvectors().transpose();
  }
  const Eigen::MatrixXd& chosen = model == CovarianceModel::independent || !clusters_usable ? plain
                                  : model == CovarianceModel::star_offsets ? offsets
                                                                           : sandwich;
  *reported = Eigen::MatrixXd::Zero(n, n);
  *independent = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index a = 0; a < m; ++a)
    for (Eigen::Index b = 0; b < m; ++b) {
      (*reported)(free[std::size_t(a)], free[std::size_t(b)]) = chosen(a, b);
      (*independent)(free[std::size_t(a)], free[std::size_t(b)]) = plain(a, b);
    }
}

}  // namespace

namespace {

ceres::Solver::Options solver_options(const FitOptions& options) {
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver.max_num_iterations = options.max_iterations;
  // A relative cost change of 1e-8 is a chi^2 change of about 0.003 over 300,000 transits:
  // far below what moves a parameter by a tenth of its sigma.
  solver.function_tolerance = 1e-8;
  solver.parameter_tolerance = 1e-10;
  solver.gradient_tolerance = 1e-14;
  solver.logging_type = ceres::SILENT;
  solver.num_threads = options.threads;
  return solver;
}

// Every transit's cross-slit rate (rad/s) and residual in sigmas, in one pass.
struct Evaluation {
  std::vector<double> rates, normalised;
};
Evaluation evaluate_all(std::span<const Transit> transits, const Eigen::VectorXd& p, double t_ref) {
  Evaluation out;
  out.rates.resize(transits.size());
  out.normalised.resize(transits.size());
  for (std::size_t i = 0; i < transits.size(); ++i) {
    const auto e = evaluate_cross_slit(p.data(), int(p.size()), t_ref, transits[i].star,
                                       transits[i].t_s, nullptr);
    out.rates[i] = e.rate;
    out.normalised[i] = e.angle / e.rate / transits[i].sigma_s;
  }
  return out;
}

// Keeps the transits within `limit` sigmas; returns how many changed.
std::size_t select(const std::vector<double>& normalised,
                   const std::vector<double>& rates,
                   double limit,
                   std::vector<char>& used) {
  std::size_t changed = 0;
  for (std::size_t i = 0; i < normalised.size(); ++i) {
    const char keep = std::abs(normalised[i]) < limit && std::abs(rates[i]) > 0 ? 1 : 0;
    changed += keep != used[i];
    used[i] = keep;
  }
  return changed;
}

double robust_scale_of(const std::vector<double>& normalised, const std::vector<char>& used) {
  std::vector<double> magnitudes;
  for (std::size_t i = 0; i < normalised.size(); ++i)
    if (used[i]) magnitudes.push_back(std::abs(normalised[i]));
  return 1.4826 * median(std::move(magnitudes));
}

}  // namespace

FitResult fit_attitude(std::span<const Transit> transits, const FitOptions& options) {
  FitResult result;
  const auto clock = std::chrono::steady_clock::now();
  result.start = bootstrap_attitude(transits, options);
  result.seconds_bootstrap = seconds_since(clock);
  result.residual_s.assign(transits.size(), std::numeric_limits<double>::quiet_NaN());
  result.used.assign(transits.size(), 0);
  if (!result.start.ok) {
    result.why = result.start.why;
    return result;
  }
  const auto fit_clock = std::chrono::steady_clock::now();
  const double t_ref = result.start.t_ref;
  result.t_ref = t_ref;
  Eigen::VectorXd p = result.start.p;
  const int n = int(p.size());
  std::vector<int> fixed;
  if (!options.fit_eta) fixed.push_back(index::eta);
  if (!options.fit_tilt) fixed.push_back(index::tilt);
  std::vector<int> free;
  for (int k = 0; k < n; ++k)
    if (std::find(fixed.begin(), fixed.end(), k) == fixed.end()) free.push_back(k);
  result.free.assign(std::size_t(n), false);
  for (const int k : free) result.free[std::size_t(k)] = true;
  auto solver = solver_options(options);
  std::optional<larmor::plugin::StopCallback> stop;
  if (options.context != nullptr) {
    stop.emplace(*options.context);
    solver.callbacks.push_back(&*stop);
  }
  const auto stopped = [&] {
    if (options.context == nullptr || !options.context->stop_requested()) return false;
    result.why = "stopped at the host's request";
    return true;
  };

  // 1. Gross outliers under the coarse attitude (misidentified pulses are off by degrees,
  //    thousands of sigmas) leave before any fit.
  std::vector<char> used(transits.size(), 1);
  auto evaluation = evaluate_all(transits, p, t_ref);
  const auto& rates = evaluation.rates;
  select(evaluation.normalised, rates,
         20 * std::max(robust_scale_of(evaluation.normalised, used), 1.0), used);

  // 2. A robust fit (Huber loss, one block per transit) on an even subsample of at most
  //    40,000 transits brings the coarse attitude to the optimum's neighbourhood cheaply.
  const std::size_t kept = std::size_t(std::count(used.begin(), used.end(), 1));
  const std::size_t stride = std::max<std::size_t>(1, (kept + 39999) / 40000);
  {
    ceres::HuberLoss huber(options.huber_sigmas);
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    std::size_t blocks = 0, seen = 0;
    for (std::size_t i = 0; i < transits.size(); ++i) {
      if (!used[i] || seen++ % stride != 0) continue;
      problem.AddResidualBlock(
          new TransitCost(transits[i], t_ref, n, 1.0 / (rates[i] * transits[i].sigma_s)), &huber,
          p.data());
      ++blocks;
    }
    if (blocks < std::size_t(n) + 10) {
      result.why = fmt::format("{} transits left for {} parameters", blocks, n);
      return result;
    }
    if (!fixed.empty()) problem.SetManifold(p.data(), new ceres::SubsetManifold(n, fixed));
    auto coarse = solver;
    coarse.initial_trust_region_radius = 1e8;
    ceres::Solver::Summary summary;
    ceres::Solve(coarse, &problem, &summary);
    if (stopped()) return result;
    result.iterations += int(summary.iterations.size());
    if (!summary.IsSolutionUsable() || !p.allFinite()) {
      result.why = fmt::format("the attitude fit failed: {}", summary.message);
      return result;
    }
  }

  // 3. Reject beyond reject_sigmas robust sigmas, fit every remaining transit by plain least
  //    squares (the covariance's assumption), and repeat until the selection settles.
  const std::vector<char> all(transits.size(), 1);
  for (int pass = 0;; ++pass) {
    if (stopped()) return result;
    evaluation = evaluate_all(transits, p, t_ref);
    auto previous = used;
    std::fill(used.begin(), used.end(), 1);
    result.robust_scale = robust_scale_of(evaluation.normalised, all);
    select(evaluation.normalised, rates,
           options.reject_sigmas * std::max(result.robust_scale, 1e-12), used);
    // Settled (or out of passes): `evaluation` is at the final p, for the covariance.
    if ((pass > 0 && used == previous) || pass == options.max_passes) break;
    ceres::Problem problem;
    constexpr std::size_t group = 256;
    std::vector<std::size_t> members;
    std::vector<double> scales;
    std::size_t total = 0;
    const auto flush = [&] {
      if (members.empty()) return;
      problem.AddResidualBlock(
          new TransitGroupCost(transits, std::move(members), std::move(scales), t_ref, n), nullptr,
          p.data());
      members.clear();
      scales.clear();
    };
    for (std::size_t i = 0; i < transits.size(); ++i) {
      if (!used[i]) continue;
      members.push_back(i);
      scales.push_back(1.0 / (rates[i] * transits[i].sigma_s));
      ++total;
      if (members.size() == group) flush();
    }
    flush();
    if (total < std::size_t(n) + 10) {
      result.why = fmt::format("{} transits left for {} parameters", total, n);
      return result;
    }
    if (!fixed.empty()) problem.SetManifold(p.data(), new ceres::SubsetManifold(n, fixed));
    // Near the optimum the model is almost linear: start as Gauss-Newton (the default LM
    // damping crawls along the weak CRA - SRA direction for several iterations).
    auto near = solver;
    near.initial_trust_region_radius = 1e14;
    ceres::Solver::Summary summary;
    ceres::Solve(near, &problem, &summary);
    if (stopped()) return result;
    result.iterations += int(summary.iterations.size());
    result.passes = pass + 1;
    if (!summary.IsSolutionUsable() || !p.allFinite()) {
      result.why = fmt::format("the attitude fit failed: {}", summary.message);
      return result;
    }
  }
  result.seconds_fit = seconds_since(fit_clock);

  // The transit times alone cannot tell the attitude from its mirror image (the body turned by
  // 180 deg about x_B, with the spin reversed): only the field of view can. The fitted
  // attitude must put the stars it fits on the slit's side, within its length.
  {
    const auto sensor = to_sensor(p, options.sensor);
    const auto attitude = to_attitude(p, t_ref);
    std::size_t seen = 0, checked = 0;
    auto wide = sensor;
    wide.field_of_view += 4 * degree;
    for (std::size_t i = 0; i < transits.size();
         i += std::max<std::size_t>(1, transits.size() / 2000)) {
      if (!used[i]) continue;
      ++checked;
      seen += wide.sees(attitude.body_to_inertial(transits[i].t_s).transpose() * transits[i].star);
    }
    if (checked == 0 || double(seen) < 0.9 * double(checked)) {
      result.why = fmt::format(
          "the fitted attitude puts only {} of {} checked transits in the field of view (the "
          "mirror solution, or eta {:.2f} deg and fov {:.2f} deg are not this sensor's)",
          seen, checked, sensor.optical_axis_angle / degree, sensor.field_of_view / degree);
      return result;
    }
  }

  const auto covariance_clock = std::chrono::steady_clock::now();
  const auto normal = accumulate(transits, used, rates, p, t_ref, free);
  covariances(normal, free, n, options.covariance, &result.covariance,
              &result.covariance_independent);
  result.seconds_covariance = seconds_since(covariance_clock);
  // observed minus fitted: the model crosses at t - angle / rate.
  for (std::size_t i = 0; i < transits.size(); ++i)
    result.residual_s[i] = evaluation.normalised[i] * transits[i].sigma_s;
  result.used = used;
  result.n_used = normal.n;
  result.n_rejected = transits.size() - normal.n;
  result.n_stars = normal.clusters;
  result.chi2_per_dof = normal.chi2 / std::max(1.0, double(normal.n) - double(free.size()));
  result.p = p;
  result.ok = true;
  return result;
}

Estimate linear_estimate(const Eigen::VectorXd& p,
                         const Eigen::MatrixXd& covariance,
                         const Eigen::VectorXd& gradient) {
  return {gradient.dot(p), std::sqrt(std::max(0.0, gradient.dot(covariance * gradient)))};
}

namespace gradient {
namespace {
Eigen::VectorXd unit(int n, int k, double value = 1.0) {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
  g[k] = value;
  return g;
}
}  // namespace
namespace {
// The gradient of a parameter that is linear in time: value(t_ref) + rate (t - t_ref).
Eigen::VectorXd linear_in_time(int n, int value, int rate, double dt) {
  auto g = unit(n, value);
  g[rate] = dt;
  return g;
}
}  // namespace
Eigen::VectorXd ra_c(int n, double t_ref, double t) {
  return linear_in_time(n, index::ra, index::ra_rate, t - t_ref);
}
Eigen::VectorXd de_c(int n, double t_ref, double t) {
  return linear_in_time(n, index::de, index::de_rate, t - t_ref);
}
Eigen::VectorXd rho(int n, double t_ref, double t) {
  return linear_in_time(n, index::rho, index::rho_rate, t - t_ref);
}
Eigen::VectorXd cra(int n, double t_ref, double t) {
  return linear_in_time(n, index::cra, index::omega_c, t - t_ref);
}
Eigen::VectorXd sra(int n, double t_ref, double t) {
  auto g = unit(n, index::sra);
  const double dt = t - t_ref;
  for (int i = 0; index::spin + i < n; ++i) g[index::spin + i] = std::pow(dt, i + 1) / (i + 1);
  return g;
}
Eigen::VectorXd cra_plus_sra(int n, double t_ref, double t) {
  return cra(n, t_ref, t) + sra(n, t_ref, t);
}
Eigen::VectorXd omega_s(int n, double t_ref, double t) {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
  for (int i = 0; index::spin + i < n; ++i) g[index::spin + i] = std::pow(t - t_ref, i);
  return g;
}
Eigen::VectorXd omega_c(int n) {
  return unit(n, index::omega_c);
}
Eigen::VectorXd rho_rate(int n) {
  return unit(n, index::rho_rate);
}
}  // namespace gradient

std::vector<HistoryWindow> fit_history(std::span<const Transit> transits,
                                       const FitResult& batch,
                                       const FitOptions& options,
                                       double window_s) {
  std::vector<HistoryWindow> out;
  if (!batch.ok || transits.empty() || !(window_s > 0)) return out;
  const int n = int(batch.p.size());
  // omega_c stays at the batch value: within one coning period it trades against omega_s
  // (their sum is what a window fixes when rho is small), and it is constant for a
  // torque-free body.
  const std::vector<int> free{index::ra,  index::de,  index::rho,
                              index::cra, index::sra, index::spin};
  std::vector<double> times;
  for (std::size_t i = 0; i < transits.size(); ++i)
    if (batch.used[i]) times.push_back(transits[i].t_s);
  if (times.empty()) return out;
  const double t_first = times.front(), t_last = times.back();
  const auto count =
      std::max<std::size_t>(1, std::size_t(std::floor((t_last - t_first) / window_s)));
  const double length = (t_last - t_first) / double(count);
  for (std::size_t w = 0; w < count; ++w) {
    HistoryWindow row;
    row.t_begin_s = t_first + double(w) * length;
    row.t_end_s = w + 1 == count ? t_last + 1e-9 : row.t_begin_s + length;
    row.t_s = 0.5 * (row.t_begin_s + row.t_end_s);
    // The window's transits (the input is in time order).
    const auto by_time = [](const Transit& tr, double t) { return tr.t_s < t; };
    const auto first =
        std::size_t(std::lower_bound(transits.begin(), transits.end(), row.t_begin_s, by_time) -
                    transits.begin());
    const auto last =
        std::size_t(std::lower_bound(transits.begin(), transits.end(), row.t_end_s, by_time) -
                    transits.begin());
    const auto window = transits.subspan(first, last - first);
    const std::vector<char> used(batch.used.begin() + std::ptrdiff_t(first),
                                 batch.used.begin() + std::ptrdiff_t(last));
    Eigen::VectorXd p = rereference_matrix(n, batch.t_ref, row.t_s) * batch.p;
    const auto rates = cross_rates(window, p, row.t_s);
    // One Gauss-Newton step from the batch solution (the window's model is nearly linear
    // about it), then the covariance there.
    Normal normal = accumulate(window, used, rates, p, row.t_s, free);
    if (normal.n < 3 * free.size()) continue;
    const Eigen::VectorXd step = -normal.information.ldlt().solve(normal.gradient);
    if (!step.allFinite()) continue;
    for (std::size_t k = 0; k < free.size(); ++k) p[free[k]] += step[Eigen::Index(k)];
    normal = accumulate(window, used, rates, p, row.t_s, free);
    Eigen::MatrixXd independent;
    covariances(normal, free, n, options.covariance, &row.covariance, &independent);
    row.p = p;
    row.transits = normal.n;
    out.push_back(std::move(row));
  }
  return out;
}

}  // namespace larmor::starsensor::attitude
