// magnetometer.star_spin_phase: Delta phi_c with the star sensor's spin phase (physics.md sec.
// 4.5, "with independent spin phase"; thesis sec. 3.3.3), beside the magnetometer-only Delta
// phi_c of magnetometer.spin_phase at the same spins.
//
// The magnetometer alone must take SRA(T_n) from the model field (SRA = lambda - alpha_bias
// with lambda the model's azimuth), fit a smooth spin to it and call what the fit leaves
// Delta phi_c: slow current effects go into the spin polynomial and are lost. With the star
// sensor's attitude (starsensor.attitude's parameters: C(t), rho(t), CRA(t), SRA(t) from the
// omega_s polynomial) nothing is fitted: at each magnetometer maximum T_n the field's head is
// at the bias azimuth in the body, so its azimuth about z_B in the precessing frame P is
//   lambda(T_n) = SRA(T_n) + alpha_bias            (alpha_bias = 90 deg + psi0),
// and its angle from z_B is 180 deg - theta (theta, to the tail, from the per-spin inversion,
// tagged at the spin midpoint and interpolated to T_n). That is the field's direction in P,
// hence in I through the star attitude, hence its tail's azimuth phi_c(T_n) about the star
// sensor's C in K. Delta_phi_c_deg = phi_c(T_n) - phi_c(t_ref) is the total change (the
// thesis's Fig. 3-11 form); Delta_phi_c_corrected_deg also removes the normal, trajectory-
// driven change of the model field's phi_c about the same C (thesis eq. 3-24), as
// magnetometer.spin_phase's delta_phi_c_corrected_deg does.
//
// Timing (t_max_model, as in magnetometer.spin_phase and with its forward model,
// spin_phase.hpp): the peak of f = K |B^B + b^B| is not exactly at the azimuth match (the field
// turns in P within a spin; about 0.04 deg in 1978), and the data's t_max_s is the middle of the
// high half above f_ref. The exact forward model with the star attitude and the field as
// measured so far (direction from lambda and theta, magnitude Bg_nT, the model's rate) gives the
// model's own T_n; the field's azimuth is moved back by the apparent rate times (model T_n -
// data T_n), twice.
//
// The magnetometer-only columns come from the `spin_phase` input, matched by spin number and
// put to zero at this stage's t_ref_s by interpolation (so the two columns share a reference).
// When the star attitude is undetermined, or the flight has no star data, the table is empty,
// the quantities undetermined, and the run goes on.

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/flight/star_attitude_model.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/cone.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"
#include "number_list.hpp"
#include "spin_phase.hpp"

namespace larmor::magnetometer {

namespace star_phase {
inline constexpr IntegerColumn spin{"spin", "", "spin counter"};
inline constexpr RealColumn t_s{"t_s", "s", "payload time of the maximum T_n"};
inline constexpr RealColumn sra{"SRA_deg", "deg", "star sensor's SRA(T_n), unwrapped"};
inline constexpr RealColumn lambda{"lambda_deg", "deg",
                                   "azimuth of the field's head about z_B in P: SRA + "
                                   "alpha_bias, with the timing correction"};
inline constexpr RealColumn phi_c{"phi_c_deg", "deg",
                                  "azimuth of the field's tail about the star sensor's C in K"};
inline constexpr RealColumn model_phi_c{"model_phi_c_deg", "deg",
                                        "the model field tail's azimuth about the same C"};
inline constexpr RealColumn delta_phi_c{"Delta_phi_c_deg", "deg",
                                        "phi_c - phi_c(t_ref): star spin phase, total change"};
inline constexpr RealColumn delta_phi_c_corrected{
    "Delta_phi_c_corrected_deg", "deg",
    "the same beyond the model's normal change (thesis eq. 3-24)"};
inline constexpr RealColumn magnetometer_delta_phi_c{
    "magnetometer_Delta_phi_c_deg", "deg",
    "magnetometer-only Delta phi_c at the same spin (spin_phase's delta_phi_c_deg), zero at "
    "t_ref_s; empty where spin_phase has no such spin"};
inline constexpr RealColumn magnetometer_delta_phi_c_corrected{
    "magnetometer_Delta_phi_c_corrected_deg", "deg",
    "magnetometer-only, beyond the model (spin_phase's delta_phi_c_corrected_deg), zero at "
    "t_ref_s"};
inline constexpr RealColumn timing_correction{"timing_correction_deg", "deg",
                                              "lambda moved by the forward model of T_n"};

const Schema& schema() {
  static const Schema s{
      .name = "StarSpinPhase",
      .doc =
          "Delta phi_c with the star sensor's spin phase beside the magnetometer-only one, "
          "per magnetometer maximum (magnetometer.star_spin_phase)",
      .columns = {spin, t_s, sra, lambda, phi_c, model_phi_c, delta_phi_c, delta_phi_c_corrected,
                  magnetometer_delta_phi_c, magnetometer_delta_phi_c_corrected, timing_correction},
      .flags = {},
      .pass_through = false};
  return s;
}
}  // namespace star_phase

class StarSpinPhase final : public Stage {
 public:
  Input<PerSpinField> per_spin{
      this,
      "per_spin",
      "per-spin field (magnetometer.per_spin_elliptic): spin, t_max_s (T_n), t_mid_s and "
      "theta_deg (interpolated to T_n), period_s, Bg_nT (the timing model's magnitude)",
      {PerSpinField::spin, PerSpinField::t_max_s, PerSpinField::t_mid_s, PerSpinField::period_s,
       PerSpinField::theta_deg, PerSpinField::Bg_nT.optional()}};
  Input<StarAttitudeParameters> parameters{
      this, "parameters",
      "the star sensor's attitude (starsensor.attitude): C, rho, CRA, SRA at t_ref_s with "
      "their rates and the omega_s polynomial; no row when undetermined",
      star_coning_attitude_columns()};
  Input<larmor::SpinPhase> spin_phase{
      this,
      "spin_phase",
      "the magnetometer-only spin phase (magnetometer.spin_phase): its Delta phi_c per spin",
      {larmor::SpinPhase::spin, larmor::SpinPhase::t_max_s, larmor::SpinPhase::delta_phi_c,
       larmor::SpinPhase::delta_phi_c_corrected}};
  Input<FieldModel> model{this, "model", "geomagnetic field model (the normal change of phi_c)"};
  Input<Trajectory> trajectory{this, "trajectory", "payload track"};
  Input<FlightMeta> flight{this, "flight", "flight metadata (launch_utc, magnetometer K and bias)"};
  OptionalInput<TruthSpins> truth_spins{
      this,
      "truth_spins",
      "a simulator's truth (phi_c_deg at t_max_s): the truth of the Delta_phi_c quantities",
      {TruthSpins::t_max_s, TruthSpins::phi_c_deg}};

  Output<Table> star_spin_phase{this, "star_spin_phase",
                                "per maximum: Delta phi_c with the star sensor's spin phase, "
                                "and the magnetometer-only one beside it",
                                star_phase::schema()};
  Output<Quantities> quantities{
      this, "quantities",
      "Delta_phi_c at times_s with the star sensor's spin phase (source "
      "starsensor.star_spin_phase) and magnetometer-only (source magnetometer.spin_phase), "
      "undetermined without a star attitude"};

  Param<double> t_ref{this,
                      {.name = "t_ref_s",
                       .unit = "s",
                       .doc = "the time of Delta phi_c = 0",
                       .default_value = 200.0}};
  Param<std::string> times{
      this,
      {.name = "times_s",
       .doc = "times of the Delta_phi_c quantities (comma-separated seconds; default: before, "
              "between and after the 1978 sheets)",
       .default_value = "95, 170, 220"}};
  spin::PeakTimingParams peak{this};

  void run(StageContext& context) override;
};

namespace {

using larmor::units::degree;
constexpr double pi = std::numbers::pi;

// The reference time within the series' span (its nearer end outside it, as spin_phase does).
double reference_time_within(const std::vector<double>& t, double t_ref) {
  return t.empty() ? t_ref : std::clamp(t_ref, t.front(), t.back());
}

// Linear interpolation of y(t) at t_at over increasing t; NaN outside [t.front(), t.back()].
double interpolate(const std::vector<double>& t, const std::vector<double>& y, double t_at) {
  if (t.empty() || !(t_at >= t.front() && t_at <= t.back())) return no_value;
  if (t.size() == 1) return y.front();
  const auto k = std::clamp<std::size_t>(
      std::size_t(std::upper_bound(t.begin(), t.end(), t_at) - t.begin()), 1, t.size() - 1);
  const double s = (t_at - t[k - 1]) / (t[k] - t[k - 1]);
  return y[k - 1] + s * (y[k] - y[k - 1]);
}

}  // namespace

void StarSpinPhase::run(StageContext& context) {
  const auto& input = per_spin.get();
  const auto& track = trajectory.get();
  const auto& params = parameters.get();
  const auto quantity_times = plugins::number_list(times);

  // --- The magnetometer-only Delta phi_c and the truth, zero at t_ref -------------------------
  const auto& magnetometer_phase = spin_phase.get();
  std::vector<double> m_t, m_total, m_beyond;  // spin_phase's rows with increasing t_max_s
  std::map<std::int64_t, std::size_t> magnetometer_row;  // spin number -> index in m_t
  {
    const auto spin_numbers = magnetometer_phase[larmor::SpinPhase::spin];
    const auto t = magnetometer_phase[larmor::SpinPhase::t_max_s];
    const auto total = magnetometer_phase[larmor::SpinPhase::delta_phi_c];
    const auto beyond = magnetometer_phase[larmor::SpinPhase::delta_phi_c_corrected];
    for (std::size_t i = 0; i < magnetometer_phase.rows(); ++i) {
      if (!std::isfinite(t[i]) || (!m_t.empty() && t[i] <= m_t.back())) continue;
      magnetometer_row[spin_numbers[i]] = m_t.size();
      m_t.push_back(t[i]);
      m_total.push_back(total[i]);
      m_beyond.push_back(beyond[i]);
    }
    const double total_ref = interpolate(m_t, m_total, reference_time_within(m_t, t_ref()));
    const double beyond_ref = interpolate(m_t, m_beyond, reference_time_within(m_t, t_ref()));
    for (auto& v : m_total) v -= total_ref;
    for (auto& v : m_beyond) v -= beyond_ref;
  }
  std::vector<double> truth_t, truth_phi;  // unwrapped phi_c of the truth, deg
  if (const auto* truth = truth_spins.get(); truth && truth->rows() > 0) {
    const auto tt = (*truth)[TruthSpins::t_max_s];
    const auto tp = (*truth)[TruthSpins::phi_c_deg];
    for (std::size_t i = 0; i < truth->rows(); ++i) {
      if (!std::isfinite(tt[i]) || !std::isfinite(tp[i])) continue;
      if (!truth_t.empty() && tt[i] <= truth_t.back()) continue;
      truth_t.push_back(tt[i]);
      truth_phi.push_back(truth_phi.empty()
                              ? tp[i]
                              : truth_phi.back() + std::remainder(tp[i] - truth_phi.back(), 360.0));
    }
  }
  const double truth_ref = interpolate(truth_t, truth_phi, reference_time_within(truth_t, t_ref()));
  // Delta_phi_c at the times from one series (NaN values: undetermined). The magnetometer-only
  // rows name the method they come from, so the comparison pairs them with the star's.
  QuantitiesBuilder rows("starsensor.star_spin_phase");
  const auto add_rows = [&](const char* source, const std::vector<double>& t,
                            const std::vector<double>& values) {
    for (double at : quantity_times) {
      QuantityRow row;
      row.quantity = "Delta_phi_c";
      row.unit = "deg";
      row.t_s = at;
      row.source = source;
      row.truth = interpolate(truth_t, truth_phi, at) - truth_ref;
      row.value = interpolate(t, values, at);
      if (std::isnan(row.value)) row.status = quantity_status::undetermined;
      rows.add(row);
    }
  };

  // --- Without a star attitude: an empty table, undetermined star rows --------------------
  const auto status_it = params.metadata.find("status");
  const std::string status =
      status_it != params.metadata.end() ? status_it->second : std::string(star_status::identified);
  const auto attitude =
      status == star_status::identified ? star_coning_attitude(params) : std::nullopt;
  const auto put_undetermined = [&](const std::string& why) {
    context.info("{}: no Delta phi_c with the star sensor's spin phase", why);
    namespace c = star_phase;
    auto table = star_spin_phase.make();
    table->set(c::spin, {});
    for (const auto& key : {c::t_s, c::sra, c::lambda, c::phi_c, c::model_phi_c, c::delta_phi_c,
                            c::delta_phi_c_corrected, c::magnetometer_delta_phi_c,
                            c::magnetometer_delta_phi_c_corrected, c::timing_correction})
      table->set(key, {});
    table->metadata["status"] = why;
    star_spin_phase.put(std::move(table));
    add_rows("starsensor.star_spin_phase", {}, {});
    add_rows("magnetometer.spin_phase", m_t, m_total);
    quantities.put(rows.build());
  };
  if (status == star_status::no_star_data) return put_undetermined("no star data");
  if (!attitude)
    return put_undetermined(fmt::format(
        "star attitude {}",
        status != star_status::identified ? status : std::string("incomplete (no finite row)")));

  const auto& magnetometer_block = flight->require_magnetometer();
  const double alpha_bias = peak.alpha_bias(magnetometer_block);
  const physics::BiasField bias{magnetometer_block.bias.B0_nT,
                                magnetometer_block.bias.gamma_deg * degree, alpha_bias - pi / 2};

  // --- The maxima: inside the trajectory, theta interpolated from the midpoints to T_n -------
  const auto numbers = input[PerSpinField::spin];
  const auto t_max = input[PerSpinField::t_max_s];
  const auto t_mid = input[PerSpinField::t_mid_s];
  const auto periods = input[PerSpinField::period_s];
  const auto thetas = input[PerSpinField::theta_deg];
  const auto measured_Bg = input.find(PerSpinField::Bg_nT);
  const auto flags = input.flags();
  std::vector<double> mid_t, mid_theta;  // increasing midpoints with a finite theta
  for (std::size_t i = 0; i < input.rows(); ++i)
    if ((flags[i] & per_spin_flag::no_solution) == 0 && std::isfinite(t_mid[i]) &&
        std::isfinite(thetas[i]) && (mid_t.empty() || t_mid[i] > mid_t.back())) {
      mid_t.push_back(t_mid[i]);
      mid_theta.push_back(thetas[i] * degree);
    }
  const double margin_s = 0.05;
  struct Spin {
    std::size_t row;
    std::int64_t number;
    double t, period, theta;
  };
  std::vector<Spin> spins;
  std::size_t left_out = 0;
  for (std::size_t i = 0; i < input.rows(); ++i) {
    if ((flags[i] & per_spin_flag::no_solution) != 0) continue;
    const double t = t_max[i];
    // theta at T_n; at the ends (T_n before the first midpoint) the nearest midpoint's.
    double theta = interpolate(mid_t, mid_theta, t);
    if (std::isnan(theta) && !mid_t.empty())
      theta = t < mid_t.front() ? mid_theta.front() : mid_theta.back();
    if (!std::isfinite(t) || !(periods[i] > 0) || !std::isfinite(theta) ||
        t < track.first_time_s() + margin_s || t > track.last_time_s() - margin_s ||
        (!spins.empty() && (numbers[i] <= spins.back().number || t <= spins.back().t))) {
      ++left_out;
      continue;
    }
    spins.push_back({i, numbers[i], t, periods[i], theta});
  }
  if (left_out > 0)
    context.warn(
        "{} maxima left out (no finite T_n, period or theta, outside the trajectory {} to {} s, "
        "or out of order)",
        left_out, track.first_time_s(), track.last_time_s());
  if (spins.size() < 2) return put_undetermined(fmt::format("{} usable maxima", spins.size()));

  // --- phi_c at each maximum from the star attitude --------------------------------------
  const FlightField field(model.get(), flight->clock(),
                          std::max(track.first_time_s(), spins.front().t - 2 * margin_s),
                          std::min(track.last_time_s(), spins.back().t + 2 * margin_s), context);
  const auto position = track.cursor();
  track.warn_interpolation_across_gaps(context, spins.front().t, spins.back().t,
                                       "the model field at the spin maxima");
  auto model_field_at = [&](double t) { return field.at(t, position.geodetic_at(t)).inertial_nT; };
  // The tail direction in I from the head's azimuth lambda about z_B in P and theta (to the
  // tail) from z_B: the head is at 180 deg - theta.
  auto tail_inertial = [&](const Eigen::Matrix3d& R_IP, double lambda, double theta) {
    const Eigen::Vector3d head_P(std::sin(theta) * std::cos(lambda),
                                 std::sin(theta) * std::sin(lambda), -std::cos(theta));
    return Eigen::Vector3d(-(R_IP * head_P));
  };

  const auto [timing, level_Hz] = peak.timing(magnetometer_block, context);
  const Eigen::Vector3d bias_B = bias.body_vector_nT();
  const double K = magnetometer_block.K_Hz_per_nT;

  std::vector<double> sra(spins.size()), lambda(spins.size()), phi_c(spins.size()),
      model_phi_c(spins.size()), correction(spins.size(), 0.0);
  std::size_t uncorrected = 0;
  for (std::size_t k = 0; k < spins.size(); ++k) {
    const auto& s = spins[k];
    const auto angles = attitude->angles(s.t);
    const Eigen::Matrix3d R_IK = attitude->coning_to_inertial(s.t);
    const Eigen::Matrix3d R_IP =
        spin::precessing_to_inertial(R_IK, angles.coning_rotation, angles.coning_angle);
    const Eigen::Vector3d model_B = model_field_at(s.t);
    double azimuth = angles.spin_rotation + alpha_bias;  // lambda(T_n), before the timing model
    if (timing != "none") {
      const Eigen::Vector3d model_rate =
          (model_field_at(s.t + margin_s) - model_field_at(s.t - margin_s)) / (2 * margin_s);
      double magnitude = model_B.norm();
      if (measured_Bg) {
        const double Bg = (*measured_Bg)[s.row];
        if (Bg > 0 && std::isfinite(Bg)) magnitude = Bg;
      }
      const double apparent_rate = 2 * pi / s.period;
      for (int iteration = 0; iteration < 2; ++iteration) {
        // The field as measured so far, changing at the model's rate; the attitude exact.
        const Eigen::Vector3d B = -magnitude * tail_inertial(R_IP, azimuth, s.theta);
        auto frequency = [&](double tau) {
          const Eigen::Matrix3d R_IB = attitude->body_to_inertial(s.t + tau);
          return K * (R_IB.transpose() * (B + model_rate * tau) + bias_B).norm();
        };
        const auto offset = spin::modelled_maximum_time(
            frequency, s.period, timing == "high_half_middle" ? level_Hz : std::optional<double>());
        if (!offset) {
          ++uncorrected;
          break;
        }
        // Turning the field's azimuth back by eps moves the pattern earlier by eps / rate.
        azimuth -= apparent_rate * *offset;
        correction[k] -= apparent_rate * *offset;
      }
    }
    sra[k] = angles.spin_rotation;
    lambda[k] = azimuth;
    phi_c[k] = physics::tail_azimuth(tail_inertial(R_IP, azimuth, s.theta), R_IK);
    model_phi_c[k] = physics::tail_azimuth(-model_B, R_IK);
    if (k > 0) {  // unwrap along the spins
      phi_c[k] = phi_c[k - 1] + geo::wrap_pi(phi_c[k] - phi_c[k - 1]);
      model_phi_c[k] = model_phi_c[k - 1] + geo::wrap_pi(model_phi_c[k] - model_phi_c[k - 1]);
    }
  }
  if (uncorrected > 0)
    context.warn(
        "{} maxima: the forward model has no peak within 2% of a spin of T_n or does not cross "
        "f_ref; left uncorrected",
        uncorrected);

  // --- Delta phi_c, both ways, zero at t_ref ----------------------------------------------
  std::vector<double> t(spins.size());
  for (std::size_t k = 0; k < spins.size(); ++k) t[k] = spins[k].t;
  const double reference_time = reference_time_within(t, t_ref());
  if (reference_time != t_ref())
    context.warn("t_ref_s = {} s lies outside the maxima ({} to {} s): Delta phi_c is zero at {} s",
                 t_ref(), t.front(), t.back(), reference_time);
  const double phi_ref = interpolate(t, phi_c, reference_time);
  const double model_ref = interpolate(t, model_phi_c, reference_time);
  std::vector<double> delta(spins.size()), corrected(spins.size());
  for (std::size_t k = 0; k < spins.size(); ++k) {
    delta[k] = (phi_c[k] - phi_ref) / degree;
    corrected[k] = delta[k] - (model_phi_c[k] - model_ref) / degree;
  }

  std::vector<double> m_delta(spins.size(), no_value), m_corrected(spins.size(), no_value);
  std::size_t matched = 0;
  for (std::size_t k = 0; k < spins.size(); ++k)
    if (const auto it = magnetometer_row.find(spins[k].number); it != magnetometer_row.end()) {
      m_delta[k] = m_total[it->second];
      m_corrected[k] = m_beyond[it->second];
      ++matched;
    }
  if (matched < spins.size())
    context.info("{} of {} maxima have no magnetometer-only spin phase (spin_phase rows {})",
                 spins.size() - matched, spins.size(), magnetometer_phase.rows());

  {
    namespace c = star_phase;
    std::vector<std::int64_t> number;
    std::vector<double> sra_deg, lambda_deg, phi_deg, model_deg, correction_deg;
    for (std::size_t k = 0; k < spins.size(); ++k) {
      number.push_back(spins[k].number);
      sra_deg.push_back(sra[k] / degree);
      lambda_deg.push_back(geo::wrap_2pi(lambda[k]) / degree);
      phi_deg.push_back(geo::wrap_2pi(phi_c[k]) / degree);
      model_deg.push_back(geo::wrap_2pi(model_phi_c[k]) / degree);
      correction_deg.push_back(correction[k] / degree);
    }
    auto table = star_spin_phase.make();
    table->set(c::spin, std::move(number))
        .set(c::t_s, t)
        .set(c::sra, std::move(sra_deg))
        .set(c::lambda, std::move(lambda_deg))
        .set(c::phi_c, std::move(phi_deg))
        .set(c::model_phi_c, std::move(model_deg))
        .set(c::delta_phi_c, delta)
        .set(c::delta_phi_c_corrected, corrected)
        .set(c::magnetometer_delta_phi_c, m_delta)
        .set(c::magnetometer_delta_phi_c_corrected, m_corrected)
        .set(c::timing_correction, std::move(correction_deg));
    table->metadata["t_ref_s"] = fmt::format("{}", t_ref());
    star_spin_phase.put(std::move(table));
  }

  // --- Quantities: Delta phi_c at the times, both ways, with the truth when simulated --------
  add_rows("starsensor.star_spin_phase", t, delta);
  add_rows("magnetometer.spin_phase", m_t, m_total);
  quantities.put(rows.build());

  double rms = 0;
  std::size_t both = 0;
  for (std::size_t k = 0; k < spins.size(); ++k)
    if (std::isfinite(m_corrected[k])) {
      rms += (corrected[k] - m_corrected[k]) * (corrected[k] - m_corrected[k]);
      ++both;
    }
  context.info(
      "{} maxima {:.1f}-{:.1f} s, t_ref {} s: Delta phi_c with the star spin phase {:.3f} to "
      "{:.3f} deg; RMS (star - magnetometer-only) beyond the model {:.4f} deg over {} spins",
      spins.size(), t.front(), t.back(), t_ref(), *std::min_element(delta.begin(), delta.end()),
      *std::max_element(delta.begin(), delta.end()),
      both > 0 ? std::sqrt(rms / double(both)) : no_value, both);
}

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::StarSpinPhase,
             "magnetometer.star_spin_phase",
             "Delta phi_c with the star sensor's spin phase, beside the magnetometer-only one");
