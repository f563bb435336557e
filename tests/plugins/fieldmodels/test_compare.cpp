// Model comparison along a flight: the table's F, D, I against a closed-form dipole with NED
// axes written out by hand; the dip rate against finite differences of that closed form along
// the smooth trajectory and against the secular variation at a fixed position; differences
// between dipoles whose difference is known analytically; a model swap; and the sheet's effect.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <numbers>

#include "comparison.hpp"
#include "flight_fixtures.hpp"
#include "harness.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/units.hpp"

using namespace larmor;
namespace comparison = larmor::fieldmodels::comparison;
using namespace larmor::test_fixtures;

namespace {

using larmor::units::degree;
constexpr double a_m = 6371.2e3;

// Field elements of a centred dipole g = (g11, h11, g10) computed without the SDK's field
// code: B = (a/r)^3 (3 (g.r^) r^ - g) in ECEF, projected on north, east, down written out from
// the geodetic latitude and longitude.
struct Elements {
  double F_nT, D_deg, I_deg;
};
Elements closed_form_dipole(const Eigen::Vector3d& gauss_nT, const geo::Geodetic& p) {
  const Eigen::Vector3d r = geo::geodetic_to_ecef(p);
  const Eigen::Vector3d u = r.normalized();
  const Eigen::Vector3d B = std::pow(a_m / r.norm(), 3) * (3 * gauss_nT.dot(u) * u - gauss_nT);
  const double sl = std::sin(p.latitude), cl = std::cos(p.latitude);
  const double so = std::sin(p.longitude), co = std::cos(p.longitude);
  const double X = B.dot(Eigen::Vector3d(-sl * co, -sl * so, cl));
  const double Y = B.dot(Eigen::Vector3d(-so, co, 0));
  const double Z = B.dot(Eigen::Vector3d(-cl * co, -cl * so, -sl));
  return {B.norm(), std::atan2(Y, X) / degree, std::atan2(Z, std::hypot(X, Y)) / degree};
}

const Eigen::Vector3d igrf1975(-2036.0, 5735.0, -30186.0);

harness::Products compare(const std::vector<std::shared_ptr<const Product>>& models,
                          std::shared_ptr<const Trajectory> track,
                          const std::map<std::string, std::string>& params,
                          harness::RecordingContext& context) {
  return harness::run_stage_with_lists(
      "fieldmodels.compare", params,
      {{"models", models}, {"trajectory", {track}}, {"flight", {flight_1978()}}}, context);
}

std::vector<std::size_t> rows_of(const Table& table, const std::string& source) {
  std::vector<std::size_t> rows;
  const auto models = table[comparison::model];
  for (std::size_t i = 0; i < models.size(); ++i)
    if (models[i] == source) rows.push_back(i);
  return rows;
}

}  // namespace

TEST(Compare, TableHoldsTheClosedFormDipoleAlongTheTrajectory) {
  const auto track = smooth_1978_trajectory(90, 230);
  harness::RecordingContext context;
  const auto out = compare({dipole()}, track, {{"step_s", "10"}}, context);
  const auto& table = harness::product<Table>(out, "comparison");
  ASSERT_EQ(table.rows(), 15u);  // 90, 100, ..., 230 s
  for (const auto* name : {"model", "model_name", "t_s", "year", "lat_deg", "lon_deg", "height_m",
                           "F_nT", "D_deg", "I_deg", "dI_dt_deg_per_s"})
    EXPECT_TRUE(table.has_column(name)) << name;
  double worst_F = 0, worst_angle = 0;
  for (std::size_t i = 0; i < table.rows(); ++i) {
    const double t = table[comparison::t_s][i];
    const auto expected = closed_form_dipole(igrf1975, smooth_1978_position(t));
    worst_F = std::max(worst_F, std::abs(table[comparison::F_nT][i] - expected.F_nT));
    worst_angle = std::max({worst_angle, std::abs(table[comparison::D_deg][i] - expected.D_deg),
                            std::abs(table[comparison::I_deg][i] - expected.I_deg)});
    EXPECT_NEAR(table[comparison::F_nT][i], expected.F_nT, 1e-6);
    EXPECT_NEAR(table[comparison::D_deg][i], expected.D_deg, 1e-9);
    EXPECT_NEAR(table[comparison::I_deg][i], expected.I_deg, 1e-9);
    EXPECT_NEAR(table[comparison::height_m][i], smooth_1978_position(t).height, 1e-6);
    EXPECT_EQ(table[comparison::model][i], "models[0]");
  }
  // 1978-03-09 08:13:10 UTC + t: day 67 of 365 plus the time of day.
  EXPECT_NEAR(table[comparison::year][0],
              1978 + (67 + (8 * 3600 + 13 * 60 + 10 + 90) / 86400.0) / 365, 1e-9);
  std::cout << "dipole table vs closed form: largest |dF| " << worst_F << " nT, |dD|, |dI| "
            << worst_angle << " deg\n";
  const auto& differences = harness::product<Table>(out, "differences");
  EXPECT_EQ(differences.rows(), 0u);
}

TEST(Compare, DipRateIsTheTotalDerivativeAlongTheMovingPayload) {
  const auto track = smooth_1978_trajectory(90, 230);
  harness::RecordingContext context;
  const auto out = compare({dipole()}, track, {{"step_s", "5"}, {"t_begin_s", "90"}}, context);
  const auto& table = harness::product<Table>(out, "comparison");
  const auto dip = [](double t) {
    return closed_form_dipole(igrf1975, smooth_1978_position(t)).I_deg;
  };
  double worst = 0, typical = 0;
  for (std::size_t i = 0; i < table.rows(); ++i) {
    const double t = table[comparison::t_s][i];
    const double rate = table[comparison::dI_dt_deg_per_s][i];
    // The exact derivative of the smooth flight (fine central difference of the closed form);
    // the stage differences the 1 Hz fixes, one-sided at the trajectory's ends.
    const double h = 1e-3;
    const double exact = (dip(t + h) - dip(t - h)) / (2 * h);
    const double fixes = t == 90    ? dip(91) - dip(90)
                         : t == 230 ? dip(230) - dip(229)
                                    : (dip(t + 1) - dip(t - 1)) / 2;
    EXPECT_NEAR(rate, fixes, 1e-10) << t;
    if (t > 90 && t < 230) {
      worst = std::max(worst, std::abs(rate - exact));
      EXPECT_NEAR(rate, exact, 1e-6) << t;
    }
    typical = std::max(typical, std::abs(rate));
  }
  std::cout << "dip rate vs exact derivative: largest difference " << worst
            << " deg/s; largest |dI/dt| " << typical << " deg/s\n";
  EXPECT_GT(typical, 1e-3);  // the motion makes it: a degree per few hundred seconds

  // The log's mean dip rate is the least-squares slope of I(t) over the rows.
  const auto t_s = table[comparison::t_s];
  const auto I = table[comparison::I_deg];
  double tm = 0, Im = 0;
  for (std::size_t i = 0; i < t_s.size(); ++i) tm += t_s[i], Im += I[i];
  tm /= t_s.size(), Im /= t_s.size();
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < t_s.size(); ++i)
    sxy += (t_s[i] - tm) * (I[i] - Im), sxx += (t_s[i] - tm) * (t_s[i] - tm);
  const double slope = std::stod(table.metadata.at("dip_rate_slope_deg_per_s.models[0]"));
  EXPECT_NEAR(slope, sxy / sxx, 1e-12);
  EXPECT_NE(context.text().find(fmt::format("{:.4e} deg/s", sxy / sxx)), std::string::npos)
      << context.text();
}

TEST(Compare, DipRateIncludesSecularVariationAtARestingPayload) {
  const auto resting = trajectory_of([](double) { return smooth_1978_position(150); }, 90, 230);
  // An exaggerated secular variation (the coefficients hold at the flight's epoch), so that
  // the dip rate it causes stands far above rounding.
  const auto model = dipole(
      {{"g11_dot_nT_per_yr", "-2e6"}, {"h11_dot_nT_per_yr", "-3e6"}, {"epoch_year", "1978.18"}});
  harness::RecordingContext context;
  const auto out = compare({model}, resting, {{"t_begin_s", "100"}, {"t_end_s", "120"}}, context);
  const auto& table = harness::product<Table>(out, "comparison");
  const auto p = smooth_1978_position(150);
  const auto with_rate = model->field_with_rate(table[comparison::year][1], p);
  const double per_second = 1.0 / (365 * 86400.0);  // 1978 has 365 days
  const double expected = field_element_rates(with_rate.field.ned_nT, with_rate.rate.ned_nT).I_rad *
                          per_second / degree;
  std::cout << "resting payload: dI/dt " << table[comparison::dI_dt_deg_per_s][1]
            << " deg/s, from the secular variation " << expected << " deg/s\n";
  // A decimal year near 1978 resolves 7 us, which limits a 2 s difference to ~4e-6.
  EXPECT_NEAR(table[comparison::dI_dt_deg_per_s][1], expected, 2e-5 * std::abs(expected));
  EXPECT_GT(std::abs(expected), 1e-6);
}

TEST(Compare, DifferencesOfDipolesWhoseDifferenceIsKnown) {
  const auto track = smooth_1978_trajectory(90, 230);
  // Scaling every coefficient by 1.01 scales F by 1.01 and leaves D, I and dI/dt unchanged.
  const auto reference = dipole();
  const auto scaled =
      dipole({{"g10_nT", "-30487.86"}, {"g11_nT", "-2056.36"}, {"h11_nT", "5792.35"}});
  // An axial dipole: its D is 0 (north is magnetic north) and I follows tan(I) = 2 tan(latitude)
  // for a sphere; the difference from the reference is closed form too.
  const auto axial = dipole({{"g11_nT", "0"}, {"h11_nT", "0"}});
  harness::RecordingContext context;
  const auto out = compare({reference, scaled, axial}, track, {{"step_s", "20"}}, context);
  const auto& values = harness::product<Table>(out, "comparison");
  const auto& differences = harness::product<Table>(out, "differences");
  ASSERT_EQ(differences.rows(), 2 * rows_of(values, "models[0]").size());
  const auto scaled_rows = rows_of(differences, "models[1]");
  const auto axial_rows = rows_of(differences, "models[2]");
  const Eigen::Vector3d axial_gauss(0, 0, -30186.0);
  double worst_dD = 0;
  for (std::size_t k = 0; k < scaled_rows.size(); ++k) {
    const std::size_t s = scaled_rows[k], x = axial_rows[k];
    const double t = differences[comparison::t_s][s];
    const auto ref = closed_form_dipole(igrf1975, smooth_1978_position(t));
    EXPECT_NEAR(differences[comparison::dF_nT][s], 0.01 * ref.F_nT, 1e-6);
    EXPECT_NEAR(differences[comparison::dD_deg][s], 0.0, 1e-10);
    EXPECT_NEAR(differences[comparison::dI_deg][s], 0.0, 1e-10);
    EXPECT_NEAR(differences[comparison::d_dI_dt_deg_per_s][s], 0.0, 1e-12);
    const auto ax = closed_form_dipole(axial_gauss, smooth_1978_position(t));
    EXPECT_NEAR(differences[comparison::dF_nT][x], ax.F_nT - ref.F_nT, 1e-6);
    EXPECT_NEAR(differences[comparison::dD_deg][x], ax.D_deg - ref.D_deg, 1e-9);
    EXPECT_NEAR(differences[comparison::dI_deg][x], ax.I_deg - ref.I_deg, 1e-9);
    worst_dD = std::max(worst_dD, std::abs(differences[comparison::dD_deg][x]));
  }
  std::cout << "axial minus IGRF 1975 dipole along the flight: |dD| up to " << worst_dD << " deg\n";
  EXPECT_GT(worst_dD, 10.0);  // the 1975 dipole's declination at Poker Flat is ~ 20 deg
  EXPECT_EQ(differences.metadata.at("reference_model"), "models[0]");
}

TEST(Compare, SwappingTheModelsNegatesTheDifferences) {
  const auto track = smooth_1978_trajectory(90, 230);
  const auto a = dipole();
  const auto b = dipole({{"offset_x_km", "-400"}, {"offset_z_km", "300"}});
  harness::RecordingContext context;
  const auto ab = compare({a, b}, track, {}, context);
  const auto ba = compare({b, a}, track, {}, context);
  const auto& d_ab = harness::product<Table>(ab, "differences");
  const auto& d_ba = harness::product<Table>(ba, "differences");
  ASSERT_EQ(d_ab.rows(), d_ba.rows());
  ASSERT_GT(d_ab.rows(), 0u);
  EXPECT_EQ(d_ab[comparison::model_name][0], b->info().name);
  EXPECT_EQ(d_ba[comparison::model_name][0], a->info().name);
  for (const auto* column : {"dF_nT", "dD_deg", "dI_deg", "d_dI_dt_deg_per_s"})
    for (std::size_t i = 0; i < d_ab.rows(); ++i)
      EXPECT_NEAR(d_ab.doubles(column)[i], -d_ba.doubles(column)[i], 1e-12) << column;
  EXPECT_GT(std::abs(d_ab[comparison::dF_nT][0]), 100.0);
}

TEST(Compare, ASheetShowsOnlyAfterThePayloadEntersIt) {
  const auto track = smooth_1978_trajectory(90, 230);
  const auto main = dipole();
  harness::RecordingContext context;
  auto sheet = harness::run_stage(
      "fieldmodels.sheet_current",
      {{"t_enter_s", "120"}, {"t_exit_s", "170"}, {"J_A_per_m2", "-5e-6"}},
      {{"main", main}, {"trajectory", track}, {"flight", flight_1978()}}, context);
  auto composite = harness::run_stage_with_lists(
      "fieldmodels.composite", {},
      {{"main", {main}}, {"perturbations", {sheet.at("perturbation")}}}, context);
  const auto out = compare({main, composite.at("model")}, track, {{"step_s", "10"}}, context);
  const auto& d = harness::product<Table>(out, "differences");
  double dD_after = 0, dI_after = 0;
  for (std::size_t i = 0; i < d.rows(); ++i) {
    const double t = d[comparison::t_s][i];
    if (t <= 120) {
      EXPECT_EQ(d[comparison::dD_deg][i], 0.0) << t;
      EXPECT_EQ(d[comparison::dI_deg][i], 0.0) << t;
    }
    if (t >= 180) {
      dD_after = d[comparison::dD_deg][i];
      dI_after = d[comparison::dI_deg][i];
      // The change is constant beyond the sheet only in the Earth-fixed vector; in D it is
      // the same to the field's own slow turn.
      EXPECT_GT(std::abs(dD_after), 0.3) << t;
    }
  }
  std::cout << "5e-6 A/m^2 downward sheet, 120-170 s: beyond it dD " << dD_after << " deg, dI "
            << dI_after << " deg\n";
  // A magnetic east-west sheet turns the declination, barely the dip.
  EXPECT_LT(std::abs(dI_after), 0.05 * std::abs(dD_after));
  EXPECT_NE(d[comparison::model_name][0].find("+ 1 perturbation"), std::string::npos);
}

TEST(Compare, WarnsOncePerModelOutsideItsValidityAndChecksItsSpan) {
  const auto track = smooth_1978_trajectory(90, 230);
  harness::RecordingContext context;
  compare({dipole({{"first_year", "1980"}}), dipole(), dipole({{"last_year", "1970"}})}, track, {},
          context);
  std::size_t warnings = 0;
  for (const auto& [level, message] : context.messages) warnings += level == LogLevel::warning;
  EXPECT_EQ(warnings, 2u) << context.text();
  EXPECT_THROW(compare({dipole({{"first_year", "1980"}, {"strict", "true"}})}, track, {}, context),
               DataError);

  const auto message = [&](const std::map<std::string, std::string>& params) {
    try {
      compare({dipole()}, track, params, context);
    } catch (const DataError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({{"t_begin_s", "80"}}).find("t_begin_s (80 s) is outside"), std::string::npos);
  EXPECT_NE(message({{"t_end_s", "240"}}).find("t_end_s (240 s) is outside"), std::string::npos);
  EXPECT_NE(
      message({{"t_begin_s", "150"}, {"t_end_s", "150"}}).find("t_end_s (150 s) is not after"),
      std::string::npos);
  EXPECT_NE(message({{"step_s", "0"}}).find("step_s"), std::string::npos);
}
