// Dipole model against the numerical gradient of the degree-1 potential (centred and shifted);
// the sheet current's sign against a numerical curl (Ampere's law), its faces and its turn into
// the dip angle; the uniform perturbation against hand-derived ECEF axes; the composition.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "flight_fixtures.hpp"
#include "harness.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/units.hpp"

using namespace larmor;
using namespace larmor::test_fixtures;

namespace {

using larmor::units::degree;
constexpr double mu0 = 4e-7 * std::numbers::pi;  // T m / A
constexpr double a_m = 6371.2e3;
const Eigen::Vector3d igrf1975_gauss_nT(-2036.0, 5735.0, -30186.0);  // (g11, h11, g10)

// V = a^3 (g . (r - c)) / |r - c|^3, nT m: the degree-1 potential about the centre c.
double degree_one_potential(const Eigen::Vector3d& gauss_nT,
                            const Eigen::Vector3d& centre_m,
                            const Eigen::Vector3d& r_m) {
  const Eigen::Vector3d d = r_m - centre_m;
  return a_m * a_m * a_m * gauss_nT.dot(d) / std::pow(d.norm(), 3);
}

// -grad V by central differences (4th order), nT.
Eigen::Vector3d minus_gradient(const Eigen::Vector3d& gauss_nT,
                               const Eigen::Vector3d& centre_m,
                               const Eigen::Vector3d& r_m) {
  constexpr double h = 20.0;
  Eigen::Vector3d g;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(i) * h;
    const auto V = [&](const Eigen::Vector3d& p) {
      return degree_one_potential(gauss_nT, centre_m, p);
    };
    g[i] = (-V(r_m + 2 * e) + 8 * V(r_m + e) - 8 * V(r_m - e) + V(r_m - 2 * e)) / (12 * h);
  }
  return -g;
}

const std::vector<geo::Geodetic> test_positions = {
    {65.47 * degree, -147.03 * degree, 169e3},  // Poker Flat, 1978 payload
    {0.0, 0.0, 0.0},
    {-33.9 * degree, 18.4 * degree, 400e3},
    {10.0 * degree, 100.0 * degree, 2000e3},
};

// The local north, east, down unit vectors in ECEF, written out from latitude and longitude
// (columns), independent of geo::ned_to_ecef.
Eigen::Matrix3d hand_ned_axes(const geo::Geodetic& p) {
  const double sl = std::sin(p.latitude), cl = std::cos(p.latitude);
  const double so = std::sin(p.longitude), co = std::cos(p.longitude);
  Eigen::Matrix3d axes;
  axes.col(0) = Eigen::Vector3d(-sl * co, -sl * so, cl);
  axes.col(1) = Eigen::Vector3d(-so, co, 0);
  axes.col(2) = Eigen::Vector3d(-cl * co, -cl * so, -sl);
  return axes;
}

// Numerical Jacobian of an ECEF vector field (column j = d/dx_j), central differences.
template <class F>
Eigen::Matrix3d jacobian(F field, const Eigen::Vector3d& r, double h) {
  Eigen::Matrix3d J;
  for (int j = 0; j < 3; ++j) {
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(j) * h;
    J.col(j) = (field(r + e) - field(r - e)) / (2 * h);
  }
  return J;
}

Eigen::Vector3d curl(const Eigen::Matrix3d& J) {
  return {J(2, 1) - J(1, 2), J(0, 2) - J(2, 0), J(1, 0) - J(0, 1)};
}

}  // namespace

// --- Dipole ------------------------------------------------------------------------------

TEST(Dipole, CentredMatchesTheGradientOfTheDegreeOnePotential) {
  const auto model = dipole();
  double worst = 0;
  for (const auto& p : test_positions) {
    const auto B = model->field(1978.2, p);
    const Eigen::Vector3d expected =
        minus_gradient(igrf1975_gauss_nT, Eigen::Vector3d::Zero(), geo::geodetic_to_ecef(p));
    worst = std::max(worst, (B.ecef_nT - expected).norm());
    EXPECT_LT((B.ecef_nT - expected).norm(), 1e-4) << "lat " << p.latitude / degree;
    EXPECT_LT((hand_ned_axes(p) * B.ned_nT - B.ecef_nT).norm(), 1e-9);
  }
  std::cout << "centred dipole vs -grad V: largest difference " << worst << " nT\n";
}

TEST(Dipole, AxialDipoleAtThePoleIsTwiceG10DownAndTheMomentIsTheTextbookOne) {
  // With only g10 the field at the north pole is -2 g10 (a/r)^3, down (g10 < 0).
  harness::RecordingContext context;
  auto out =
      harness::run_stage("fieldmodels.dipole", {{"g11_nT", "0"}, {"h11_nT", "0"}}, {}, context);
  const auto& model = harness::product<FieldModel>(out, "model");
  const geo::Geodetic pole{std::numbers::pi / 2, 0.0, 0.0};
  const double r = geo::wgs84_polar_radius();
  const auto B = model.field(1975.0, pole);
  EXPECT_NEAR(B.ned_nT.z(), 2 * 30186.0 * std::pow(a_m / r, 3), 1e-8);
  EXPECT_NEAR(std::hypot(B.ned_nT.x(), B.ned_nT.y()), 0.0, 1e-8);
  // m = 4 pi a^3 g / mu0: 7.8e22 A m^2 for |g10| = 30186 nT (Earth's dipole moment).
  const double moment = std::stod(model.metadata.at("moment_A_m2"));
  EXPECT_NEAR(moment, 4 * std::numbers::pi * std::pow(a_m, 3) * 30186e-9 / mu0, 1e16);
  EXPECT_NEAR(moment, 7.806e22, 0.001e22);
}

TEST(Dipole, EccentricMatchesTheShiftedPotentialAndIsDivergenceFree) {
  const Eigen::Vector3d centre_m(-400e3, 300e3, 200e3);
  const auto model =
      dipole({{"offset_x_km", "-400"}, {"offset_y_km", "300"}, {"offset_z_km", "200"}});
  EXPECT_NE(model->info().name.find("eccentric"), std::string::npos);
  double worst = 0, worst_divergence = 0;
  for (const auto& p : test_positions) {
    const Eigen::Vector3d r = geo::geodetic_to_ecef(p);
    const Eigen::Vector3d expected = minus_gradient(igrf1975_gauss_nT, centre_m, r);
    const Eigen::Vector3d B = model->field(1978.2, p).ecef_nT;
    worst = std::max(worst, (B - expected).norm());
    EXPECT_LT((B - expected).norm(), 1e-4);
    // And it differs from the centred dipole by far more than that.
    EXPECT_GT((B - dipole()->field(1978.2, p).ecef_nT).norm(), 100.0);
    const auto J = jacobian(
        [&](const Eigen::Vector3d& x) {
          return model->field(1978.2, geo::ecef_to_geodetic(x)).ecef_nT;
        },
        r, 10.0);
    const double scale = J.norm();  // nT/m, about 1e-2
    worst_divergence = std::max(worst_divergence, std::abs(J.trace()) / scale);
    EXPECT_LT(std::abs(J.trace()), 1e-7 * scale);
  }
  std::cout << "eccentric dipole vs -grad V: largest difference " << worst
            << " nT; |div B| / |grad B| at most " << worst_divergence << "\n";
}

TEST(Dipole, SecularVariationIsLinearInTheCoefficients) {
  const auto drifting = dipole({{"g10_dot_nT_per_yr", "25.6"},
                                {"g11_dot_nT_per_yr", "10"},
                                {"h11_dot_nT_per_yr", "-10.2"},
                                {"epoch_year", "1975"}});
  // The same dipole ten years on, from its own coefficients.
  const auto later = dipole({{"g10_nT", "-29930"}, {"g11_nT", "-1936"}, {"h11_nT", "5633"}});
  EXPECT_TRUE(drifting->info().has_secular_variation);
  for (const auto& p : test_positions) {
    EXPECT_LT((drifting->field(1985.0, p).ecef_nT - later->field(1985.0, p).ecef_nT).norm(), 1e-8);
    const auto with_rate = drifting->field_with_rate(1978.0, p);
    const Eigen::Vector3d difference =
        drifting->field(1979.0, p).ned_nT - drifting->field(1978.0, p).ned_nT;
    EXPECT_LT((with_rate.rate.ned_nT - difference).norm(), 1e-8);
    EXPECT_LT((with_rate.field.ned_nT - drifting->field(1978.0, p).ned_nT).norm(), 1e-12);
  }
  EXPECT_FALSE(dipole()->info().has_secular_variation);
  EXPECT_EQ(dipole()->field_with_rate(1978.0, test_positions[0]).rate.ecef_nT.norm(), 0.0);
}

TEST(Dipole, BadParametersAreDataErrorsNamingThem) {
  harness::RecordingContext context;
  const auto message = [&](const std::map<std::string, std::string>& params) {
    try {
      harness::run_stage("fieldmodels.dipole", params, {}, context);
    } catch (const DataError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({{"g10_nT", "0"}, {"g11_nT", "0"}, {"h11_nT", "0"}}).find("g10_nT"),
            std::string::npos);
  EXPECT_NE(message({{"first_year", "2000"}, {"last_year", "1990"}}).find("last_year"),
            std::string::npos);
  EXPECT_NE(message({{"offset_z_km", "5000"}}).find("offset_x_km"), std::string::npos);
  EXPECT_THROW(
      harness::run_stage("fieldmodels.dipole", {{"reference_radius_km", "0"}}, {}, context),
      std::invalid_argument);
}

TEST(Dipole, ValidityIsAWarningOrWithStrictAnError) {
  const auto model = dipole({{"first_year", "1980"}, {"last_year", "1990"}});
  harness::RecordingContext context;
  model->check_years(1978.2, 1978.2, context);
  ASSERT_EQ(context.messages.size(), 1u);
  EXPECT_EQ(context.messages[0].first, LogLevel::warning);
  const auto strict = dipole({{"first_year", "1980"}, {"strict", "true"}});
  EXPECT_THROW(strict->check_years(1978.2, 1978.2, context), DataError);
}

// --- Sheet current -----------------------------------------------------------------------

namespace {

Eigen::Vector3d ecef_at(const Trajectory& track, double t) {
  const auto p = track.at(t);
  return geo::geodetic_to_ecef({p.lat_deg * degree, p.lon_deg * degree, p.height_m});
}

struct Sheet {
  std::shared_ptr<const FieldModel> main;
  std::shared_ptr<Trajectory> track;
  std::shared_ptr<const FieldPerturbation> field;
  std::string log;
};

Sheet make_sheet(double t_enter, double t_exit, double J, double orientation_deg = 0) {
  Sheet sheet{dipole(), smooth_1978_trajectory(90, 230), nullptr, {}};
  harness::RecordingContext context;
  auto out = harness::run_stage(
      "fieldmodels.sheet_current",
      {{"t_enter_s", fmt::format("{}", t_enter)},
       {"t_exit_s", fmt::format("{}", t_exit)},
       {"J_A_per_m2", fmt::format("{}", J)},
       {"orientation_deg", fmt::format("{}", orientation_deg)}},
      {{"main", sheet.main}, {"trajectory", sheet.track}, {"flight", flight_1978()}}, context);
  sheet.field = std::dynamic_pointer_cast<const FieldPerturbation>(out.at("perturbation"));
  sheet.log = context.text();
  return sheet;
}

// Independent reconstruction of the sheet's frame from its definition: the field direction at
// the midpoint of the crossing, upward along the field, and the horizontal elongation at
// azimuth D + 90 deg + orientation (NED unit vectors written out from latitude and longitude).
struct SheetFrame {
  Eigen::Vector3d field_dir, upward, elongation, middle;
  double dip_rad = 0, declination_rad = 0;
};

SheetFrame frame_of(const Sheet& sheet, double t_enter, double t_exit, double orientation_deg) {
  SheetFrame f;
  f.middle = 0.5 * (ecef_at(*sheet.track, t_enter) + ecef_at(*sheet.track, t_exit));
  const auto g = geo::ecef_to_geodetic(f.middle);
  const double sl = std::sin(g.latitude), cl = std::cos(g.latitude);
  const double so = std::sin(g.longitude), co = std::cos(g.longitude);
  const Eigen::Vector3d north(-sl * co, -sl * so, cl), east(-so, co, 0),
      down(-cl * co, -cl * so, -sl);
  f.field_dir = sheet.main->field(1978.19, g).ecef_nT.normalized();
  f.upward = f.field_dir.dot(down) > 0 ? Eigen::Vector3d(-f.field_dir) : f.field_dir;
  const double X = f.field_dir.dot(north), Y = f.field_dir.dot(east), Z = f.field_dir.dot(down);
  f.declination_rad = std::atan2(Y, X);
  f.dip_rad = std::atan2(Z, std::hypot(X, Y));
  const double azimuth = f.declination_rad + std::numbers::pi / 2 + orientation_deg * degree;
  f.elongation = std::cos(azimuth) * north + std::sin(azimuth) * east;
  return f;
}

}  // namespace

TEST(SheetCurrent, CurlOverMu0IsTheCurrentAlongTheFieldInsideAndZeroOutside) {
  for (const double J : {-5e-6, 4e-6}) {
    const double t_enter = 95, t_exit = 170;
    const auto sheet = make_sheet(t_enter, t_exit, J);
    const auto frame = frame_of(sheet, t_enter, t_exit, 0);
    const Eigen::Vector3d entry = ecef_at(*sheet.track, t_enter);
    const Eigen::Vector3d exit = ecef_at(*sheet.track, t_exit);
    const auto dB_T = [&](const Eigen::Vector3d& r) {
      return Eigen::Vector3d(sheet.field->ecef_nT(r) * 1e-9);
    };

    const Eigen::Matrix3d inside = jacobian(dB_T, 0.5 * (entry + exit), 10.0);
    const Eigen::Vector3d current = curl(inside) / mu0;  // A/m^2
    const Eigen::Vector3d expected = J * frame.upward;
    const double residual = (current - expected).norm() / std::abs(J);
    std::cout << "J " << J << " A/m^2: curl(dB)/mu0 = " << current.transpose()
              << ", relative residual " << residual << ", div dB / (mu0 J) "
              << inside.trace() / (mu0 * std::abs(J)) << "\n";
    EXPECT_LT(residual, 1e-6);
    EXPECT_LT(std::abs(inside.trace()), 1e-6 * mu0 * std::abs(J));
    // Upward current for J > 0: the curl has a positive local-up component.
    const Eigen::Vector3d up =
        -geo::ned_to_ecef(geo::ecef_to_geodetic(0.5 * (entry + exit))).col(2);
    EXPECT_GT(current.dot(up) * J, 0.0);

    for (const double beyond : {-0.3, 1.3}) {
      const Eigen::Vector3d r = entry + beyond * (exit - entry);
      const Eigen::Matrix3d outside = jacobian(dB_T, r, 10.0);
      EXPECT_LT(curl(outside).norm() / mu0, 1e-9 * std::abs(J)) << beyond;
    }

    // The jump: the thickness between the face planes (normal to field and elongation)
    // times mu0 J, perpendicular to the field and to the normal.
    const Eigen::Vector3d normal = frame.field_dir.cross(frame.elongation).normalized();
    const double w = std::abs(normal.dot(exit - entry));
    const Eigen::Vector3d jump_T =
        dB_T(exit + 0.2 * (exit - entry)) - dB_T(entry - 0.2 * (exit - entry));
    std::cout << "  thickness " << w / 1e3 << " km, jump " << jump_T.norm() * 1e9
              << " nT (mu0 J w = " << mu0 * std::abs(J) * w * 1e9 << " nT)\n";
    EXPECT_NEAR(jump_T.norm(), mu0 * std::abs(J) * w, 1e-9 * mu0 * std::abs(J) * w);
    EXPECT_LT(std::abs(jump_T.normalized().dot(frame.field_dir)), 1e-12);
    EXPECT_LT(std::abs(jump_T.normalized().dot(normal)), 1e-12);
    // The crossing of the 1978 sheets: about 50 km thick, a few hundred nT.
    EXPECT_GT(w, 40e3);
    EXPECT_LT(w, 70e3);
  }
}

TEST(SheetCurrent, FacesPassThroughTheEntryAndExitPositionsAndContainFieldAndElongation) {
  const double t_enter = 95, t_exit = 170, J = -5e-6;
  const auto sheet = make_sheet(t_enter, t_exit, J);
  const auto frame = frame_of(sheet, t_enter, t_exit, 0);
  const Eigen::Vector3d entry = ecef_at(*sheet.track, t_enter);
  const Eigen::Vector3d exit = ecef_at(*sheet.track, t_exit);
  const Eigen::Vector3d full = sheet.field->ecef_nT(exit);
  EXPECT_GT(full.norm(), 100.0);
  for (const double along_field : {-30e3, 0.0, 50e3}) {
    for (const double along_sheet : {-1000e3, 0.0, 300e3}) {
      const Eigen::Vector3d shift = along_field * frame.field_dir + along_sheet * frame.elongation;
      EXPECT_LT(sheet.field->ecef_nT(entry + shift).norm(), 1e-6);
      EXPECT_LT((sheet.field->ecef_nT(exit + shift) - full).norm(), 1e-6);
      // Linear across: half way through, half the change.
      EXPECT_LT((sheet.field->ecef_nT(0.5 * (entry + exit) + shift) - 0.5 * full).norm(), 1e-6);
    }
  }
  // The side the payload comes from is zero; beyond the exit it stays at the full change.
  EXPECT_EQ(sheet.field->ecef_nT(ecef_at(*sheet.track, 90)).norm(), 0.0);
  EXPECT_LT((sheet.field->ecef_nT(ecef_at(*sheet.track, 230)) - full).norm(), 1e-9);
  // Just inside each face the field has started (or not yet finished) changing.
  EXPECT_GT(sheet.field->ecef_nT(ecef_at(*sheet.track, 96)).norm(), 1.0);
  EXPECT_GT((sheet.field->ecef_nT(ecef_at(*sheet.track, 169)) - full).norm(), 1.0);
}

TEST(SheetCurrent, OrientationRotatesPartOfTheChangeIntoTheDipAngle) {
  // A weak sheet keeps the change first order: the dip part over the declination part of the
  // change is sin(I) tan(orientation) (the elongation's component perpendicular to the field).
  const double t_enter = 95, t_exit = 170, J = -1e-8;
  for (const double orientation_deg : {0.0, 20.0, -35.0}) {
    const auto sheet = make_sheet(t_enter, t_exit, J, orientation_deg);
    const auto frame = frame_of(sheet, t_enter, t_exit, orientation_deg);
    const auto g = geo::ecef_to_geodetic(frame.middle);
    const Eigen::Vector3d main_ned = sheet.main->field(1978.19, g).ned_nT;
    const Eigen::Vector3d change_ned =
        geo::ned_to_ecef(g).transpose() * sheet.field->ecef_nT(ecef_at(*sheet.track, t_exit));
    const auto before = field_elements(main_ned);
    const auto after = field_elements(main_ned + change_ned);
    const double dip_part = before.F_nT * (after.I_rad - before.I_rad);
    const double declination_part = before.H_nT * (after.D_rad - before.D_rad);
    const double ratio = dip_part / declination_part;
    const double expected = std::sin(frame.dip_rad) * std::tan(orientation_deg * degree);
    std::cout << "orientation " << orientation_deg << " deg: (F dI)/(H dD) = " << ratio
              << ", sin(I) tan(orientation) = " << expected << "; dD "
              << (after.D_rad - before.D_rad) / degree << " deg, dI "
              << (after.I_rad - before.I_rad) / degree << " deg\n";
    EXPECT_NEAR(ratio, expected, 1e-4);
    // Both parts are perpendicular to the field, so together they make up the whole change.
    EXPECT_NEAR(std::hypot(dip_part, declination_part), change_ned.norm(),
                1e-4 * change_ned.norm());
  }
}

TEST(SheetCurrent, BadWindowsAreDataErrorsNamingTheParameter) {
  const auto message = [](const std::map<std::string, std::string>& params,
                          std::shared_ptr<const FieldModel> main,
                          std::shared_ptr<Trajectory> track) {
    harness::RecordingContext context;
    try {
      harness::run_stage("fieldmodels.sheet_current", params,
                         {{"main", main}, {"trajectory", track}, {"flight", flight_1978()}},
                         context);
    } catch (const DataError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const auto main = dipole();
  const auto track = smooth_1978_trajectory(90, 230);
  const auto window = [](std::string enter, std::string exit) {
    return std::map<std::string, std::string>{
        {"t_enter_s", enter}, {"t_exit_s", exit}, {"J_A_per_m2", "1e-6"}};
  };
  EXPECT_NE(message(window("170", "95"), main, track).find("t_exit_s (95 s) is not after"),
            std::string::npos);
  EXPECT_NE(message(window("120", "120"), main, track).find("t_exit_s"), std::string::npos);
  EXPECT_NE(message(window("80", "120"), main, track).find("t_enter_s (80 s) is outside"),
            std::string::npos);
  EXPECT_NE(message(window("100", "231"), main, track).find("t_exit_s (231 s) is outside"),
            std::string::npos);

  // A uniform field and a payload that moves along it: the faces coincide.
  struct Uniform final : FieldModel {
    Eigen::Vector3d ecef_nT;
    explicit Uniform(Eigen::Vector3d b) : FieldModel({"uniform", "test", 1900, 2100}), ecef_nT(b) {}
    FieldVector field(double, const geo::Geodetic& p) const override {
      return {geo::ned_to_ecef(p).transpose() * ecef_nT, ecef_nT};
    }
    FieldWithRate field_with_rate(double y, const geo::Geodetic& p) const override {
      return {field(y, p), {}};
    }
  };
  const geo::Geodetic start{65.5 * degree, -147.0 * degree, 170e3};
  const Eigen::Vector3d start_ecef = geo::geodetic_to_ecef(start);
  const Eigen::Vector3d b = -geo::ned_to_ecef(start) * Eigen::Vector3d(0.2, 0.05, 1.0);  // up
  const auto uniform = std::make_shared<Uniform>(b * 5e4);
  const auto end = geo::ecef_to_geodetic(start_ecef + 30e3 * b.normalized());
  auto along = std::make_shared<Trajectory>();
  along->add_column("t_s", "s", std::vector<double>{100, 160})
      .add_column("lat_deg", "deg",
                  std::vector<double>{start.latitude / degree, end.latitude / degree})
      .add_column("lon_deg", "deg",
                  std::vector<double>{start.longitude / degree, end.longitude / degree})
      .add_column("height_m", "m", std::vector<double>{start.height, end.height});
  const auto along_message = message(window("100", "160"), uniform, along);
  EXPECT_NE(along_message.find("moves along the sheet"), std::string::npos) << along_message;
  EXPECT_NE(along_message.find("t_enter_s"), std::string::npos);
}

// --- Uniform perturbation and composition -------------------------------------------------

TEST(UniformPerturbation, IsConstantInTheLocalNorthEastDownBasis) {
  harness::RecordingContext context;
  auto out =
      harness::run_stage("fieldmodels.uniform_perturbation",
                         {{"north_nT", "1"}, {"east_nT", "2"}, {"down_nT", "3"}}, {}, context);
  const auto& uniform = harness::product<FieldPerturbation>(out, "perturbation");
  // At latitude 0, longitude 0: north = +z, east = +y, down = -x.
  const double a = geo::wgs84_equatorial_radius();
  EXPECT_LT((uniform.ecef_nT({a, 0, 0}) - Eigen::Vector3d(-3, 2, 1)).norm(), 1e-12);
  // At latitude 0, longitude 90 deg: north = +z, east = -x, down = -y.
  EXPECT_LT((uniform.ecef_nT({0, a + 300e3, 0}) - Eigen::Vector3d(-2, -3, 1)).norm(), 1e-12);
}

TEST(Composite, AddsEveryPerturbationInBothBasesAndKeepsTheMainRateAndValidity) {
  const auto main = dipole({{"g10_dot_nT_per_yr", "25"},
                            {"first_year", "1965"},
                            {"last_year", "1985"},
                            {"strict", "true"}});
  const auto sheet = make_sheet(95, 170, -5e-6);
  harness::RecordingContext context;
  auto uniform_out =
      harness::run_stage("fieldmodels.uniform_perturbation",
                         {{"north_nT", "10"}, {"east_nT", "-20"}, {"down_nT", "30"}}, {}, context);
  auto out = harness::run_stage_with_lists(
      "fieldmodels.composite", {},
      {{"main", {main}}, {"perturbations", {sheet.field, uniform_out.at("perturbation")}}},
      context);
  const auto& composite = harness::product<FieldModel>(out, "model");
  EXPECT_EQ(composite.info().name, main->info().name + " + 2 perturbations");
  EXPECT_EQ(composite.info().first_year, 1965);
  EXPECT_EQ(composite.info().last_year, 1985);
  EXPECT_TRUE(composite.info().strict);
  EXPECT_TRUE(composite.info().has_secular_variation);
  for (const double t : {90.0, 130.0, 200.0}) {
    // Positions from the trajectory's own columns, so the composite's conversion of the
    // position (geodetic -> ECEF once, shared by its parts) is checked against another route.
    const auto fix = sheet.track->at(t);
    const geo::Geodetic p{fix.lat_deg * degree, fix.lon_deg * degree, fix.height_m};
    const Eigen::Vector3d r = ecef_at(*sheet.track, t);
    const Eigen::Matrix3d axes = hand_ned_axes(p);
    const Eigen::Vector3d expected_sheet_ned = axes.transpose() * sheet.field->ecef_nT(r);
    const auto total = composite.field_with_rate(1978.19, p);
    const auto base = main->field_with_rate(1978.19, p);
    EXPECT_LT(
        (total.field.ned_nT - base.field.ned_nT - expected_sheet_ned - Eigen::Vector3d(10, -20, 30))
            .norm(),
        1e-9);
    // In ECEF: the main field, the sheet, and the uniform offset turned by the hand axes.
    EXPECT_LT((total.field.ecef_nT - base.field.ecef_nT - sheet.field->ecef_nT(r) -
               axes * Eigen::Vector3d(10, -20, 30))
                  .norm(),
              1e-9);
    EXPECT_LT((axes * total.field.ned_nT - total.field.ecef_nT).norm(), 1e-9);
    EXPECT_EQ(total.rate.ned_nT, base.rate.ned_nT);
    EXPECT_LT((composite.field(1978.19, p).ecef_nT - total.field.ecef_nT).norm(), 1e-12);
  }
}
