// currents.sheet_inversion against the exact forward model of a sheet (physics/sheet_current.hpp):
// a sheet simulated along the 1978-like trajectory in Debian's IGRF-12, Delta phi_c computed from
// its field exactly (the tail's azimuth about C with and without the sheet), inverted, J back with
// its sign and scale; the segmentation on noisy copies (its sigma against the scatter over noise
// realisations); the refusals (along the field, gaps and NaN, a short trajectory, two or no
// inputs, a fit stopped early).

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numeric>
#include <random>

#include "flight_fixtures.hpp"
#include "harness.hpp"
#include "larmor/flight/coning.hpp"
#include "larmor/flight/currents.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/physics/cone.hpp"
#include "larmor/physics/sheet_current.hpp"
#include "larmor/units.hpp"
#include "sheet_inversion.hpp"

using namespace larmor;
using units::degree;

namespace {

struct SimulatedSheet {
  double t_enter, t_exit, J, orientation_deg = 0;
};

// The flight: 1978-like trajectory 60-530 s, IGRF-12, C fixed at the 1978 star-sensor value.
struct Flight {
  std::shared_ptr<const FieldModel> model;
  std::shared_ptr<Trajectory> trajectory = test_fixtures::smooth_1978_trajectory(60, 530);
  std::shared_ptr<FlightMeta> meta = test_fixtures::flight_1978();
  std::shared_ptr<ConingCenter> center = std::make_shared<ConingCenter>();
  Eigen::Vector3d C = physics::CenterTrack{0, 243.75 * degree, 73.30 * degree, 0, 0}.at(0);

  Flight() {
    harness::RecordingContext context;
    model = std::dynamic_pointer_cast<const FieldModel>(
        harness::run_stage("fieldmodels.igrf", {}, {}, context).at("model"));
    center->set(ConingCenter::method, {"least_squares"})
        .set(ConingCenter::t_s, {90.0})
        .set(ConingCenter::ra, {243.75})
        .set(ConingCenter::de, {73.30})
        .set(ConingCenter::ra_rate, {0.0})
        .set(ConingCenter::de_rate, {0.0});
  }

  // Delta phi_c beyond the main field (eq. 3-24's corrected form) at spins every 0.4 s in
  // [from, to]: the exact azimuth change the sheets' field makes, zero at the first spin.
  [[nodiscard]] std::pair<std::vector<double>, std::vector<double>> delta_phi_c(
      const std::vector<SimulatedSheet>& sheets, double from, double to) const {
    harness::RecordingContext context;
    std::vector<physics::SheetCurrent> fields;
    for (const auto& s : sheets)
      fields.push_back(physics::sheet_current(
          *model, {.entry_ecef_m = geo::geodetic_to_ecef(trajectory->geodetic_at(s.t_enter)),
                   .exit_ecef_m = geo::geodetic_to_ecef(trajectory->geodetic_at(s.t_exit)),
                   .year = meta->clock().decimal_year_utc(0.5 * (s.t_enter + s.t_exit)),
                   .current_density_A_per_m2 = s.J,
                   .orientation_rad = s.orientation_deg * degree}));
    const FlightField field(*model, meta->clock(), from - 1, to + 1, context);
    std::vector<double> t, phi;
    for (double at = from; at <= to; at += 0.4033) {
      const auto position = trajectory->geodetic_at(at);
      const auto sample = field.at(at, position);
      Eigen::Vector3d change_ecef = Eigen::Vector3d::Zero();
      for (const auto& f : fields) change_ecef += f.change_ecef_nT(geo::geodetic_to_ecef(position));
      const Eigen::Vector3d change = field.rotation().ecef_to_inertial(at) * change_ecef;
      const double with = physics::tail_azimuth(-(sample.inertial_nT + change), C);
      const double without = physics::tail_azimuth(-sample.inertial_nT, C);
      t.push_back(at);
      phi.push_back(std::remainder(with - without, 2 * std::numbers::pi) / degree);
    }
    return {t, phi};
  }
};

const Flight& test_flight() {
  static const Flight f;
  return f;
}

std::shared_ptr<SpinPhase> spin_phase_of(const std::vector<double>& t,
                                         const std::vector<double>& phi_deg) {
  auto table = std::make_shared<SpinPhase>();
  table->set(SpinPhase::t_max_s, t).set(SpinPhase::delta_phi_c_corrected, phi_deg);
  return table;
}

struct Inverted {
  harness::Products out;
  std::string log;
  [[nodiscard]] const Sheets& sheets() const { return harness::product<Sheets>(out, "sheets"); }
  [[nodiscard]] const Table& series() const { return harness::product<Table>(out, "series"); }
};

Inverted invert(const std::vector<double>& t,
                const std::vector<double>& phi_deg,
                const std::map<std::string, std::string>& params = {},
                std::shared_ptr<Trajectory> trajectory = nullptr) {
  harness::RecordingContext context;
  const auto& f = test_flight();
  Inverted result;
  result.out = harness::run_stage("currents.sheet_inversion", params,
                                  {{"spin_phase", spin_phase_of(t, phi_deg)},
                                   {"center", f.center},
                                   {"model", f.model},
                                   {"trajectory", trajectory ? trajectory : f.trajectory},
                                   {"flight", f.meta}},
                                  context);
  result.log = context.text();
  return result;
}

// The row with the most overlap with [a, b] that carries a J.
std::optional<std::size_t> matching_row(const Sheets& sheets, double a, double b) {
  std::optional<std::size_t> best;
  double most = 0;
  for (std::size_t i = 0; i < sheets.rows(); ++i) {
    if (!std::isfinite(sheets.value(Sheets::J_A_per_m2, i))) continue;
    const double o = std::min(b, sheets.value(Sheets::t_exit_s, i)) -
                     std::max(a, sheets.value(Sheets::t_enter_s, i));
    if (o > most) most = o, best = i;
  }
  return best;
}

}  // namespace

// Sign and scale: a downward sheet (J < 0) and an upward one, through the exact forward model;
// the second spans 200-280 s, where beta falls from 55 to 10 deg and the kernel by a quarter, so
// J is constant only in G, not in t.
TEST(SheetInversion, RoundTripThroughTheForwardModelGivesJBackWithItsSign) {
  const std::vector<SimulatedSheet> truth{{95, 170, -5e-6}, {200, 280, 4e-6}};
  const auto [t, phi] = test_flight().delta_phi_c(truth, 70, 330);
  const auto result = invert(t, phi);
  const auto& sheets = result.sheets();
  ASSERT_GT(sheets.rows(), 0u) << result.log;
  for (const auto& s : truth) {
    const auto row = matching_row(sheets, s.t_enter, s.t_exit);
    ASSERT_TRUE(row) << s.t_enter;
    const double J = sheets.value(Sheets::J_A_per_m2, *row);
    EXPECT_NEAR(J / s.J, 1.0, 0.02) << "J of the sheet " << s.t_enter << "-" << s.t_exit << "\n"
                                    << result.log;
    EXPECT_NEAR(sheets.value(Sheets::t_enter_s, *row), s.t_enter, 0.5);
    EXPECT_NEAR(sheets.value(Sheets::t_exit_s, *row), s.t_exit, 0.5);
    EXPECT_EQ(sheets.flags()[*row] & (sheet_flag::not_significant | sheet_flag::along_field), 0u);
  }
  // Outside the sheets nothing is detected.
  for (std::size_t i = 0; i < sheets.rows(); ++i) {
    const double middle =
        0.5 * (sheets.value(Sheets::t_enter_s, i) + sheets.value(Sheets::t_exit_s, i));
    const bool inside = (middle > 95 && middle < 170) || (middle > 200 && middle < 280);
    if (!inside) {
      EXPECT_NE(sheets.flags()[i] & sheet_flag::not_significant, 0u) << middle;
    }
  }
  // The kernel is the sec. 6 relation in magnitude (the flight is nearly in the magnetic
  // meridian), and beta runs as the trajectory says.
  const auto& series = result.series();
  const auto k = series[currents::sheet_series::kernel];
  const auto k6 = series[currents::sheet_series::kernel_sec6];
  const auto beta = series[currents::sheet_series::beta];
  const auto ts = series[currents::sheet_series::t_s];
  const auto V_H = series[currents::sheet_series::V_H];
  for (std::size_t i = 0; i < series.rows(); i += 50) {
    EXPECT_NEAR(std::abs(k[i]) / k6[i], 1.0, 0.03) << ts[i];
    // The vertical speed of the parabola through 310 km at 292 s, at this spin.
    const double vu = 2 * 310e3 / (292.0 * 292.0) * (292.0 - ts[i]);
    EXPECT_NEAR(std::tan(beta[i] * degree) * V_H[i], vu, 0.01 * std::abs(vu) + 1.0) << ts[i];
    EXPECT_NEAR(V_H[i], 469.0, 0.06 * 469.0) << ts[i];
  }
}

// Known breakpoints with noise: the breakpoints come back within 2 s, and the reported sigma of
// J matches the scatter of J over 30 noise realisations, for white noise (0.003 deg) and for
// red noise (AR(1), 0.8 per spin, 0.0015 deg: tau about 9 spins, which the sigma must carry).
void expect_honest_sigmas(double correlation, double sigma_deg, double breakpoint_s) {
  const std::vector<SimulatedSheet> truth{{110, 160, -3e-6}};
  const auto [t, clean] = test_flight().delta_phi_c(truth, 70, 250);
  std::mt19937 random(1978);
  std::normal_distribution<double> innovation(0.0,
                                              sigma_deg * std::sqrt(1 - correlation * correlation));
  std::vector<double> J, sigma;
  for (int realisation = 0; realisation < 30; ++realisation) {
    auto phi = clean;
    double noise = innovation(random) / std::sqrt(1 - correlation * correlation);
    for (auto& v : phi) {
      noise = correlation * noise + innovation(random);
      v += noise;
    }
    const auto result = invert(t, phi);
    const auto row = matching_row(result.sheets(), 110, 160);
    ASSERT_TRUE(row) << result.log;
    EXPECT_NEAR(result.sheets().value(Sheets::t_enter_s, *row), 110, breakpoint_s) << result.log;
    EXPECT_NEAR(result.sheets().value(Sheets::t_exit_s, *row), 160, breakpoint_s) << result.log;
    J.push_back(result.sheets().value(Sheets::J_A_per_m2, *row));
    sigma.push_back(result.sheets().value(Sheets::sigma_J_A_per_m2, *row));
  }
  const double mean = std::accumulate(J.begin(), J.end(), 0.0) / double(J.size());
  double scatter = 0;
  for (double v : J) scatter += (v - mean) * (v - mean);
  scatter = std::sqrt(scatter / double(J.size() - 1));
  const double reported = std::accumulate(sigma.begin(), sigma.end(), 0.0) / double(sigma.size());
  std::cout << "correlation " << correlation << ": mean J " << mean << ", scatter " << scatter
            << ", mean reported sigma " << reported << ", ratio " << reported / scatter << "\n";
  EXPECT_NEAR(mean / -3e-6, 1.0, 0.03);
  EXPECT_LT(std::abs(mean + 3e-6), 3 * scatter / std::sqrt(double(J.size())) + 1e-8);
  // 30 realisations fix the scatter to about 13 %: the ratio within 0.6-1.6.
  EXPECT_GT(reported / scatter, 0.6) << "reported " << reported << " scatter " << scatter;
  EXPECT_LT(reported / scatter, 1.6) << "reported " << reported << " scatter " << scatter;
}

TEST(SheetInversion, SegmentationOnWhiteNoiseHasHonestSigmas) {
  expect_honest_sigmas(0.0, 0.003, 2.0);
}
TEST(SheetInversion, SegmentationOnRedNoiseHasHonestSigmas) {
  expect_honest_sigmas(0.8, 0.0015, 2.0);
}

// At the end of the 1978 flight the payload falls nearly along the field line (beta + I under
// 5 deg after 511 s): no J there, a flagged row with the reason.
TEST(SheetInversion, RefusesJWhereThePayloadMovesAlongTheField) {
  const auto [t, phi] = test_flight().delta_phi_c({{300, 400, 2e-6}}, 250, 525);
  const auto result = invert(t, phi, {{"along_field_deg", "8"}});
  const auto& sheets = result.sheets();
  bool refused = false;
  for (std::size_t i = 0; i < sheets.rows(); ++i)
    if (sheets.flags()[i] & sheet_flag::along_field) {
      refused = true;
      EXPECT_TRUE(std::isnan(sheets.value(Sheets::J_A_per_m2, i)));
      EXPECT_GT(sheets.value(Sheets::t_enter_s, i), 470.0);
      EXPECT_NE(sheets.value(Sheets::reason, i).find("beta near -I"), std::string::npos);
    }
  EXPECT_TRUE(refused) << result.log;
  const auto row = matching_row(sheets, 300, 400);
  ASSERT_TRUE(row);
  EXPECT_NEAR(sheets.value(Sheets::J_A_per_m2, *row) / 2e-6, 1.0, 0.02);
}

// NaN rows are excluded and counted; a 12 s hole inside a sheet flags it `gap`.
TEST(SheetInversion, FlagsGapsAndCountsNaNRows) {
  auto [t, phi] = test_flight().delta_phi_c({{95, 170, -5e-6}}, 70, 250);
  std::vector<double> t_gap, phi_gap;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] > 120 && t[i] < 132) continue;
    t_gap.push_back(t[i]);
    phi_gap.push_back(i % 97 == 5 ? std::nan("") : phi[i]);
  }
  const auto result = invert(t_gap, phi_gap);
  EXPECT_NE(result.log.find("NaN or infinite"), std::string::npos) << result.log;
  const auto row = matching_row(result.sheets(), 95, 170);
  ASSERT_TRUE(row);
  EXPECT_NE(result.sheets().flags()[*row] & sheet_flag::gap, 0u) << result.log;
  EXPECT_NE(result.sheets().value(Sheets::reason, *row).find("gap"), std::string::npos);
  EXPECT_NEAR(result.sheets().value(Sheets::J_A_per_m2, *row) / -5e-6, 1.0, 0.02);
  for (std::size_t i = 0; i < result.sheets().rows(); ++i)
    if (!(result.sheets().flags()[i] & sheet_flag::along_field)) {
      EXPECT_TRUE(std::isfinite(result.sheets().value(Sheets::J_A_per_m2, i)));
    }
}

TEST(SheetInversion, ATrajectoryTooShortForASegmentIsANamedError) {
  const auto [t, phi] = test_flight().delta_phi_c({{95, 170, -5e-6}}, 70, 250);
  try {
    invert(t, phi, {}, test_fixtures::smooth_1978_trajectory(60, 75));
    FAIL() << "no error";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("trajectory"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("min_segment_s"), std::string::npos) << error.what();
  }
}

TEST(SheetInversion, ExactlyOneDeltaPhiCInputIsConnected) {
  const auto& f = test_flight();
  harness::RecordingContext context;
  const harness::Products common{
      {"center", f.center}, {"model", f.model}, {"trajectory", f.trajectory}, {"flight", f.meta}};
  EXPECT_THROW(harness::run_stage("currents.sheet_inversion", {}, common, context), DataError);
  auto both = common;
  both["spin_phase"] = spin_phase_of({100, 101, 102}, {0, 0, 0});
  auto star = std::make_shared<Table>(Schema{
      .name = "StarSpinPhase",
      .doc = "",
      .columns = {RealColumn{"t_s", "s", ""}, RealColumn{"Delta_phi_c_corrected_deg", "deg", ""}},
      .flags = {},
      .pass_through = false});
  both["star_spin_phase"] = star;
  EXPECT_THROW(harness::run_stage("currents.sheet_inversion", {}, both, context), DataError);
}

// The star attitude undetermined: the star-sensor table is empty; no sheets, J_sheet
// undetermined, and no error.
TEST(SheetInversion, AnEmptyDeltaPhiCGivesUndeterminedRows) {
  const auto& f = test_flight();
  harness::RecordingContext context;
  auto star = std::make_shared<Table>(Schema{
      .name = "StarSpinPhase",
      .doc = "",
      .columns = {RealColumn{"t_s", "s", ""}, RealColumn{"Delta_phi_c_corrected_deg", "deg", ""}},
      .flags = {},
      .pass_through = false});
  star->set(RealColumn{"t_s", "s", ""}, {})
      .set(RealColumn{"Delta_phi_c_corrected_deg", "deg", ""}, {});
  const auto out = harness::run_stage("currents.sheet_inversion", {},
                                      {{"star_spin_phase", star},
                                       {"model", f.model},
                                       {"trajectory", f.trajectory},
                                       {"flight", f.meta}},
                                      context);
  EXPECT_EQ(harness::product<Sheets>(out, "sheets").rows(), 0u);
  const auto& q = harness::product<Quantities>(out, "quantities");
  ASSERT_EQ(q.rows(), 1u);
  EXPECT_EQ(q.value(Quantities::status), quantity_status::undetermined);
}

// A refined fit stopped after one iteration is flagged not_converged with the reason.
TEST(SheetInversion, AFitThatDoesNotConvergeIsFlagged) {
  const auto [t, phi] = test_flight().delta_phi_c({{95, 170, -5e-6}, {170, 220, 4e-6}}, 70, 300);
  const auto result = invert(t, phi, {{"max_iterations", "1"}});
  bool flagged = false;
  for (std::size_t i = 0; i < result.sheets().rows(); ++i)
    if (result.sheets().flags()[i] & sheet_flag::not_converged) {
      flagged = true;
      EXPECT_NE(result.sheets().value(Sheets::reason, i).find("did not converge"),
                std::string::npos);
    }
  EXPECT_TRUE(flagged) << result.log;
}

// currents.sheet_scores: the true sheet's match is the detection with the most overlap, its
// errors follow from the rows; the absorbed spin rate is the star sensor's omega_s minus the
// magnetometer fit's, both evaluated here from their polynomials.
TEST(SheetScores, MatchesByOverlapAndScoresTheMatch) {
  auto found = std::make_shared<Sheets>();
  found->set(Sheets::source, {"star_sensor", "star_sensor", "star_sensor"})
      .set(Sheets::t_enter_s, {70.0, 95.5, 169.0})
      .set(Sheets::sigma_t_enter_s, {std::nan(""), 0.1, 0.1})
      .set(Sheets::t_exit_s, {95.5, 169.0, 220.0})
      .set(Sheets::sigma_t_exit_s, {0.1, 0.1, 0.1})
      .set(Sheets::J_A_per_m2, {1e-9, -4.5e-6, 4e-6})
      .set(Sheets::sigma_J_A_per_m2, {1e-9, 1e-8, 1e-8})
      .set(Sheets::orientation_deg, {std::nan(""), std::nan(""), std::nan("")})
      .set(Sheets::sigma_orientation_deg, {std::nan(""), std::nan(""), std::nan("")})
      .set(Sheets::reason, {"not significant", "", ""});
  found->set_flags({sheet_flag::not_significant, 0, 0});
  auto truth = std::make_shared<TruthSheets>();
  truth->set(TruthSheets::t_enter_s, {95.0})
      .set(TruthSheets::t_exit_s, {170.0})
      .set(TruthSheets::J_A_per_m2, {-5e-6})
      .set(TruthSheets::orientation_deg, {0.0})
      .set(TruthSheets::thickness_m, {5e4})
      .set(TruthSheets::jump_nT, {-300.0});
  auto fit = std::make_shared<SpinFit>();
  fit->set(SpinFit::rate, {"omega_s"})
      .set(SpinFit::degree, {1})
      .set(SpinFit::a0, {848.0})
      .set(SpinFit::a1, {-1e-3})
      .set(SpinFit::a2, {0.0});
  auto attitude = std::make_shared<StarAttitudeParameters>();
  attitude->set(StarAttitudeParameters::t_ref_s, {200.0})
      .set(StarAttitudeParameters::omega_s_a0_deg_per_s, {847.9})
      .set(StarAttitudeParameters::omega_s_a1_deg_per_s2, {-5e-4});
  harness::RecordingContext context;
  const auto out = harness::run_stage_with_lists(
      "currents.sheet_scores", {{"times_s", "100"}},
      {{"sheets", {found}}, {"truth", {truth}}, {"spin_fit", {fit}}, {"attitude", {attitude}}},
      context);
  const auto& scores = harness::product<Table>(out, "scores");
  ASSERT_EQ(scores.rows(), 1u) << context.text();
  EXPECT_DOUBLE_EQ(scores.value(RealColumn{"t_enter_s", "s", ""}), 95.5);
  EXPECT_NEAR(scores.value(RealColumn{"J_error_percent", "%", ""}), 10.0, 1e-9);
  EXPECT_NEAR(scores.value(RealColumn{"entry_error_s", "s", ""}), 0.5, 1e-12);
  EXPECT_NEAR(scores.value(RealColumn{"exit_error_s", "s", ""}), -1.0, 1e-12);
  // (0.5 x 1e-9 + 73.5 x -4.5e-6 + 1 x 4e-6) / 75
  EXPECT_NEAR(scores.value(RealColumn{"weighted_J_A_per_m2", "A/m^2", ""}),
              (0.5 * 1e-9 + 73.5 * -4.5e-6 + 1.0 * 4e-6) / 75.0, 1e-15);
  const auto& absorption = harness::product<Table>(out, "spin_absorption");
  ASSERT_EQ(absorption.rows(), 1u);
  const double star = 847.9 - 5e-4 * (100 - 200), magnetometer = 848.0 - 1e-3 * 100;
  EXPECT_NEAR(absorption.value(RealColumn{"omega_s_absorbed_deg_per_s", "deg/s", ""}),
              star - magnetometer, 1e-9);
}

// The coning center undetermined (its table has no row): no sheets, J_sheet undetermined; with
// no C input connected at all, a named error.
TEST(SheetInversion, AnUndeterminedConingCenterGivesUndeterminedRows) {
  const auto& f = test_flight();
  const auto [t, phi] = f.delta_phi_c({{95, 170, -5e-6}}, 70, 250);
  auto empty_center = std::make_shared<ConingCenter>();
  for (const auto& key : {ConingCenter::t_s, ConingCenter::ra, ConingCenter::de,
                          ConingCenter::ra_rate, ConingCenter::de_rate})
    empty_center->set(key, {});
  harness::RecordingContext context;
  harness::Products inputs{{"spin_phase", spin_phase_of(t, phi)},
                           {"center", empty_center},
                           {"model", f.model},
                           {"trajectory", f.trajectory},
                           {"flight", f.meta}};
  const auto out = harness::run_stage("currents.sheet_inversion", {}, inputs, context);
  EXPECT_EQ(harness::product<Sheets>(out, "sheets").rows(), 0u);
  EXPECT_EQ(harness::product<Quantities>(out, "quantities").value(Quantities::status),
            quantity_status::undetermined);
  inputs.erase("center");
  try {
    harness::run_stage("currents.sheet_inversion", {}, inputs, context);
    FAIL() << "no error";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("center"), std::string::npos) << error.what();
  }
}

// A sheet rotated 20 deg clockwise, through the forward model: with the assumed orientation 0 its
// J comes out biased (Delta phi_c sees only part of the jump); with the orientation given, as a
// fitted sheet of the `orientations` input or as orientation_deg, J comes back within 2 %.
TEST(SheetInversion, AGivenOrientationCorrectsARotatedSheet) {
  const auto& f = test_flight();
  const auto [t, phi] = f.delta_phi_c({{95, 170, -5e-6, 20}}, 70, 300);
  const auto J_of = [&](const Inverted& result) {
    const auto row = matching_row(result.sheets(), 95, 170);
    return row ? result.sheets().value(Sheets::J_A_per_m2, *row) : std::nan("");
  };
  const double assumed = J_of(invert(t, phi));
  EXPECT_GT(std::abs(assumed / -5e-6 - 1), 0.03) << "the orientation should matter here";
  EXPECT_NEAR(J_of(invert(t, phi, {{"orientation_deg", "20"}})) / -5e-6, 1.0, 0.02);

  auto fitted = std::make_shared<Sheets>();
  fitted->set(Sheets::source, {"vector"})
      .set(Sheets::t_enter_s, {96.0})
      .set(Sheets::sigma_t_enter_s, {0.5})
      .set(Sheets::t_exit_s, {169.0})
      .set(Sheets::sigma_t_exit_s, {0.5})
      .set(Sheets::J_A_per_m2, {-5e-6})
      .set(Sheets::sigma_J_A_per_m2, {1e-8})
      .set(Sheets::orientation_deg, {20.0})
      .set(Sheets::sigma_orientation_deg, {0.5})
      .set(Sheets::reason, {""});
  fitted->set_flags({0});
  harness::RecordingContext context;
  const auto out = harness::run_stage("currents.sheet_inversion", {},
                                      {{"spin_phase", spin_phase_of(t, phi)},
                                       {"center", f.center},
                                       {"orientations", fitted},
                                       {"model", f.model},
                                       {"trajectory", f.trajectory},
                                       {"flight", f.meta}},
                                      context);
  const auto& sheets = harness::product<Sheets>(out, "sheets");
  const auto row = matching_row(sheets, 95, 170);
  ASSERT_TRUE(row) << context.text();
  EXPECT_NEAR(sheets.value(Sheets::J_A_per_m2, *row) / -5e-6, 1.0, 0.02) << context.text();
  EXPECT_NE(context.text().find("from the orientations input"), std::string::npos);
  std::cout << "rotated 20 deg: J assumed 0 deg " << assumed << ", with the orientation "
            << sheets.value(Sheets::J_A_per_m2, *row) << " A/m^2\n";
}
