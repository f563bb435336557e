// Spherical-harmonic field models: each reader stage against published test values (WMM2015,
// IGRF-14), against other tables of the same model (casacore IGRF-12, IGRF 1965 vs 1975),
// against an independent Schmidt-normalised evaluation written here, and against GeographicLib's
// own MagneticModel; rates, validity and the messages for malformed files.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include "harness.hpp"
#include "iaga_to_geographiclib.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/units.hpp"
#include "toy_format_reader.hpp"

using namespace larmor;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
const std::filesystem::path kData = std::filesystem::path(LARMOR_SHARED_DATA_DIR) / "fieldmodels";
const std::filesystem::path kBadTables =
    std::filesystem::path(LARMOR_SOURCE_TEST_DIR) / "bad_tables";
const std::string kIgrf14 = (kData / "igrf14coeffs.txt").string();
const std::string kIgrf1975 = (kData / "igrf1975_IGRF2_epoch1975_n8.txt").string();
const std::string kIgrf1965 = (kData / "igrf1965_IGRF1_epoch1965_n8.txt").string();
// |IGRF 1975 - IGRF-14| at Poker Flat on the ground in 1978 (measured 233 nT): see
// PokerFlat1978 below.
constexpr double kPokerFlatBound_nT = 250.0;

std::shared_ptr<const FieldModel> load(const std::string& type,
                                       const std::map<std::string, std::string>& params,
                                       harness::RecordingContext& context) {
  const auto out = harness::run_stage(type, params, {}, context);
  return std::dynamic_pointer_cast<const FieldModel>(out.at("model"));
}
std::shared_ptr<const FieldModel> load(const std::string& type,
                                       const std::map<std::string, std::string>& params) {
  harness::RecordingContext context;
  return load(type, params, context);
}

geo::Geodetic at(double lat_deg, double lon_deg, double height_km) {
  return {lat_deg * kDeg, lon_deg * kDeg, height_km * 1e3};
}

std::filesystem::path temp_folder(const std::string& name) {
  const auto folder = std::filesystem::temp_directory_path() /
                      ("larmor-test-models-" + std::to_string(::getpid())) / name;
  std::filesystem::create_directories(folder);
  return folder;
}

// --- An independent evaluation: Schmidt semi-normalised Legendre functions by the classical
// recursions in colatitude, the field in spherical components, rotated to ECEF and NED. ----

struct Coefficients {
  int degree = 0;
  std::vector<std::vector<double>> g, h;  // [n][m]
  explicit Coefficients(int n_max = 0)
      : degree(n_max), g(n_max + 1, std::vector<double>(n_max + 1)), h(g) {}
};

FieldVector independent_field(const Coefficients& c, double a_m, const geo::Geodetic& p) {
  const Eigen::Vector3d r_ecef = geo::geodetic_to_ecef(p);
  const double r = r_ecef.norm();
  const double theta = std::acos(r_ecef.z() / r);
  const double phi = std::atan2(r_ecef.y(), r_ecef.x());
  const double ct = std::cos(theta), st = std::sin(theta);
  const int N = c.degree;
  std::vector<std::vector<double>> P(N + 1, std::vector<double>(N + 1)), dP = P;
  P[0][0] = 1;
  dP[0][0] = 0;
  for (int n = 1; n <= N; ++n) {
    if (n == 1) {
      P[1][1] = st;
      dP[1][1] = ct;
    } else {
      const double k = std::sqrt((2.0 * n - 1) / (2.0 * n));
      P[n][n] = k * st * P[n - 1][n - 1];
      dP[n][n] = k * (ct * P[n - 1][n - 1] + st * dP[n - 1][n - 1]);
    }
    for (int m = 0; m < n; ++m) {
      const double k1 = std::sqrt(double(n * n - m * m));
      const double k2 = n >= 2 && m <= n - 2 ? std::sqrt(double((n - 1) * (n - 1) - m * m)) : 0;
      const double Pm2 = n >= 2 && m <= n - 2 ? P[n - 2][m] : 0;
      const double dPm2 = n >= 2 && m <= n - 2 ? dP[n - 2][m] : 0;
      P[n][m] = ((2.0 * n - 1) * ct * P[n - 1][m] - k2 * Pm2) / k1;
      dP[n][m] = ((2.0 * n - 1) * (ct * dP[n - 1][m] - st * P[n - 1][m]) - k2 * dPm2) / k1;
    }
  }
  double Br = 0, Bt = 0, Bp = 0;
  for (int n = 1; n <= N; ++n) {
    const double f = std::pow(a_m / r, n + 2);
    for (int m = 0; m <= n; ++m) {
      const double cm = std::cos(m * phi), sm = std::sin(m * phi);
      Br += (n + 1) * f * (c.g[n][m] * cm + c.h[n][m] * sm) * P[n][m];
      Bt -= f * (c.g[n][m] * cm + c.h[n][m] * sm) * dP[n][m];
      Bp += f * m * (c.g[n][m] * sm - c.h[n][m] * cm) * P[n][m] / st;
    }
  }
  const Eigen::Vector3d r_hat(st * std::cos(phi), st * std::sin(phi), ct);
  const Eigen::Vector3d t_hat(ct * std::cos(phi), ct * std::sin(phi), -st);
  const Eigen::Vector3d p_hat(-std::sin(phi), std::cos(phi), 0);
  FieldVector out;
  out.ecef_nT = Br * r_hat + Bt * t_hat + Bp * p_hat;
  out.ned_nT = geo::ned_to_ecef(p).transpose() * out.ecef_nT;
  return out;
}

// A single-epoch table as the format describes it: n m g h gdot hdot [gddot hddot].
struct SingleEpoch {
  double epoch = 0;
  std::array<Coefficients, 3> terms;  // value, first and second derivative
};

SingleEpoch read_single_epoch(const std::string& file) {
  SingleEpoch table;
  std::ifstream in(file);
  std::string line;
  std::vector<std::vector<double>> rows;
  int N = 0;
  while (std::getline(in, line)) {
    if (line.rfind("# epoch:", 0) == 0) table.epoch = std::stod(line.substr(8));
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::vector<double> row;
    double v = 0;
    while (words >> v) row.push_back(v);
    if (row.size() < 4) continue;
    N = std::max(N, int(row[0]));
    rows.push_back(row);
  }
  for (auto& term : table.terms) term = Coefficients(N);
  for (const auto& row : rows)
    for (std::size_t k = 0; 2 * k + 3 < row.size() && k < 3; ++k) {
      table.terms[k].g[int(row[0])][int(row[1])] = row[2 + 2 * k];
      table.terms[k].h[int(row[0])][int(row[1])] = row[3 + 2 * k];
    }
  return table;
}

Coefficients at_time(const SingleEpoch& table, double year) {
  const double dt = year - table.epoch;
  Coefficients c(table.terms[0].degree);
  for (int n = 1; n <= c.degree; ++n)
    for (int m = 0; m <= n; ++m) {
      c.g[n][m] = table.terms[0].g[n][m] + dt * table.terms[1].g[n][m] +
                  dt * dt / 2 * table.terms[2].g[n][m];
      c.h[n][m] = table.terms[0].h[n][m] + dt * table.terms[1].h[n][m] +
                  dt * dt / 2 * table.terms[2].h[n][m];
    }
  return c;
}

Coefficients rate_at_time(const SingleEpoch& table, double year) {
  const double dt = year - table.epoch;
  Coefficients c(table.terms[0].degree);
  for (int n = 1; n <= c.degree; ++n)
    for (int m = 0; m <= n; ++m) {
      c.g[n][m] = table.terms[1].g[n][m] + dt * table.terms[2].g[n][m];
      c.h[n][m] = table.terms[1].h[n][m] + dt * table.terms[2].h[n][m];
    }
  return c;
}

std::vector<geo::Geodetic> grid(const std::vector<double>& heights_km) {
  std::vector<geo::Geodetic> points;
  for (double lat = -85; lat <= 85; lat += 17)
    for (double lon = -180; lon < 180; lon += 30)
      for (double h : heights_km) points.push_back(at(lat, lon, h));
  points.push_back(at(90, 0, 0));  // the pole, where sin(colatitude) vanishes
  points.back().latitude -= 1e-9;  // (the independent evaluation divides by it)
  return points;
}

double max_abs_difference(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

}  // namespace

// --- Published test values ------------------------------------------------------------------

TEST(CofModel, ReproducesTheWmm2015OfficialTestValues) {
  const auto model = load("fieldmodels.cof", {{"path", "/usr/share/morse/data/WMM.COF"}});
  EXPECT_EQ(model->info().name, "WMM-2015");
  EXPECT_EQ(model->info().degree, 12);
  EXPECT_DOUBLE_EQ(model->info().first_year, 2015.0);
  EXPECT_DOUBLE_EQ(model->info().last_year, 2020.0);
  std::ifstream in(kData / "wmm2015-official-test-values.csv");
  std::string line;
  double max_nT = 0, max_deg = 0;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("year", 0) == 0) continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream words(line);
    double year, h_km, lat, lon, X, Y, Z, H, F, I, D;
    words >> year >> h_km >> lat >> lon >> X >> Y >> Z >> H >> F >> I >> D;
    const auto e = field_elements(model->field(year, at(lat, lon, h_km)).ned_nT);
    for (double d : {e.X_nT - X, e.Y_nT - Y, e.Z_nT - Z, e.H_nT - H, e.F_nT - F})
      max_nT = std::max(max_nT, std::abs(d));
    for (double d : {e.I_rad / kDeg - I, e.D_rad / kDeg - D})
      max_deg = std::max(max_deg, std::abs(d));
    ++rows;
  }
  std::cout << "WMM2015 official test values: " << rows << " rows, max error " << max_nT << " nT, "
            << max_deg << " deg\n";
  RecordProperty("max_error_nT", std::to_string(max_nT));
  RecordProperty("max_error_deg", std::to_string(max_deg));
  EXPECT_EQ(rows, 6);
  // The published values are rounded to 0.1 nT and 0.01 deg.
  EXPECT_LE(max_nT, 0.1);
  EXPECT_LE(max_deg, 0.01);
}

TEST(IagaTable, ReproducesTheIgrf14TestValues) {
  const auto model = load("fieldmodels.iaga_table", {{"path", kIgrf14}});
  EXPECT_EQ(model->info().name, "IGRF-14");
  EXPECT_EQ(model->info().degree, 13);
  EXPECT_DOUBLE_EQ(model->info().first_year, 1900.0);
  EXPECT_DOUBLE_EQ(model->info().last_year, 2030.0);
  std::ifstream in(kData / "igrf14-test-values-geodetic.txt");
  double year, h_km, colat, lon, X, Y, Z, F;
  double max_nT = 0, max_after_nT = 0;
  int rows = 0, after = 0;
  while (in >> year >> h_km >> colat >> lon >> X >> Y >> Z >> F) {
    const auto b = model->field(year, at(90 - colat, lon, h_km)).ned_nT;
    const double error = std::max(max_abs_difference(b, {X, Y, Z}), std::abs(b.norm() - F));
    if (year <= 2030) {
      max_nT = std::max(max_nT, error);
      ++rows;
    } else {
      max_after_nT = std::max(max_after_nT, error);
      ++after;
    }
  }
  std::cout << "IGRF-14 test values: " << rows << " rows up to 2030, max error " << max_nT
            << " nT; " << after << " rows after 2030 (extrapolated), max " << max_after_nT
            << " nT\n";
  RecordProperty("rows", rows);
  RecordProperty("max_error_nT", std::to_string(max_nT));
  EXPECT_GT(rows, 1500);
  // The values are printed to 1e-5 nT; what remains is the official program's arithmetic.
  EXPECT_LE(max_nT, 0.1);
}

// --- Debian's IGRF-12 against IGRF-14 --------------------------------------------------------

TEST(CasacoreIgrf, AgreesWithIgrf14WhereBothAreDefinitive) {
  harness::RecordingContext context;
  const auto igrf12 = load("fieldmodels.igrf", {}, context);
  EXPECT_EQ(igrf12->info().name, "IGRF-12 (casacore)");
  EXPECT_EQ(igrf12->info().degree, 13);
  EXPECT_DOUBLE_EQ(igrf12->info().first_year, 1900.0);
  EXPECT_DOUBLE_EQ(igrf12->info().last_year, 2020.0);
  ASSERT_EQ(context.files.size(), 1u);
  const auto igrf14 = load("fieldmodels.iaga_table", {{"path", kIgrf14}});
  double max_definitive = 0, max_2012 = 0;
  const auto points = grid({0, 300});
  // DGRF 1945-2010 are in both tables; 2010-2015 IGRF-12 interpolates towards its provisional
  // IGRF 2015, IGRF-14 towards DGRF 2015.
  for (double year = 1945; year <= 2010; year += 1.25)
    for (const auto& p : points)
      max_definitive = std::max(max_definitive, max_abs_difference(igrf12->field(year, p).ned_nT,
                                                                   igrf14->field(year, p).ned_nT));
  for (const auto& p : points)
    max_2012 = std::max(max_2012, max_abs_difference(igrf12->field(2012.0, p).ned_nT,
                                                     igrf14->field(2012.0, p).ned_nT));
  std::cout << "IGRF-12 (casacore) vs IGRF-14, 1945-2010: max difference " << max_definitive
            << " nT; at 2012.0: " << max_2012 << " nT\n";
  RecordProperty("max_difference_1945_2010_nT", std::to_string(max_definitive));
  RecordProperty("max_difference_2012_nT", std::to_string(max_2012));
  EXPECT_LE(max_definitive, 0.1);
  EXPECT_GT(max_2012, 1.0);
}

// --- Single-epoch tables ---------------------------------------------------------------------

TEST(SingleEpochTable, Igrf1975MatchesAnIndependentEvaluation) {
  const auto model = load("fieldmodels.single_epoch_table", {{"path", kIgrf1975}});
  EXPECT_EQ(model->info().name, "IGRF 1975 (IGRF-2)");
  EXPECT_EQ(model->info().degree, 8);
  EXPECT_DOUBLE_EQ(model->info().first_year, 1975.0);
  EXPECT_DOUBLE_EQ(model->info().last_year, 1980.0);
  const auto table = read_single_epoch(kIgrf1975);
  double max_nT = 0;
  for (double year : {1975.0, 1978.18, 1980.0, 1983.5})
    for (const auto& p : grid({0, 120, 300, 1000}))
      max_nT = std::max(
          max_nT, max_abs_difference(model->field(year, p).ned_nT,
                                     independent_field(at_time(table, year), 6371.2e3, p).ned_nT));
  std::cout << "IGRF 1975 vs independent evaluation: max difference " << max_nT << " nT\n";
  EXPECT_LE(max_nT, 1e-6);
}

TEST(SingleEpochTable, SecondDerivativesAndPerTermDegrees) {
  // An IGS/75-shaped table: the IGRF 1975 main field extended to degree 12 with made-up
  // small terms, its SV (degree 8) as the first derivative, and a made-up degree-6 second
  // derivative. Rows beyond a term's degree carry zeros.
  const auto igrf1975 = read_single_epoch(kIgrf1975);
  std::mt19937 random(1975);
  std::uniform_real_distribution<double> small(-4.0, 4.0), tiny(-0.8, 0.8);
  SingleEpoch table;
  table.epoch = 1975.0;
  for (auto& term : table.terms) term = Coefficients(12);
  const auto folder = temp_folder("igs75");
  const auto file = folder / "igs75_shaped.txt";
  {
    std::ofstream out(file);
    out << "# model: IGS/75-shaped test table\n# epoch: 1975.0\n# reference_radius_km: 6371.2\n"
        << "# columns: n m g h gdot hdot gddot hddot\n# units: nT, nT/yr, nT/yr^2\n"
        << "# made up in the test: main field to 12, first derivative to 8, second to 6\n";
    out.precision(17);
    for (int n = 1; n <= 12; ++n)
      for (int m = 0; m <= n; ++m) {
        auto& [value, first, second] = table.terms;
        value.g[n][m] = n <= 8 ? igrf1975.terms[0].g[n][m] : small(random);
        value.h[n][m] = m == 0 ? 0 : n <= 8 ? igrf1975.terms[0].h[n][m] : small(random);
        first.g[n][m] = n <= 8 ? igrf1975.terms[1].g[n][m] : 0;
        first.h[n][m] = n <= 8 ? igrf1975.terms[1].h[n][m] : 0;
        second.g[n][m] = n <= 6 ? tiny(random) : 0;
        second.h[n][m] = n <= 6 && m > 0 ? tiny(random) : 0;
        out << n << ' ' << m << ' ' << value.g[n][m] << ' ' << value.h[n][m] << ' ' << first.g[n][m]
            << ' ' << first.h[n][m] << ' ' << second.g[n][m] << ' ' << second.h[n][m] << '\n';
      }
  }
  const auto model =
      load("fieldmodels.single_epoch_table", {{"path", file.string()}, {"valid_to_year", "1985"}});
  EXPECT_EQ(model->info().degree, 12);
  EXPECT_DOUBLE_EQ(model->info().last_year, 1985.0);
  double max_nT = 0, max_rate = 0, max_second_order_nT = 0;
  for (double year : {1970.0, 1975.0, 1978.18, 1984.9})
    for (const auto& p : grid({0, 300})) {
      const auto got = model->field_with_rate(year, p);
      const auto want = independent_field(at_time(table, year), 6371.2e3, p);
      const auto want_rate = independent_field(rate_at_time(table, year), 6371.2e3, p);
      max_nT = std::max(max_nT, max_abs_difference(got.field.ned_nT, want.ned_nT));
      max_nT = std::max(max_nT, max_abs_difference(got.field.ecef_nT, want.ecef_nT));
      max_rate = std::max(max_rate, max_abs_difference(got.rate.ned_nT, want_rate.ned_nT));
      // The second derivative really is used: without it the field differs.
      SingleEpoch linear = table;
      linear.terms[2] = Coefficients(12);
      max_second_order_nT = std::max(
          max_second_order_nT,
          max_abs_difference(got.field.ned_nT,
                             independent_field(at_time(linear, year), 6371.2e3, p).ned_nT));
    }
  std::cout << "IGS/75-shaped table vs independent evaluation: max " << max_nT << " nT, rate "
            << max_rate << " nT/yr; second-derivative contribution up to " << max_second_order_nT
            << " nT\n";
  EXPECT_LE(max_nT, 1e-6);
  EXPECT_LE(max_rate, 1e-8);
  EXPECT_GT(max_second_order_nT, 1.0);
}

TEST(SingleEpochTable, Igrf1965ExtrapolatedTo1975IsIgrf1975) {
  // README: IGRF 1975's main field is IGRF 1965 + 10 years of its SV, the coefficients agree
  // to <= 0.5 nT (rounding). Check that, then bound the field difference by it: with
  // S_n = sum_m (dg^2 + dh^2), the Schmidt addition theorem sum_m P_nm^2 = 1 (and its gradient
  // form, sum over the 2n+1 harmonics of |grad_1 Y|^2 = n (n + 1)) and Cauchy-Schwarz give
  // |dB| <= sum_n (a/r)^(n+2) sqrt(S_n) sqrt((n+1)^2 + n (n+1)) at any point.
  const auto t1965 = read_single_epoch(kIgrf1965), t1975 = read_single_epoch(kIgrf1975);
  const auto extrapolated = at_time(t1965, 1975.0);
  std::vector<double> S(9, 0.0);
  double max_coefficient = 0;
  for (int n = 1; n <= 8; ++n)
    for (int m = 0; m <= n; ++m) {
      const double dg = extrapolated.g[n][m] - t1975.terms[0].g[n][m];
      const double dh = extrapolated.h[n][m] - t1975.terms[0].h[n][m];
      max_coefficient = std::max({max_coefficient, std::abs(dg), std::abs(dh)});
      S[n] += dg * dg + dh * dh;
    }
  EXPECT_LE(max_coefficient, 0.5 + 1e-9);
  const auto model1965 =
      load("fieldmodels.single_epoch_table", {{"path", kIgrf1965}, {"valid_from_year", "1955"}});
  EXPECT_DOUBLE_EQ(model1965->info().first_year, 1955.0);
  const auto model1975 = load("fieldmodels.single_epoch_table", {{"path", kIgrf1975}});
  double max_nT = 0, max_bound_nT = 0;
  for (const auto& p : grid({0, 300})) {
    const double r = geo::geodetic_to_ecef(p).norm();
    double bound = 0;
    for (int n = 1; n <= 8; ++n)
      bound += std::pow(6371.2e3 / r, n + 2) * std::sqrt(S[n]) *
               std::sqrt((n + 1.0) * (n + 1.0) + n * (n + 1.0));
    const double difference =
        (model1965->field(1975.0, p).ned_nT - model1975->field(1975.0, p).ned_nT).norm();
    max_nT = std::max(max_nT, difference);
    max_bound_nT = std::max(max_bound_nT, bound);
    EXPECT_LE(difference, bound * (1 + 1e-12));
  }
  // They are different tables: IGRF 1975 carries a new SV for 1975-80.
  double max_1978_nT = 0;
  for (const auto& p : grid({0}))
    max_1978_nT = std::max(max_1978_nT, max_abs_difference(model1965->field(1978.0, p).ned_nT,
                                                           model1975->field(1978.0, p).ned_nT));
  std::cout << "IGRF 1965 + 10 yr SV vs IGRF 1975: max coefficient difference " << max_coefficient
            << " nT, max field difference " << max_nT << " nT (bound " << max_bound_nT
            << " nT); at 1978.0 (different SV) " << max_1978_nT << " nT\n";
  EXPECT_GT(max_1978_nT, 10.0);
}

// --- GeographicLib's MagneticModel on the same coefficients ---------------------------------

TEST(GeographicLibModel, ConvertedIgrf14AgreesWithTheIagaReader) {
  const auto folder = temp_folder("magnetic");
  model_files::write_geographiclib_model(model_files::read_iaga_coefficients(kIgrf14), folder,
                                         "igrf14t", "IGRF14TS");
  harness::RecordingContext context;
  const auto converted = load("fieldmodels.geographiclib",
                              {{"name", "igrf14t"}, {"directory", folder.string()}}, context);
  EXPECT_EQ(converted->info().degree, 13);
  EXPECT_DOUBLE_EQ(converted->info().first_year, 1900.0);
  EXPECT_DOUBLE_EQ(converted->info().last_year, 2030.0);
  EXPECT_EQ(context.files.size(), 2u);
  const auto iaga = load("fieldmodels.iaga_table", {{"path", kIgrf14}});
  double max_nT = 0, max_rate = 0;
  for (double year : {1900.0, 1917.3, 1978.18, 1997.5, 2000.0, 2012.4, 2024.99, 2027.5})
    for (const auto& p : grid({0, 300, 2000})) {
      const auto a = converted->field_with_rate(year, p), b = iaga->field_with_rate(year, p);
      max_nT = std::max({max_nT, max_abs_difference(a.field.ned_nT, b.field.ned_nT),
                         max_abs_difference(a.field.ecef_nT, b.field.ecef_nT)});
      max_rate = std::max(max_rate, max_abs_difference(a.rate.ned_nT, b.rate.ned_nT));
    }
  std::cout << "GeographicLib MagneticModel (converted IGRF-14) vs iaga_table: max " << max_nT
            << " nT, rate " << max_rate << " nT/yr\n";
  // Same sums, same interpolation, different order of operations: rounding only.
  EXPECT_LE(max_nT, 1e-6);
  EXPECT_LE(max_rate, 1e-6);
}

// --- Rates --------------------------------------------------------------------------------

TEST(Rates, AreTheDerivativeOfTheField) {
  const auto folder = temp_folder("magnetic-rates");
  model_files::write_geographiclib_model(model_files::read_iaga_coefficients(kIgrf14), folder,
                                         "igrf14r", "IGRF14RT");
  struct Case {
    std::shared_ptr<const FieldModel> model;
    double year;
  };
  const std::vector<Case> cases = {
      {load("fieldmodels.iaga_table", {{"path", kIgrf14}}), 2012.3},
      {load("fieldmodels.iaga_table", {{"path", kIgrf14}}), 2027.0},
      {load("fieldmodels.igrf", {}), 1981.7},
      {load("fieldmodels.cof", {}), 2022.0},
      {load("fieldmodels.single_epoch_table", {{"path", kIgrf1975}}), 1978.18},
      {load("fieldmodels.geographiclib", {{"name", "igrf14r"}, {"directory", folder.string()}}),
       1992.1},
  };
  // Central differences are exact for the piecewise-linear and quadratic laws away from epochs;
  // h = 0.1 yr leaves only rounding (~1e-11 x 6e4 nT / 0.2 yr).
  const double h = 0.1;
  for (const auto& [model, year] : cases) {
    double max_error = 0, max_rate = 0;
    for (const auto& p : grid({0, 300})) {
      const auto rate = model->field_with_rate(year, p).rate;
      const Eigen::Vector3d ned =
          (model->field(year + h, p).ned_nT - model->field(year - h, p).ned_nT) / (2 * h);
      const Eigen::Vector3d ecef =
          (model->field(year + h, p).ecef_nT - model->field(year - h, p).ecef_nT) / (2 * h);
      max_error = std::max({max_error, max_abs_difference(rate.ned_nT, ned),
                            max_abs_difference(rate.ecef_nT, ecef)});
      max_rate = std::max(max_rate, rate.ned_nT.cwiseAbs().maxCoeff());
    }
    std::cout << model->info().name << " at " << year << ": max |rate| " << max_rate
              << " nT/yr, max rate - central difference " << max_error << " nT/yr\n";
    EXPECT_GT(max_rate, 10.0) << model->info().name;
    EXPECT_LE(max_error, 1e-5) << model->info().name;
  }
}

// --- Validity -------------------------------------------------------------------------------

TEST(Validity, WarnsOnceOrThrowsWhenStrict) {
  const auto lenient = load("fieldmodels.single_epoch_table", {{"path", kIgrf1975}});
  harness::RecordingContext context;
  lenient->check_years(1976, 1979, context);
  EXPECT_TRUE(context.messages.empty());
  lenient->check_years(1978.1, 1981.5, context);
  ASSERT_EQ(context.messages.size(), 1u);
  EXPECT_EQ(context.messages[0].first, LogLevel::warning);
  EXPECT_NE(context.messages[0].second.find("IGRF 1975 (IGRF-2)"), std::string::npos);
  EXPECT_NE(context.messages[0].second.find("1975.0000 to 1980.0000"), std::string::npos);

  for (const auto& [type, params] :
       std::vector<std::pair<std::string, std::map<std::string, std::string>>>{
           {"fieldmodels.single_epoch_table", {{"path", kIgrf1975}, {"strict", "true"}}},
           {"fieldmodels.iaga_table", {{"path", kIgrf14}, {"strict", "true"}}},
           {"fieldmodels.cof", {{"strict", "true"}}},
           {"fieldmodels.igrf", {{"strict", "true"}}}}) {
    const auto strict = load(type, params);
    EXPECT_TRUE(strict->info().strict) << type;
    harness::RecordingContext quiet;
    EXPECT_THROW(strict->check_years(1850, 1851, quiet), DataError) << type;
    EXPECT_NO_THROW(strict->check_years(strict->info().first_year, strict->info().last_year, quiet))
        << type;
    EXPECT_TRUE(quiet.messages.empty()) << type;
  }
}

// --- Malformed files ------------------------------------------------------------------------

TEST(BadTables, NameTheFileLineAndWhatWasExpected) {
  struct Case {
    std::string type, file, message;
  };
  const std::vector<Case> cases = {
      {"fieldmodels.iaga_table", "iaga_missing_column.txt",
       ":7: expected 6 columns (g/h, n, m, 2 epochs and the SV), found 5"},
      {"fieldmodels.iaga_table", "iaga_epochs_out_of_order.txt",
       ":3: expected epochs in increasing order, found 2000.0 after 2005.0"},
      {"fieldmodels.iaga_table", "iaga_non_numeric.txt",
       ":7: expected a number for g 2 0 secular variation, found 'O.5'"},
      {"fieldmodels.iaga_table", "iaga_duplicate_row.txt",
       ":7: expected each (n, m) once, found g n=1 m=1 again (first on line 5)"},
      {"fieldmodels.iaga_table", "iaga_missing_row.txt",
       ":10: expected a g row for every (n, m) with 1 <= n <= 2 and 0 <= m <= n; 1 missing: (2, "
       "2)"},
      {"fieldmodels.iaga_table", "iaga_degree_beyond_header.txt",
       ":7: expected degree n <= 2 (line 1 says n=1,2), found n=3"},
      {"fieldmodels.iaga_table", "iaga_no_header.txt",
       ":2: expected the header line 'g/h n m EPOCH... SV' before the first coefficient row"},
      {"fieldmodels.cof", "cof_missing_column.COF",
       ":4: expected 6 columns (n m g h gdot hdot), found 5"},
      {"fieldmodels.cof", "cof_non_numeric.COF",
       ":3: expected a number for h of n=1 m=1, found '5O.0'"},
      {"fieldmodels.cof", "cof_duplicate_row.COF",
       ":4: expected each (n, m) once, found n=1 m=0 again (first on line 2)"},
      {"fieldmodels.cof", "cof_missing_row.COF",
       ":6: expected a row for every (n, m) with 1 <= n <= 2 and 0 <= m <= n; 1 missing: (2, 1)"},
      {"fieldmodels.single_epoch_table", "single_missing_epoch.txt",
       ":5: expected a header line '# epoch: ...' before the first coefficient row"},
      {"fieldmodels.single_epoch_table", "single_missing_column.txt",
       ":8: expected 6 columns (n m g h gdot hdot), found 5"},
      {"fieldmodels.single_epoch_table", "single_non_numeric.txt",
       ":8: expected a number for hdot of n=1 m=1, found 'abc'"},
      {"fieldmodels.single_epoch_table", "single_missing_row.txt",
       ":10: expected a row for every (n, m) with 1 <= n <= 2 and 0 <= m <= n; 1 missing: (2, 2)"},
      {"fieldmodels.single_epoch_table", "single_bad_columns.txt",
       ":4: expected columns 'n m g h', 'n m g h gdot hdot' or 'n m g h gdot hdot gddot hddot', "
       "found 'n m g h gdot'"},
      {"fieldmodels.iaga_table", "no_such_table.txt",
       ":1: cannot read the file (No such file or directory)"},
      {"fieldmodels.igrf", "no_such_casacore_table",
       ":1: expected a casacore table with columns MJD, COEF, dCOEF"},
  };
  for (const auto& c : cases) {
    const auto path = (kBadTables / c.file).string();
    harness::RecordingContext context;
    try {
      (void)harness::run_stage(c.type, {{"path", path}}, {}, context);
      ADD_FAILURE() << c.file << ": no error";
    } catch (const DataError& error) {
      EXPECT_EQ(std::string(error.what()).rfind(path + c.message, 0), 0u)
          << c.file << "\n  got:      " << error.what() << "\n  expected: " << path << c.message;
    }
  }
  harness::RecordingContext context;
  EXPECT_THROW((void)harness::run_stage(
                   "fieldmodels.geographiclib",
                   {{"name", "no_such_model"}, {"directory", kBadTables.string()}}, {}, context),
               DataError);
}

// --- The 1978 flight: the thesis's model against the definitive one --------------------------

TEST(PokerFlat1978, Igrf1975AgainstTheDefinitiveModel) {
  // IGRF 1975 is degree 8 and, for 1978, a forecast (IGRF 1965's field carried forward with
  // predicted SV); DGRF 1975/1980 (in IGRF-14) are degree 10 and fitted to later data. Their
  // difference at the site is bounded exactly by the coefficient differences at that date
  // (Cauchy-Schwarz with the Schmidt addition theorem, as in Igrf1965ExtrapolatedTo1975), and
  // splits into the degree 9-10 terms IGRF 1975 lacks and the error of its degree <= 8 terms.
  const double year = geo::FlightClock("1978-03-09T08:13:10Z").decimal_year_utc(0);
  EXPECT_NEAR(year, 1978 + 67.34 / 365, 1e-3);
  const auto igrf1975 = load("fieldmodels.single_epoch_table", {{"path", kIgrf1975}});
  const auto igrf14 = load("fieldmodels.iaga_table", {{"path", kIgrf14}});
  const auto table1975 = read_single_epoch(kIgrf1975);
  const auto iaga = model_files::read_iaga_coefficients(kIgrf14);
  const auto i1975 = static_cast<std::size_t>(
      std::find(iaga.epochs.begin(), iaga.epochs.end(), 1975.0) - iaga.epochs.begin());
  ASSERT_LT(i1975 + 1, iaga.epochs.size());
  const double w = (year - 1975.0) / 5.0;
  Coefficients dgrf(13), dgrf_low(8), dgrf_high(13), difference_low(8);
  for (int n = 1; n <= 13; ++n)
    for (int m = 0; m <= n; ++m) {
      dgrf.g[n][m] = (1 - w) * iaga.g[i1975][n][m] + w * iaga.g[i1975 + 1][n][m];
      dgrf.h[n][m] = (1 - w) * iaga.h[i1975][n][m] + w * iaga.h[i1975 + 1][n][m];
      auto& part = n <= 8 ? dgrf_low : dgrf_high;
      part.g[n][m] = dgrf.g[n][m];
      part.h[n][m] = dgrf.h[n][m];
    }
  const auto at_flight = at_time(table1975, year);
  std::vector<double> S(14, 0.0);
  for (int n = 1; n <= 13; ++n)
    for (int m = 0; m <= n; ++m) {
      const double g1975 = n <= 8 ? at_flight.g[n][m] : 0, h1975 = n <= 8 ? at_flight.h[n][m] : 0;
      S[n] += std::pow(dgrf.g[n][m] - g1975, 2) + std::pow(dgrf.h[n][m] - h1975, 2);
    }
  for (double height_km : {0.0, 300.0}) {
    const auto p = at(65.12, -147.48, height_km);
    const auto b1975 = igrf1975->field(year, p).ned_nT, b14 = igrf14->field(year, p).ned_nT;
    const auto a = field_elements(b1975), b = field_elements(b14);
    for (const auto& [name, e] : {std::pair{"IGRF 1975", a}, std::pair{"IGRF-14 (DGRF)", b}})
      std::cout << "Poker Flat " << year << ", " << height_km << " km, " << name << ": X " << e.X_nT
                << " Y " << e.Y_nT << " Z " << e.Z_nT << " nT, D " << e.D_rad / kDeg << " I "
                << e.I_rad / kDeg << " deg, F " << e.F_nT << " nT\n";
    const double r = geo::geodetic_to_ecef(p).norm();
    double bound = 0;
    for (int n = 1; n <= 13; ++n)
      bound += std::pow(6371.2e3 / r, n + 2) * std::sqrt(S[n]) *
               std::sqrt((n + 1.0) * (n + 1.0) + n * (n + 1.0));
    const Eigen::Vector3d truncation = independent_field(dgrf_high, 6371.2e3, p).ned_nT;
    const Eigen::Vector3d low_degree = independent_field(dgrf_low, 6371.2e3, p).ned_nT - b1975;
    const double difference = (b1975 - b14).norm();
    std::cout << "  IGRF-14 - IGRF 1975: " << (b14 - b1975).transpose() << " nT (|dB| "
              << difference << " nT, bound " << bound << " nT): degree 9-10 terms "
              << truncation.transpose() << " nT, degree <= 8 terms " << low_degree.transpose()
              << " nT; dD " << (b.D_rad - a.D_rad) / kDeg << " deg, dI "
              << (b.I_rad - a.I_rad) / kDeg << " deg\n";
    RecordProperty("difference_nT_at_" + std::to_string(int(height_km)) + "_km",
                   std::to_string(difference));
    EXPECT_LE(difference, bound);
    EXPECT_LE((truncation + low_degree - (b14 - b1975)).norm(), 1e-6);
    // Not "a few tens of nT": in the auroral zone the degree 9-10 terms IGRF 1975 lacks are
    // 150 nT at the ground (90 nT at 300 km) by themselves, and its degree <= 8 forecast is off
    // by another 60-90 nT. These limits are the measured values with ~10% margin, kept as a
    // guard (the exact statement is the bound above).
    EXPECT_LE(difference, height_km == 0 ? kPokerFlatBound_nT : 160.0);
    EXPECT_LE(low_degree.norm(), 100.0);
  }
}

// --- The registry of readers behind fieldmodels.file ------------------------------------------

namespace {

std::filesystem::path write_toy_file(const std::string& name, const std::string& row) {
  const auto file = temp_folder("toy") / name;
  std::ofstream(file) << test_fixtures::toy_format_signature << "\n" << row << "\n";
  return file;
}

std::string model_file_error(const std::filesystem::path& file) {
  harness::RecordingContext context;
  try {
    load("fieldmodels.file", {{"path", file.string()}}, context);
  } catch (const DataError& error) {
    return error.what();
  }
  return "no error";
}

}  // namespace

TEST(ModelFile, PicksUpAReaderRegisteredInATestOnlyFileByItsSniff) {
  // toy_format_reader.cpp, compiled into this test alone, registered the "toy" format; the
  // plugin's fieldmodels.file has never heard of it.
  const auto file = write_toy_file("field.toy", "12000 -3000 51000");
  harness::RecordingContext context;
  const auto model = load("fieldmodels.file", {{"path", file.string()}}, context);
  EXPECT_EQ(model->info().name, "toy");
  const auto position = at(65.12, -147.48, 100);
  EXPECT_EQ(model->field(1978.2, position).ned_nT, Eigen::Vector3d(12000, -3000, 51000));
  ASSERT_EQ(context.files.size(), 1u);
  EXPECT_EQ(context.files[0], file);
  // A malformed toy file is the toy reader's DataError, with its line.
  EXPECT_NE(model_file_error(write_toy_file("bad.toy", "12000 x")).find("bad.toy:2: expected"),
            std::string::npos);
}

TEST(ModelFile, EachPluginFormatIsRecognisedByExactlyItsOwnReader) {
  (void)harness::build_registry();  // loads the plugin, which registers its readers
  const auto folder = temp_folder("magnetic-sniff");
  model_files::write_geographiclib_model(model_files::read_iaga_coefficients(kIgrf14), folder,
                                         "igrf14s", "IGRF14SN");
  const std::vector<std::pair<std::filesystem::path, std::string>> cases{
      {kIgrf14, "iaga_table"},
      {kIgrf1975, "single_epoch_table"},
      {kIgrf1965, "single_epoch_table"},
      {"/usr/share/morse/data/WMM.COF", "cof"},
      {"/usr/share/casacore/data/geodetic/IGRF", "igrf"},
      {folder / "igrf14s.wmm", "geographiclib"},
      {write_toy_file("again.toy", "1 2 3"), "toy"}};
  for (const auto& [file, format] : cases)
    EXPECT_EQ(field_model_reader_for(file).name, format) << file;
  std::vector<std::string> names;
  for (const auto& reader : field_model_readers()) names.push_back(reader.name);
  for (const char* name : {"igrf", "iaga_table", "single_epoch_table", "cof", "geographiclib"})
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
  // Files of no format: named, with what each reader expects, the toy one included.
  const auto unknown = model_file_error(kData / "igrf14-test-values-geodetic.txt");
  EXPECT_NE(unknown.find("igrf14-test-values-geodetic.txt: not a field-model file"),
            std::string::npos)
      << unknown;
  EXPECT_NE(unknown.find("a toy field model"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("a NOAA .COF file"), std::string::npos) << unknown;
  EXPECT_NE(model_file_error(folder).find("no registered reader recognises this folder"),
            std::string::npos);
}

TEST(ModelFile, TwoReadersClaimingOneFileIsAnErrorUntilOneIsUnregistered) {
  const auto file = write_toy_file("claimed.toy", "1 2 3");
  {
    const FieldModelReaderRegistration rival{
        {.name = "rival",
         .doc = "anything",
         .sniff = [](const FieldModelFileHead&) { return true; },
         .read = [](const std::filesystem::path&, const FieldModelReadOptions&)
             -> std::shared_ptr<FieldModel> { throw std::logic_error("never read"); },
         .input_files = {}}};
    const auto message = model_file_error(file);
    EXPECT_NE(message.find("more than one field-model reader (toy and rival)"), std::string::npos)
        << message;
    // A second reader of an existing name is refused, and so is a reader without a read.
    const auto complete = [](std::string name) {
      return FieldModelReader{.name = std::move(name),
                              .doc = "again",
                              .sniff = [](const FieldModelFileHead&) { return false; },
                              .read = [](const std::filesystem::path&, const FieldModelReadOptions&)
                                  -> std::shared_ptr<FieldModel> { return nullptr; },
                              .input_files = {}};
    };
    EXPECT_THROW(FieldModelReaderRegistration{complete("rival")}, std::logic_error);
    auto without_read = complete("incomplete");
    without_read.read = nullptr;
    EXPECT_THROW(FieldModelReaderRegistration{without_read}, std::logic_error);
    EXPECT_THROW(field_model_reader("incomplete"), std::out_of_range);
  }
  EXPECT_EQ(model_file_error(file), "no error");
  EXPECT_THROW(field_model_reader("rival"), std::out_of_range);
}
