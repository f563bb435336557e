// magnetometer.spin_phase: the spin rotation angle SRA at each magnetometer maximum, the
// Euler spin rate omega_s, its polynomial fit, the residual spin phase attributed to
// Delta phi_c, and CRA/SRA at a reference time, from the magnetometer alone (physics.md
// sec. 4.5; thesis eqs. 3-8, 3-16, 3-24 to 3-26).
//
// Attitude without the spin. C(t) comes from the coning-center table (RA/DE in J2000 at its
// t_s, with linear drifts), and so does the inertial coning rate omega_c = dCRA/dt (not the
// coning stages' theta-modulation rate omega_theta = omega_c - dphi_c/dt); rho(t) = rho_deg +
// rho_rate t and t_0 come from the coning table, and CRA(t) = CRA(t_0) + omega_c (t - t_0).
// CRA(t_0) follows from the geometry (spin_phase.hpp): t_0 is a maximum of theta, where the
// spin axis is farthest from the field's tail u, on the far side of C, so CRA(t_0) = phi_c(t_0)
// + 90 deg with phi_c the model tail's azimuth about C in K.
//
// Without measured coning (coning_status upper_limit) the body frame is R_IK Rz(CRA + SRA -
// 180 deg) to within rho: the stage holds CRA = 0 and rho = 0, so what it computes as SRA is
// CRA + SRA and its rate omega_s + omega_c. It reports those (and Delta phi_c, which does not
// need them apart) and leaves CRA, SRA and omega_s NaN (undetermined in its quantities); the
// spin fit is then of omega_s + omega_c (SpinFit::rate says so).
//
// Spin angle. lambda(T_n) is the azimuth of the model field's head about z_B in the precessing
// frame P = R_IK Rz(CRA - 180 deg) Rx(rho); SRA(T_n) = lambda(T_n) - alpha_bias + 2 pi n,
// alpha_bias = 90 deg + psi0, with n from the spin counter. lambda turns at about -omega_c (P
// follows CRA), so the Euler spin advances by 2 pi - omega_c T per magnetometer spin: this is
// what separates omega_s (2.36 rev/s in 1978) from the apparent rate (2.48 rev/s).
//
// Timing correction (t_max_model). The relation holds at the exact azimuth match, but the
// field's change within a spin (coning turns it in P; the payload climbs through the gradient)
// moves the peak of f = K|B^B + b^B| off it, by about 0.04 deg in 1978, and the data's t_max_s
// is the middle of the high half above f_ref, which drift makes asymmetric (tens of us off the
// peak). With the attitude so far, the exact forward model f(t) near T_n (field linear in time
// and scaled to the measured Bg_nT, coning exact, spin at the local rate) gives the model's
// own T_n: the peak, or the middle of its high half. Moving SRA by the apparent rate times
// (model T_n - data T_n) puts the model's T_n on the data's; two iterations (the second moves
// SRA by < 1e-6 deg).
//
// Spin rate and fit. omega_s on each interval between good maxima is the SRA difference over
// the time difference, tagged at the interval's midpoint; a least-squares polynomial in flight
// time t (thesis eq. 3-8: omega_s = a0 + a1 t + a2 t^2) fits them. Sigmas are the formal
// standard errors from the residual scatter (treating intervals as independent: real
// residuals are correlated by currents and by the coning-rate ripple, so they are lower
// bounds).
//
// Delta phi_c. The residual spin phase r_n = integral(omega_s,p) + c - SRA(T_n) (c by least
// squares) is what the fitted smooth spin leaves: the field's azimuth about C departs from the
// model's by r_n, since lambda is the head's azimuth about z_B ~ C in a frame turning with CRA,
// so a change in phi_c moves lambda, hence the measured SRA, one for one. Because lambda
// already follows the model field along the trajectory, r_n is free of the model's normal
// (trajectory-driven) phi_c change (thesis eq. 3-24): delta_phi_c_corrected_deg = r_n -
// r(t_ref); delta_phi_c_deg adds the model's own change back, model_phi_c(T_n) -
// model_phi_c(t_ref), so it is the total azimuth change the magnetometer implies (the thesis's
// Fig. 3-11 form). Slow, large-scale current effects are absorbed by the polynomial and lost,
// as in the thesis.

#include "spin_phase.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "larmor/flight/coning.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/physics/polynomial.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::magnetometer {

namespace {
using larmor::units::degree;
constexpr double pi = std::numbers::pi;
}  // namespace

class SpinPhase final : public Stage {
 public:
  Input<PerSpinField> per_spin{
      this,
      "per_spin",
      "per-spin field (magnetometer.per_spin_elliptic): spin, t_max_s (peak of f), period_s, "
      "Bg_nT when present (the timing model scales the field to it)",
      {PerSpinField::spin, PerSpinField::t_max_s, PerSpinField::period_s,
       PerSpinField::Bg_nT.optional()}};
  Input<ConingParameters> coning{
      this,
      "coning",
      "coning parameters: coning_status, rho(t), t0 (a maximum of theta); at upper_limit only "
      "CRA + SRA and omega_s + omega_c are determined",
      {ConingParameters::status, ConingParameters::rho, ConingParameters::rho_rate,
       ConingParameters::t0}};
  Input<larmor::ConingCenter> center{
      this,
      "center",
      "coning center (magnetometer.coning_center), first row: C(t) from RA/DE at t_s with their "
      "rates, and the inertial omega_c",
      {larmor::ConingCenter::method, larmor::ConingCenter::t_s, larmor::ConingCenter::ra,
       larmor::ConingCenter::de, larmor::ConingCenter::ra_rate, larmor::ConingCenter::de_rate,
       larmor::ConingCenter::omega_c}};
  Input<FieldModel> model{this, "model", "geomagnetic field model"};
  Input<Trajectory> trajectory{this, "trajectory", "payload track"};
  Input<FlightMeta> flight{this, "flight", "flight metadata (launch_utc, magnetometer K and bias)"};

  Output<larmor::SpinPhase> spin_phase{this, "spin_phase",
                                       "per spin: SRA, CRA, lambda, omega_s, Delta phi_c"};
  Output<SpinFit> spin_fit{this, "spin_fit",
                           "one row: omega_s polynomial coefficients in t with sigmas, "
                           "residual RMS, fit span"};
  Output<RotationAngles> rotation_angles{this, "rotation_angles",
                                         "one row: CRA and SRA (0-360 deg) at t_ref_s, with t0_s, "
                                         "CRA(t0) and phi_c(t0)"};
  Output<Quantities> quantities{
      this, "quantities",
      "CRA, SRA, CRA_plus_SRA, omega_s, omega_s_plus_omega_c at t_ref_s (CRA, SRA and omega_s "
      "undetermined without measured coning)"};

  Param<std::int64_t> fit_degree{this,
                                 {.name = "omega_s_degree",
                                  .doc = "degree of the omega_s polynomial in flight time",
                                  .default_value = 2,
                                  .min = 0,
                                  .max = 2}};
  Param<double> t_ref{this,
                      {.name = "t_ref_s",
                       .unit = "s",
                       .doc = "reference time of CRA, SRA and of Delta phi_c = 0",
                       .default_value = 200.0}};
  Param<double> fit_begin{this,
                          {.name = "fit_begin_s",
                           .unit = "s",
                           .doc = "first time used by the fit (default: the first spin)",
                           .optional = true}};
  Param<double> fit_end{this,
                        {.name = "fit_end_s",
                         .unit = "s",
                         .doc = "last time used by the fit (default: the last spin)",
                         .optional = true}};
  spin::PeakTimingParams peak{this};

  void run(StageContext& context) override;

 private:
  struct Spin {
    std::size_t row = 0;  // in the input
    std::int64_t number = 0;
    double t_max = 0, period = 0;
    Eigen::Vector3d field_I = Eigen::Vector3d::Zero();  // nT
    Eigen::Matrix3d R_IK = Eigen::Matrix3d::Identity();
    double cra = 0, rho = 0;
    double lambda = 0;             // rad, unwrapped along the spins
    double sra = 0;                // rad, unwrapped
    double model_phi_c = 0;        // rad, unwrapped
    double timing_correction = 0;  // rad
  };
};

namespace {

// The integral of the polynomial from 0 to t.
double polynomial_integral(const std::vector<double>& a, double t) {
  double v = 0;
  for (std::size_t i = a.size(); i-- > 0;) v = v * t + a[i] / double(i + 1);
  return v * t;
}

// Linear interpolation of y(t) at t_at over increasing t, clamped to the ends.
double interpolate(const std::vector<double>& t, const std::vector<double>& y, double t_at) {
  if (t_at <= t.front()) return y.front();
  if (t_at >= t.back()) return y.back();
  const auto k = std::size_t(std::upper_bound(t.begin(), t.end(), t_at) - t.begin());
  const double s = (t_at - t[k - 1]) / (t[k] - t[k - 1]);
  return y[k - 1] + s * (y[k] - y[k - 1]);
}

}  // namespace

void SpinPhase::run(StageContext& context) {
  const auto& input = per_spin.get();
  const auto& track = trajectory.get();
  const auto& magnetometer_block = flight->require_magnetometer();
  const int degree_of_fit = int(fit_degree());

  // --- Inputs ---------------------------------------------------------------------------
  const auto& coning_table = coning.get();
  const auto& center_table = center.get();
  // magnetometer.coning_center puts its least-squares estimate first, then the alternatives.
  if (center_table.rows() > 1)
    context.info("input 'center' has {} rows; using the first ({})", center_table.rows(),
                 center_table.value(larmor::ConingCenter::method));
  // Without measured coning rho is at most its limit: the attitude is taken with rho = 0 and
  // CRA = 0, so what is computed as SRA is CRA + SRA and its rate omega_s + omega_c.
  const bool coning_measured = coning_table.coning_measured();
  if (!coning_measured)
    context.info(
        "coning not measured (coning_status {}, rho below {} deg): CRA, SRA and omega_s are "
        "undetermined; CRA + SRA, omega_s + omega_c and Delta phi_c are reported",
        coning_table.value(ConingParameters::status), coning_table.value(ConingParameters::rho));
  const double omega_c =
      coning_measured ? center_table.value(larmor::ConingCenter::omega_c) * degree : 0.0;
  const double rho_0 = coning_measured ? coning_table.value(ConingParameters::rho) * degree : 0.0;
  const double rho_rate =
      coning_measured ? coning_table.value(ConingParameters::rho_rate) * degree : 0.0;
  const double center_epoch = center_table.value(larmor::ConingCenter::t_s);
  const double ra = center_table.value(larmor::ConingCenter::ra) * degree;
  const double de = center_table.value(larmor::ConingCenter::de) * degree;
  const double ra_rate = center_table.value(larmor::ConingCenter::ra_rate) * degree;
  const double de_rate = center_table.value(larmor::ConingCenter::de_rate) * degree;
  if (coning_measured && !std::isfinite(omega_c))
    throw DataError(
        "input 'center' has no omega_c_deg_per_s (NaN): connect the coning center's 'coning' "
        "input so that it reports the inertial coning rate");
  for (double v : {omega_c, rho_0, rho_rate, ra, de, ra_rate, de_rate, center_epoch})
    if (!std::isfinite(v)) throw DataError("inputs 'coning' and 'center' must be finite");

  const double alpha_bias = peak.alpha_bias(magnetometer_block);
  const physics::BiasField bias{magnetometer_block.bias.B0_nT,
                                magnetometer_block.bias.gamma_deg * degree, alpha_bias - pi / 2};

  // Good maxima: every row but those without a solution (T_n does not need one, but such
  // rows are dropped upstream), inside the trajectory with a margin for the field's rate.
  const auto numbers = input[PerSpinField::spin];
  const auto t_max = input[PerSpinField::t_max_s];
  const auto periods = input[PerSpinField::period_s];
  const auto flags = input.flags();
  const double margin_s = 0.05;
  std::vector<Spin> spins;
  std::size_t outside = 0;
  for (std::size_t i = 0; i < input.rows(); ++i) {
    if ((flags[i] & per_spin_flag::no_solution) != 0) continue;
    if (!std::isfinite(t_max[i]) || !(periods[i] > 0))
      throw DataError(
          fmt::format("per_spin row {} (spin {}): t_max_s or period_s is not a "
                      "finite positive time",
                      i, numbers[i]));
    if (t_max[i] < track.first_time_s() + margin_s || t_max[i] > track.last_time_s() - margin_s) {
      ++outside;
      continue;
    }
    if (!spins.empty() && (numbers[i] <= spins.back().number || t_max[i] <= spins.back().t_max))
      throw DataError(
          fmt::format("per_spin row {} (spin {}): spin and t_max_s must increase", i, numbers[i]));
    Spin s{};
    s.row = i;
    s.number = numbers[i];
    s.t_max = t_max[i];
    s.period = periods[i];
    spins.push_back(s);
  }
  if (outside > 0)
    context.warn("{} spins outside the trajectory ({} to {} s) left out", outside,
                 track.first_time_s(), track.last_time_s());
  // degree + 1 coefficients need degree + 2 rate intervals for a residual, so degree + 3 spins.
  const auto needed = std::size_t(degree_of_fit + 3);
  if (spins.size() < needed)
    throw DataError(
        fmt::format("{} usable spins: an omega_s polynomial of degree {} needs at "
                    "least {}",
                    spins.size(), degree_of_fit, needed));
  // The spin counter must count magnetometer maxima: each step about the elapsed time over
  // the apparent period.
  for (std::size_t k = 1; k < spins.size(); ++k) {
    const double expected =
        (spins[k].t_max - spins[k - 1].t_max) / (0.5 * (spins[k].period + spins[k - 1].period));
    if (std::abs(double(spins[k].number - spins[k - 1].number) - expected) > 0.5)
      throw DataError(fmt::format(
          "spin {} follows spin {} after {:.4f} s, {:.2f} periods: the "
          "spin counter does not count the maxima",
          spins[k].number, spins[k - 1].number, spins[k].t_max - spins[k - 1].t_max, expected));
  }
  // CRA is anchored at t0, a maximum of theta; without coning CRA is held at 0.
  const double t0 =
      coning_measured ? coning_table.value(ConingParameters::t0) : spins.front().t_max;
  if (!(t0 >= track.first_time_s() && t0 <= track.last_time_s()))
    throw DataError(fmt::format("t0_s = {} s lies outside the trajectory ({} to {} s)", t0,
                                track.first_time_s(), track.last_time_s()));

  // --- Model field and attitude without the spin ------------------------------------------
  const double span_begin =
      std::max(track.first_time_s(), std::min(spins.front().t_max, t0) - 2 * margin_s);
  const double span_end =
      std::min(track.last_time_s(), std::max(spins.back().t_max, t0) + 2 * margin_s);
  const FlightField field(model.get(), flight->clock(), span_begin, span_end, context);
  const auto position = track.cursor();
  track.warn_interpolation_across_gaps(context, spins.front().t_max, spins.back().t_max,
                                       "the model field at the spin maxima");
  auto field_at = [&](double t) { return field.at(t, position.geodetic_at(t)).inertial_nT; };
  auto coning_to_inertial = [&](double t) {
    return physics::coning_frame(
        geo::unit_vector({ra + ra_rate * (t - center_epoch), de + de_rate * (t - center_epoch)}));
  };
  const double phi_c_t0 = physics::tail_azimuth(-field_at(t0), coning_to_inertial(t0));
  const double cra_t0 = coning_measured ? spin::coning_rotation_at_theta_maximum(phi_c_t0) : 0.0;
  auto cra_at = [&](double t) { return cra_t0 + omega_c * (t - t0); };
  auto rho_at = [&](double t) { return rho_0 + rho_rate * t; };

  // --- lambda and SRA at each maximum -----------------------------------------------------
  for (std::size_t k = 0; k < spins.size(); ++k) {
    auto& s = spins[k];
    s.field_I = field_at(s.t_max);
    s.R_IK = coning_to_inertial(s.t_max);
    s.cra = cra_at(s.t_max);
    s.rho = rho_at(s.t_max);
    const double lambda = spin::field_azimuth_in_precessing_frame(
        s.field_I, spin::precessing_to_inertial(s.R_IK, s.cra, s.rho));
    const double phi_c = physics::tail_azimuth(-s.field_I, s.R_IK);
    if (k == 0) {
      s.lambda = lambda;
      s.model_phi_c = phi_c;
      // The spin counter's constant: SRA of the first maximum in [0, 2 pi).
      s.sra = geo::wrap_2pi(lambda - alpha_bias);
      continue;
    }
    const auto& previous = spins[k - 1];
    // P turns with CRA, so lambda falls at about omega_c: unwrap about that prediction.
    const double predicted = previous.lambda - omega_c * (s.t_max - previous.t_max);
    s.lambda = predicted + geo::wrap_pi(lambda - predicted);
    s.model_phi_c = previous.model_phi_c + geo::wrap_pi(phi_c - previous.model_phi_c);
    s.sra = spins.front().sra + (s.lambda - spins.front().lambda) +
            2 * pi * double(s.number - spins.front().number);
  }

  auto local_rate = [&](std::size_t k) {  // rad/s, central where possible
    const std::size_t a = k == 0 ? 0 : k - 1, b = std::min(k + 1, spins.size() - 1);
    return (spins[b].sra - spins[a].sra) / (spins[b].t_max - spins[a].t_max);
  };

  // --- Timing correction: what T_n measures, by the forward model ----------------------------
  const auto [timing, level_Hz] = peak.timing(magnetometer_block, context);
  const auto measured_Bg = input.find(PerSpinField::Bg_nT);
  std::size_t uncorrected = 0;
  if (timing != "none") {
    const Eigen::Vector3d bias_B = bias.body_vector_nT();
    const double K = magnetometer_block.K_Hz_per_nT;
    std::vector<double> rates(spins.size());
    for (std::size_t k = 0; k < spins.size(); ++k) rates[k] = local_rate(k);
    for (std::size_t k = 0; k < spins.size(); ++k) {
      auto& s = spins[k];
      // The field's rate only serves the forward model of T_n.
      const Eigen::Vector3d field_rate_I =
          (field_at(s.t_max + margin_s) - field_at(s.t_max - margin_s)) / (2 * margin_s);
      const double apparent_rate = 2 * pi / s.period;
      // The crossings depend on |B| itself: use the measured magnitude where there is one.
      double scale = 1;
      if (timing == "high_half_middle" && measured_Bg) {
        const double Bg = (*measured_Bg)[s.row];
        if (Bg > 0 && std::isfinite(Bg)) scale = Bg / s.field_I.norm();
      }
      for (int iteration = 0; iteration < 2; ++iteration) {
        // f near T_n with the field linear in time and the spin at the local rate; C's drift
        // within a spin is negligible (1e-4 deg/s).
        auto frequency = [&](double tau) {
          const double t = s.t_max + tau;
          const Eigen::Matrix3d R_IB = s.R_IK * physics::rot_z(cra_at(t) - pi) *
                                       physics::rot_x(rho_at(t)) *
                                       physics::rot_z(s.sra + rates[k] * tau);
          return K *
                 (R_IB.transpose() * (scale * (s.field_I + field_rate_I * tau)) + bias_B).norm();
        };
        // The model's T_n, relative to the data's.
        const auto measured = spin::modelled_maximum_time(
            frequency, s.period, timing == "high_half_middle" ? level_Hz : std::optional<double>());
        if (!measured) {
          ++uncorrected;
          break;
        }
        // Turning the body ahead by eps moves the whole pattern earlier by eps / apparent rate.
        s.sra += apparent_rate * *measured;
        s.timing_correction += apparent_rate * *measured;
      }
    }
    if (uncorrected > 0)
      context.warn(
          "{} spins: the forward model has no peak within 2% of a spin of T_n or does not cross "
          "f_ref; left uncorrected",
          uncorrected);
  }

  // --- omega_s per interval and its polynomial ----------------------------------------------
  const double begin_s = fit_begin.get().value_or(spins.front().t_max);
  const double end_s = fit_end.get().value_or(spins.back().t_max);
  std::vector<double> t_rate, rate;
  for (std::size_t k = 1; k < spins.size(); ++k) {
    if (spins[k - 1].t_max < begin_s || spins[k].t_max > end_s) continue;
    t_rate.push_back(0.5 * (spins[k].t_max + spins[k - 1].t_max));
    rate.push_back((spins[k].sra - spins[k - 1].sra) / (spins[k].t_max - spins[k - 1].t_max) /
                   degree);
  }
  if (t_rate.size() < std::size_t(degree_of_fit + 2))
    throw DataError(
        fmt::format("{} spin intervals in the fit span {} to {} s: an omega_s "
                    "polynomial of degree {} needs at least {}",
                    t_rate.size(), begin_s, end_s, degree_of_fit, degree_of_fit + 2));
  const auto fit = physics::fit_polynomial(t_rate, rate, degree_of_fit);  // deg/s, t in s

  // Residual spin phase, with the integration constant by least squares over the span.
  std::vector<double> t_all, residual, model_phi_c;
  double constant = 0;
  std::size_t in_span = 0;
  for (const auto& s : spins) {
    if (s.t_max < begin_s || s.t_max > end_s) continue;
    constant += s.sra / degree - polynomial_integral(fit.coefficients, s.t_max);
    ++in_span;
  }
  constant /= double(in_span);
  double phase_rms = 0;
  for (const auto& s : spins) {
    t_all.push_back(s.t_max);
    residual.push_back(polynomial_integral(fit.coefficients, s.t_max) + constant - s.sra / degree);
    model_phi_c.push_back(s.model_phi_c / degree);
    if (s.t_max >= begin_s && s.t_max <= end_s) phase_rms += residual.back() * residual.back();
  }
  phase_rms = std::sqrt(phase_rms / double(in_span));
  const double residual_ref = interpolate(t_all, residual, t_ref());
  const double model_phi_c_ref = interpolate(t_all, model_phi_c, t_ref());

  // --- Products ----------------------------------------------------------------------------
  // Without measured coning the computed SRA is CRA + SRA (CRA held at 0, rho at 0).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto part = [&](double value) { return coning_measured ? value : nan; };
  {
    using Kind = larmor::SpinPhase;
    std::vector<std::int64_t> number;
    std::vector<double> t, lambda, sra, cra, total, omega, omega_total, correction, raw, model_abs,
        corrected;
    for (std::size_t k = 0; k < spins.size(); ++k) {
      const auto& s = spins[k];
      number.push_back(s.number);
      t.push_back(s.t_max);
      lambda.push_back(geo::wrap_2pi(s.lambda) / degree);
      sra.push_back(part(s.sra / degree));
      cra.push_back(part(geo::wrap_2pi(s.cra) / degree));
      total.push_back((s.sra + s.cra) / degree);
      omega.push_back(part(local_rate(k) / degree));
      omega_total.push_back((local_rate(k) + omega_c) / degree);
      correction.push_back(s.timing_correction / degree);
      corrected.push_back(residual[k] - residual_ref);
      raw.push_back(corrected.back() + model_phi_c[k] - model_phi_c_ref);
      model_abs.push_back(geo::wrap_2pi(s.model_phi_c) / degree);
    }
    auto table = spin_phase.make();
    table->set(Kind::spin, std::move(number))
        .set(Kind::t_max_s, std::move(t))
        .set(Kind::lambda, std::move(lambda))
        .set(Kind::sra, std::move(sra))
        .set(Kind::cra, std::move(cra))
        .set(Kind::cra_plus_sra, std::move(total))
        .set(Kind::omega_s, std::move(omega))
        .set(Kind::omega_s_plus_omega_c, std::move(omega_total))
        .set(Kind::timing_correction, std::move(correction))
        .set(Kind::delta_phi_c, std::move(raw))
        .set(Kind::model_phi_c, std::move(model_abs))
        .set(Kind::delta_phi_c_corrected, std::move(corrected));
    spin_phase.put(std::move(table));
  }
  {
    // Without coning the rates fitted are those of CRA + SRA: omega_s + omega_c.
    auto table = spin_fit.make();
    table
        ->set(SpinFit::rate,
              {std::string(coning_measured ? spin_rate::omega_s : spin_rate::omega_s_plus_omega_c)})
        .set(SpinFit::degree, {std::int64_t(degree_of_fit)});
    const RealColumn coefficients[] = {SpinFit::a0, SpinFit::a1, SpinFit::a2};
    const RealColumn sigmas[] = {SpinFit::sigma_a0, SpinFit::sigma_a1, SpinFit::sigma_a2};
    for (int i = 0; i <= degree_of_fit; ++i) {
      table->set(coefficients[i], {fit.coefficients[std::size_t(i)]});
      table->set(sigmas[i], {fit.sigmas[std::size_t(i)]});
    }
    table->set(SpinFit::residual_rms, {fit.rms})
        .set(SpinFit::phase_residual_rms, {phase_rms})
        .set(SpinFit::fit_begin, {t_rate.front()})
        .set(SpinFit::fit_end, {t_rate.back()})
        .set(SpinFit::intervals, {std::int64_t(t_rate.size())})
        .set(SpinFit::uncorrected_spins, {std::int64_t(uncorrected)});
    spin_fit.put(std::move(table));
  }
  // SRA at t_ref from the nearest maximum and the fitted spin (as thesis eq. 3-25 does).
  std::size_t nearest = 0;
  for (std::size_t k = 1; k < spins.size(); ++k)
    if (std::abs(spins[k].t_max - t_ref()) < std::abs(spins[nearest].t_max - t_ref())) nearest = k;
  const double sra_ref =
      spins[nearest].sra + (polynomial_integral(fit.coefficients, t_ref()) -
                            polynomial_integral(fit.coefficients, spins[nearest].t_max)) *
                               degree;
  const double cra_ref = geo::wrap_2pi(cra_at(t_ref())) / degree;
  const double sra_ref_deg = geo::wrap_2pi(sra_ref) / degree;
  const double total_ref_deg = geo::wrap_2pi(sra_ref + cra_at(t_ref())) / degree;
  const double rate_ref = physics::polynomial_value(fit.coefficients, t_ref());  // deg/s
  {
    using Kind = RotationAngles;
    auto table = rotation_angles.make();
    table->set(Kind::t_ref_s, {t_ref()})
        .set(Kind::cra, {part(cra_ref)})
        .set(Kind::sra, {part(sra_ref_deg)})
        .set(Kind::cra_plus_sra, {total_ref_deg})
        .set(Kind::omega_s, {part(rate_ref)})
        .set(Kind::omega_s_plus_omega_c, {rate_ref + omega_c / degree})
        .set(Kind::omega_c, {part(omega_c / degree)})
        .set(Kind::t0_s, {part(t0)})
        .set(Kind::cra_t0, {part(cra_t0 / degree)})
        .set(Kind::phi_c_t0, {part(geo::wrap_2pi(phi_c_t0) / degree)})
        .set(Kind::sra_from_spin, {spins[nearest].number});
    rotation_angles.put(std::move(table));
  }
  {
    // The formal sigmas of the fit are lower bounds (correlated residuals), so none is given.
    QuantitiesBuilder rows("magnetometer.spin_phase");
    if (coning_measured)
      rows.measured("CRA", cra_ref, no_value, "deg", t_ref())
          .measured("SRA", sra_ref_deg, no_value, "deg", t_ref())
          .measured("omega_s", rate_ref, no_value, "deg/s", t_ref());
    else
      rows.undetermined("CRA", "deg", t_ref())
          .undetermined("SRA", "deg", t_ref())
          .undetermined("omega_s", "deg/s", t_ref());
    rows.measured("CRA_plus_SRA", total_ref_deg, no_value, "deg", t_ref())
        .measured("omega_s_plus_omega_c", rate_ref + omega_c / degree, no_value, "deg/s", t_ref());
    quantities.put(rows.build());
  }
  context.info(
      "{} = {:.4f} {:+.5e} t ... deg/s ({} intervals, RMS {:.4f} deg/s); phase "
      "residual RMS {:.4f} deg; t_ref {} s: CRA {:.3f} deg, SRA {:.3f} deg, CRA + SRA {:.3f} deg",
      coning_measured ? "omega_s" : "omega_s + omega_c", fit.coefficients[0],
      fit.coefficients.size() > 1 ? fit.coefficients[1] : 0.0, t_rate.size(), fit.rms, phase_rms,
      t_ref(), part(cra_ref), part(sra_ref_deg), total_ref_deg);
}

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::SpinPhase,
             "magnetometer.spin_phase",
             "Spin phase SRA, Euler spin rate omega_s and Delta phi_c from the magnetometer "
             "maxima; CRA and SRA at a reference time");
