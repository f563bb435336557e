// magnetometer.spin_phase against the exact forward model: the 1978 star-sensor attitude, a
// dipole field along a 1978-like trajectory and the 1978 bias. The maxima T_n are found here,
// independently of the stage, as the maxima of f(t) = K |R_IB^T B + b| (a root of df/dt per
// spin); t_0 as the time where theta = theta_c + rho, from angles alone (no azimuth
// convention), so the stage's CRA(t_0) derivation is checked rather than repeated.

#include <gtest/gtest.h>

#include <cmath>
#include <iomanip>
#include <iostream>
#include <numbers>
#include <optional>

#include "flight_fixtures.hpp"
#include "harness.hpp"
#include "larmor/flight/coning.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/units.hpp"
#include "spin_phase.hpp"

using namespace larmor;
using namespace larmor::test_fixtures;

namespace {

using larmor::units::degree;
constexpr double pi = std::numbers::pi;

double wrap_deg(double a) {
  return std::remainder(a, 360.0);
}

const std::shared_ptr<Trajectory>& track() {
  static const auto t = smooth_1978_trajectory(0, 600);
  return t;
}

// The exact forward model of one flight: truth attitude, field and bias.
class Forward {
 public:
  explicit Forward(const FieldModel& model, std::shared_ptr<const Trajectory> trajectory = track())
      : trajectory_(std::move(trajectory)),
        clock_("1978-03-09T08:13:10Z"),
        field_(model, clock_, trajectory_->first_time_s(), trajectory_->last_time_s(), context_) {}

  physics::ConingAttitude attitude = physics::star_sensor_attitude_1978();
  physics::BiasField bias{9957, 7.78 * degree, 22.6 * degree};

  Eigen::Vector3d field(double t) const {
    const auto p = trajectory_->at(t);
    return field_.at(t, {p.lat_deg * degree, p.lon_deg * degree, p.height_m}).inertial_nT;
  }
  const FlightField& flight_field() const { return field_; }
  double frequency_Hz(double t) const {
    return physics::kCesiumScaleFactor_Hz_per_nT *
           (attitude.body_to_inertial(t).transpose() * field(t) + bias.body_vector_nT()).norm();
  }
  // Body azimuth of the field head minus the bias azimuth, (-pi, pi]; falls through 0 once
  // per magnetometer spin.
  double azimuth_offset(double t) const {
    return geo::wrap_pi(physics::azimuth(attitude.body_to_inertial(t).transpose() * field(t)) -
                        bias.azimuth());
  }

 private:
  std::shared_ptr<const Trajectory> trajectory_;
  harness::RecordingContext context_;
  geo::FlightClock clock_;
  FlightField field_;
};

template <class G>
double bisect(G g, double a, double b, int iterations = 60) {
  const bool rising = g(a) < 0;
  for (int i = 0; i < iterations; ++i) {
    const double m = 0.5 * (a + b);
    ((g(m) < 0) == rising ? a : b) = m;
  }
  return 0.5 * (a + b);
}

struct Maxima {
  std::vector<std::int64_t> spin;
  std::vector<double> t_max, period;
};

// Every maximum of f in [t_begin, t_end]: bracket the azimuth match, then the root of df/dt
// near it. Maxima in [gap_begin, gap_end] are dropped with their spin numbers kept (the 1978
// signal loss at 419 s).
Maxima find_maxima(
    const Forward& forward, double t_begin, double t_end, double gap_begin, double gap_end) {
  Maxima m;
  const double step = 0.02;
  std::int64_t n = 0;
  double g_previous = forward.azimuth_offset(t_begin);
  for (double t = t_begin; t + step <= t_end; t += step) {
    const double g = forward.azimuth_offset(t + step);
    if (g_previous > 0 && g <= 0) {
      const double match = bisect([&](double x) { return forward.azimuth_offset(x); }, t, t + step);
      const double h = 1e-6;
      const double peak = bisect(
          [&](double x) { return forward.frequency_Hz(x + h) - forward.frequency_Hz(x - h); },
          match - 3e-3, match + 3e-3);
      if (peak < gap_begin || peak > gap_end) {
        m.spin.push_back(n);
        m.t_max.push_back(peak);
      }
      ++n;
    }
    g_previous = g;
  }
  for (std::size_t k = 0; k < m.t_max.size(); ++k) {
    const std::size_t a = k == 0 ? 0 : k - 1, b = std::min(k + 1, m.t_max.size() - 1);
    m.period.push_back((m.t_max[b] - m.t_max[a]) / double(m.spin[b] - m.spin[a]));
  }
  return m;
}

std::shared_ptr<PerSpinField> per_spin_table(const Maxima& m) {
  auto table = std::make_shared<PerSpinField>();
  const auto n = m.t_max.size();
  table->add_column("spin", "", m.spin)
      .add_column("t_max_s", "s", m.t_max)
      .add_column("t_mid_s", "s", m.t_max)
      .add_column("period_s", "s", m.period)
      .add_column("Bg_nT", "nT", std::vector<double>(n, 5e4))
      .add_column("theta_deg", "deg", std::vector<double>(n, 45.0))
      .add_column("branch", "", std::vector<std::string>(n, "plus"));
  return table;
}

// t_0: the first time at or after t_first where theta = theta_c + rho (z_B, C and u coplanar,
// z_B on the far side): the maximum of theta - theta_c - rho <= 0, by golden section.
double geometric_t0(const Forward& forward, double t_first) {
  auto h = [&](double t) {
    const auto a = physics::field_angles(forward.field(t), forward.attitude.coning_to_inertial(t),
                                         forward.attitude.body_to_inertial(t));
    return a.theta - a.theta_c - forward.attitude.angles(t).coning_angle;
  };
  double best = t_first;
  for (double t = t_first; t < t_first + 8.2; t += 0.01)
    if (h(t) > h(best)) best = t;
  double a = std::max(t_first, best - 0.01), b = best + 0.01;
  const double r = (std::sqrt(5.0) - 1) / 2;
  for (int i = 0; i < 80; ++i) {
    const double c = b - r * (b - a), d = a + r * (b - a);
    (h(c) > h(d) ? b : a) = h(c) > h(d) ? d : c;
  }
  return 0.5 * (a + b);
}

// The coning parameters the stage reads (status, rho(t), t0), measured or (rho = 0) an upper limit.
std::shared_ptr<ConingParameters> coning_table(double t0, bool measured = true) {
  auto table = std::make_shared<ConingParameters>();
  table
      ->set(ConingParameters::status,
            {std::string(measured ? coning_status::measured : coning_status::upper_limit)})
      .set(ConingParameters::rho, {measured ? 0.22 : 0.05})
      .set(ConingParameters::rho_rate, {measured ? 0.000074 : std::nan("")})
      .set(ConingParameters::t0, {measured ? t0 : std::nan("")});
  return table;
}

// The star sensor's C (physics.md sec. 5), at t_s = 0, with the inertial omega_c.
std::shared_ptr<ConingCenter> center_table(bool with_drift, double omega_c = 44.32) {
  auto table = std::make_shared<ConingCenter>();
  table->set(ConingCenter::method, {std::string("least_squares")})
      .set(ConingCenter::t_s, {0.0})
      .set(ConingCenter::ra, {243.75})
      .set(ConingCenter::de, {73.30})
      .set(ConingCenter::ra_rate, {with_drift ? -1.72e-4 : 0.0})
      .set(ConingCenter::de_rate, {with_drift ? -1.49e-4 : 0.0})
      .set(ConingCenter::omega_c, {omega_c});
  return table;
}

// One simulated flight: the maxima of a true field, and the t_0 of the truth.
struct Flight {
  std::shared_ptr<const FieldModel> truth_model;
  std::unique_ptr<Forward> forward;
  Maxima maxima;
  double t0 = 0;
};

Flight simulate(std::shared_ptr<const FieldModel> truth_model,
                std::optional<physics::ConingAttitude> attitude = std::nullopt) {
  Flight f;
  f.truth_model = std::move(truth_model);
  f.forward = std::make_unique<Forward>(*f.truth_model);
  if (attitude) f.forward->attitude = *attitude;
  f.maxima = find_maxima(*f.forward, 70, 520, 419.0, 419.6);
  // Without coning theta has no maximum to anchor CRA at.
  f.t0 = f.forward->attitude.coning_angle_ref > 0 ? geometric_t0(*f.forward, f.maxima.t_max.front())
                                                  : f.maxima.t_max.front();
  return f;
}

// The simulated T_n are exact peaks of f, so the stage models them as such unless told.
harness::Products run_spin_phase(const Flight& flight,
                                 std::shared_ptr<const FieldModel> model,
                                 std::map<std::string, std::string> params = {},
                                 bool center_drift = true,
                                 bool coning_measured = true) {
  params.emplace("t_max_model", "f_peak");
  harness::RecordingContext context;
  auto out = harness::run_stage("magnetometer.spin_phase", params,
                                {{"per_spin", per_spin_table(flight.maxima)},
                                 {"coning", coning_table(flight.t0, coning_measured)},
                                 {"center", center_table(center_drift)},
                                 {"model", model},
                                 {"trajectory", track()},
                                 {"flight", flight_1978_with_magnetometer()}},
                                context);
  std::cout << "  stage log: " << context.text() << "\n";
  return out;
}

const Flight& quiet_flight() {
  static const Flight f = simulate(dipole());
  return f;
}

struct SraErrors {
  double max = 0, rms = 0;
};
SraErrors sra_errors(const Flight& flight, const Table& phase) {
  SraErrors e;
  for (std::size_t k = 0; k < phase.rows(); ++k) {
    const double t = phase.doubles("t_max_s")[k];
    const double truth = flight.forward->attitude.angles(t).spin_rotation / degree;
    const double d = wrap_deg(phase.doubles("SRA_deg")[k] - truth);
    e.max = std::max(e.max, std::abs(d));
    e.rms += d * d;
  }
  e.rms = std::sqrt(e.rms / double(phase.rows()));
  return e;
}

// --- Hand-derived geometry (the stage's own header) ---------------------------------------

TEST(SpinGeometry, LambdaIsTheHeadAzimuthInP) {
  namespace spin = larmor::magnetometer::spin;
  const Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  // CRA = 180 deg, rho = 0: P = K.
  Eigen::Matrix3d P = spin::precessing_to_inertial(K, pi, 0);
  EXPECT_NEAR(spin::field_azimuth_in_precessing_frame({1, 0, 0}, P), 0, 1e-15);
  EXPECT_NEAR(spin::field_azimuth_in_precessing_frame({0, 1, 0}, P), pi / 2, 1e-15);
  EXPECT_NEAR(spin::field_azimuth_in_precessing_frame({1, 0, 5}, P), 0, 1e-15);  // z ignored
  // CRA = 270 deg: P = Rz(90 deg), so x_P = y_K and y_P = -x_K.
  P = spin::precessing_to_inertial(K, 1.5 * pi, 0);
  EXPECT_NEAR(spin::field_azimuth_in_precessing_frame({0, 1, 0}, P), 0, 1e-15);
  EXPECT_NEAR(spin::field_azimuth_in_precessing_frame({-1, 0, 0}, P), pi / 2, 1e-15);
  // CRA = 180 deg, rho = 90 deg: P = Rx(90 deg), y_P = z_K.
  P = spin::precessing_to_inertial(K, pi, pi / 2);
  EXPECT_NEAR(spin::field_azimuth_in_precessing_frame({0, 0, 1}, P), pi / 2, 1e-15);
  // The body frame is P turned by SRA: a field along the body's bias azimuth has
  // lambda - SRA = alpha_bias.
  const double sra = 1.234, psi0 = 22.6 * degree;
  const physics::AttitudeAngles angles{0.7, 0.3, sra};
  const Eigen::Matrix3d R_KB = physics::body_to_coning(angles);
  const Eigen::Vector3d bias_direction_B(-std::sin(psi0), std::cos(psi0), 0.4);
  const double lambda = spin::field_azimuth_in_precessing_frame(
      R_KB * bias_direction_B, spin::precessing_to_inertial(K, 0.7, 0.3));
  EXPECT_NEAR(geo::wrap_pi(lambda - sra - (pi / 2 + psi0)), 0, 1e-14);
}

TEST(SpinGeometry, ConingRotationAtThetaMaximum) {
  namespace spin = larmor::magnetometer::spin;
  // For any tail azimuth phi_c, CRA(t_0) = phi_c + 90 deg puts z_B at theta_c + rho from u.
  const double theta_c = 45.2 * degree, rho = 0.3 * degree;
  for (const double phi_c : {-170.0, -30.0, 0.0, 75.0, 179.0}) {
    const Eigen::Vector3d u(std::sin(theta_c) * std::cos(phi_c * degree),
                            std::sin(theta_c) * std::sin(phi_c * degree), std::cos(theta_c));
    const double cra = spin::coning_rotation_at_theta_maximum(phi_c * degree);
    const auto z_B = physics::spin_axis_in_coning_frame(rho, cra);
    EXPECT_NEAR(physics::angle_between(u, z_B), theta_c + rho, 1e-12) << phi_c;
    // Half a coning period later the spin axis is nearest: theta_c - rho.
    EXPECT_NEAR(physics::angle_between(u, physics::spin_axis_in_coning_frame(rho, cra + pi)),
                theta_c - rho, 1e-12);
  }
}

// --- The quiet 1978-like flight -----------------------------------------------------------

TEST(SpinPhase, MagnetometerOnlyAgainstTruth) {
  const auto& flight = quiet_flight();
  std::cout << "simulated maxima: " << flight.maxima.t_max.size() << " in "
            << flight.maxima.t_max.front() << " - " << flight.maxima.t_max.back() << " s (spins "
            << flight.maxima.spin.front() << " - " << flight.maxima.spin.back()
            << "); truth t0 = " << std::setprecision(9) << flight.t0 << " s\n";
  const auto out = run_spin_phase(flight, flight.truth_model);
  const auto& phase = harness::product<Table>(out, "spin_phase");
  const auto& fit = harness::product<Table>(out, "spin_fit");
  const auto& angles = harness::product<Table>(out, "rotation_angles");
  ASSERT_EQ(phase.rows(), flight.maxima.t_max.size());

  // SRA at each maximum, with and without the peak correction.
  const auto corrected = sra_errors(flight, phase);
  const auto out_plain = run_spin_phase(flight, flight.truth_model, {{"t_max_model", "none"}});
  const auto plain = sra_errors(flight, harness::product<Table>(out_plain, "spin_phase"));
  std::cout << "SRA(T_n) - truth: t_max_model f_peak: max " << corrected.max << " deg, RMS "
            << corrected.rms << " deg; none: max " << plain.max << " deg, RMS " << plain.rms
            << " deg\n";
  EXPECT_LT(corrected.max, 0.005);
  EXPECT_LT(plain.max, 0.06);
  EXPECT_LT(corrected.max, 0.5 * plain.max);

  // The Euler spin rate, not the apparent one (2.48 rev/s = 892 deg/s).
  std::vector<double> a;
  for (int i = 0; i <= 2; ++i)
    a.push_back(fit.doubles(fmt::format(
        "omega_s_a{}_{}", i, i == 0 ? "deg_per_s" : fmt::format("deg_per_s{}", i + 1)))[0]);
  std::cout << "omega_s fit: " << a[0] << " + " << a[1] << " t + " << a[2] << " t^2 deg/s; sigmas "
            << fit.doubles("sigma_omega_s_a0_deg_per_s")[0] << ", "
            << fit.doubles("sigma_omega_s_a1_deg_per_s2")[0] << ", "
            << fit.doubles("sigma_omega_s_a2_deg_per_s3")[0] << "; rate RMS "
            << fit.doubles("residual_rms_deg_per_s")[0] << " deg/s, phase RMS "
            << fit.doubles("phase_residual_rms_deg")[0] << " deg over "
            << fit.doubles("fit_begin_s")[0] << " - " << fit.doubles("fit_end_s")[0]
            << " s (thesis 848.079 - 0.5999e-3 t + 0.24e-6 t^2; truth 847.97 - 4.6e-4 (t - 200))\n";
  double worst = 0;
  for (double t = 100; t <= 450; t += 1) {
    const double fitted = a[0] + a[1] * t + a[2] * t * t;
    worst = std::max(worst, std::abs(fitted - (847.97 - 4.6e-4 * (t - 200))));
  }
  std::cout << "omega_s fit - truth, 100-450 s: max " << worst << " deg/s\n";
  EXPECT_LT(worst, 0.02);
  double mean_rate = 0;
  for (double w : phase.doubles("omega_s_deg_per_s")) mean_rate += w / double(phase.rows());
  EXPECT_NEAR(mean_rate, 847.97, 0.5);

  // Rotation angles at 200 s against the star-sensor truth.
  const double cra = angles.doubles("CRA_deg")[0], sra = angles.doubles("SRA_deg")[0];
  std::cout << "t_ref 200 s: CRA " << cra << " deg (truth 348.29, thesis 345.32), SRA " << sra
            << " deg (truth 135.72, thesis 137.5); phi_c(t0) " << angles.doubles("phi_c_t0_deg")[0]
            << " deg, CRA(t0) " << angles.doubles("CRA_t0_deg")[0] << " deg\n";
  EXPECT_NEAR(wrap_deg(cra - 348.29), 0, 0.01);
  EXPECT_NEAR(wrap_deg(sra - 135.72), 0, 0.01);

  // Without currents Delta phi_c stays flat; the model's own phi_c change is in the raw one.
  double rms = 0, model_change_max = 0;
  for (std::size_t k = 0; k < phase.rows(); ++k) {
    const double d = phase.doubles("delta_phi_c_corrected_deg")[k];
    rms += d * d / double(phase.rows());
    model_change_max =
        std::max(model_change_max, std::abs(phase.doubles("delta_phi_c_deg")[k] - d));
  }
  std::cout << "quiet flight: Delta phi_c (corrected) RMS " << std::sqrt(rms)
            << " deg; model phi_c change from t_ref up to " << model_change_max << " deg\n";
  EXPECT_LT(std::sqrt(rms), 0.005);
}

// rho = 0 (issue 8, sec. 5): the magnetometer still fixes CRA + SRA, its rate omega_s +
// omega_c and Delta phi_c, not CRA, SRA and omega_s apart.
TEST(SpinPhase, WithoutConingGivesCraPlusSraAndDeltaPhiC) {
  auto attitude = physics::star_sensor_attitude_1978();
  attitude.coning_angle_ref = 0;
  attitude.coning_angle_rate = 0;
  const Flight flight = simulate(dipole(), attitude);
  const auto out = run_spin_phase(flight, flight.truth_model, {}, true, false);
  const auto& phase = harness::product<Table>(out, "spin_phase");
  const auto& angles = harness::product<Table>(out, "rotation_angles");
  const auto& fit = harness::product<Table>(out, "spin_fit");
  // Quantities::number (a column key) hides Table::value: read through the base.
  const Table& rows = harness::product<Quantities>(out, "quantities");

  // The truth at 200 s: with rho = 0 the body frame is R_IK Rz(CRA + SRA - 180 deg).
  const auto truth = attitude.angles(200);
  const double total_truth = (truth.coning_rotation + truth.spin_rotation) / degree;
  const double rate_truth = (attitude.spin_rate(200) + attitude.coning_rate) / degree;
  const double total = angles.value(RotationAngles::cra_plus_sra);
  const double rate = angles.value(RotationAngles::omega_s_plus_omega_c);
  std::cout << "rho = 0: (CRA + SRA)(200 s) " << total << " deg (truth "
            << geo::wrap_360(total_truth) << "), omega_s + omega_c " << rate << " deg/s (truth "
            << rate_truth << ")\n";
  EXPECT_NEAR(wrap_deg(total - total_truth), 0, 0.01);
  EXPECT_NEAR(rate, rate_truth, 0.02);
  EXPECT_TRUE(std::isnan(angles.value(RotationAngles::cra)));
  EXPECT_TRUE(std::isnan(angles.value(RotationAngles::sra)));
  EXPECT_TRUE(std::isnan(angles.value(RotationAngles::omega_s)));
  EXPECT_EQ(fit.value(SpinFit::rate), spin_rate::omega_s_plus_omega_c);

  std::map<std::string, std::string> status;
  for (std::size_t k = 0; k < rows.rows(); ++k) {
    status[rows.value(Quantities::quantity, k)] = rows.value(Quantities::status, k);
    EXPECT_EQ(rows.value(Quantities::t_s, k), 200.0);
  }
  EXPECT_EQ(status["CRA"], quantity_status::undetermined);
  EXPECT_EQ(status["SRA"], quantity_status::undetermined);
  EXPECT_EQ(status["omega_s"], quantity_status::undetermined);
  EXPECT_EQ(status["CRA_plus_SRA"], quantity_status::measured);
  EXPECT_EQ(status["omega_s_plus_omega_c"], quantity_status::measured);

  // Delta phi_c per spin: flat without currents, and every spin has one.
  ASSERT_EQ(phase.rows(), flight.maxima.t_max.size());
  double rms = 0;
  for (double d : phase[SpinPhase::delta_phi_c_corrected]) rms += d * d / double(phase.rows());
  std::cout << "rho = 0: Delta phi_c (corrected) RMS " << std::sqrt(rms) << " deg\n";
  EXPECT_LT(std::sqrt(rms), 0.005);
  EXPECT_TRUE(std::isnan(phase[SpinPhase::sra][0]));
}

TEST(SpinPhase, ConstantCenterAndShiftedT0) {
  // Informative: what a coning center without its drift and a 0.1 s error in t_0 cost.
  const auto& flight = quiet_flight();
  const auto out = run_spin_phase(flight, flight.truth_model, {}, false);
  const auto e = sra_errors(flight, harness::product<Table>(out, "spin_phase"));
  const auto& angles = harness::product<Table>(out, "rotation_angles");
  std::cout << "center without drift: SRA(T_n) - truth max " << e.max << " deg, RMS " << e.rms
            << " deg; CRA(200) " << angles.doubles("CRA_deg")[0] << " deg\n";
  EXPECT_LT(e.max, 0.2);

  // The same maxima with t_0 late by 0.1 s.
  harness::RecordingContext context;
  auto shifted = harness::run_stage("magnetometer.spin_phase", {{"t_max_model", "f_peak"}},
                                    {{"per_spin", per_spin_table(flight.maxima)},
                                     {"coning", coning_table(flight.t0 + 0.1)},
                                     {"center", center_table(true)},
                                     {"model", flight.truth_model},
                                     {"trajectory", track()},
                                     {"flight", flight_1978_with_magnetometer()}},
                                    context);
  const double cra_shifted =
      harness::product<Table>(shifted, "rotation_angles").doubles("CRA_deg")[0];
  std::cout << "t0 + 0.1 s: CRA(200) " << cra_shifted << " deg\n";
  // CRA(t_0) hardly changes in 0.1 s (phi_c is slow), so CRA(200) moves by -omega_c * 0.1 s.
  EXPECT_NEAR(wrap_deg(cra_shifted - 348.29), -4.432, 0.01);
}

// --- A field-aligned sheet ----------------------------------------------------------------

TEST(SpinPhase, SheetCurrentStepInDeltaPhiC) {
  const auto main_model = dipole();
  const double t_enter = 200, t_exit = 215, J = 2e-5;
  harness::RecordingContext context;
  const auto sheet = harness::run_stage(
      "fieldmodels.sheet_current",
      {{"t_enter_s", fmt::format("{}", t_enter)},
       {"t_exit_s", fmt::format("{}", t_exit)},
       {"J_A_per_m2", fmt::format("{}", J)},
       {"orientation_deg", "0"}},
      {{"main", main_model}, {"trajectory", track()}, {"flight", flight_1978_with_magnetometer()}},
      context);
  const auto composite = harness::run_stage_with_lists(
      "fieldmodels.composite", {},
      {{"main", {main_model}}, {"perturbations", {sheet.at("perturbation")}}}, context);
  const auto truth_model = std::dynamic_pointer_cast<const FieldModel>(composite.at("model"));
  const auto flight = simulate(truth_model);
  const auto out = run_spin_phase(flight, main_model);  // the stage knows only the main field
  const auto& phase = harness::product<Table>(out, "spin_phase");

  // The step: straight lines through the corrected Delta phi_c on each side, at mid-crossing
  // (the polynomial's smooth share of the step cancels to first order).
  const auto t = phase.doubles("t_max_s");
  const auto d = phase.doubles("delta_phi_c_corrected_deg");
  auto line_at = [&](double a, double b, double at) {
    double n = 0, st = 0, sy = 0, stt = 0, sty = 0;
    for (std::size_t k = 0; k < t.size(); ++k) {
      if (t[k] < a || t[k] > b) continue;
      n += 1;
      st += t[k];
      sy += d[k];
      stt += t[k] * t[k];
      sty += t[k] * d[k];
    }
    const double slope = (n * sty - st * sy) / (n * stt - st * st);
    return (sy - slope * st) / n + slope * at;
  };
  const double middle = 0.5 * (t_enter + t_exit);
  const double measured =
      line_at(t_exit + 2, t_exit + 27, middle) - line_at(t_enter - 27, t_enter - 2, middle);

  // The truth: the change of the tail's azimuth about the true C that the sheet makes.
  const Forward main_forward(*main_model);
  auto phi_c_change = [&](double at) {
    const auto R_IK = flight.forward->attitude.coning_to_inertial(at);
    return wrap_deg((physics::azimuth(R_IK.transpose() * -flight.forward->field(at)) -
                     physics::azimuth(R_IK.transpose() * -main_forward.field(at))) /
                    degree);
  };
  const double expected = phi_c_change(t_exit + 10) - phi_c_change(t_enter - 10);

  // physics.md sec. 6: |Delta phi_c| = |Delta B_y| / (B cos(I - alpha_c)), B_y the
  // transverse (magnetic east) change. The sign from the definitions: phi_c is the TAIL's
  // azimuth about C ~ up, increasing counterclockwise seen from above; the tail lies on the
  // south side of C (the field points north and down), where counterclockwise is eastward; an
  // eastward change of B moves the tail westward. So Delta phi_c = -Delta B_east / (B cos(I -
  // alpha_c)). Ampere: an upward sheet crossed northward turns B westward (up x north = west),
  // so phi_c increases (as the thesis says: positive dphi_c/dt, current out of the ionosphere).
  const auto p_after = smooth_1978_position(t_exit + 10);
  const auto& ff = main_forward.flight_field();
  const auto main_ned = ff.at(t_exit + 10, p_after).field.ned_nT;
  const auto total_ned = flight.forward->flight_field().at(t_exit + 10, p_after).field.ned_nT;
  const auto elements = field_elements(main_ned);
  const Eigen::Vector3d magnetic_east(-std::sin(elements.D_rad), std::cos(elements.D_rad), 0);
  const double dB_east = (total_ned - main_ned).dot(magnetic_east);
  const Eigen::Vector3d C_ecef =
      ff.rotation().inertial_to_ecef(middle) * flight.forward->attitude.coning_center(middle);
  const double alpha_c = geo::local_direction(smooth_1978_position(middle), C_ecef).zenith_angle;
  const double formula = -dB_east / (elements.F_nT * std::cos(elements.I_rad - alpha_c)) / degree;

  std::cout << "sheet " << t_enter << "-" << t_exit << " s, J = " << J
            << " A/m^2 (up): Delta phi_c step measured " << measured << " deg, exact " << expected
            << " deg, formula -dB_east/(B cos(I - alpha_c)) " << formula << " deg (Delta B_east "
            << dB_east << " nT, I " << elements.I_rad / degree << " deg, alpha_c "
            << alpha_c / degree << " deg)\n";
  EXPECT_GT(expected, 0.2);  // upward current crossed northward: phi_c increases
  // A control: the same step measured across a quiet stretch is no step.
  const double quiet = line_at(315, 340, 310) - line_at(280, 305, 310);
  std::cout << "quiet stretch 280-340 s: step " << quiet << " deg\n";
  EXPECT_LT(std::abs(quiet), 0.05 * std::abs(expected));
  EXPECT_NEAR(measured, expected, 0.1 * std::abs(expected));
  EXPECT_NEAR(formula, expected, 0.05 * std::abs(expected));
}

// --- The example flight end to end ---------------------------------------------------------

TEST(SpinPhase, ExampleFlightEndToEnd) {
  // Real T_n: the middle of each spin's high half from the RLCD counts (physics.md sec. 4.2),
  // not the exact peak of f, through the whole chain. Truth coning parameters and center.
  harness::RecordingContext context;
  const auto folder = harness::run_stage("telemetry.flight_folder",
                                         {{"path", LARMOR_EXAMPLE_FLIGHT_DIR}}, {}, context);
  const auto timed = harness::run_stage("magnetometer.light_time", {},
                                        {{"spins", folder.at("spins")},
                                         {"flight", folder.at("meta")},
                                         {"trajectory", folder.at("trajectory")}},
                                        context);
  const auto field =
      harness::run_stage("magnetometer.per_spin_elliptic", {},
                         {{"spins", timed.at("spins")}, {"flight", folder.at("meta")}}, context);
  const auto model = dipole();  // the example flight's field: the IGRF 1975 dipole
  const auto trajectory = std::dynamic_pointer_cast<const Trajectory>(folder.at("trajectory"));
  const Forward forward(*model, trajectory);
  const auto& per_spin = harness::product<PerSpinField>(field, "per_spin");
  const double t0 = geometric_t0(forward, per_spin.doubles("t_max_s")[0]);
  const auto truth = read_csv(std::string(LARMOR_EXAMPLE_FLIGHT_DIR) + "/truth_spins.csv");
  std::map<std::int64_t, double> truth_t_max;  // the exact peaks of f
  for (const auto& row : truth.rows)
    truth_t_max[*parse_csv_integer(row.fields[0])] =
        *parse_csv_double(row.fields[truth.require_column("t_max_s")]);

  struct Result {
    double max_sra = 0, max_dt = 0, cra_error = 0, sra_error = 0;
    std::size_t rows = 0;
  };
  const double t_ref = 130;
  auto run = [&](const std::string& t_max_model) {
    const auto out = harness::run_stage("magnetometer.spin_phase",
                                        {{"t_ref_s", "130"}, {"t_max_model", t_max_model}},
                                        {{"per_spin", field.at("per_spin")},
                                         {"coning", coning_table(t0)},
                                         {"center", center_table(true)},
                                         {"model", model},
                                         {"trajectory", trajectory},
                                         {"flight", folder.at("meta")}},
                                        context);
    const auto& phase = harness::product<Table>(out, "spin_phase");
    const auto& angles = harness::product<Table>(out, "rotation_angles");
    Result r;
    r.rows = phase.rows();
    for (std::size_t k = 0; k < phase.rows(); ++k) {
      const double t = phase.doubles("t_max_s")[k];
      r.max_dt = std::max(r.max_dt, std::abs(t - truth_t_max.at(phase.integers("spin")[k])));
      r.max_sra = std::max(r.max_sra,
                           std::abs(wrap_deg(phase.doubles("SRA_deg")[k] -
                                             forward.attitude.angles(t).spin_rotation / degree)));
    }
    const auto truth_angles = forward.attitude.angles(t_ref);
    r.cra_error = wrap_deg(angles.doubles("CRA_deg")[0] - truth_angles.coning_rotation / degree);
    r.sra_error = wrap_deg(angles.doubles("SRA_deg")[0] - truth_angles.spin_rotation / degree);
    std::cout << "example flight, t_max_model " << t_max_model << ": " << r.rows
              << " spins; |t_max_s - true peak| up to " << r.max_dt * 1e6
              << " us; SRA(T_n) - truth max " << r.max_sra << " deg; at 130 s CRA - truth "
              << r.cra_error << " deg, SRA - truth " << r.sra_error << " deg\n";
    return r;
  };
  const auto modelled = run("high_half_middle");
  const auto as_peak = run("f_peak");
  EXPECT_GT(modelled.rows, 100u);
  EXPECT_LT(modelled.max_sra, 0.005);
  EXPECT_LT(modelled.max_sra, 0.5 * as_peak.max_sra);
  EXPECT_LT(std::abs(modelled.cra_error), 0.01);
  EXPECT_LT(std::abs(modelled.sra_error), 0.005);
}

// --- Bad input ----------------------------------------------------------------------------

std::string stage_error(std::shared_ptr<PerSpinField> per_spin,
                        std::shared_ptr<ConingParameters> coning,
                        std::shared_ptr<ConingCenter> center,
                        const std::map<std::string, std::string>& params = {}) {
  harness::RecordingContext context;
  try {
    harness::run_stage("magnetometer.spin_phase", params,
                       {{"per_spin", per_spin},
                        {"coning", coning},
                        {"center", center},
                        {"model", dipole()},
                        {"trajectory", track()},
                        {"flight", flight_1978_with_magnetometer()}},
                       context);
  } catch (const DataError& e) {
    return e.what();
  }
  return "no error";
}

Maxima few_maxima(int count) {
  Maxima m;
  for (int k = 0; k < count; ++k) {
    m.spin.push_back(k);
    m.t_max.push_back(100 + 0.4035 * k);
    m.period.push_back(0.4035);
  }
  return m;
}

TEST(SpinPhase, BadInputIsADataError) {
  const auto good = few_maxima(40);
  // A missing column is a validation error of the connection now (the inputs declare what
  // they read); the stage checks the values.
  std::string e;
  e = stage_error(per_spin_table(few_maxima(4)), coning_table(100), center_table(true));
  std::cout << "too few spins: " << e << "\n";
  EXPECT_NE(e.find("needs at least 5"), std::string::npos) << e;
  // A lower degree needs fewer.
  EXPECT_EQ(stage_error(per_spin_table(few_maxima(4)), coning_table(100), center_table(true),
                        {{"omega_s_degree", "1"}}),
            "no error");

  auto coning = coning_table(100);
  // A center without the inertial omega_c (its coning input unconnected) is named.
  e = stage_error(per_spin_table(good), coning, center_table(true, std::nan("")));
  std::cout << "no omega_c: " << e << "\n";
  EXPECT_NE(e.find("omega_c_deg_per_s"), std::string::npos) << e;

  // Consecutive spin numbers three periods apart: the counter does not count the maxima.
  auto skipped = few_maxima(40);
  for (std::size_t k = 20; k < skipped.t_max.size(); ++k) skipped.t_max[k] += 2 * 0.4035;
  e = stage_error(per_spin_table(skipped), coning, center_table(true));
  std::cout << "bad counter: " << e << "\n";
  EXPECT_NE(e.find("spin counter"), std::string::npos) << e;
}

}  // namespace
