// starsensor.attitude: the fit's transit model against the SDK's forward model, and the stage
// on identified transits made by that forward model (physics::slit_transits over BSC5 to
// V 5): the 1978 attitude and a rho = 3 deg scenario recovered within the bounds and
// within three of their sigmas, misidentified pulses rejected, star-shared timing errors in
// the covariance, and undetermined input giving undetermined products.

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <random>

#include "attitude_model.hpp"
#include "attitude_test_data.hpp"
#include "flight_fixtures.hpp"
#include "harness.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/flight/stars.hpp"

namespace larmor {
namespace {

namespace att = starsensor::attitude;
constexpr double deg = std::numbers::pi / 180;

const StarCatalogue* bright_stars() {
  static const std::shared_ptr<StarCatalogue> catalogue =
      std::filesystem::exists(debian_bsc5_path) ? read_star_catalogue(debian_bsc5_path, 5.0)
                                                : nullptr;
  return catalogue.get();
}

std::shared_ptr<FlightMeta> flight_with_star_sensor() {
  auto meta = test_fixtures::flight_1978();
  meta->star_sensor = FlightMeta::StarSensor{45, 30, 0.1, 50000, 70, 5};
  return meta;
}

// The identification a perfect identifier would give for these transits.
std::shared_ptr<StarIdentification> identification_of(
    const std::vector<att::test_data::SimulatedTransit>& transits,
    std::string_view status = star_status::identified) {
  std::vector<double> t, sigma, area, V, ra, de, fap;
  std::vector<std::int64_t> bsn, blend;
  for (const auto& s : transits) {
    const auto radec = geo::radec_of(s.transit.star);
    t.push_back(s.transit.t_s);
    sigma.push_back(s.transit.sigma_s);
    area.push_back(1e-3 * std::pow(10.0, -0.4 * s.V_mag));
    V.push_back(s.V_mag);
    ra.push_back(radec.right_ascension / deg);
    de.push_back(radec.declination / deg);
    bsn.push_back(s.transit.star_id);
    blend.push_back(0);
    fap.push_back(1e-9);
  }
  auto id = std::make_shared<StarIdentification>();
  id->set(StarIdentification::t_s, t);
  id->set(StarIdentification::sigma_t_s, sigma);
  id->set(StarIdentification::amplitude, area);
  id->set(StarIdentification::bsn, bsn);
  id->set(StarIdentification::V_mag, V);
  id->set(StarIdentification::ra_deg, ra);
  id->set(StarIdentification::de_deg, de);
  id->set(StarIdentification::blend, blend);
  id->set(StarIdentification::false_alarm_probability, fap);
  id->metadata["status"] = std::string(status);
  return id;
}

struct Run {
  harness::Products out;
  std::string log;
  const StarAttitudeParameters& parameters() const {
    return harness::product<StarAttitudeParameters>(out, "parameters");
  }
  const Quantities& quantities() const { return harness::product<Quantities>(out, "quantities"); }
  const StarTransits& transits() const { return harness::product<StarTransits>(out, "transits"); }
  const StarAttitudeHistory& history() const {
    return harness::product<StarAttitudeHistory>(out, "history");
  }
  double value(const std::string& column) const { return parameters().doubles(column)[0]; }
  double sigma(const std::string& column) const {
    return parameters().doubles("sigma_" + column)[0];
  }
};

Run run_attitude(std::shared_ptr<StarIdentification> id,
                 const std::map<std::string, std::string>& params = {}) {
  harness::RecordingContext context;
  Run run;
  run.out =
      harness::run_stage("starsensor.attitude", params,
                         {{"identification", id}, {"flight", flight_with_star_sensor()}}, context);
  run.log = context.text();
  return run;
}

double wrap_180(double d) {
  return std::remainder(d, 360.0);
}

// Every parameter against the truth, within `factor` times the bounds and within
// three of its sigmas.
void expect_attitude(const Run& run, const physics::ConingAttitude& truth, double factor) {
  const double t_ref = run.value("t_ref_s");
  ASSERT_DOUBLE_EQ(t_ref, 200.0);
  const auto ra_de = truth.coning_center_ra_de(t_ref);
  const auto angles = truth.angles(t_ref);
  const auto check = [&](const std::string& column, double truth_value, double bound, bool angle) {
    double error = run.value(column) - truth_value;
    if (angle) error = wrap_180(error);
    const double sigma = run.sigma(column);
    SCOPED_TRACE(column);
    EXPECT_LT(std::abs(error), bound) << "error " << error << " sigma " << sigma;
    EXPECT_LT(std::abs(error), 3 * sigma) << "error " << error << " sigma " << sigma;
    EXPECT_GT(sigma, 0);
  };
  const double rho0 = truth.coning_angle_ref - truth.coning_angle_rate * truth.t_ref_s;
  // C: within 0.005 deg on the sky at t_ref.
  check("RA_C_deg", ra_de.right_ascension / deg, factor * 0.005 / std::cos(ra_de.declination),
        true);
  check("DE_C_deg", ra_de.declination / deg, factor * 0.005, false);
  check("omega_c_deg_per_s", truth.coning_rate / deg, factor * 0.0005, false);
  check("rho_deg", rho0 / deg, factor * 0.002, false);
  check("CRA_deg", angles.coning_rotation / deg, factor * 0.05, true);
  check("SRA_deg", angles.spin_rotation / deg, factor * 0.05, true);
  check("CRA_plus_SRA_deg", (angles.coning_rotation + angles.spin_rotation) / deg, factor * 0.002,
        true);
  check("omega_s_a0_deg_per_s", truth.spin_rate(t_ref) / deg, factor * 0.001, false);
  // The great-circle distance of C, and C(t) and omega_s(t) over the window from the
  // quantities at 90 and 200 s.
  const Eigen::Vector3d c =
      geo::unit_vector({run.value("RA_C_deg") * deg, run.value("DE_C_deg") * deg});
  EXPECT_LT(physics::angle_between(c, truth.coning_center(t_ref)) / deg, factor * 0.005);
  const auto& q = run.quantities();
  const auto names = q[Quantities::quantity];
  const auto times = q[Quantities::t_s];
  const auto values = q[Quantities::number];
  const auto sigmas = q[Quantities::sigma];
  std::map<std::pair<std::string, double>, std::pair<double, double>> rows;
  for (std::size_t i = 0; i < q.rows(); ++i) rows[{names[i], times[i]}] = {values[i], sigmas[i]};
  for (const double t : {90.0, 200.0}) {
    SCOPED_TRACE(t);
    const auto [ra, sigma_ra] = rows.at({"RA_C", t});
    const auto [de, sigma_de] = rows.at({"DE_C", t});
    EXPECT_LT(
        physics::angle_between(geo::unit_vector({ra * deg, de * deg}), truth.coning_center(t)) /
            deg,
        factor * 0.01);
    const auto [omega_s, sigma_omega_s] = rows.at({"omega_s", t});
    EXPECT_LT(std::abs(omega_s - truth.spin_rate(t) / deg), factor * 0.001);
    EXPECT_LT(std::abs(omega_s - truth.spin_rate(t) / deg), 3 * sigma_omega_s);
    const auto [sum, sigma_sum] = rows.at({"CRA_plus_SRA", t});
    const auto a = truth.angles(t);
    EXPECT_LT(std::abs(wrap_180(sum - (a.coning_rotation + a.spin_rotation) / deg)),
              factor * 0.002);
    EXPECT_LT(std::abs(wrap_180(sum - (a.coning_rotation + a.spin_rotation) / deg)), 3 * sigma_sum);
  }
}

// ---- The model ------------------------------------------------------------------------------

TEST(StarAttitudeModel, TheTwinAndTheAnalyticGradientAreTheSdkForwardModel) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> uniform(70, 520);
  for (const auto& attitude :
       {physics::star_sensor_attitude_1978(), att::test_data::second_scenario_attitude()}) {
    for (const double tilt : {0.0, 0.4 * deg}) {
      auto sensor = physics::slit_sensor_1978();
      sensor.tilt = tilt;
      sensor.optical_axis_angle = 44 * deg;
      const Eigen::VectorXd p = att::to_parameters(attitude, sensor, 1);
      const int n = int(p.size());
      for (int k = 0; k < 50; ++k) {
        const Eigen::Vector3d star =
            Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
        const double t = uniform(rng);
        const auto sdk = physics::cross_slit(attitude, sensor, star, t);
        const double twin = att::cross_slit_angle(p.data(), n, attitude.t_ref_s, star, t);
        std::vector<double> gradient(static_cast<std::size_t>(n));
        const auto fast =
            att::evaluate_cross_slit(p.data(), n, attitude.t_ref_s, star, t, gradient.data());
        EXPECT_NEAR(twin, sdk.angle, 1e-12);
        EXPECT_NEAR(fast.angle, sdk.angle, 1e-12);
        // cross_slit's rate is a central difference over 1 us.
        EXPECT_NEAR(fast.rate, sdk.rate, 1e-7 * std::abs(sdk.rate) + 1e-8);
        // The analytic gradient against dual numbers through the twin.
        using Jet = ceres::Jet<double, 16>;
        ASSERT_LE(n, 16);
        std::vector<Jet> jets(static_cast<std::size_t>(n));
        for (int j = 0; j < n; ++j) jets[std::size_t(j)] = Jet(p[j], j);
        const Jet angle = att::cross_slit_angle(jets.data(), n, attitude.t_ref_s, star, t);
        for (int j = 0; j < n; ++j)
          EXPECT_NEAR(gradient[std::size_t(j)], angle.v[j],
                      1e-9 * (1 + std::abs(angle.v[j])) * (1 + std::abs(t - attitude.t_ref_s)))
              << "parameter " << j;
      }
    }
  }
}

TEST(StarAttitudeModel, RereferencingKeepsTheAttitude) {
  const auto attitude = physics::star_sensor_attitude_1978();
  auto a = attitude;
  a.spin_rate_coefficients.push_back(3e-7);
  const auto sensor = physics::slit_sensor_1978();
  const Eigen::VectorXd p = att::to_parameters(a, sensor, 2);
  const Eigen::VectorXd moved = att::rereference_matrix(int(p.size()), 200, 90) * p;
  const auto b = att::to_attitude(moved, 90);
  for (const double t : {70.0, 200.0, 520.0}) {
    EXPECT_NEAR((a.body_to_inertial(t) - b.body_to_inertial(t)).norm(), 0, 1e-9) << t;
    EXPECT_NEAR(a.spin_rate(t), b.spin_rate(t), 1e-12);
  }
}

// ---- The stage --------------------------------------------------------------------------------

TEST(StarAttitude, Recovers1978AttitudeFromAPulseList) {
  if (!bright_stars()) GTEST_SKIP() << "xplanet is not installed";
  const auto truth = physics::star_sensor_attitude_1978();
  att::test_data::Noise noise;  // the pulse list's 2e-5 s receiver-time jitter
  noise.seed = 11;
  const auto transits = att::test_data::simulate(truth, physics::slit_sensor_1978(),
                                                 *bright_stars(), 5.0, 70, 520, noise);
  ASSERT_GT(transits.size(), 250000u);  // the issue: ~300 k transits of V < 5 stars
  const auto run = run_attitude(identification_of(transits));
  ASSERT_EQ(run.parameters().rows(), 1u) << run.log;
  EXPECT_EQ(run.parameters().metadata.at("status"), star_status::identified);
  expect_attitude(run, truth, 1.0);
  // Residuals: the pulse list's jitter, every transit used.
  const auto residual = run.transits()[StarTransits::residual_s];
  double sum = 0;
  for (const double r : residual) sum += r * r;
  EXPECT_NEAR(std::sqrt(sum / double(residual.size())), 2e-5, 1e-6);
  // The history: windows of about one coning period (8.1 s), each near the truth.
  const auto& history = run.history();
  EXPECT_GT(history.rows(), 40u);
  std::size_t within = 0, within_omega_s = 0;
  for (std::size_t i = 0; i < history.rows(); ++i) {
    const double t = history.doubles("t_s")[i];
    const auto a = truth.angles(t);
    const double error = wrap_180(history.doubles("CRA_plus_SRA_deg")[i] -
                                  (a.coning_rotation + a.spin_rotation) / deg);
    within += std::abs(error) < 3 * history.doubles("sigma_CRA_plus_SRA_deg")[i];
    const Eigen::Vector3d c = geo::unit_vector(
        {history.doubles("RA_C_deg")[i] * deg, history.doubles("DE_C_deg")[i] * deg});
    EXPECT_LT(physics::angle_between(c, truth.coning_center(t)) / deg, 0.01) << t;
    within_omega_s += std::abs(history.doubles("omega_s_deg_per_s")[i] - truth.spin_rate(t) / deg) <
                      3 * history.doubles("sigma_omega_s_deg_per_s")[i];
  }
  EXPECT_GE(double(within), 0.9 * double(history.rows()));
  EXPECT_GE(double(within_omega_s), 0.9 * double(history.rows()));
}

TEST(StarAttitude, RecoversARho3DegreeScenarioWithTwiceTheNoise) {
  if (!bright_stars()) GTEST_SKIP() << "xplanet is not installed";
  const auto truth = att::test_data::second_scenario_attitude();
  att::test_data::Noise noise;
  noise.seed = 12;
  noise.list_jitter_s = 4e-5;
  noise.raw_detection = true;  // plus a detection-like sigma from each pulse's width and SNR
  noise.snr_at_V4 = 4.5;
  const auto transits = att::test_data::simulate(truth, physics::slit_sensor_1978(),
                                                 *bright_stars(), 5.0, 70, 520, noise);
  const auto run = run_attitude(identification_of(transits));
  ASSERT_EQ(run.parameters().rows(), 1u) << run.log;
  expect_attitude(run, truth, 2.0);
}

TEST(StarAttitude, TheRobustFitRejectsMisidentifiedPulses) {
  if (!bright_stars()) GTEST_SKIP() << "xplanet is not installed";
  const auto truth = physics::star_sensor_attitude_1978();
  att::test_data::Noise noise;
  noise.seed = 13;
  noise.misidentified = 0.005;
  const auto transits = att::test_data::simulate(truth, physics::slit_sensor_1978(),
                                                 *bright_stars(), 5.0, 70, 520, noise);
  const auto run = run_attitude(identification_of(transits));
  ASSERT_EQ(run.parameters().rows(), 1u) << run.log;
  expect_attitude(run, truth, 1.0);
  const auto used = run.transits().integers("used");
  std::size_t wrong = 0, wrong_used = 0, right = 0, right_rejected = 0;
  for (std::size_t i = 0; i < transits.size(); ++i) {
    if (transits[i].misidentified) {
      ++wrong;
      wrong_used += used[i] != 0;
    } else {
      ++right;
      right_rejected += used[i] == 0;
    }
  }
  EXPECT_GT(wrong, 1000u);
  // A misidentified star lies degrees off the slit, unless it happens to cross near the
  // same time (then it is within 5 sigma and harmless).
  EXPECT_LT(double(wrong_used), 0.01 * double(wrong));
  EXPECT_LT(double(right_rejected), 1e-4 * double(right));
}

// One star's transits share an error (a neighbour pulls every centroid alike): the covariance
// grouped by star covers the errors, the independent-transit one is several times too small.
TEST(StarAttitude, StarSharedErrorsAreInTheCovariance) {
  if (!bright_stars()) GTEST_SKIP() << "xplanet is not installed";
  const auto truth = physics::star_sensor_attitude_1978();
  double pull2_clusters = 0, pull2_independent = 0;
  int count = 0;
  for (const std::uint64_t seed : {21, 22, 23, 24}) {
    att::test_data::Noise noise;
    noise.seed = seed;
    noise.raw_detection = true;
    noise.star_offset_s = 2e-5;
    const auto transits = att::test_data::simulate(truth, physics::slit_sensor_1978(),
                                                   *bright_stars(), 5.0, 150, 250, noise);
    const auto id = identification_of(transits);
    const auto clusters = run_attitude(id);
    const auto independent = run_attitude(id, {{"covariance", "independent"}});
    ASSERT_EQ(clusters.parameters().rows(), 1u) << clusters.log;
    const auto a = truth.angles(200);
    const auto ra_de = truth.coning_center_ra_de(200);
    const std::vector<std::pair<std::string, double>> checks{
        {"RA_C_deg", ra_de.right_ascension / deg},
        {"DE_C_deg", ra_de.declination / deg},
        {"rho_deg", (truth.coning_angle_ref - 200 * truth.coning_angle_rate) / deg},
        {"CRA_plus_SRA_deg", (a.coning_rotation + a.spin_rotation) / deg},
        {"omega_s_a0_deg_per_s", truth.spin_rate(200) / deg}};
    for (const auto& [column, value] : checks) {
      const double error = wrap_180(clusters.value(column) - value);
      SCOPED_TRACE(column);
      EXPECT_LT(std::abs(error), 3.5 * clusters.sigma(column));
      pull2_clusters += std::pow(error / clusters.sigma(column), 2);
      pull2_independent += std::pow(error / independent.sigma(column), 2);
      ++count;
    }
    EXPECT_GT(clusters.sigma("CRA_plus_SRA_deg"), 2 * independent.sigma("CRA_plus_SRA_deg"));
  }
  const double rms_clusters = std::sqrt(pull2_clusters / count);
  const double rms_independent = std::sqrt(pull2_independent / count);
  EXPECT_LT(rms_clusters, 1.6);
  EXPECT_GT(rms_clusters, 0.4);
  EXPECT_GT(rms_independent, 2.5);
}

// The star_offsets covariance lies above the delete-one-star jackknife in every
// direction (it is the jackknife plus the positive part of the offset model's excess), and
// with a per-star shared offset it is well above the independent-transit covariance.
TEST(StarAttitude, StarOffsetCovarianceIsAboveTheJackknife) {
  if (!bright_stars()) GTEST_SKIP() << "xplanet is not installed";
  const auto truth = physics::star_sensor_attitude_1978();
  att::test_data::Noise noise;
  noise.seed = 31;
  noise.raw_detection = true;
  noise.star_offset_s = 2e-5;
  const auto transits = att::test_data::simulate(truth, physics::slit_sensor_1978(),
                                                 *bright_stars(), 5.0, 150, 250, noise);
  const auto id = identification_of(transits);
  const auto offsets = run_attitude(id, {{"covariance", "star_offsets"}});
  const auto jackknife = run_attitude(id);
  const auto independent = run_attitude(id, {{"covariance", "independent"}});
  ASSERT_EQ(offsets.parameters().rows(), 1u) << offsets.log;
  EXPECT_EQ(offsets.parameters().metadata.at("covariance"), "star_offsets");
  for (const auto* column : {"RA_C_deg", "DE_C_deg", "rho_deg", "CRA_deg", "SRA_deg",
                             "CRA_plus_SRA_deg", "omega_s_a0_deg_per_s", "omega_c_deg_per_s"}) {
    SCOPED_TRACE(column);
    EXPECT_GE(offsets.sigma(column), jackknife.sigma(column) * (1 - 1e-9));
    EXPECT_LT(offsets.sigma(column), 10 * jackknife.sigma(column));
  }
  EXPECT_GT(offsets.sigma("CRA_plus_SRA_deg"), 2 * independent.sigma("CRA_plus_SRA_deg"));
}

// ---- Undetermined input -------------------------------------------------------------------

void expect_undetermined(const Run& run, std::string_view status) {
  EXPECT_EQ(run.parameters().rows(), 0u);
  EXPECT_EQ(run.parameters().metadata.at("status"), status);
  EXPECT_EQ(run.history().rows(), 0u);
  const auto& q = run.quantities();
  ASSERT_GT(q.rows(), 0u);
  for (const auto& s : q[Quantities::status]) EXPECT_EQ(s, quantity_status::undetermined);
  std::size_t timed_cra_plus_sra = 0;
  for (const auto& name : q[Quantities::quantity]) timed_cra_plus_sra += name == "CRA_plus_SRA";
  EXPECT_EQ(timed_cra_plus_sra, 2u);  // at 90 and 200 s
}

TEST(StarAttitude, AnUndeterminedIdentificationGivesAnUndeterminedAttitude) {
  std::vector<att::test_data::SimulatedTransit> transits(50);
  for (std::size_t i = 0; i < transits.size(); ++i) {
    transits[i].transit.t_s = 70 + 0.01 * double(i);
    transits[i].transit.sigma_s = 2e-5;
    transits[i].transit.star_id = 0;
  }
  const auto run = run_attitude(identification_of(transits, star_status::undetermined));
  expect_undetermined(run, star_status::undetermined);
  EXPECT_EQ(run.transits().rows(), 50u);
}

TEST(StarAttitude, NoStarDataGivesEmptyProducts) {
  const auto run = run_attitude(identification_of({}, star_status::no_star_data));
  expect_undetermined(run, star_status::no_star_data);
  EXPECT_EQ(run.transits().rows(), 0u);
}

TEST(StarAttitude, TooFewTransitsAreUndeterminedNotAnError) {
  if (!bright_stars()) GTEST_SKIP() << "xplanet is not installed";
  const auto truth = physics::star_sensor_attitude_1978();
  auto transits = att::test_data::simulate(truth, physics::slit_sensor_1978(), *bright_stars(), 5.0,
                                           100, 100.02, {});
  ASSERT_LT(transits.size(), 30u);
  const auto run = run_attitude(identification_of(transits));
  expect_undetermined(run, star_status::undetermined);
  EXPECT_NE(run.log.find("at least 30"), std::string::npos) << run.log;
}

}  // namespace
}  // namespace larmor
