// The joint calibration and spin-axis fit of one science zone (see calibration_fit.hpp for the
// frames, the sensor model and the convention ph_1 = 0).
//
// 1. The usable samples (finite counts and field, a non-zero field, increasing time).
// 2. The start, from the data alone:
//    - a common gain from |counts| against |B_model|;
//    - per axis, a regression of the counts on |B| cos(psi), |B| sin(psi) and a slow cubic in
//      time (psi: the apparent phase of `apparent`): the spin-modulated part sweeps a plane in
//      sensor coordinates whose normal is the spin axis there (the field turns clockwise about
//      the spin axis in the body, so the normal's sign follows), hence th_i and ph_i; the
//      per-axis modulation amplitudes refine the gains (three passes);
//    - per spin, the field component along that axis against |B_model| gives the angle theta
//      between the axis and the field; the spin axis in I is the least-squares center of those
//      cones about the model field (larmor/physics/cone.hpp, tail convention u = -B/|B|,
//      theta_c = pi - theta). The mirror images about the tails' great circle fit almost
//      equally well: every minimum is a start, and the fit with the lowest cost is kept;
//    - the phase: at an upward zero crossing of sensor axis k, the body azimuth of the field
//      is ph_k + 90 deg, so phi = beta - ph_k - 90 deg (beta: the field's azimuth about s in
//      S); the inertial rate omega = 2 pi / apparent period + d beta / dt (the apparent phase
//      is phi - beta; omega > 0 is a right-handed turn about s).
// 3. Ceres, residuals counts_i/G_i - O_i - n_i.B_B in nT per sample (weighted by G_i / G_ref,i,
//    see SampleResidual), analytic derivatives. Per start: the calibration and the phase with
//    the axis held, then everything, both on every few samples without a loss (to walk in from
//    the rough start), then all samples with the soft-L1 loss (the auroral currents). The spin
//    axis is two tangent-plane angles about the current estimate, re-centred after each solve.
//    The lowest cost wins; a second minimum (axis > 2 deg away) within ambiguity_cost_margin
//    of it leaves the axis undetermined (the mirror solution the field along the axis cannot
//    exclude when it changes too little against the offsets and the unmodelled fields).
// 4. The covariance: Ceres' (J^T J)^-1 of the robust problem with the gauge fixed by ph_1 = 0,
//    times the robust-weighted residual variance s^2 and times the residual's integrated
//    autocorrelation time tau (in samples, of the residual despun into S, where the model
//    error along the orbit is slow): the effective number of independent samples is n / tau.
//    This is exact for white residuals and keeps slow, correlated model error (which the fit
//    cannot tell from a wrong axis or gain) from passing as thousands of independent samples.
#include "calibration_fit.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

#include "larmor/physics/cone.hpp"
#include "larmor/stats.hpp"

namespace larmor_fluxgate {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kRadPerDeg = kPi / 180;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline double value_of(double x) {
  return x;
}
template <typename T, int N>
double value_of(const ceres::Jet<T, N>& x) {
  return x.a;
}

// Columns x, y, z of S in I for a spin axis of any length (the header's definition).
template <typename T>
Eigen::Matrix<T, 3, 3> spin_frame_of(const Eigen::Matrix<T, 3, 1>& axis) {
  using std::sqrt;
  const Eigen::Matrix<T, 3, 1> z = axis / sqrt(axis.dot(axis));
  Eigen::Matrix<T, 3, 1> x = Eigen::Matrix<T, 3, 1>::UnitZ().cross(z);
  if (value_of(sqrt(x.dot(x))) < 1e-6) x = Eigen::Matrix<T, 3, 1>::UnitX().cross(z);
  x /= sqrt(x.dot(x));
  Eigen::Matrix<T, 3, 3> frame;
  frame.col(0) = x;
  frame.col(1) = z.cross(x);
  frame.col(2) = z;
  return frame;
}

template <typename T>
Eigen::Matrix<T, 3, 1> sensor_direction(const T& polar, const T& azimuth) {
  using std::cos;
  using std::sin;
  return {sin(polar) * cos(azimuth), sin(polar) * sin(azimuth), cos(polar)};
}

// The spin axis as two angles in the tangent plane at `center`: s = unit(center + a e1 + b e2),
// e1 = unit(Z_I x center) (east-like), e2 = center x e1 (north-like).
struct AxisTangentPlane {
  Eigen::Vector3d center = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX();
  Eigen::Vector3d e2 = Eigen::Vector3d::UnitY();
  void recentre(const Eigen::Vector3d& axis) {
    const Eigen::Matrix3d frame = spin_frame_of<double>(axis);
    center = frame.col(2);
    e1 = frame.col(0);
    e2 = frame.col(1);
  }
  template <typename T>
  Eigen::Matrix<T, 3, 1> axis(const T* tangent) const {
    return center.cast<T>() + tangent[0] * e1.cast<T>() + tangent[1] * e2.cast<T>();
  }
};

// Every fitted quantity, in the units Ceres sees (angles in rad).
struct Parameters {
  std::array<double, 3> gains{};            // counts/nT
  std::array<double, 3> reference_gains{};  // the residuals' fixed scale (SampleResidual)
  std::array<double, 3> offsets{};          // nT
  std::array<double, 3> polar{};            // th_i, rad
  std::array<double, 2> azimuth{};          // ph_2, ph_3, rad (ph_1 = 0)
  std::array<double, 2> tangent{};          // spin axis about plane.center, rad
  // phi = phase[0] + phase[1] tau + phase[2] tau^2, tau = (t - t_ref) / time_scale: the three
  // terms have derivatives of one size (phi0 in rad, omega T and alpha T^2 / 2 in rad), which
  // keeps the normal matrix well conditioned for the covariance.
  std::array<double, 3> phase{};
  double time_scale = 1;  // s
  AxisTangentPlane plane;

  [[nodiscard]] Eigen::Vector3d spin_axis() const {
    return plane.axis(tangent.data()).normalized();
  }
  void recentre() {
    plane.recentre(spin_axis());
    tangent = {0, 0};
  }
  [[nodiscard]] SensorCalibration calibration() const {
    SensorCalibration c;
    for (int i = 0; i < 3; ++i) {
      c.gain_counts_per_nT[i] = gains[i];
      c.offset_nT[i] = offsets[i];
      c.polar_deg[i] = polar[i] / kRadPerDeg;
    }
    c.azimuth_deg = {0, azimuth[0] / kRadPerDeg, azimuth[1] / kRadPerDeg};
    return c;
  }
  [[nodiscard]] double phase_at(double dt) const {
    const double tau = dt / time_scale;
    return phase[0] + phase[1] * tau + phase[2] * tau * tau;
  }
  [[nodiscard]] double rate() const { return phase[1] / time_scale; }
  [[nodiscard]] double acceleration() const { return 2 * phase[2] / (time_scale * time_scale); }
  void set_phase(double phi0, double omega, double alpha) {
    phase = {phi0, omega * time_scale, 0.5 * alpha * time_scale * time_scale};
  }
};

struct Sample {
  double dt = 0;   // t - t_ref, s
  double tau = 0;  // dt / Parameters::time_scale
  Eigen::Vector3d counts;
  Eigen::Vector3d field_inertial_nT;
};

// (counts_i - G_i (n_i . B_B + O_i)) / G_ref_i, nT: the residual counts_i / G_i - O_i - n_i . B_B
// weighted by G_i / G_ref_i, with G_ref the gains of the previous solve held fixed. Dividing the
// noisy counts by the fitted gain itself would let the fit shrink the noise by inflating a
// weakly determined gain (a bias growing as the noise variance: 2 % in G3 at 2 nT noise when
// the field along that axis changes little).
struct SampleResidual {
  const Sample* sample;
  const AxisTangentPlane* plane;
  const std::array<double, 3>* reference_gains;

  template <typename T>
  bool operator()(const T* gains,
                  const T* offsets,
                  const T* polar,
                  const T* azimuth,
                  const T* tangent,
                  const T* phase,
                  T* residual) const {
    using std::cos;
    using std::sin;
    const Eigen::Matrix<T, 3, 3> frame = spin_frame_of<T>(plane->axis(tangent));
    const Eigen::Matrix<T, 3, 1> field_spin =
        frame.transpose() * sample->field_inertial_nT.cast<T>();
    const double tau = sample->tau;
    const T phi = phase[0] + phase[1] * tau + phase[2] * (tau * tau);
    const T c = cos(phi), s = sin(phi);
    const Eigen::Matrix<T, 3, 1> field_body(c * field_spin[0] + s * field_spin[1],
                                            -s * field_spin[0] + c * field_spin[1], field_spin[2]);
    const T azimuths[3] = {T(0), azimuth[0], azimuth[1]};
    for (int i = 0; i < 3; ++i)
      residual[i] =
          (T(sample->counts[i]) -
           gains[i] * (offsets[i] + sensor_direction<T>(polar[i], azimuths[i]).dot(field_body))) /
          (*reference_gains)[static_cast<std::size_t>(i)];
    return true;
  }
};

Eigen::Matrix3d sensor_matrix(const SensorCalibration& calibration) {
  Eigen::Matrix3d n;
  for (int i = 0; i < 3; ++i)
    n.row(i) = sensor_direction<double>(calibration.polar_deg[i] * kRadPerDeg,
                                        calibration.azimuth_deg[i] * kRadPerDeg)
                   .transpose();
  return n;
}

Eigen::Vector3d residual_of(const Parameters& p, const Sample& sample) {
  Eigen::Vector3d r;
  SampleResidual{&sample, &p.plane, &p.gains}(p.gains.data(), p.offsets.data(), p.polar.data(),
                                              p.azimuth.data(), p.tangent.data(), p.phase.data(),
                                              r.data());
  return r;
}

// What every sample's residual shares at one evaluation point, computed once per point (a
// Ceres EvaluationCallback): the rotation I -> S and its derivatives by the two tangent angles,
// and the sensor directions with their derivatives by th_i and ph_i.
class SharedTerms : public ceres::EvaluationCallback {
 public:
  explicit SharedTerms(const Parameters& p) : p_(p) { update(); }
  void PrepareForEvaluation(bool, bool new_evaluation_point) override {
    if (new_evaluation_point) update();
  }
  Eigen::Matrix3d to_spin;                   // R_IS^T
  std::array<Eigen::Matrix3d, 2> d_to_spin;  // d R_IS^T / d tangent_j
  std::array<Eigen::Vector3d, 3> direction, d_polar, d_azimuth;

 private:
  void update() {
    using Jet = ceres::Jet<double, 2>;
    const Jet tangent[2] = {Jet(p_.tangent[0], 0), Jet(p_.tangent[1], 1)};
    const Eigen::Matrix<Jet, 3, 3> frame = spin_frame_of<Jet>(p_.plane.axis(tangent));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        to_spin(r, c) = frame(c, r).a;
        d_to_spin[0](r, c) = frame(c, r).v[0];
        d_to_spin[1](r, c) = frame(c, r).v[1];
      }
    const double azimuths[3] = {0, p_.azimuth[0], p_.azimuth[1]};
    for (std::size_t i = 0; i < 3; ++i) {
      const double th = p_.polar[i], ph = azimuths[i];
      direction[i] = sensor_direction<double>(th, ph);
      d_polar[i] = {std::cos(th) * std::cos(ph), std::cos(th) * std::sin(ph), -std::sin(th)};
      d_azimuth[i] = {-std::sin(th) * std::sin(ph), std::sin(th) * std::cos(ph), 0};
    }
  }
  const Parameters& p_;
};

// SampleResidual with analytic derivatives (the same residual; the autodiff version stays the
// definition that residual_of evaluates).
class AnalyticSampleResidual : public ceres::SizedCostFunction<3, 3, 3, 3, 2, 2, 3> {
 public:
  AnalyticSampleResidual(const Sample& sample,
                         const SharedTerms& shared,
                         const std::array<double, 3>& reference_gains)
      : sample_(sample), shared_(shared), reference_gains_(reference_gains) {}

  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    const double* gains = parameters[0];
    const double* offsets = parameters[1];
    const double* phase = parameters[5];
    const Eigen::Vector3d v = shared_.to_spin * sample_.field_inertial_nT;
    const double tau = sample_.tau;
    const double phi = phase[0] + phase[1] * tau + phase[2] * tau * tau;
    const double c = std::cos(phi), s = std::sin(phi);
    const Eigen::Vector3d body(c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]);
    const Eigen::Vector3d body_by_phi(-s * v[0] + c * v[1], -c * v[0] - s * v[1], 0);
    std::array<double, 3> scale{};  // d residual_i / d (n_i . B_B)
    for (std::size_t i = 0; i < 3; ++i) {
      const double along = shared_.direction[i].dot(body);
      residuals[i] =
          (sample_.counts[static_cast<Eigen::Index>(i)] - gains[i] * (offsets[i] + along)) /
          reference_gains_[i];
      scale[i] = -gains[i] / reference_gains_[i];
      if (jacobians != nullptr && jacobians[0] != nullptr) {
        for (std::size_t j = 0; j < 3; ++j) jacobians[0][3 * i + j] = 0;
        jacobians[0][4 * i] = -(offsets[i] + along) / reference_gains_[i];
      }
    }
    if (jacobians == nullptr) return true;
    if (jacobians[1] != nullptr) {
      std::fill(jacobians[1], jacobians[1] + 9, 0.0);
      for (std::size_t i = 0; i < 3; ++i) jacobians[1][4 * i] = scale[i];
    }
    if (jacobians[2] != nullptr) {
      std::fill(jacobians[2], jacobians[2] + 9, 0.0);
      for (std::size_t i = 0; i < 3; ++i)
        jacobians[2][4 * i] = scale[i] * shared_.d_polar[i].dot(body);
    }
    if (jacobians[3] != nullptr) {
      std::fill(jacobians[3], jacobians[3] + 6, 0.0);
      jacobians[3][2] = scale[1] * shared_.d_azimuth[1].dot(body);
      jacobians[3][5] = scale[2] * shared_.d_azimuth[2].dot(body);
    }
    if (jacobians[4] != nullptr) {
      for (std::size_t j = 0; j < 2; ++j) {
        const Eigen::Vector3d w = shared_.d_to_spin[j] * sample_.field_inertial_nT;
        const Eigen::Vector3d body_by_tangent(c * w[0] + s * w[1], -s * w[0] + c * w[1], w[2]);
        for (std::size_t i = 0; i < 3; ++i)
          jacobians[4][2 * i + j] = scale[i] * shared_.direction[i].dot(body_by_tangent);
      }
    }
    if (jacobians[5] != nullptr) {
      const double powers[3] = {1, tau, tau * tau};
      for (std::size_t i = 0; i < 3; ++i) {
        const double along_by_phi = scale[i] * shared_.direction[i].dot(body_by_phi);
        for (std::size_t k = 0; k < 3; ++k) jacobians[5][3 * i + k] = along_by_phi * powers[k];
      }
    }
    return true;
  }

 private:
  const Sample& sample_;
  const SharedTerms& shared_;
  const std::array<double, 3>& reference_gains_;
};

double wrap_two_pi(double angle) {
  angle = std::fmod(angle, 2 * kPi);
  return angle < 0 ? angle + 2 * kPi : angle;
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// ---------------------------------------------------------------------------------------------
// The start.

struct SensorStart {
  std::array<double, 3> gains{};
  Eigen::Vector3d spin_axis_sensor = Eigen::Vector3d::UnitZ();  // unit, sensor coordinates
};

// Regression of each axis on |B| cos psi, |B| sin psi and a cubic in time; returns the in-plane
// amplitude vectors P (cos) and Q (sin) in sensor coordinates (units of |B|).
std::pair<Eigen::Vector3d, Eigen::Vector3d> spin_modulation(const std::vector<Sample>& samples,
                                                            const std::vector<double>& psi,
                                                            const std::array<double, 3>& gains) {
  const auto n = static_cast<Eigen::Index>(samples.size());
  const double half_span = std::max(0.5 * (samples.back().dt - samples.front().dt), 1e-9);
  const double mid = 0.5 * (samples.back().dt + samples.front().dt);
  Eigen::MatrixXd design(n, 6);
  Eigen::MatrixXd values(n, 3);
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto& sample = samples[static_cast<std::size_t>(k)];
    const double b = sample.field_inertial_nT.norm();
    const double tau = (sample.dt - mid) / half_span;
    design.row(k) << b * std::cos(psi[static_cast<std::size_t>(k)]),
        b * std::sin(psi[static_cast<std::size_t>(k)]), 1, tau, tau * tau, tau * tau * tau;
    for (int i = 0; i < 3; ++i)
      values(k, i) = sample.counts[i] / gains[static_cast<std::size_t>(i)];
  }
  const Eigen::MatrixXd coefficients = design.colPivHouseholderQr().solve(values);
  return {coefficients.row(0).transpose(), coefficients.row(1).transpose()};
}

std::optional<SensorStart> sensor_start(const std::vector<Sample>& samples,
                                        const std::vector<double>& psi,
                                        std::string& why) {
  std::vector<double> ratio;
  ratio.reserve(samples.size());
  for (const auto& s : samples) ratio.push_back(s.counts.norm() / s.field_inertial_nT.norm());
  const double common_gain = larmor::stats::median(ratio);
  if (!(common_gain > 0)) {
    why = "the raw |counts| are zero: no gain can be estimated";
    return std::nullopt;
  }
  SensorStart start;
  start.gains = {common_gain, common_gain, common_gain};
  for (int pass = 0; pass < 3; ++pass) {
    const auto [cos_part, sin_part] = spin_modulation(samples, psi, start.gains);
    const Eigen::Vector3d normal = cos_part.cross(sin_part);
    if (!(normal.norm() > 1e-6)) {
      why = "no spin modulation in the counts: the sweep plane is undefined";
      return std::nullopt;
    }
    // psi increases with time and the field turns clockwise about s in the body.
    start.spin_axis_sensor = -normal.normalized();
    // Relative gains from the modulation amplitude over sin th_i (axes nearly along the spin
    // axis carry no modulation: they keep the median relative gain).
    std::array<double, 3> relative{};
    std::vector<double> determined;
    for (int i = 0; i < 3; ++i) {
      const double sin_polar = Eigen::Vector3d::Unit(i).cross(start.spin_axis_sensor).norm();
      const double amplitude = std::hypot(cos_part[i], sin_part[i]);
      relative[static_cast<std::size_t>(i)] = sin_polar > 0.3 ? amplitude / sin_polar : kNaN;
      if (sin_polar > 0.3) determined.push_back(relative[static_cast<std::size_t>(i)]);
    }
    if (determined.empty()) {
      why = "no sensor axis carries the spin modulation";
      return std::nullopt;
    }
    const double typical = larmor::stats::median(determined);
    std::array<double, 3> gains{};
    for (std::size_t i = 0; i < 3; ++i)
      gains[i] = start.gains[i] * (std::isfinite(relative[i]) ? relative[i] : typical);
    // The common scale: |counts / G| = |B| in the median.
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const auto& c = samples[k].counts;
      ratio[k] = Eigen::Vector3d(c[0] / gains[0], c[1] / gains[1], c[2] / gains[2]).norm() /
                 samples[k].field_inertial_nT.norm();
    }
    const double scale = larmor::stats::median(ratio);
    for (auto& g : gains) g *= scale;
    start.gains = gains;
  }
  return start;
}

// Per spin: the cone of the spin axis about the model field tail.
std::vector<larmor::physics::ConeSample> spin_cones(const std::vector<Sample>& samples,
                                                    const std::vector<double>& psi,
                                                    const SensorStart& sensor,
                                                    double samples_per_spin) {
  std::vector<larmor::physics::ConeSample> cones;
  std::size_t begin = 0;
  while (begin < samples.size()) {
    const double spin_index = std::floor(psi[begin] / (2 * kPi));
    std::size_t end = begin;
    while (end < samples.size() && std::floor(psi[end] / (2 * kPi)) == spin_index) ++end;
    const auto count = static_cast<Eigen::Index>(end - begin);
    if (static_cast<double>(count) >= std::max(8.0, 0.6 * samples_per_spin)) {
      // par = c0 + a cos psi + b sin psi: c0 is the field along the axis, free of leakage.
      Eigen::MatrixXd design(count, 3);
      Eigen::VectorXd along(count);
      Eigen::Vector3d field_sum = Eigen::Vector3d::Zero();
      for (Eigen::Index j = 0; j < count; ++j) {
        const auto k = begin + static_cast<std::size_t>(j);
        const auto& c = samples[k].counts;
        const Eigen::Vector3d v(c[0] / sensor.gains[0], c[1] / sensor.gains[1],
                                c[2] / sensor.gains[2]);
        design.row(j) << 1, std::cos(psi[k]), std::sin(psi[k]);
        along[j] = v.dot(sensor.spin_axis_sensor);
        field_sum += samples[k].field_inertial_nT;
      }
      const Eigen::Vector3d coefficients = design.colPivHouseholderQr().solve(along);
      const Eigen::Vector3d field = field_sum / static_cast<double>(count);
      const double cos_theta = std::clamp(coefficients[0] / field.norm(), -1.0, 1.0);
      cones.push_back({0.5 * (samples[begin].dt + samples[end - 1].dt), kPi - std::acos(cos_theta),
                       -field.normalized()});
    }
    begin = end;
  }
  return cones;
}

// The spin-axis candidates in I: every minimum of the cone least squares.
std::vector<Eigen::Vector3d> axis_candidates(
    const std::vector<larmor::physics::ConeSample>& cones) {
  namespace ph = larmor::physics;
  std::vector<Eigen::Vector3d> candidates;
  if (cones.size() < 3) return candidates;
  const ph::ConeSample& first = cones.front();
  const ph::ConeSample* farthest = &cones.back();
  for (const auto& c : cones)
    if (angle_between(c.tail, first.tail) > angle_between(farthest->tail, first.tail))
      farthest = &c;
  std::vector<Eigen::Vector3d> starts;
  if (angle_between(first.tail, farthest->tail) > 1e-4) {
    const auto cones12 =
        ph::intersect_cones(first.tail, farthest->tail, first.theta_c, farthest->theta_c);
    starts = ph::center_starting_points(first.tail, farthest->tail, cones12);
  }
  if (starts.empty()) {
    // The field direction does not turn: the axis is only known on a cone; any point of it.
    const Eigen::Vector3d side = spin_frame_of<double>(first.tail).col(0);
    starts.push_back(std::cos(first.theta_c) * first.tail + std::sin(first.theta_c) * side);
  }
  try {
    for (const auto& minimum : ph::fit_coning_center(cones, first.t_s, starts, false))
      candidates.push_back(minimum.track.at(first.t_s));
  } catch (const std::exception&) {
    candidates = starts;  // a singular cone problem: start from the geometric points
  }
  return candidates;
}

// Field azimuth about `axis` in S at every sample, unwrapped.
std::vector<double> field_azimuths(const std::vector<Sample>& samples,
                                   const Eigen::Vector3d& axis) {
  const Eigen::Matrix3d frame = spin_frame_of<double>(axis);
  std::vector<double> beta(samples.size());
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const Eigen::Vector3d b = frame.transpose() * samples[k].field_inertial_nT;
    beta[k] = std::atan2(b[1], b[0]);
    if (k > 0) beta[k] = beta[k - 1] + std::remainder(beta[k] - beta[k - 1], 2 * kPi);
  }
  return beta;
}

double slope(const std::vector<Sample>& samples, const std::vector<double>& values) {
  double mean_t = 0, mean_v = 0;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    mean_t += samples[k].dt;
    mean_v += values[k];
  }
  mean_t /= static_cast<double>(samples.size());
  mean_v /= static_cast<double>(samples.size());
  double stt = 0, stv = 0;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    stt += (samples[k].dt - mean_t) * (samples[k].dt - mean_t);
    stv += (samples[k].dt - mean_t) * (values[k] - mean_v);
  }
  return stt > 0 ? stv / stt : 0;
}

// The value of `values` at dt by linear interpolation (the nearest end outside the samples).
double interpolate(const std::vector<Sample>& samples,
                   const std::vector<double>& values,
                   double dt) {
  const auto after = std::lower_bound(samples.begin(), samples.end(), dt,
                                      [](const Sample& s, double t) { return s.dt < t; });
  if (after == samples.begin()) return values.front();
  if (after == samples.end()) return values.back();
  const auto k = static_cast<std::size_t>(after - samples.begin());
  const double w = (dt - samples[k - 1].dt) / (samples[k].dt - samples[k - 1].dt);
  return (1 - w) * values[k - 1] + w * values[k];
}

Parameters start_parameters(const std::vector<Sample>& samples,
                            const SensorStart& sensor,
                            const Eigen::Vector3d& axis_inertial,
                            const ApparentSpin& apparent,
                            double time_scale) {
  Parameters p;
  p.time_scale = time_scale;
  p.gains = sensor.gains;
  p.offsets = {0, 0, 0};
  const Eigen::Vector3d& s = sensor.spin_axis_sensor;
  // Body x: sensor axis 1 projected on the spin plane (ph_1 = 0).
  Eigen::Vector3d body_x = Eigen::Vector3d::UnitX() - s.x() * s;
  if (body_x.norm() < 1e-6) body_x = Eigen::Vector3d::UnitY() - s.y() * s;
  body_x.normalize();
  const Eigen::Vector3d body_y = s.cross(body_x);
  std::array<double, 3> azimuth{};
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(i);
    p.polar[static_cast<std::size_t>(i)] = std::acos(std::clamp(e.dot(s), -1.0, 1.0));
    azimuth[static_cast<std::size_t>(i)] = std::atan2(e.dot(body_y), e.dot(body_x));
  }
  p.azimuth = {azimuth[1], azimuth[2]};
  p.plane.recentre(axis_inertial);
  p.tangent = {0, 0};

  const std::vector<double> beta = field_azimuths(samples, axis_inertial);
  const double beta_rate = slope(samples, beta);
  const double omega = 2 * kPi / apparent.period_s + beta_rate;
  const double crossing_dt = apparent.upward_crossing_s - apparent.t_ref_s;
  const int axis = std::clamp(apparent.axis, 0, 2);
  const double phi_crossing =
      interpolate(samples, beta, crossing_dt) - azimuth[static_cast<std::size_t>(axis)] - kPi / 2;
  p.set_phase(wrap_two_pi(phi_crossing - omega * crossing_dt), omega, 0);
  return p;
}

// ---------------------------------------------------------------------------------------------
// The solves.

struct SolveResult {
  double cost = 0;
  int iterations = 0;
  bool usable = false;
  std::string message;
};

void add_residuals(ceres::Problem& problem,
                   Parameters& p,
                   const SharedTerms& shared,
                   const std::vector<Sample>& samples,
                   std::size_t stride,
                   double loss_scale,
                   const FitOptions& options,
                   bool hold_axis = false) {
  for (std::size_t k = 0; k < samples.size(); k += stride) {
    auto* cost = new AnalyticSampleResidual(samples[k], shared, p.reference_gains);
    problem.AddResidualBlock(cost, loss_scale > 0 ? new ceres::SoftLOneLoss(loss_scale) : nullptr,
                             p.gains.data(), p.offsets.data(), p.polar.data(), p.azimuth.data(),
                             p.tangent.data(), p.phase.data());
  }
  if (!options.fit_non_orthogonality) {
    problem.SetParameterBlockConstant(p.polar.data());
    problem.SetParameterBlockConstant(p.azimuth.data());
  }
  if (hold_axis) problem.SetParameterBlockConstant(p.tangent.data());
  if (options.phase_degree < 2)
    problem.SetManifold(p.phase.data(), new ceres::SubsetManifold(3, {2}));
  for (int i = 0; i < 3; ++i) problem.SetParameterLowerBound(p.gains.data(), i, 1e-12);
}

SolveResult solve(Parameters& p,
                  const std::vector<Sample>& samples,
                  std::size_t stride,
                  double loss_scale,
                  const FitOptions& options,
                  bool hold_axis = false) {
  p.reference_gains = p.gains;
  SharedTerms shared(p);
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &shared;
  ceres::Problem problem(problem_options);
  add_residuals(problem, p, shared, samples, stride, loss_scale, options, hold_axis);
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = 1e-12;
  solver.parameter_tolerance = 1e-12;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  SolveResult result;
  result.cost = summary.final_cost;
  result.iterations = static_cast<int>(summary.iterations.size());
  result.usable = summary.IsSolutionUsable() && std::isfinite(summary.final_cost);
  result.message = summary.message;
  p.recentre();
  return result;
}

// Integrated autocorrelation time (samples) of a multi-component series, with Sokal's
// automatic window (the smallest W with W >= 5 tau(W)).
double integrated_autocorrelation(const std::vector<Eigen::Vector3d>& series) {
  const std::size_t n = series.size();
  if (n < 10) return 1;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : series) mean += v;
  mean /= static_cast<double>(n);
  auto autocovariance = [&](std::size_t lag) {
    double sum = 0;
    for (std::size_t k = 0; k + lag < n; ++k) sum += (series[k] - mean).dot(series[k + lag] - mean);
    return sum / static_cast<double>(n);
  };
  const double variance = autocovariance(0);
  if (!(variance > 0)) return 1;
  double tau = 1;
  for (std::size_t lag = 1; lag < n / 2; ++lag) {
    tau += 2 * autocovariance(lag) / variance;
    if (static_cast<double>(lag) >= 5 * tau) break;
  }
  return std::max(tau, 1.0);
}

}  // namespace

// ---------------------------------------------------------------------------------------------

Eigen::Matrix3d spin_frame(const Eigen::Vector3d& spin_axis) {
  return spin_frame_of<double>(spin_axis);
}

Eigen::Vector3d predicted_counts(const SensorCalibration& calibration,
                                 const Eigen::Vector3d& spin_axis,
                                 double phase_rad,
                                 const Eigen::Vector3d& field_inertial_nT) {
  const Eigen::Vector3d field_spin = spin_frame(spin_axis).transpose() * field_inertial_nT;
  const Eigen::Vector3d field_body =
      Eigen::AngleAxisd(phase_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix().transpose() *
      field_spin;
  const Eigen::Vector3d along = sensor_matrix(calibration) * field_body;
  Eigen::Vector3d counts;
  for (int i = 0; i < 3; ++i)
    counts[i] = calibration.gain_counts_per_nT[static_cast<std::size_t>(i)] *
                (along[i] + calibration.offset_nT[static_cast<std::size_t>(i)]);
  return counts;
}

Eigen::Vector3d calibrated_field_body(const SensorCalibration& calibration,
                                      const Eigen::Vector3d& counts) {
  Eigen::Vector3d along;
  for (int i = 0; i < 3; ++i)
    along[i] = counts[i] / calibration.gain_counts_per_nT[static_cast<std::size_t>(i)] -
               calibration.offset_nT[static_cast<std::size_t>(i)];
  return sensor_matrix(calibration).partialPivLu().solve(along);
}

ZoneFit fit_zone(const ZoneSamples& zone, const ApparentSpin& apparent, const FitOptions& options) {
  ZoneFit fit;
  fit.t_ref_s = apparent.t_ref_s;
  try {
    // 1. Usable samples.
    std::vector<Sample> samples;
    const std::size_t n_in = std::min({zone.t_s.size(), zone.counts.size(), zone.model_nT.size()});
    samples.reserve(n_in);
    for (std::size_t k = 0; k < n_in; ++k) {
      const bool finite =
          std::isfinite(zone.t_s[k]) && zone.counts[k].allFinite() && zone.model_nT[k].allFinite();
      const bool ordered = samples.empty() || zone.t_s[k] - apparent.t_ref_s > samples.back().dt;
      if (!finite || !ordered || !(zone.model_nT[k].norm() > 0)) continue;
      samples.push_back({zone.t_s[k] - apparent.t_ref_s, 0, zone.counts[k], zone.model_nT[k]});
    }
    fit.samples_used = static_cast<int>(samples.size());
    fit.samples_excluded = static_cast<int>(
        std::max({zone.t_s.size(), zone.counts.size(), zone.model_nT.size()}) - samples.size());
    if (std::cmp_less(samples.size(), std::max(options.min_samples, 20))) {
      fit.reason = fmt::format("{} usable samples ({} excluded), fewer than the {} needed",
                               samples.size(), fit.samples_excluded, options.min_samples);
      return fit;
    }
    if (!(apparent.period_s > 0) || !std::isfinite(apparent.period_s) ||
        !std::isfinite(apparent.upward_crossing_s) || !std::isfinite(apparent.t_ref_s)) {
      fit.reason = "no apparent spin period: the zero crossings gave none";
      return fit;
    }
    const double span = samples.back().dt - samples.front().dt;
    const double time_scale =
        std::max({std::abs(samples.front().dt), std::abs(samples.back().dt), 1e-3});
    for (auto& sample : samples) sample.tau = sample.dt / time_scale;
    const double samples_per_spin =
        static_cast<double>(samples.size()) * apparent.period_s / std::max(span, 1e-9);

    // 2. The start.
    std::vector<double> psi(samples.size());
    for (std::size_t k = 0; k < samples.size(); ++k)
      psi[k] = 2 * kPi * (samples[k].dt + apparent.t_ref_s - apparent.upward_crossing_s) /
               apparent.period_s;
    std::string why;
    const auto sensor = sensor_start(samples, psi, why);
    if (!sensor) {
      fit.reason = why;
      return fit;
    }
    const auto cones = spin_cones(samples, psi, *sensor, samples_per_spin);
    const auto candidates = axis_candidates(cones);
    if (candidates.empty()) {
      fit.reason =
          fmt::format("only {} complete spins: no cone fit for the spin axis", cones.size());
      return fit;
    }
    fit.start_candidates = static_cast<int>(candidates.size());

    // 3. The fits, one per start; the lowest cost wins.
    const std::size_t stride = std::max<std::size_t>(1, samples.size() / 1200);
    std::optional<Parameters> best;
    SolveResult best_result;
    std::vector<std::pair<double, Eigen::Vector3d>> minima;  // cost, axis of every usable fit
    for (const auto& candidate : candidates) {
      Parameters p = start_parameters(samples, *sensor, candidate, apparent, time_scale);
      // The calibration and the phase first, with the axis held at the candidate: from the
      // rough start, a free axis walks into a worse minimum (seen on ELFIN-A's real zones).
      const SolveResult held = solve(p, samples, stride, 0, options, true);
      if (!held.usable) continue;
      SolveResult rough = solve(p, samples, stride, 0, options);
      if (!rough.usable) continue;
      rough.iterations += held.iterations;
      SolveResult fine = solve(p, samples, 1, options.loss_scale_nT, options);
      fine.iterations += rough.iterations;
      fit.iterations += fine.iterations;
      if (fine.usable) minima.emplace_back(fine.cost, p.spin_axis());
      if (fine.usable && (!best || fine.cost < best_result.cost)) {
        best = p;
        best_result = fine;
      }
    }
    if (!best) {
      fit.reason = "the least squares did not converge from any start: " + best_result.message;
      return fit;
    }
    Parameters& p = *best;
    // The runner-up: the lowest cost among the minima more than 2 deg from the best axis.
    for (const auto& [cost, axis] : minima)
      if (angle_between(axis, p.spin_axis()) > 2 * kRadPerDeg &&
          (fit.second_minimum_cost_ratio == 0 ||
           cost / best_result.cost < fit.second_minimum_cost_ratio)) {
        fit.second_minimum_cost_ratio = cost / best_result.cost;
        fit.second_minimum_angle_deg = angle_between(axis, p.spin_axis()) / kRadPerDeg;
      }
    fit.solved = true;
    fit.calibration = p.calibration();
    fit.spin_axis = p.spin_axis();
    fit.phase_rad = wrap_two_pi(p.phase[0]);
    fit.spin_rate_rad_s = p.rate();
    fit.spin_period_s = 2 * kPi / p.rate();
    fit.spin_acceleration_rad_s2 = p.acceleration();

    // Residuals and diagnostics.
    const Eigen::Matrix3d sensor_inverse = sensor_matrix(fit.calibration).inverse();
    double vector_ss = 0, magnitude_ss = 0, weighted_ss = 0;
    std::vector<Eigen::Vector3d> despun(samples.size());
    fit.magnitude_residual_nT.resize(samples.size());
    fit.axis_field_angle_min_deg = 180;
    const double loss2 = options.loss_scale_nT * options.loss_scale_nT;
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const Eigen::Vector3d r = residual_of(p, samples[k]);
      const double weight =
          options.loss_scale_nT > 0 ? 1 / std::sqrt(1 + r.squaredNorm() / loss2) : 1;
      vector_ss += r.squaredNorm();
      weighted_ss += weight * r.squaredNorm();
      const double phi = p.phase_at(samples[k].dt);
      despun[k] = Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitZ()) *
                  (sensor_inverse * (std::sqrt(weight) * r));
      const double dm = calibrated_field_body(fit.calibration, samples[k].counts).norm() -
                        samples[k].field_inertial_nT.norm();
      fit.magnitude_residual_nT[k] = dm;
      magnitude_ss += dm * dm;
      const double angle = angle_between(fit.spin_axis, samples[k].field_inertial_nT) / kRadPerDeg;
      fit.axis_field_angle_min_deg = std::min(fit.axis_field_angle_min_deg, angle);
      fit.axis_field_angle_max_deg = std::max(fit.axis_field_angle_max_deg, angle);
    }
    const double n = static_cast<double>(samples.size());
    fit.vector_residual_rms_nT = std::sqrt(vector_ss / n);
    fit.magnitude_residual_rms_nT = std::sqrt(magnitude_ss / n);
    // The largest angle between model field directions: a double sweep (farthest from the
    // first, then farthest from that one).
    auto farthest_from = [&](const Eigen::Vector3d& from) {
      double largest = 0;
      Eigen::Vector3d where = from;
      for (const auto& s : samples)
        if (const double a = angle_between(from, s.field_inertial_nT); a > largest) {
          largest = a;
          where = s.field_inertial_nT;
        }
      return std::pair{largest, where};
    };
    const auto [first_sweep, far_end] = farthest_from(samples.front().field_inertial_nT);
    fit.field_direction_change_deg =
        std::max(first_sweep, farthest_from(far_end).first) / kRadPerDeg;
    const std::vector<double> beta = field_azimuths(samples, fit.spin_axis);
    fit.field_azimuth_rate_rad_s = slope(samples, beta);

    // 4. The covariance.
    int free_parameters = 16;
    if (!options.fit_non_orthogonality) free_parameters -= 5;
    if (options.phase_degree < 2) free_parameters -= 1;
    fit.residual_sigma_nT = std::sqrt(weighted_ss / std::max(3 * n - free_parameters, 1.0));
    fit.residual_correlation_samples = integrated_autocorrelation(despun);
    fit.covariance_scale =
        fit.residual_sigma_nT * fit.residual_sigma_nT * fit.residual_correlation_samples;

    p.reference_gains = p.gains;
    SharedTerms shared(p);
    ceres::Problem::Options problem_options;
    problem_options.evaluation_callback = &shared;
    ceres::Problem problem(problem_options);
    add_residuals(problem, p, shared, samples, 1, options.loss_scale_nT, options);
    std::vector<const double*> blocks{p.gains.data(), p.offsets.data()};
    std::vector<std::string> names{"G1", "G2", "G3", "O1", "O2", "O3"};
    if (options.fit_non_orthogonality) {
      blocks.insert(blocks.end(), {p.polar.data(), p.azimuth.data()});
      names.insert(names.end(), {"th1", "th2", "th3", "ph2", "ph3"});
    }
    blocks.insert(blocks.end(), {p.tangent.data(), p.phase.data()});
    names.insert(names.end(), {"axis_e1", "axis_e2", "phi0", "omega", "alpha"});
    ceres::Covariance::Options covariance_options;
    covariance_options.algorithm_type = ceres::DENSE_SVD;
    covariance_options.min_reciprocal_condition_number = 1e-20;
    covariance_options.num_threads = 1;
    ceres::Covariance covariance(covariance_options);
    std::vector<std::pair<const double*, const double*>> pairs;
    for (std::size_t a = 0; a < blocks.size(); ++a)
      for (std::size_t b = a; b < blocks.size(); ++b) pairs.emplace_back(blocks[a], blocks[b]);
    const auto size = static_cast<Eigen::Index>(names.size());
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> full(size, size);
    if (!covariance.Compute(pairs, &problem) ||
        !covariance.GetCovarianceMatrix(blocks, full.data())) {
      fit.sigma_spin_axis_deg = std::numeric_limits<double>::infinity();
      fit.reason = fmt::format(
          "the normal matrix is singular: the spin axis and the calibration are undetermined "
          "(the model field turns {:.2f} deg in the zone, axis-field angle {:.1f}..{:.1f} deg)",
          fit.field_direction_change_deg, fit.axis_field_angle_min_deg,
          fit.axis_field_angle_max_deg);
      return fit;
    }
    // Back from the scaled phase terms to omega (rad/s) and alpha (rad/s^2).
    Eigen::VectorXd units = Eigen::VectorXd::Ones(size);
    units[size - 2] = 1 / p.time_scale;
    units[size - 1] = 2 / (p.time_scale * p.time_scale);
    Eigen::MatrixXd scaled =
        fit.covariance_scale * (units.asDiagonal() * full * units.asDiagonal());
    if (options.phase_degree < 2) {  // alpha is held at 0: drop its row and column
      scaled.conservativeResize(size - 1, size - 1);
      names.pop_back();
    }
    fit.covariance = scaled;
    fit.parameter_names = names;
    auto sigma_of = [&](const std::string& name) {
      const auto at = std::find(names.begin(), names.end(), name);
      if (at == names.end()) return 0.0;
      const auto i = at - names.begin();
      return std::sqrt(std::max(scaled(i, i), 0.0));
    };
    for (std::size_t i = 0; i < 3; ++i) {
      const auto axis = std::to_string(i + 1);
      fit.sigma.gain_counts_per_nT[i] = sigma_of("G" + axis);
      fit.sigma.offset_nT[i] = sigma_of("O" + axis);
      fit.sigma.polar_deg[i] = sigma_of("th" + axis) / kRadPerDeg;
    }
    fit.sigma.azimuth_deg = {0, sigma_of("ph2") / kRadPerDeg, sigma_of("ph3") / kRadPerDeg};
    const auto axis_at = std::find(names.begin(), names.end(), "axis_e1") - names.begin();
    const Eigen::Matrix2d axis_covariance = scaled.block<2, 2>(axis_at, axis_at);
    const double largest =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(axis_covariance).eigenvalues().maxCoeff();
    fit.sigma_spin_axis_deg = std::sqrt(std::max(largest, 0.0)) / kRadPerDeg;
    fit.sigma_spin_rate_rad_s = sigma_of("omega");
    fit.sigma_spin_period_s =
        2 * kPi * fit.sigma_spin_rate_rad_s / (fit.spin_rate_rad_s * fit.spin_rate_rad_s);
    fit.axis_determined = fit.sigma_spin_axis_deg <= options.max_axis_sigma_deg;
    const bool ambiguous = fit.second_minimum_cost_ratio > 0 &&
                           fit.second_minimum_cost_ratio < 1 + options.ambiguity_cost_margin;
    if (fit.axis_determined && ambiguous) {
      fit.axis_determined = false;
      fit.reason = fmt::format(
          "the spin axis is ambiguous: a second minimum {:.1f} deg away costs only {:.1f} % more "
          "(the field along the axis changes too little, axis-field angle {:.1f}..{:.1f} deg, to "
          "tell it from the offsets)",
          fit.second_minimum_angle_deg, 100 * (fit.second_minimum_cost_ratio - 1),
          fit.axis_field_angle_min_deg, fit.axis_field_angle_max_deg);
    } else if (!fit.axis_determined)
      fit.reason = fmt::format(
          "the spin axis is undetermined: sigma {:.3g} deg > {:.3g} deg (the model field turns "
          "{:.2f} deg in the zone, axis-field angle {:.1f}..{:.1f} deg)",
          fit.sigma_spin_axis_deg, options.max_axis_sigma_deg, fit.field_direction_change_deg,
          fit.axis_field_angle_min_deg, fit.axis_field_angle_max_deg);
    if (!(fit.spin_rate_rad_s > 0))
      fit.reason += (fit.reason.empty() ? "" : "; ") +
                    std::string("the fitted spin rate is not positive (a left-handed sensor?)");
  } catch (const std::exception& error) {
    fit.solved = false;
    fit.reason = std::string("the fit failed: ") + error.what();
  }
  return fit;
}

}  // namespace larmor_fluxgate
