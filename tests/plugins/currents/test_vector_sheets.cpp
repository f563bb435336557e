// currents.vector_sheets and currents.vector_field: the magnetometer as a vector instrument with
// the star attitude.
// - Round trip: per-spin data made with the SDK's exact sheet forward model (physics::
//   sheet_current), a known bias different from flight.yaml's and noise; the fit must give the
//   sheets and the bias back.
// - The covariance against the scatter of the estimates over noise realisations.
// - Non-convergence, a missing star attitude and a bad parameter: flags and named errors.
// - The targets on the simulated 1978 flights, through the pipelines.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "flight_fixtures.hpp"
#include "harness.hpp"
#include "larmor/csv.hpp"
#include "larmor/flight/currents.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/flight/star_attitude_model.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/sheet_current.hpp"
#include "larmor/units.hpp"
#include "pipeline.hpp"
#include "runner.hpp"
#include "vector_field.hpp"

namespace fs = std::filesystem;
using namespace larmor;
using units::degree;

namespace {

// --- Synthetic data through the exact forward model -------------------------------------------

struct TrueSheet {
  double t_enter_s, t_exit_s, J_A_per_m2, orientation_deg;
};
struct TrueFlight {
  double B0_nT, gamma_deg, psi0_deg;  // the bias flown (flight.yaml states the fixture's)
  std::vector<TrueSheet> sheets;
};
struct Noise {
  double Bg_nT = 0, theta_deg = 0, lambda_deg = 0;
};

std::shared_ptr<const FieldModel> igrf() {
  harness::RecordingContext context;
  auto out = harness::run_stage("fieldmodels.igrf", {}, {}, context);
  return std::dynamic_pointer_cast<const FieldModel>(out.at("model"));
}

// The star attitude's parameters row of an attitude model (status identified).
std::shared_ptr<StarAttitudeParameters> parameters_of(const physics::ConingAttitude& a) {
  using P = StarAttitudeParameters;
  auto p = std::make_shared<P>();
  const auto one = [&](const RealColumn& key, double value) { p->set(key, {value}); };
  one(P::t_ref_s, a.t_ref_s);
  one(P::RA_C_deg, a.coning_center_ra_ref / degree);
  one(P::DE_C_deg, a.coning_center_de_ref / degree);
  one(P::RA_C_rate_deg_per_s, a.coning_center_ra_rate / degree);
  one(P::DE_C_rate_deg_per_s, a.coning_center_de_rate / degree);
  one(P::omega_c_deg_per_s, a.coning_rate / degree);
  one(P::rho_deg, (a.coning_angle_ref - a.coning_angle_rate * a.t_ref_s) / degree);  // at t = 0
  one(P::rho_rate_deg_per_s, a.coning_angle_rate / degree);
  one(P::CRA_deg, a.coning_rotation_ref / degree);
  one(P::SRA_deg, a.spin_rotation_ref / degree);
  one(P::omega_s_a0_deg_per_s, a.spin_rate_coefficients.at(0) / degree);
  one(P::omega_s_a1_deg_per_s2, a.spin_rate_coefficients.at(1) / degree);
  p->metadata["status"] = "identified";
  return p;
}

struct Fixture {
  std::shared_ptr<const FieldModel> model = igrf();
  std::shared_ptr<Trajectory> track = test_fixtures::smooth_1978_trajectory(60, 530);
  std::shared_ptr<FlightMeta> flight = test_fixtures::flight_1978_with_magnetometer();
  physics::ConingAttitude attitude = physics::star_sensor_attitude_1978();

  // One row per spin (every 0.4 s from 70.2 to 519.8 s): Bg and theta as an inversion with
  // flight.yaml's bias finds them, lambda as star_spin_phase finds it with flight.yaml's psi0.
  std::shared_ptr<Table> data(const TrueFlight& truth, const Noise& noise, unsigned seed) const {
    harness::RecordingContext context;
    const auto clock = flight->clock();
    const FlightField field(*model, clock, 69, 521, context);
    std::vector<physics::SheetCurrent> sheets;
    for (const auto& s : truth.sheets)
      sheets.push_back(physics::sheet_current(
          *model, {.entry_ecef_m = geo::geodetic_to_ecef(track->geodetic_at(s.t_enter_s)),
                   .exit_ecef_m = geo::geodetic_to_ecef(track->geodetic_at(s.t_exit_s)),
                   .year = clock.decimal_year_utc(0.5 * (s.t_enter_s + s.t_exit_s)),
                   .current_density_A_per_m2 = s.J_A_per_m2,
                   .orientation_rad = s.orientation_deg * degree}));
    const auto in_P = [&](double t) {
      const auto where = track->geodetic_at(t);
      Eigen::Vector3d B = field.at(t, where).field.ecef_nT;
      for (const auto& sheet : sheets) B += sheet.change_ecef_nT(geo::geodetic_to_ecef(where));
      const Eigen::Matrix3d R_IP =
          attitude.coning_to_inertial(t) * physics::precessing_to_coning(attitude.angles(t));
      return Eigen::Vector3d(R_IP.transpose() * field.rotation().ecef_to_inertial(t) * B);
    };
    const auto& pre = flight->magnetometer->bias;
    std::mt19937 random(seed);
    std::normal_distribution<double> gauss(0.0, 1.0);
    namespace v = currents::vector;
    std::vector<std::int64_t> spin;
    std::vector<double> t_max, t_mid, Bg, theta, lambda;
    for (int k = 0; 70.2 + 0.4 * k <= 519.8; ++k) {
      const double mid = 70.2 + 0.4 * k, max = mid - 0.1;
      const Eigen::Vector3d B_mid = in_P(mid), B_max = in_P(max);
      const auto extremes = v::spin_extremes(std::hypot(B_mid.x(), B_mid.y()), B_mid.z(),
                                             truth.B0_nT, truth.gamma_deg * degree);
      const auto inverted = v::invert_spin_extremes(extremes, pre.B0_nT, pre.gamma_deg * degree);
      spin.push_back(k);
      t_mid.push_back(mid);
      t_max.push_back(max);
      Bg.push_back(inverted.Bg_nT + noise.Bg_nT * gauss(random));
      theta.push_back(inverted.theta / degree + noise.theta_deg * gauss(random));
      lambda.push_back(std::atan2(B_max.y(), B_max.x()) / degree + pre.psi0_deg - truth.psi0_deg +
                       noise.lambda_deg * gauss(random));
    }
    auto table = std::make_shared<Table>(v::vector_field_schema());
    const std::vector<double> empty(spin.size(), std::nan(""));
    table->set(v::spin, spin)
        .set(v::t_max_s, t_max)
        .set(v::t_mid_s, t_mid)
        .set(v::Bg_nT, Bg)
        .set(v::theta_deg, theta)
        .set(v::lambda_deg, lambda);
    for (const auto* key : {&v::B_I_x_nT, &v::B_I_y_nT, &v::B_I_z_nT, &v::B_north_nT, &v::B_east_nT,
                            &v::B_down_nT, &v::model_north_nT, &v::model_east_nT, &v::model_down_nT,
                            &v::dB_north_nT, &v::dB_east_nT, &v::dB_down_nT})
      table->set(*key, empty);
    return table;
  }

  harness::Products fit(const std::shared_ptr<Table>& data,
                        const std::map<std::string, std::string>& params,
                        harness::RecordingContext& context,
                        std::shared_ptr<StarAttitudeParameters> star = nullptr) const {
    return harness::run_stage("currents.vector_sheets", params,
                              {{"vector_field", data},
                               {"parameters", star ? star : parameters_of(attitude)},
                               {"model", model},
                               {"trajectory", track},
                               {"flight", flight}},
                              context);
  }
};

// The fixture's flight.yaml states 9957 nT, 7.78 deg, 22.6 deg; the payload flies the issue's
// offsets the other way round (the pre-flight values are +50 nT, +1 deg, +1 deg off).
const TrueFlight kTwoSheets{9907, 6.78, 21.6, {{95, 170, -5e-6, 0.0}, {170, 220, 4e-6, 20.0}}};

struct Bias {
  double value, sigma;
  std::string status;
};
Bias bias_row(const Table& calibration, const std::string& name) {
  const auto names = calibration.strings("parameter");
  const auto status = calibration.strings("status");
  for (std::size_t i = 0; i < calibration.rows(); ++i)
    if (names[i] == name)
      return {calibration.doubles("fitted")[i], calibration.doubles("sigma")[i], status[i]};
  throw std::runtime_error("no calibration row " + name);
}

}  // namespace

TEST(StarConingAttitude, TheParametersRowGivesTheAttitudeBack) {
  const auto attitude = physics::star_sensor_attitude_1978();
  const auto back = star_coning_attitude(*parameters_of(attitude));
  ASSERT_TRUE(back);
  for (double t : {70.0, 200.0, 519.0}) {
    const Eigen::Matrix3d difference = back->body_to_inertial(t) - attitude.body_to_inertial(t);
    EXPECT_LT(difference.cwiseAbs().maxCoeff(), 1e-12) << t;
  }
  StarAttitudeParameters empty;
  EXPECT_FALSE(star_coning_attitude(empty));
}

TEST(VectorSheets, InvertingTheExtremesIsExact) {
  namespace v = currents::vector;
  const auto extremes = v::spin_extremes_of_inversion(52000, 45 * degree, 9957, 7.78 * degree);
  const auto back = v::invert_spin_extremes(extremes, 9957, 7.78 * degree);
  EXPECT_NEAR(back.Bg_nT, 52000, 1e-6);
  EXPECT_NEAR(back.theta / degree, 45, 1e-9);
  // sec. 4.2: X = Bg^2 + B0^2 + 2 Bg B0 sin(theta + gamma), k^2 X = 4 Bg B0 sin theta cos gamma.
  const double X = 52000.0 * 52000 + 9957.0 * 9957 + 2 * 52000.0 * 9957 * std::sin(52.78 * degree);
  const double k2X = 4 * 52000.0 * 9957 * std::sin(45 * degree) * std::cos(7.78 * degree);
  EXPECT_NEAR(extremes.largest_nT, std::sqrt(X), 1e-6);
  EXPECT_NEAR(extremes.smallest_nT, std::sqrt(X - k2X), 1e-6);
}

TEST(VectorSheets, RoundTripThroughTheForwardModelRecoversSheetsAndBias) {
  const Fixture fixture;
  const auto data = fixture.data(kTwoSheets, {1.0, 0.01, 0.01}, 7);
  harness::RecordingContext context;
  const auto out = fixture.fit(data, {{"sheets_s", "97:168, 172:218"}}, context);
  std::cout << context.text() << "\n";
  const auto& sheets = harness::product<Sheets>(out, "sheets");
  ASSERT_EQ(sheets.rows(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& truth = kTwoSheets.sheets[k];
    EXPECT_EQ(sheets.flags()[k], 0u) << sheets.strings("reason")[k];
    const double J = sheets.value(Sheets::J_A_per_m2, k);
    const double sJ = sheets.value(Sheets::sigma_J_A_per_m2, k);
    EXPECT_NEAR(J, truth.J_A_per_m2, 0.01 * std::abs(truth.J_A_per_m2)) << k;
    EXPECT_NEAR(J, truth.J_A_per_m2, 5 * sJ) << k;
    // Two sheets meet at 170 s: the noise (30 times the simulated 1978 flight's in azimuth)
    // moves the shared face by about a second, within its sigma.
    const double te = sheets.value(Sheets::t_enter_s, k), tx = sheets.value(Sheets::t_exit_s, k);
    EXPECT_NEAR(te, truth.t_enter_s, 1.5) << k;
    EXPECT_NEAR(tx, truth.t_exit_s, 1.5) << k;
    EXPECT_NEAR(te, truth.t_enter_s, 4 * sheets.value(Sheets::sigma_t_enter_s, k)) << k;
    EXPECT_NEAR(tx, truth.t_exit_s, 4 * sheets.value(Sheets::sigma_t_exit_s, k)) << k;
    EXPECT_NEAR(sheets.value(Sheets::orientation_deg, k), truth.orientation_deg, 1.0) << k;
    EXPECT_EQ(sheets.strings("source")[k], "vector");
  }
  const auto& calibration = harness::product<Table>(out, "calibration");
  const auto B0 = bias_row(calibration, "B0"), gamma = bias_row(calibration, "gamma"),
             psi0 = bias_row(calibration, "psi0");
  EXPECT_EQ(B0.status, "measured");
  EXPECT_EQ(gamma.status, "measured");
  EXPECT_EQ(psi0.status, "measured");
  EXPECT_NEAR(B0.value, kTwoSheets.B0_nT, 1.0);
  EXPECT_NEAR(gamma.value, kTwoSheets.gamma_deg, 0.01);
  EXPECT_NEAR(psi0.value, kTwoSheets.psi0_deg, 0.01);
  EXPECT_NEAR(B0.value, kTwoSheets.B0_nT, 5 * B0.sigma);
  EXPECT_NEAR(psi0.value, kTwoSheets.psi0_deg, 5 * psi0.sigma);
  // The per-spin residuals after the fit are at the noise level.
  const auto& residuals = harness::product<Table>(out, "residuals");
  double sum2 = 0;
  for (double r : residuals.doubles("F_max_residual_nT")) sum2 += r * r;
  EXPECT_LT(std::sqrt(sum2 / double(residuals.rows())), 2.0);
}

// Model selection between neighbours: one true sheet started as two pieces that share a face
// comes back as one (the BIC of the weighted residuals prefers it), with its J and rotation;
// without the rule the two pieces stay.
TEST(VectorSheets, OneSheetStartedAsTwoPiecesIsMergedByTheInformationCriterion) {
  const Fixture fixture;
  const TrueFlight truth{9907, 6.78, 21.6, {{100, 210, -3e-6, 10.0}}};
  const auto data = fixture.data(truth, {0.5, 0.005, 0.005}, 23);
  harness::RecordingContext context;
  const auto out = fixture.fit(data, {{"sheets_s", "101:150, 150:209"}}, context);
  const auto& sheets = harness::product<Sheets>(out, "sheets");
  ASSERT_EQ(sheets.rows(), 1u) << context.text();
  EXPECT_NE(context.text().find("one sheet preferred"), std::string::npos) << context.text();
  EXPECT_EQ(sheets.flags()[0], 0u) << sheets.strings("reason")[0];
  const double J = sheets.value(Sheets::J_A_per_m2, 0);
  EXPECT_NEAR(J, -3e-6, 0.01 * 3e-6);
  EXPECT_NEAR(J, -3e-6, 5 * sheets.value(Sheets::sigma_J_A_per_m2, 0));
  EXPECT_NEAR(sheets.value(Sheets::orientation_deg, 0), 10.0, 1.0);
  EXPECT_NEAR(sheets.value(Sheets::t_enter_s, 0), 100, 1.0);
  EXPECT_NEAR(sheets.value(Sheets::t_exit_s, 0), 210, 1.0);
  // Its quantities sit at the middle of the merged start (101-209 s).
  const auto& quantities = harness::product<Quantities>(out, "quantities");
  for (std::size_t i = 0; i < quantities.rows(); ++i) {
    if (quantities.strings("quantity")[i] == "J_sheet") {
      EXPECT_DOUBLE_EQ(quantities.doubles("t_s")[i], 155.0);
    }
  }

  harness::RecordingContext apart_context;
  const auto apart = fixture.fit(
      data, {{"sheets_s", "101:150, 150:209"}, {"merge_adjacent", "false"}}, apart_context);
  EXPECT_EQ(harness::product<Sheets>(apart, "sheets").rows(), 2u);
}

// Two true sheets of the same sign and different J that share a face at 160 s stay two: the
// merged model's misfit outweighs the four parameters it saves.
TEST(VectorSheets, TwoSheetsOfDifferentJStayTwo) {
  const Fixture fixture;
  const TrueFlight truth{9907, 6.78, 21.6, {{100, 160, -4e-6, 0.0}, {160, 210, -2.5e-6, 0.0}}};
  const auto data = fixture.data(truth, {0.5, 0.005, 0.005}, 29);
  harness::RecordingContext context;
  const auto out = fixture.fit(data, {{"sheets_s", "101:160, 160:209"}}, context);
  const auto& sheets = harness::product<Sheets>(out, "sheets");
  ASSERT_EQ(sheets.rows(), 2u) << context.text();
  EXPECT_NE(context.text().find("kept apart"), std::string::npos) << context.text();
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& sheet = truth.sheets[k];
    EXPECT_NEAR(sheets.value(Sheets::J_A_per_m2, k), sheet.J_A_per_m2,
                0.01 * std::abs(sheet.J_A_per_m2))
        << k;
    // The shared face, where J changes by 1.5e-6 A/m^2 only, has a sigma of about 1 s with
    // this noise: within 2.5 s.
    EXPECT_NEAR(sheets.value(Sheets::t_enter_s, k), sheet.t_enter_s, 2.5) << k;
    EXPECT_NEAR(sheets.value(Sheets::t_exit_s, k), sheet.t_exit_s, 2.5) << k;
  }
}

// The fit starts from currents.sheet_inversion's sheets: rows of from_source (star_sensor by
// default) without flags; another source's rows and flagged rows are left out.
TEST(VectorSheets, StartsFromTheStarSensorSheetsOfTheInversion) {
  const Fixture fixture;
  auto initial = std::make_shared<Sheets>();
  const double nan = std::nan("");
  initial->set(Sheets::source, {"magnetometer", "star_sensor", "star_sensor", "star_sensor"})
      .set(Sheets::t_enter_s, {90, 96.5, 300, 171})
      .set(Sheets::sigma_t_enter_s, {1, 1, 1, 1})
      .set(Sheets::t_exit_s, {160, 168.5, 320, 219})
      .set(Sheets::sigma_t_exit_s, {1, 1, 1, 1})
      .set(Sheets::J_A_per_m2, {-3e-6, -4.5e-6, 1e-8, 3.5e-6})
      .set(Sheets::sigma_J_A_per_m2, {1e-7, 1e-7, 1e-7, 1e-7})
      .set(Sheets::orientation_deg, {nan, nan, nan, nan})
      .set(Sheets::sigma_orientation_deg, {nan, nan, nan, nan})
      .set(Sheets::reason, {"", "", "below the rule", ""});
  initial->set_flags({0, 0, sheet_flag::not_significant, 0});
  harness::RecordingContext context;
  const auto out =
      harness::run_stage("currents.vector_sheets", {},
                         {{"vector_field", fixture.data(kTwoSheets, {0.5, 0.005, 0.005}, 11)},
                          {"parameters", parameters_of(fixture.attitude)},
                          {"model", fixture.model},
                          {"trajectory", fixture.track},
                          {"flight", fixture.flight},
                          {"initial_sheets", initial}},
                         context);
  const auto& sheets = harness::product<Sheets>(out, "sheets");
  ASSERT_EQ(sheets.rows(), 2u) << context.text();
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& truth = kTwoSheets.sheets[k];
    EXPECT_NEAR(sheets.value(Sheets::J_A_per_m2, k), truth.J_A_per_m2,
                0.01 * std::abs(truth.J_A_per_m2));
    EXPECT_NEAR(sheets.value(Sheets::orientation_deg, k), truth.orientation_deg, 1.0);
  }
  // Its J_sheet rows are at the starting sheets' midpoints, where the inversion reports its own.
  const auto& quantities = harness::product<Quantities>(out, "quantities");
  std::vector<double> times;
  for (std::size_t i = 0; i < quantities.rows(); ++i)
    if (quantities.strings("quantity")[i] == "J_sheet")
      times.push_back(quantities.doubles("t_s")[i]);
  EXPECT_EQ(times, (std::vector<double>{132.5, 195.0}));
}

// currents.vector_field: per-spin Bg, theta and lambda made from the model field plus a sheet
// in P give back, in NED at T_n, the sheet's field as the residual against the model (the
// whole chain P -> I -> ECEF -> NED; a wrong frame or sign is off by hundreds of nT).
TEST(VectorField, TheResidualIsTheSheetsFieldInNED) {
  const Fixture fixture;
  harness::RecordingContext context;
  const auto clock = fixture.flight->clock();
  const FlightField field(*fixture.model, clock, 69, 200, context);
  const auto sheet = physics::sheet_current(
      *fixture.model, {.entry_ecef_m = geo::geodetic_to_ecef(fixture.track->geodetic_at(95)),
                       .exit_ecef_m = geo::geodetic_to_ecef(fixture.track->geodetic_at(170)),
                       .year = clock.decimal_year_utc(132.5),
                       .current_density_A_per_m2 = -5e-6,
                       .orientation_rad = 20 * degree});
  const auto in_P = [&](double t) {
    const auto where = fixture.track->geodetic_at(t);
    const Eigen::Vector3d B =
        field.at(t, where).field.ecef_nT + sheet.change_ecef_nT(geo::geodetic_to_ecef(where));
    const auto& a = fixture.attitude;
    const Eigen::Matrix3d R_IP =
        a.coning_to_inertial(t) * physics::precessing_to_coning(a.angles(t));
    return Eigen::Vector3d(R_IP.transpose() * field.rotation().ecef_to_inertial(t) * B);
  };
  auto per_spin = std::make_shared<PerSpinField>();
  auto phase = std::make_shared<Table>();
  std::vector<std::int64_t> spin;
  std::vector<double> t_max, t_mid, Bg, theta, lambda;
  for (int k = 0; 70.2 + 0.4 * k <= 190; ++k) {
    const double mid = 70.2 + 0.4 * k, max = mid - 0.1;
    const Eigen::Vector3d B_mid = in_P(mid), B_max = in_P(max);
    spin.push_back(k);
    t_mid.push_back(mid);
    t_max.push_back(max);
    Bg.push_back(B_mid.norm());
    theta.push_back(std::atan2(std::hypot(B_mid.x(), B_mid.y()), -B_mid.z()) / degree);
    lambda.push_back(std::atan2(B_max.y(), B_max.x()) / degree);
  }
  per_spin->set(PerSpinField::spin, spin)
      .set(PerSpinField::t_max_s, t_max)
      .set(PerSpinField::t_mid_s, t_mid)
      .set(PerSpinField::Bg_nT, Bg)
      .set(PerSpinField::theta_deg, theta);
  phase->add_column("spin", "", spin);
  phase->add_column("t_s", "s", t_max);
  phase->add_column("lambda_deg", "deg", lambda);
  const auto out = harness::run_stage("currents.vector_field", {},
                                      {{"per_spin", per_spin},
                                       {"star_spin_phase", phase},
                                       {"parameters", parameters_of(fixture.attitude)},
                                       {"model", fixture.model},
                                       {"trajectory", fixture.track},
                                       {"flight", fixture.flight}},
                                      context);
  namespace v = currents::vector;
  const auto& table = harness::product<Table>(out, "vector_field");
  ASSERT_EQ(table.rows(), spin.size()) << context.text();
  double largest_error = 0, largest_change = 0;
  // Bg and theta are carried from t_mid to T_n (0.1 s) by the model's change alone: the sheet's
  // own change over that interval (up to 0.43 nT here) is the error left.
  for (std::size_t i = 0; i < table.rows(); ++i) {
    const double t = table.value(v::t_max_s, i);
    const auto where = fixture.track->geodetic_at(t);
    const Eigen::Vector3d expected =
        geo::ned_to_ecef(where).transpose() * sheet.change_ecef_nT(geo::geodetic_to_ecef(where));
    const Eigen::Vector3d found(table.value(v::dB_north_nT, i), table.value(v::dB_east_nT, i),
                                table.value(v::dB_down_nT, i));
    largest_error = std::max(largest_error, (found - expected).norm());
    largest_change = std::max(largest_change, expected.norm());
  }
  std::cout << "largest sheet field " << largest_change << " nT, largest error " << largest_error
            << " nT\n";
  EXPECT_GT(largest_change, 100.0);  // the sheet is seen
  EXPECT_LT(largest_error, 0.5);
  // Without a star attitude: an empty table and undetermined quantities.
  auto undetermined = std::make_shared<StarAttitudeParameters>();
  for (const auto& column : StarAttitudeParameters::kind_schema().columns)
    if (column.type == ColumnType::real)
      undetermined->add_column(column.name, column.unit, std::vector<double>{});
  undetermined->metadata["status"] = "undetermined";
  const auto none = harness::run_stage("currents.vector_field", {},
                                       {{"per_spin", per_spin},
                                        {"star_spin_phase", phase},
                                        {"parameters", undetermined},
                                        {"model", fixture.model},
                                        {"trajectory", fixture.track},
                                        {"flight", fixture.flight}},
                                       context);
  EXPECT_EQ(harness::product<Table>(none, "vector_field").rows(), 0u);
  const auto& quantities = harness::product<Quantities>(none, "quantities");
  ASSERT_GT(quantities.rows(), 0u);
  for (std::size_t i = 0; i < quantities.rows(); ++i)
    EXPECT_EQ(quantities.strings("status")[i], "undetermined");
}

// A starting sheet the trajectory cannot hold: every sheet flagged, the reason, no NaN.
TEST(VectorSheets, ASheetOutsideTheTrajectoryIsFlaggedNotFitted) {
  const Fixture fixture;
  harness::RecordingContext context;
  const auto out =
      fixture.fit(fixture.data(kTwoSheets, {}, 1), {{"sheets_s", "95:170, 600:700"}}, context);
  const auto& sheets = harness::product<Sheets>(out, "sheets");
  ASSERT_EQ(sheets.rows(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_NE(sheets.flags()[k] & sheet_flag::not_converged, 0u);
    EXPECT_NE(sheets.strings("reason")[k].find("impossible"), std::string::npos)
        << sheets.strings("reason")[k];
    EXPECT_TRUE(std::isfinite(sheets.value(Sheets::J_A_per_m2, k)));
  }
  EXPECT_EQ(bias_row(harness::product<Table>(out, "calibration"), "gamma").status, "undetermined");
}

// fit_bias: false keeps flight.yaml's bias (status fixed) and fits the sheets alone.
TEST(VectorSheets, WithTheBiasHeldTheCalibrationIsFlightYamls) {
  const Fixture fixture;
  const TrueFlight truth{9957, 7.78, 22.6, {{95, 170, -5e-6, 0.0}}};
  harness::RecordingContext context;
  const auto out = fixture.fit(fixture.data(truth, {1.0, 0.01, 0.01}, 9),
                               {{"sheets_s", "96:168"}, {"fit_bias", "false"}}, context);
  const auto& calibration = harness::product<Table>(out, "calibration");
  for (const auto& [name, value] : {std::pair{"B0", 9957.0}, {"gamma", 7.78}, {"psi0", 22.6}}) {
    const auto row = bias_row(calibration, name);
    EXPECT_EQ(row.status, "fixed") << name;
    EXPECT_DOUBLE_EQ(row.value, value) << name;
    EXPECT_TRUE(std::isnan(row.sigma)) << name;
  }
  const auto& sheets = harness::product<Sheets>(out, "sheets");
  ASSERT_EQ(sheets.rows(), 1u);
  EXPECT_NEAR(sheets.value(Sheets::J_A_per_m2), -5e-6, 0.05e-6);
}

// priors: true adds flight.yaml's sigmas (20 nT, 0.29 deg) as priors. With noisy data the prior
// pulls B0 towards the pre-flight value and shrinks its sigma; the data still dominate gamma.
TEST(VectorSheets, PriorsFromFlightYamlPullTowardsThePreflightValues) {
  const Fixture fixture;
  const auto data = fixture.data(kTwoSheets, {30.0, 0.3, 0.01}, 21);
  harness::RecordingContext context;
  const auto free = fixture.fit(data, {{"sheets_s", "95:170, 170:220"}}, context);
  const auto with =
      fixture.fit(data, {{"sheets_s", "95:170, 170:220"}, {"priors", "true"}}, context);
  const auto B0_free = bias_row(harness::product<Table>(free, "calibration"), "B0");
  const auto B0_with = bias_row(harness::product<Table>(with, "calibration"), "B0");
  std::cout << "B0 without priors " << B0_free.value << " +- " << B0_free.sigma << ", with "
            << B0_with.value << " +- " << B0_with.sigma << "\n";
  EXPECT_LT(B0_with.sigma, B0_free.sigma);
  // The prior is at 9957 nT (flight.yaml), the truth at 9907 nT: alone, a prior of sigma s_p on
  // an estimate of sigma s moves it by s^2 / (s^2 + s_p^2) of the way (gamma's correlation with
  // B0 changes that somewhat).
  const double s2 = B0_free.sigma * B0_free.sigma;
  const double expected = s2 / (s2 + 20.0 * 20.0) * (9957 - B0_free.value);
  EXPECT_GT(B0_with.value - B0_free.value, 0.3 * expected);
  EXPECT_LT(B0_with.value - B0_free.value, 3.0 * expected);
  const auto gamma_with = bias_row(harness::product<Table>(with, "calibration"), "gamma");
  EXPECT_NEAR(gamma_with.value, kTwoSheets.gamma_deg, 0.05);
}

TEST(VectorSheets, CovarianceMatchesTheScatterOverNoiseRealisations) {
  const Fixture fixture;
  const TrueFlight truth{9907, 6.78, 21.6, {{120, 200, -3e-6, 10.0}}};
  const Noise noise{2.0, 0.02, 0.02};
  std::vector<double> J, B0, gamma, psi0, sJ, sB0, sgamma, spsi0;
  const int realisations = 16;
  for (int r = 0; r < realisations; ++r) {
    harness::RecordingContext context;
    const auto out = fixture.fit(fixture.data(truth, noise, 100 + unsigned(r)),
                                 {{"sheets_s", "120:200"}}, context);
    const auto& sheets = harness::product<Sheets>(out, "sheets");
    ASSERT_EQ(sheets.rows(), 1u);
    J.push_back(sheets.value(Sheets::J_A_per_m2));
    sJ.push_back(sheets.value(Sheets::sigma_J_A_per_m2));
    const auto& calibration = harness::product<Table>(out, "calibration");
    for (auto [name, value, sigma] :
         {std::tuple{"B0", &B0, &sB0}, {"gamma", &gamma, &sgamma}, {"psi0", &psi0, &spsi0}}) {
      const auto row = bias_row(calibration, name);
      value->push_back(row.value);
      sigma->push_back(row.sigma);
    }
  }
  const auto scatter = [](const std::vector<double>& v) {
    double mean = 0, sum2 = 0;
    for (double x : v) mean += x / double(v.size());
    for (double x : v) sum2 += (x - mean) * (x - mean);
    return std::sqrt(sum2 / double(v.size() - 1));
  };
  const auto mean = [](const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m += x / double(v.size());
    return m;
  };
  for (auto [name, values, sigmas] : {std::tuple{"J", &J, &sJ},
                                      {"B0", &B0, &sB0},
                                      {"gamma", &gamma, &sgamma},
                                      {"psi0", &psi0, &spsi0}}) {
    const double ratio = scatter(*values) / mean(*sigmas);
    std::cout << name << ": scatter " << scatter(*values) << ", mean sigma " << mean(*sigmas)
              << ", ratio " << ratio << "\n";
    // 16 realisations fix a scatter to about 18 %; the correlation-time factor may add a few %.
    EXPECT_GT(ratio, 0.55) << name;
    EXPECT_LT(ratio, 1.6) << name;
  }
}

TEST(VectorSheets, AFitThatDoesNotConvergeIsFlaggedWithItsReasonAndNoNaN) {
  const Fixture fixture;
  const auto data = fixture.data(kTwoSheets, {1.0, 0.01, 0.01}, 3);
  harness::RecordingContext context;
  const auto out =
      fixture.fit(data, {{"sheets_s", "100:160, 180:210"}, {"max_iterations", "1"}}, context);
  const auto& sheets = harness::product<Sheets>(out, "sheets");
  ASSERT_EQ(sheets.rows(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_NE(sheets.flags()[k] & sheet_flag::not_converged, 0u);
    EXPECT_NE(sheets.strings("reason")[k].find("no convergence"), std::string::npos)
        << sheets.strings("reason")[k];
    EXPECT_TRUE(std::isfinite(sheets.value(Sheets::J_A_per_m2, k)));
    EXPECT_TRUE(std::isfinite(sheets.value(Sheets::t_enter_s, k)));
  }
  const auto& calibration = harness::product<Table>(out, "calibration");
  for (const char* name : {"B0", "gamma", "psi0"})
    EXPECT_EQ(bias_row(calibration, name).status, "undetermined") << name;
  const auto& quantities = harness::product<Quantities>(out, "quantities");
  for (std::size_t i = 0; i < quantities.rows(); ++i)
    EXPECT_EQ(quantities.strings("status")[i], "undetermined") << quantities.strings("quantity")[i];
}

// One sheet started where the data have two: the fit would have to leave most spins out to
// look good; it says that the sheets do not describe the data instead.
TEST(VectorSheets, AMissingSheetIsReportedNotHiddenByClipping) {
  const Fixture fixture;
  harness::RecordingContext context;
  const auto out = fixture.fit(fixture.data(kTwoSheets, {1.0, 0.01, 0.01}, 5),
                               {{"sheets_s", "95:220"}}, context);
  const auto& sheets = harness::product<Sheets>(out, "sheets");
  ASSERT_EQ(sheets.rows(), 1u);
  EXPECT_NE(sheets.flags()[0] & sheet_flag::not_converged, 0u);
  EXPECT_NE(sheets.strings("reason")[0].find("the sheets do not describe the data"),
            std::string::npos)
      << sheets.strings("reason")[0];
  EXPECT_TRUE(std::isfinite(sheets.value(Sheets::J_A_per_m2)));
  EXPECT_EQ(bias_row(harness::product<Table>(out, "calibration"), "psi0").status, "undetermined");
  // Every spin stays in the fit.
  for (auto used : harness::product<Table>(out, "residuals").integers("used")) EXPECT_EQ(used, 1);
}

TEST(VectorSheets, WithoutAStarAttitudeEverythingIsUndeterminedAndTheRunGoesOn) {
  const Fixture fixture;
  auto star = std::make_shared<StarAttitudeParameters>();
  for (const auto& column : StarAttitudeParameters::kind_schema().columns)
    if (column.type == ColumnType::real)
      star->add_column(column.name, column.unit, std::vector<double>{});
  star->metadata["status"] = "undetermined";
  harness::RecordingContext context;
  const auto out =
      fixture.fit(fixture.data(kTwoSheets, {}, 1), {{"sheets_s", "95:170"}}, context, star);
  const auto& sheets = harness::product<Sheets>(out, "sheets");
  ASSERT_EQ(sheets.rows(), 1u);
  EXPECT_NE(sheets.flags()[0] & sheet_flag::not_converged, 0u);
  EXPECT_NE(sheets.strings("reason")[0].find("star attitude: undetermined"), std::string::npos);
  EXPECT_TRUE(std::isnan(sheets.value(Sheets::sigma_J_A_per_m2)));  // no sigma: not fitted
  const auto& calibration = harness::product<Table>(out, "calibration");
  EXPECT_EQ(bias_row(calibration, "B0").status, "undetermined");
  EXPECT_EQ(harness::product<Table>(out, "residuals").rows(), 0u);
}

TEST(VectorSheets, ABadSheetWindowIsANamedError) {
  const Fixture fixture;
  harness::RecordingContext context;
  try {
    fixture.fit(fixture.data(kTwoSheets, {}, 1), {{"sheets_s", "95-170"}}, context);
    FAIL() << "expected a DataError";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("sheets_s: '95-170' is not a window"),
              std::string::npos)
        << error.what();
  }
}

// The bias scenario key: flight.yaml states the flown bias plus magnetometer.preflight_offset;
// a bad key or an impossible offset is an error naming the file, line and key. The scenario is
// the 1978 one with the block added (written to a temporary file).
TEST(BiasScenario, ThePreflightOffsetGoesIntoFlightYamlAndBadKeysAreNamed) {
  const fs::path pipelines = fs::path(LARMOR_SOURCE_DIR) / "pipelines";
  std::ifstream in(pipelines / "scenarios/poker-flat-1978.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string bias_line = "    sigma_gamma_deg: 0.29\n";
  ASSERT_NE(text.find(bias_line), std::string::npos);
  text.replace(text.find(bias_line), bias_line.size(),
               bias_line +
                   "    sigma_psi0_deg: 0.2\n"
                   "  preflight_offset:\n    B0_nT: 50\n    gamma_deg: 1\n    psi0_deg: 1\n");
  harness::RecordingContext context;
  const auto run_scenario = [&](const std::string& scenario_text) {
    const fs::path file = fs::temp_directory_path() /
                          ("larmor-bias-scenario-" + std::to_string(::getpid()) + ".yaml");
    std::ofstream(file) << scenario_text;
    try {
      auto out =
          harness::run_stage("simulation.trajectory", {{"scenario", file.string()}}, {}, context);
      fs::remove(file);
      return out;
    } catch (...) {
      fs::remove(file);
      throw;
    }
  };
  const auto out = run_scenario(text);
  const auto& meta = harness::product<FlightMeta>(out, "meta");
  ASSERT_TRUE(meta.magnetometer);
  EXPECT_DOUBLE_EQ(meta.magnetometer->bias.B0_nT, 9957 + 50);
  EXPECT_DOUBLE_EQ(meta.magnetometer->bias.gamma_deg, 7.78 + 1);
  EXPECT_DOUBLE_EQ(meta.magnetometer->bias.psi0_deg, 22.6 + 1);
  EXPECT_DOUBLE_EQ(meta.magnetometer->bias.sigma_psi0_deg, 0.2);

  // The stage parameters replace the scenario's offsets.
  const auto replaced =
      harness::run_stage("simulation.trajectory",
                         {{"scenario", (pipelines / "scenarios/poker-flat-1978.yaml").string()},
                          {"preflight_offset_B0_nT", "-20"},
                          {"preflight_offset_gamma_deg", "0.5"}},
                         {}, context);
  const auto& replaced_meta = harness::product<FlightMeta>(replaced, "meta");
  EXPECT_DOUBLE_EQ(replaced_meta.magnetometer->bias.B0_nT, 9957 - 20);
  EXPECT_DOUBLE_EQ(replaced_meta.magnetometer->bias.gamma_deg, 7.78 + 0.5);
  EXPECT_DOUBLE_EQ(replaced_meta.magnetometer->bias.psi0_deg, 22.6);

  const auto message_for = [&](const std::string& from, const std::string& to) {
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    std::string changed = text;
    changed.replace(at, from.size(), to);
    try {
      run_scenario(changed);
    } catch (const DataError& error) {
      return std::string(error.what());
    }
    return std::string("no error");
  };
  const auto unknown = message_for("    gamma_deg: 1\n", "    gama_deg: 1\n");
  EXPECT_NE(unknown.find("unknown key 'magnetometer.preflight_offset.gama_deg'"), std::string::npos)
      << unknown;
  EXPECT_NE(unknown.find(".yaml:"), std::string::npos) << unknown;  // file:line:column
  const auto negative = message_for("    B0_nT: 50\n", "    B0_nT: -9990\n");
  EXPECT_NE(negative.find("expected a positive B0"), std::string::npos) << negative;
}

// --- The targets on the simulated flights ---------------------------------------------

namespace {

const fs::path kPipelines = fs::path(LARMOR_SOURCE_DIR) / "pipelines";

fs::path run(const std::string& pipeline,
             const std::vector<std::string>& overrides,
             const std::string& name) {
  const auto run = harness::run_pipeline_file(kPipelines / pipeline, overrides, "vector-" + name);
  EXPECT_TRUE(run.result.ok) << run.result.failed_stage << ": " << run.result.message;
  return run.folder;
}

struct CsvTable {
  explicit CsvTable(const fs::path& file) : doc(read_csv(file)) {}
  [[nodiscard]] std::string text(std::size_t row, const std::string& column) const {
    return doc.rows.at(row).fields.at(doc.require_column(column));
  }
  [[nodiscard]] double number(std::size_t row, const std::string& column) const {
    const auto field = text(row, column);
    return field.empty() ? std::nan("") : std::stod(field);
  }
  [[nodiscard]] std::size_t row_where(const std::string& column, const std::string& value) const {
    for (std::size_t i = 0; i < doc.rows.size(); ++i)
      if (text(i, column) == value) return i;
    throw std::runtime_error("no row with " + column + " = " + value);
  }
  CsvDocument doc;
};

// The pre-flight calibration: +50 nT, +1 deg, +1 deg off the flown bias.
const std::vector<std::string> kBiasOffsetScenario{
    "scenario.preflight_offset_B0_nT=50",   "scenario.preflight_offset_gamma_deg=1",
    "scenario.preflight_offset_psi0_deg=1", "flight.preflight_offset_B0_nT=50",
    "flight.preflight_offset_gamma_deg=1",  "flight.preflight_offset_psi0_deg=1"};

void print(const fs::path& file) {
  std::cout << file.filename().string() << ":\n";
  for (const auto& row : read_csv(file).rows) {
    for (const auto& field : row.fields) std::cout << field << ",";
    std::cout << "\n";
  }
}

}  // namespace

// Issue 10, case (a): the 1978 flight, pre-flight bias off by +50 nT, +1 deg, +1 deg, reduced
// with the simulation's model. Vector fit: J within 5 %, orientation within 5 deg, entry and
// exit within 2 s; B0 within 5 nT, gamma within 0.05 deg; psi0 within 0.1 deg (jointly with the
// sheets) or undetermined.
TEST(VectorSheetsPipeline, PokerFlat1978WithABiasOffsetMeetsTheTargets) {
  const auto folder = run("poker-flat-1978.yaml", kBiasOffsetScenario, "a");
  print(folder / "vector_sheets.sheets.csv");
  print(folder / "vector_sheets.calibration.csv");
  const CsvTable sheets(folder / "vector_sheets.sheets.csv");
  const double truth[2][4] = {{95, 170, -5e-6, 0}, {170, 220, 4e-6, 0}};
  ASSERT_EQ(sheets.doc.rows.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(sheets.text(k, "flag"), "0") << sheets.text(k, "reason");
    EXPECT_NEAR(sheets.number(k, "J_A_per_m2"), truth[k][2], 0.05 * std::abs(truth[k][2])) << k;
    EXPECT_NEAR(sheets.number(k, "orientation_deg"), truth[k][3], 5.0) << k;
    EXPECT_NEAR(sheets.number(k, "t_enter_s"), truth[k][0], 2.0) << k;
    EXPECT_NEAR(sheets.number(k, "t_exit_s"), truth[k][1], 2.0) << k;
  }
  const CsvTable calibration(folder / "vector_sheets.calibration.csv");
  const auto B0 = calibration.row_where("parameter", "B0");
  const auto gamma = calibration.row_where("parameter", "gamma");
  const auto psi0 = calibration.row_where("parameter", "psi0");
  EXPECT_DOUBLE_EQ(calibration.number(B0, "preflight"), 10007);  // the offset pre-flight value
  EXPECT_DOUBLE_EQ(calibration.number(B0, "truth"), 9957);
  EXPECT_LE(std::abs(calibration.number(B0, "fitted_minus_truth")), 5.0);
  EXPECT_LE(std::abs(calibration.number(gamma, "fitted_minus_truth")), 0.05);
  if (calibration.text(psi0, "status") == "measured")
    EXPECT_LE(std::abs(calibration.number(psi0, "fitted_minus_truth")), 0.1);
  else
    EXPECT_EQ(calibration.text(psi0, "status"), "undetermined");
}

// Case (b): the same flight without sheets: psi0 within 0.1 deg.
TEST(VectorSheetsPipeline, WithoutSheetsPsi0IsWithinATenthOfADegree) {
  auto overrides = kBiasOffsetScenario;
  overrides.insert(overrides.end(), {"sheet_down.J_A_per_m2=0", "sheet_up.J_A_per_m2=0",
                                     "vector_sheets.sheets_s=none"});
  const auto folder = run("poker-flat-1978.yaml", overrides, "b");
  print(folder / "vector_sheets.calibration.csv");
  const CsvTable calibration(folder / "vector_sheets.calibration.csv");
  const auto psi0 = calibration.row_where("parameter", "psi0");
  EXPECT_EQ(calibration.text(psi0, "status"), "measured");
  EXPECT_LE(std::abs(calibration.number(psi0, "fitted_minus_truth")), 0.1);
  EXPECT_LE(
      std::abs(calibration.number(calibration.row_where("parameter", "B0"), "fitted_minus_truth")),
      5.0);
  EXPECT_LE(std::abs(calibration.number(calibration.row_where("parameter", "gamma"),
                                        "fitted_minus_truth")),
            0.05);
}

// Case (d): the large-scale sheet (1e-6 A/m^2 down, rotated 20 deg, the payload inside it all
// flight): J within 5 %, orientation within 5 deg; psi0 undetermined (degenerate with the
// sheet's offset).
TEST(VectorSheetsPipeline, TheLargeScaleSheetIsRecoveredWithItsRotation) {
  const auto folder = run("large-scale-sheet-1978.yaml", {}, "d");
  print(folder / "vector_sheets.sheets.csv");
  print(folder / "vector_sheets.calibration.csv");
  const CsvTable sheets(folder / "vector_sheets.sheets.csv");
  ASSERT_EQ(sheets.doc.rows.size(), 1u);
  EXPECT_NEAR(sheets.number(0, "J_A_per_m2"), -1e-6, 0.05e-6);
  EXPECT_NEAR(sheets.number(0, "orientation_deg"), 20.0, 5.0);
  EXPECT_EQ(std::stoul(sheets.text(0, "flag")) & sheet_flag::at_data_edge,
            sheet_flag::at_data_edge);
  const CsvTable calibration(folder / "vector_sheets.calibration.csv");
  EXPECT_EQ(calibration.text(calibration.row_where("parameter", "psi0"), "status"), "undetermined");
}

// Case (c): simulated with IGRF-12, reduced with IGRF 1975 (physics.md sec. 4.4: the model's
// own error enters the same residuals). No target: the fit must still run and say what it
// found, and the model's error must show in the calibration (gamma absorbs a constant error of
// |B|: 1 deg in gamma is about 100 nT in Bg) beyond the same-model error.
TEST(VectorSheetsPipeline, ReducedWithAnotherModelTheCalibrationCarriesTheModelError) {
  const fs::path flight =
      fs::temp_directory_path() / ("larmor-vector-c-flight-" + std::to_string(::getpid()));
  fs::remove_all(flight);
  const auto simulated = harness::run_command(
      {"simulate", "--out", flight.string(), "--set", "flight.preflight_offset_B0_nT=50", "--set",
       "flight.preflight_offset_gamma_deg=1", "--set", "flight.preflight_offset_psi0_deg=1",
       "--set", "sim.preflight_offset_B0_nT=50", "--set", "sim.preflight_offset_gamma_deg=1",
       "--set", "sim.preflight_offset_psi0_deg=1"});
  ASSERT_EQ(simulated.code, 0) << simulated.errors;
  const auto same = run("reduce-flight.yaml", {"flight.path=" + flight.string()}, "c-same");
  const auto other = run("reduce-flight.yaml",
                         {"flight.path=" + flight.string(),
                          "igrf.path=" + (fs::path(LARMOR_SHARED_DATA_DIR) /
                                          "fieldmodels/igrf1975_IGRF2_epoch1975_n8.txt")
                                             .string()},
                         "c-1975");
  print(same / "vector_sheets.calibration.csv");
  print(other / "vector_sheets.calibration.csv");
  print(other / "vector_sheets.sheets.csv");
  const CsvTable with_same(same / "vector_sheets.calibration.csv");
  const CsvTable with_other(other / "vector_sheets.calibration.csv");
  const auto gamma_error = [](const CsvTable& table) {
    return std::abs(table.number(table.row_where("parameter", "gamma"), "fitted_minus_truth"));
  };
  EXPECT_LE(gamma_error(with_same), 0.05);
  EXPECT_GT(gamma_error(with_other), 5 * gamma_error(with_same));
  for (const char* name : {"B0", "gamma", "psi0"}) {
    const auto status = with_other.text(with_other.row_where("parameter", name), "status");
    EXPECT_TRUE(status == "measured" || status == "undetermined") << name << ": " << status;
  }
  fs::remove_all(flight);
}
