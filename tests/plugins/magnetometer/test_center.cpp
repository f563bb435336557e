// magnetometer.coning_center against independent geometry:
// - a hand-made field (straight down everywhere, so the tail is the local geodetic up, computed
//   here from geodesy and the Earth rotation) with a known C: the two cone intersections contain
//   C and its mirror image about the plane of u1, u2;
// - cones that miss (apart, and one inside the other): the closure, the minimal change of
//   theta_c2 derived by hand, the touching solution, and the trajectory-plane option;
// - least squares along a 1978-like trajectory in IGRF with 0.01 deg noise: C recovered within a
//   few sigma, and the sigmas agree with the scatter over seeds; with a drifting C as well;
// - the local direction and the RA/DE of date against a local frame built by hand;
// - bad input.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <iostream>
#include <numbers>
#include <random>

#include "flight_fixtures.hpp"
#include "harness.hpp"
#include "larmor/flight/coning.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/geo/celestial.hpp"
#include "larmor/geo/earth_rotation.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/units.hpp"

using namespace larmor;

namespace {

using larmor::units::degree;
constexpr const char* launch_1978 = "1978-03-09T08:13:10Z";

double angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

Eigen::Vector3d unit_radec_deg(double ra_deg, double de_deg) {
  return geo::unit_vector({ra_deg * degree, de_deg * degree});
}

// A field pointing straight down (geodetic) everywhere: its tail is the local up.
class VerticalField final : public FieldModel {
 public:
  VerticalField() : FieldModel({"vertical test field", "test", 1900, 2100, 0, false, false}) {}
  [[nodiscard]] FieldVector field(double, const geo::Geodetic& position) const override {
    const Eigen::Vector3d ned(0, 0, 50'000);
    return {ned, geo::ned_to_ecef(position) * ned};
  }
  [[nodiscard]] FieldWithRate field_with_rate(double year,
                                              const geo::Geodetic& position) const override {
    return {field(year, position), {}};
  }
};

// The hand-made track: due north from 50 to 80 deg latitude in 600 s at 100 km, linear in time
// so the 1 Hz fixes interpolate it exactly.
geo::Geodetic hand_made_position(double t) {
  return {(50.0 + 30.0 * t / 600.0) * degree, -147.48 * degree, 100e3};
}

// The 1978-like track (physics.md sec. 7): height a parabola through 0 at t = 0 and 310 km at
// 292 s; ground track a great circle (on a sphere) at azimuth 28 deg from Poker Flat, at
// 469 m/s horizontal speed at the payload's height.
geo::Geodetic position_1978(double t) {
  const double radius = 6371e3, lat0 = 65.12 * degree, lon0 = -147.48 * degree;
  const double azimuth = 28 * degree, apogee = 310e3, t_apogee = 292.0;
  const auto height = [&](double s) {
    return apogee * s * (2 * t_apogee - s) / (t_apogee * t_apogee);
  };
  // Central angle travelled: integral of 469 / (R + h) by Simpson's rule.
  const int n = 200;
  double sum = 0;
  for (int k = 0; k <= n; ++k) {
    const double s = t * k / n;
    const double weight = (k == 0 || k == n) ? 1 : (k % 2 == 1 ? 4 : 2);
    sum += weight * 469.0 / (radius + height(s));
  }
  const double sigma = sum * t / (3.0 * n);
  const double lat = std::asin(std::sin(lat0) * std::cos(sigma) +
                               std::cos(lat0) * std::sin(sigma) * std::cos(azimuth));
  const double lon = lon0 + std::atan2(std::sin(azimuth) * std::sin(sigma) * std::cos(lat0),
                                       std::cos(sigma) - std::sin(lat0) * std::sin(lat));
  return {lat, lon, height(t)};
}

std::shared_ptr<const FieldModel> model_stage(const std::string& type) {
  harness::RecordingContext context;
  return std::dynamic_pointer_cast<const FieldModel>(
      harness::run_stage(type, {}, {}, context).at("model"));
}

// The tail u = -B/|B| in I at time t, evaluated here with the SDK's pieces (not the stage).
struct Tails {
  const FieldModel& model;
  std::function<geo::Geodetic(double)> position;
  geo::FlightClock clock{launch_1978};
  geo::EarthRotation rotation;
  Tails(const FieldModel& m, std::function<geo::Geodetic(double)> p, double t_end)
      : model(m), position(std::move(p)), rotation(clock, 0, t_end) {}
  Eigen::Vector3d operator()(double t) const {
    const auto b = model.field(clock.decimal_year_utc(t), position(t)).ecef_nT;
    return -(rotation.ecef_to_inertial(t) * b).normalized();
  }
};

std::shared_ptr<ThetaCSeries> theta_c_table(const std::vector<double>& t,
                                            const std::vector<double>& theta_deg) {
  std::vector<std::int64_t> spin(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) spin[i] = static_cast<std::int64_t>(i);
  auto table = std::make_shared<ThetaCSeries>();
  table->set(ThetaCSeries::spin, spin)
      .set(ThetaCSeries::t_mid_s, t)
      .set(ThetaCSeries::theta_c, theta_deg)
      .set(ThetaCSeries::residual, std::vector<double>(t.size(), 0.0));
  return table;
}

std::shared_ptr<ThetaCFit> line_fit(double theta_c0_deg, double rate_deg_per_s) {
  auto table = std::make_shared<ThetaCFit>();
  table->set(ThetaCFit::theta_c0, {theta_c0_deg}).set(ThetaCFit::theta_c_rate, {rate_deg_per_s});
  return table;
}

// The straight line through (t1, theta1) and (t2, theta2), as a one-row fit table.
std::shared_ptr<ThetaCFit> fit_through(double t1, double theta1_deg, double t2, double theta2_deg) {
  const double rate = (theta2_deg - theta1_deg) / (t2 - t1);
  return line_fit(theta1_deg - rate * t1, rate);
}

struct Solution {
  std::string method;
  Eigen::Vector3d c;
  std::size_t row;
};

std::vector<Solution> solutions(const Table& center) {
  std::vector<Solution> out;
  for (std::size_t k = 0; k < center.rows(); ++k)
    out.push_back({center.strings("method")[k],
                   unit_radec_deg(center.doubles("RA_deg")[k], center.doubles("DE_deg")[k]), k});
  return out;
}

const Solution* find(const std::vector<Solution>& all, const std::string& method) {
  for (const auto& s : all)
    if (s.method == method) return &s;
  return nullptr;
}

harness::Products run_center(const std::map<std::string, std::string>& params,
                             std::shared_ptr<ThetaCSeries> theta_c,
                             std::shared_ptr<const FieldModel> model,
                             std::shared_ptr<Trajectory> track,
                             std::shared_ptr<ThetaCFit> fit,
                             harness::RecordingContext& context,
                             std::shared_ptr<ConingParameters> coning = nullptr) {
  harness::Products inputs{{"theta_c", std::move(theta_c)},
                           {"model", std::move(model)},
                           {"trajectory", std::move(track)},
                           {"flight", test_fixtures::flight_1978()}};
  if (fit) inputs["fit"] = std::move(fit);
  if (coning) inputs["coning"] = std::move(coning);
  return harness::run_stage("magnetometer.coning_center", params, inputs, context);
}

// A series of exact theta_c = angle(C, u(t)) at `times`.
std::shared_ptr<ThetaCSeries> exact_series(const Tails& tails,
                                           const Eigen::Vector3d& c,
                                           const std::vector<double>& times) {
  std::vector<double> theta;
  for (double t : times) theta.push_back(angle(c, tails(t)) / degree);
  return theta_c_table(times, theta);
}

std::vector<double> times_between(double first, double last, double step) {
  std::vector<double> t;
  for (double s = first; s <= last + 1e-9; s += step) t.push_back(s);
  return t;
}

// --- Hand-made geometry -------------------------------------------------------------------

TEST(ConingCenter, IntersectionsContainTheTruthAndItsMirrorImage) {
  const auto model = std::make_shared<VerticalField>();
  const auto track = test_fixtures::trajectory_of(hand_made_position, 0, 600);
  const Tails tails(*model, hand_made_position, 600);
  const double t1 = 100, t2 = 400;
  const Eigen::Vector3d u1 = tails(t1), u2 = tails(t2);
  // C about 40 deg from both tails, off their plane.
  const Eigen::Vector3d c_true = unit_radec_deg(150.0, 40.0);
  const double theta1 = angle(c_true, u1) / degree, theta2 = angle(c_true, u2) / degree;
  std::cout << "hand-made: tails " << angle(u1, u2) / degree << " deg apart, theta_c1 " << theta1
            << " deg, theta_c2 " << theta2 << " deg\n";

  harness::RecordingContext context;
  const auto out = run_center({{"t1_s", "100"}, {"t2_s", "400"}},
                              exact_series(tails, c_true, times_between(20, 580, 5)), model, track,
                              fit_through(t1, theta1, t2, theta2), context);
  const auto& center = harness::product<Table>(out, "center");
  const auto all = solutions(center);
  ASSERT_EQ(center.rows(), 3u) << context.text();
  EXPECT_EQ(all[0].method, "least_squares");
  const auto* first = find(all, "intersection_1");
  const auto* second = find(all, "intersection_2");
  ASSERT_TRUE(first && second);

  // Both lie on both cones.
  for (const auto* s : {first, second}) {
    EXPECT_NEAR(angle(s->c, u1) / degree, theta1, 1e-9);
    EXPECT_NEAR(angle(s->c, u2) / degree, theta2, 1e-9);
    EXPECT_NEAR(center.doubles("closure_deg")[s->row], 0.0, 1e-12);
    EXPECT_NEAR(center.doubles("theta_c2_change_deg")[s->row], 0.0, 1e-9);
  }
  // One is the truth, the other its reflection about the plane of u1, u2.
  const Eigen::Vector3d normal = u1.cross(u2).normalized();
  const Eigen::Vector3d mirror = c_true - 2 * c_true.dot(normal) * normal;
  const double to_first = angle(first->c, c_true), to_second = angle(second->c, c_true);
  const Eigen::Vector3d& other = to_first < to_second ? second->c : first->c;
  std::cout << "hand-made: intersection errors " << std::min(to_first, to_second) / degree
            << " deg (truth), " << angle(other, mirror) / degree << " deg (mirror)\n";
  EXPECT_LT(std::min(to_first, to_second) / degree, 1e-8);
  EXPECT_LT(angle(other, mirror) / degree, 1e-8);
  EXPECT_GT(angle(first->c, second->c) / degree, 1.0);

  // The exact series has one answer: the truth (the up direction's path is not a great
  // circle, so the mirror fits worse).
  EXPECT_LT(angle(all[0].c, c_true) / degree, 1e-6);
  std::cout << "hand-made: least squares error " << angle(all[0].c, c_true) / degree
            << " deg, series RMS " << center.doubles("series_rms_deg")[0] << " deg\n";
}

TEST(ConingCenter, ThetaCFromTheSeriesWithoutAFit) {
  // No fit input: theta_c at t1, t2 from a local line through the spins; the exact series is
  // curved, so the cones are slightly off, but far less than the 20 s window's curvature bound.
  const auto model = std::make_shared<VerticalField>();
  const auto track = test_fixtures::trajectory_of(hand_made_position, 0, 600);
  const Tails tails(*model, hand_made_position, 600);
  const Eigen::Vector3d c_true = unit_radec_deg(150.0, 40.0);
  harness::RecordingContext context;
  const auto out = run_center({{"t1_s", "100"}, {"t2_s", "400"}},
                              exact_series(tails, c_true, times_between(20, 580, 0.4)), model,
                              track, nullptr, context);
  const auto& center = harness::product<Table>(out, "center");
  double nearest = 180;
  for (const auto& s : solutions(center))
    if (s.method.rfind("intersection", 0) == 0)
      nearest = std::min(nearest, angle(s.c, c_true) / degree);
  std::cout << "series without fit: nearest intersection " << nearest << " deg from the truth\n";
  EXPECT_LT(nearest, 0.01);
  EXPECT_NE(center.metadata.at("theta_c_source").find("local"), std::string::npos);
}

// Cones that miss: the touching solution keeps theta_c1 and changes theta_c2 by the gap.
void check_missing_cones(double theta1_deg,
                         double theta2_deg,
                         double expected_change_deg,
                         const char* name) {
  const auto model = std::make_shared<VerticalField>();
  const auto track = test_fixtures::trajectory_of(hand_made_position, 0, 600);
  const Tails tails(*model, hand_made_position, 600);
  const double t1 = 100, t2 = 400;
  const Eigen::Vector3d u1 = tails(t1), u2 = tails(t2);
  harness::RecordingContext context;
  const auto out = run_center({{"t1_s", "100"}, {"t2_s", "400"}, {"trajectory_plane", "true"}},
                              theta_c_table({100, 250, 400}, {theta1_deg, 30, theta2_deg}), model,
                              track, fit_through(t1, theta1_deg, t2, theta2_deg), context);
  const auto& center = harness::product<Table>(out, "center");
  const auto all = solutions(center);
  EXPECT_EQ(find(all, "intersection_1"), nullptr) << name;
  const auto* touching = find(all, "touching");
  ASSERT_NE(touching, nullptr) << name << "\n" << context.text();
  const double change = center.doubles("theta_c2_change_deg")[touching->row];
  const double closure = center.doubles("closure_deg")[touching->row];
  std::cout << name << ": tails " << angle(u1, u2) / degree << " deg apart, closure " << closure
            << " deg, theta_c2 change " << change << " deg (expected " << expected_change_deg
            << ")\n";
  EXPECT_NEAR(change, expected_change_deg, 1e-9) << name;
  EXPECT_NEAR(closure, std::abs(expected_change_deg), 1e-9) << name;
  EXPECT_NEAR(angle(touching->c, u1) / degree, theta1_deg, 1e-9) << name;
  EXPECT_NEAR(angle(touching->c, u2) / degree, theta2_deg + expected_change_deg, 1e-9) << name;
  EXPECT_NEAR(touching->c.dot(u1.cross(u2).normalized()), 0.0, 1e-12) << name;
  EXPECT_NE(context.text().find("the cones miss by"), std::string::npos) << context.text();

  // The trajectory plane: the vertical plane of the northward track at t1, in I at t1.
  const auto* plane = find(all, "trajectory_plane");
  ASSERT_NE(plane, nullptr) << name;
  const auto p1 = hand_made_position(t1);
  const Eigen::Matrix3d ned = geo::ned_to_ecef(p1);
  const Eigen::Vector3d plane_normal_ecef =
      ned.col(1);  // due north track: the plane's normal is east
  const Eigen::Vector3d plane_normal = tails.rotation.ecef_to_inertial(t1) * plane_normal_ecef;
  EXPECT_NEAR(plane->c.dot(plane_normal), 0.0, 1e-9) << name;
  EXPECT_NEAR(angle(plane->c, u1) / degree, theta1_deg, 1e-9) << name;
}

TEST(ConingCenter, ConesApart) {
  const VerticalField model;
  const Tails tails(model, hand_made_position, 600);
  const double gamma = angle(tails(100), tails(400)) / degree;
  // theta_c1 + theta_c2 < gamma: raise theta_c2 by gamma - theta_c1 - theta_c2.
  check_missing_cones(0.4 * gamma, 0.3 * gamma, 0.3 * gamma, "cones apart");
}

TEST(ConingCenter, ConeInsideTheOther) {
  const VerticalField model;
  const Tails tails(model, hand_made_position, 600);
  const double gamma = angle(tails(100), tails(400)) / degree;
  // As in 1978: theta_c1 > theta_c2 + gamma by 0.3 deg; raise theta_c2 by 0.3 deg.
  check_missing_cones(45.0, 45.0 - gamma - 0.3, 0.3, "cone 2 inside cone 1");
  // theta_c2 > theta_c1 + gamma: lower theta_c2 by theta_c2 - theta_c1 - gamma.
  check_missing_cones(30.0, 30.0 + gamma + 0.5, -0.5, "cone 1 inside cone 2");
}

// --- Least squares along a 1978-like flight ----------------------------------------------

struct LeastSquaresRun {
  double ra, de, sigma_ra, sigma_de, corr, ra_rate = 0, de_rate = 0, sigma_ra_rate = 0,
                                           sigma_de_rate = 0;
};

const std::shared_ptr<const FieldModel>& igrf() {
  static const auto model = model_stage("fieldmodels.igrf");
  return model;
}

LeastSquaresRun run_1978(unsigned seed,
                         bool drift,
                         const Eigen::Vector3d* c_fixed,
                         harness::RecordingContext& context,
                         std::shared_ptr<const Table>* out_table = nullptr) {
  static const auto track = test_fixtures::trajectory_of(position_1978, 0, 560);
  static const Tails tails(*igrf(), position_1978, 560);
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<double> t = times_between(70, 520, 0.4), theta;
  for (double s : t) {
    // The star-sensor truth (physics.md sec. 5), or a fixed C.
    const Eigen::Vector3d c =
        c_fixed ? *c_fixed : unit_radec_deg(243.75 - 1.72e-4 * s, 73.30 - 1.49e-4 * s);
    theta.push_back(angle(c, tails(s)) / degree + noise(random));
  }
  const auto out =
      run_center({{"t1_s", "90"}, {"t2_s", "490"}, {"drift", drift ? "true" : "false"}},
                 theta_c_table(t, theta), igrf(), track, nullptr, context);
  const auto table = std::dynamic_pointer_cast<const Table>(out.at("center"));
  if (out_table) *out_table = table;
  EXPECT_EQ(table->strings("method")[0], "least_squares");
  return {table->doubles("RA_deg")[0],
          table->doubles("DE_deg")[0],
          table->doubles("sigma_RA_deg")[0],
          table->doubles("sigma_DE_deg")[0],
          table->doubles("corr_RA_DE")[0],
          table->doubles("RA_rate_deg_per_s")[0],
          table->doubles("DE_rate_deg_per_s")[0],
          table->doubles("sigma_RA_rate_deg_per_s")[0],
          table->doubles("sigma_DE_rate_deg_per_s")[0]};
}

TEST(ConingCenter, LeastSquaresRecoversTheCenterWithHonestSigmas) {
  const Eigen::Vector3d c_true = unit_radec_deg(243.75, 73.30);
  const int seeds = 20;
  double sum_ra = 0, sum_de = 0, sum2_ra = 0, sum2_de = 0, mean_sigma_ra = 0, mean_sigma_de = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    harness::RecordingContext context;
    const auto fit = run_1978(static_cast<unsigned>(seed), false, &c_true, context);
    const double dra = std::remainder(fit.ra - 243.75, 360.0), dde = fit.de - 73.30;
    if (seed <= 3)
      std::cout << "1978-like, seed " << seed << ": RA " << fit.ra << " +- " << fit.sigma_ra
                << " DE " << fit.de << " +- " << fit.sigma_de << " deg, corr " << fit.corr << "\n"
                << (seed == 1 ? context.text() + "\n" : "");
    // Within 5 sigma for every seed (a 1-in-10^6 event per coordinate for a Gaussian).
    EXPECT_LT(std::abs(dra), 5 * fit.sigma_ra) << "seed " << seed;
    EXPECT_LT(std::abs(dde), 5 * fit.sigma_de) << "seed " << seed;
    sum_ra += dra;
    sum_de += dde;
    sum2_ra += dra * dra;
    sum2_de += dde * dde;
    mean_sigma_ra += fit.sigma_ra / seeds;
    mean_sigma_de += fit.sigma_de / seeds;
  }
  // Scatter about the truth against the reported sigma: for 20 seeds the ratio of an RMS to
  // the true sigma lies within 0.6-1.4 with >99% probability.
  const double rms_ra = std::sqrt(sum2_ra / seeds), rms_de = std::sqrt(sum2_de / seeds);
  std::cout << "1978-like, " << seeds << " seeds: mean error RA " << sum_ra / seeds << " DE "
            << sum_de / seeds << " deg; RMS error RA " << rms_ra << " DE " << rms_de
            << " deg; mean sigma RA " << mean_sigma_ra << " DE " << mean_sigma_de << " deg\n";
  EXPECT_GT(rms_ra / mean_sigma_ra, 0.6);
  EXPECT_LT(rms_ra / mean_sigma_ra, 1.4);
  EXPECT_GT(rms_de / mean_sigma_de, 0.6);
  EXPECT_LT(rms_de / mean_sigma_de, 1.4);
}

TEST(ConingCenter, LeastSquaresWithDriftFollowsTheStarSensorTruth) {
  harness::RecordingContext context;
  const auto fit = run_1978(7, true, nullptr, context);
  // Truth at t1 = 90 s.
  const double ra_true = 243.75 - 1.72e-4 * 90, de_true = 73.30 - 1.49e-4 * 90;
  std::cout << "drift: RA(90 s) " << fit.ra << " +- " << fit.sigma_ra << " (truth " << ra_true
            << "), DE(90 s) " << fit.de << " +- " << fit.sigma_de << " (truth " << de_true
            << "); rates RA " << fit.ra_rate << " +- " << fit.sigma_ra_rate << " DE " << fit.de_rate
            << " +- " << fit.sigma_de_rate << " deg/s (truth -1.72e-4, -1.49e-4)\n";
  EXPECT_LT(std::abs(std::remainder(fit.ra - ra_true, 360.0)), 5 * fit.sigma_ra);
  EXPECT_LT(std::abs(fit.de - de_true), 5 * fit.sigma_de);
  EXPECT_LT(std::abs(fit.ra_rate + 1.72e-4), 5 * fit.sigma_ra_rate);
  EXPECT_LT(std::abs(fit.de_rate + 1.49e-4), 5 * fit.sigma_de_rate);
}

// Precession J2000 -> date with the IAU 1976 angles (Lieske et al. 1977) written out here, as
// an independent check of the of-date columns: P = R3(-z) R2(theta) R3(-zeta), R_i the frame
// rotations. Nutation (at most 17" in longitude, 9" in obliquity) is left out: at DE 73 deg it
// moves RA by up to 0.02 deg and DE by up to 0.005 deg.
Eigen::Vector3d precessed(double decimal_year, const Eigen::Vector3d& c) {
  const double T = (decimal_year - 2000.0) / 100.0, arcsec = degree / 3600;
  const double zeta = (2306.2181 * T + 0.30188 * T * T + 0.017998 * T * T * T) * arcsec;
  const double z = (2306.2181 * T + 1.09468 * T * T + 0.018203 * T * T * T) * arcsec;
  const double theta = (2004.3109 * T - 0.42665 * T * T - 0.041833 * T * T * T) * arcsec;
  auto R3 = [](double a) {
    Eigen::Matrix3d m;
    m << std::cos(a), std::sin(a), 0, -std::sin(a), std::cos(a), 0, 0, 0, 1;
    return m;
  };
  auto R2 = [](double a) {
    Eigen::Matrix3d m;
    m << std::cos(a), 0, -std::sin(a), 0, 1, 0, std::sin(a), 0, std::cos(a);
    return m;
  };
  return R3(-z) * R2(theta) * R3(-zeta) * c;
}

TEST(ConingCenter, LocalDirectionAndOfDateAgainstAFrameBuiltByHand) {
  harness::RecordingContext context;
  std::shared_ptr<const Table> table;
  const Eigen::Vector3d c_true = unit_radec_deg(243.75, 73.30);
  run_1978(3, false, &c_true, context, &table);
  const geo::FlightClock clock(launch_1978);
  const geo::EarthRotation rotation(clock, 0, 600);
  const double t1 = 90;
  const auto site = position_1978(t1);
  // NED unit vectors in I at t1.
  const Eigen::Matrix3d ned_in_inertial = rotation.ecef_to_inertial(t1) * geo::ned_to_ecef(site);
  for (std::size_t k = 0; k < table->rows(); ++k) {
    const double ra = table->doubles("RA_deg")[k], de = table->doubles("DE_deg")[k];
    const Eigen::Vector3d c = unit_radec_deg(ra, de);
    const Eigen::Vector3d local = ned_in_inertial.transpose() * c;
    const double zenith = std::acos(-local.z()) / degree;
    double azimuth = std::atan2(local.y(), local.x()) / degree;
    if (azimuth < 0) azimuth += 360;
    const auto via_sdk = rotation.radec_to_local({ra * degree, de * degree}, site, t1);
    const auto of_date = geo::radec_of(precessed(clock.decimal_year_utc(t1), c));
    std::cout << table->strings("method")[k] << ": RA " << ra << " DE " << de << " deg; zenith "
              << table->doubles("zenith_angle_deg")[k] << " (by hand " << zenith << ", SDK "
              << via_sdk.zenith_angle / degree << ") azimuth " << table->doubles("azimuth_deg")[k]
              << " (by hand " << azimuth << ", SDK " << via_sdk.azimuth / degree << "); of date RA "
              << table->doubles("RA_of_date_deg")[k] << " DE "
              << table->doubles("DE_of_date_deg")[k] << "; closure "
              << table->doubles("closure_deg")[k] << " deg, theta_c2 change "
              << table->doubles("theta_c2_change_deg")[k] << " deg\n";
    EXPECT_NEAR(table->doubles("zenith_angle_deg")[k], zenith, 1e-7);
    EXPECT_NEAR(std::remainder(table->doubles("azimuth_deg")[k] - azimuth, 360.0), 0.0, 1e-7);
    EXPECT_NEAR(std::remainder(
                    table->doubles("RA_of_date_deg")[k] - of_date.right_ascension / degree, 360.0),
                0.0, 0.03);
    EXPECT_NEAR(table->doubles("DE_of_date_deg")[k], of_date.declination / degree, 0.007);
    // Precession from J2000 to 1978 moves RA by about -0.3 deg at this DE; it must show.
    EXPECT_GT(std::abs(table->doubles("RA_of_date_deg")[k] - ra), 0.05);
  }
  // The truth seen from the payload at 90 s: the star sensor's 31.27 / 33.22 deg are the
  // thesis's numbers; physics.md sec. 4.6 says RA/DE give about 31.8 / 32.3 deg at 90 s.
  const auto truth_local = rotation.radec_to_local({243.75 * degree, 73.30 * degree}, site, t1);
  std::cout << "truth at 90 s: zenith " << truth_local.zenith_angle / degree << " azimuth "
            << truth_local.azimuth / degree << " deg\n";
  EXPECT_NEAR(table->doubles("zenith_angle_deg")[0], truth_local.zenith_angle / degree, 0.5);
}

// --- Bad input ------------------------------------------------------------------------------

std::string data_error(const std::map<std::string, std::string>& params,
                       std::shared_ptr<ThetaCSeries> series) {
  const auto model = std::make_shared<VerticalField>();
  const auto track = test_fixtures::trajectory_of(hand_made_position, 0, 600);
  harness::RecordingContext context;
  try {
    run_center(params, std::move(series), model, track, nullptr, context);
  } catch (const DataError& error) {
    return error.what();
  }
  return "no DataError";
}

TEST(ConingCenter, BadInputNamesTheParameter) {
  const auto good = [] {
    std::vector<double> t = times_between(50, 550, 1), theta(t.size(), 40.0);
    for (std::size_t i = 0; i < t.size(); ++i) theta[i] += 0.01 * t[i];
    return theta_c_table(t, theta);
  };
  const auto two = theta_c_table({100, 200}, {40, 41});
  const std::string few = data_error({}, two);
  const std::string same = data_error({{"t1_s", "200"}, {"t2_s", "200"}}, good());
  const std::string early = data_error({{"t1_s", "-5"}}, good());
  const std::string late = data_error({{"t2_s", "700"}}, good());
  const std::string reference = data_error({{"t_ref_s", "-5"}}, good());
  std::cout << few << "\n" << same << "\n" << early << "\n" << late << "\n" << reference << "\n";
  EXPECT_NE(few.find("theta_c: 2 usable spins"), std::string::npos);
  EXPECT_NE(same.find("t1_s and t2_s"), std::string::npos);
  EXPECT_NE(early.find("t1_s (-5 s) is outside the trajectory"), std::string::npos);
  EXPECT_NE(late.find("t2_s (700 s) is outside the trajectory"), std::string::npos);
  EXPECT_NE(reference.find("t_ref_s (-5 s) is outside the trajectory"), std::string::npos);
}

}  // namespace

namespace {

// The thesis's own theta_c fit (physics.md sec. 5: 45.206 - 0.00801 t deg) in Debian's IGRF-12
// along the 1978-like track, for the record: what the cones do and where the trajectory-plane
// assumption puts C, next to the thesis (zenith 31.85, azimuth 28.09, DE 75.11, RA 251.84 deg).
TEST(ConingCenter, ThesisThetaCFitInIgrf) {
  const auto track = test_fixtures::trajectory_of(position_1978, 0, 560);
  std::vector<double> t = times_between(70, 520, 0.4), theta;
  for (double s : t) theta.push_back(45.206 - 0.00801 * s);
  auto fit = line_fit(45.206, -0.00801);
  harness::RecordingContext context;
  const auto out = run_center({{"t1_s", "90"}, {"t2_s", "490"}, {"trajectory_plane", "true"}},
                              theta_c_table(t, theta), igrf(), track, fit, context);
  const auto& center = harness::product<Table>(out, "center");
  std::cout << context.text() << "\n";
  for (std::size_t k = 0; k < center.rows(); ++k)
    std::cout << center.strings("method")[k] << ": RA " << center.doubles("RA_deg")[k] << " DE "
              << center.doubles("DE_deg")[k] << " zenith " << center.doubles("zenith_angle_deg")[k]
              << " azimuth " << center.doubles("azimuth_deg")[k] << " deg; closure "
              << center.doubles("closure_deg")[k] << " theta_c2 change "
              << center.doubles("theta_c2_change_deg")[k] << " deg\n";
  ASSERT_GE(center.rows(), 3u);
  EXPECT_EQ(center.strings("method")[0], "least_squares");
  EXPECT_EQ(center.strings("method").back(), "trajectory_plane");
  EXPECT_EQ(center.metadata.at("theta_c_source"), "fit");
  EXPECT_NEAR(std::stod(center.metadata.at("theta_c1_deg")), 45.206 - 0.00801 * 90, 1e-6);
  // The trajectory plane at t1 is the vertical plane of the 28 deg ground track (to the track's
  // curvature and the height change between t1 and t2), so C's azimuth is 28 or 208 deg.
  const double plane_azimuth = center.doubles("azimuth_deg").back();
  EXPECT_NEAR(std::remainder(plane_azimuth - 28.0, 180.0), 0.0, 0.5);
}

}  // namespace

namespace {

// The inertial coning rate (issue 8, sec. 5): omega_c = omega_theta + dphi_c/dt, with dphi_c/dt
// the mean rate of the model tail's azimuth about C. Here C is fixed, so phi_c is measured from
// any fixed axis perpendicular to C: a frame built by hand, and a straight line by hand.
TEST(ConingCenter, InertialConingRateAddsTheTailAzimuthRate) {
  const auto track = test_fixtures::trajectory_of(position_1978, 0, 560);
  static const Tails tails(*igrf(), position_1978, 560);
  const Eigen::Vector3d c = unit_radec_deg(243.75, 73.30);
  const std::vector<double> t = times_between(70, 520, 0.4);
  auto coning = std::make_shared<ConingParameters>();
  const double omega_theta = 44.3173;
  coning->set(ConingParameters::status, {std::string(coning_status::measured)})
      .set(ConingParameters::omega_theta, {omega_theta})
      .set(ConingParameters::sigma_omega_theta, {0.00085});
  harness::RecordingContext context;
  const auto out = run_center({{"t1_s", "90"}, {"t2_s", "490"}, {"t_ref_s", "200"}},
                              exact_series(tails, c, t), igrf(), track, nullptr, context, coning);
  const auto& center = harness::product<ConingCenter>(out, "center");

  const Eigen::Vector3d x = Eigen::Vector3d::UnitZ().cross(c).normalized(), y = c.cross(x);
  double n = 0, st = 0, sp = 0, stt = 0, stp = 0, previous = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const Eigen::Vector3d u = tails(t[i]);
    double phi = std::atan2(u.dot(y), u.dot(x));
    if (i > 0) phi = previous + std::remainder(phi - previous, 2 * std::numbers::pi);
    previous = phi;
    n += 1;
    st += t[i];
    sp += phi;
    stt += t[i] * t[i];
    stp += t[i] * phi;
  }
  const double rate = (n * stp - st * sp) / (n * stt - st * st) / degree;
  const double omega_c = center.value(ConingCenter::omega_c);
  std::cout << "dphi_c/dt " << rate << " deg/s (stage "
            << center.value(ConingCenter::tail_azimuth_rate) << "); omega_c " << omega_c
            << " deg/s from omega_theta " << omega_theta << "\n";
  EXPECT_GT(std::abs(rate), 1e-3);  // the correction matters at the 1978 precision
  EXPECT_NEAR(omega_c, omega_theta + rate, 1e-6);
  EXPECT_GE(center.value(ConingCenter::sigma_omega_c), 0.00085);  // and C's share

  // Quantities::number (a column key) hides Table::value: read through the base.
  const Table& rows = harness::product<Quantities>(out, "quantities");
  bool found = false;
  for (std::size_t k = 0; k < rows.rows(); ++k) {
    const std::string name = rows.value(Quantities::quantity, k);
    if (name == "omega_c") {
      found = true;
      EXPECT_EQ(rows.value(Quantities::status, k), quantity_status::measured);
      EXPECT_NEAR(rows.value(Quantities::number, k), omega_c, 1e-12);
    } else {
      EXPECT_EQ(rows.value(Quantities::t_s, k), 200.0) << name;
    }
  }
  EXPECT_TRUE(found);

  // Without measured coning the rate is undetermined.
  auto limit = std::make_shared<ConingParameters>();
  limit->set(ConingParameters::status, {std::string(coning_status::upper_limit)})
      .set(ConingParameters::omega_theta, {std::nan("")})
      .set(ConingParameters::sigma_omega_theta, {std::nan("")});
  const auto limited = run_center({{"t1_s", "90"}, {"t2_s", "490"}}, exact_series(tails, c, t),
                                  igrf(), track, nullptr, context, limit);
  EXPECT_TRUE(
      std::isnan(harness::product<ConingCenter>(limited, "center").value(ConingCenter::omega_c)));
}

// C at t_ref, not at t1 (issue 8, sec. 5): with drift the least-squares C moves, and every row
// refers to t_ref_s. A fast drift (ten times the star sensor's) makes the difference plain.
TEST(ConingCenter, DriftingCenterIsReportedAtTheReferenceTime) {
  const auto track = test_fixtures::trajectory_of(position_1978, 0, 560);
  static const Tails tails(*igrf(), position_1978, 560);
  auto truth = [](double s) { return unit_radec_deg(243.75 - 1.72e-3 * s, 73.30 - 1.49e-3 * s); };
  const std::vector<double> t = times_between(70, 520, 0.4);
  std::vector<double> theta;
  for (double s : t) theta.push_back(angle(truth(s), tails(s)) / degree);
  harness::RecordingContext context;
  const auto out =
      run_center({{"t1_s", "90"}, {"t2_s", "490"}, {"t_ref_s", "300"}, {"drift", "true"}},
                 theta_c_table(t, theta), igrf(), track, nullptr, context);
  const auto& center = harness::product<ConingCenter>(out, "center");
  const auto at_300 = geo::radec_of(truth(300));
  std::cout << "drift, t_ref 300 s: RA " << center.value(ConingCenter::ra) << " DE "
            << center.value(ConingCenter::de) << " deg (truth " << at_300.right_ascension / degree
            << ", " << at_300.declination / degree << ")\n";
  EXPECT_EQ(center.value(ConingCenter::t_s), 300.0);
  EXPECT_NEAR(
      std::remainder(center.value(ConingCenter::ra) - at_300.right_ascension / degree, 360.0), 0.0,
      0.01);
  EXPECT_NEAR(center.value(ConingCenter::de), at_300.declination / degree, 0.01);
}

}  // namespace
