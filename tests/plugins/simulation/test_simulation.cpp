// simulation.trajectory and simulation.flight: the simulated 1978 flight (Debian's IGRF-12
// plus the two sheets of pipelines/simulate-1978.yaml) is built once per test binary and
// checked against the telemetry reader, independent evaluations of attitude and field, the
// per-spin inversion, and hand-derived trajectory, light-time and dropout geometry; scenario
// errors are checked on small scenarios.

#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <GeographicLib/Geodesic.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <span>
#include <sstream>

#include "harness.hpp"
#include "larmor/flight/currents.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/truth.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/units.hpp"

using namespace larmor;
namespace fs = std::filesystem;

namespace {

using units::degree;

const fs::path kScenarios = fs::path(LARMOR_SOURCE_DIR) / "pipelines" / "scenarios";
const fs::path k1978 = kScenarios / "poker-flat-1978.yaml";

fs::path temporary_folder(const std::string& name) {
  const auto dir =
      fs::temp_directory_path() / ("larmor-test-simulation-" + std::to_string(::getpid())) / name;
  fs::create_directories(dir.parent_path());
  return dir;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The scenario text without its `star_sensor:` block (the block and its indented lines).
std::string without_star_sensor(const std::string& text) {
  std::istringstream lines(text);
  std::string out;
  bool inside = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("star_sensor:", 0) == 0)
      inside = true;
    else if (inside && !line.empty() && line[0] != ' ' && line[0] != '#')
      inside = false;
    if (!inside) out += line + "\n";
  }
  return out;
}

// A copy of a scenario with text substitutions, for the short and the broken scenarios. The
// magnetometer's tests leave the star sensor out (its tests are in test_star_simulation.cpp),
// so each test process simulates no transit.
fs::path edited_scenario(const fs::path& source,
                         const std::string& name,
                         const std::vector<std::pair<std::string, std::string>>& edits) {
  std::string text = without_star_sensor(read_text(source));
  for (const auto& [from, to] : edits) {
    const auto at = text.find(from);
    if (at == std::string::npos) throw std::logic_error("edit not found: " + from);
    text.replace(at, from.size(), to);
  }
  const auto file = temporary_folder(name + ".yaml");
  std::ofstream(file) << text;
  return file;
}

// The line (1-based) of the first occurrence of `needle` in a file.
int line_of(const fs::path& file, const std::string& needle) {
  std::istringstream lines(read_text(file));
  int n = 0;
  for (std::string line; std::getline(lines, line);) {
    ++n;
    if (line.find(needle) != std::string::npos) return n;
  }
  return -1;
}

struct Flight {
  harness::Products trajectory_stage, flight;
  std::shared_ptr<const Product> field;
  fs::path folder;
  std::string log;
};

// The pipeline of pipelines/simulate-1978.yaml, stage by stage, for a scenario.
Flight simulate(const fs::path& scenario,
                bool with_sheets,
                const std::string& folder_name = "",
                std::map<std::string, std::string> extra = {}) {
  harness::RecordingContext context;
  Flight f;
  const auto igrf = harness::run_stage("fieldmodels.igrf", {}, {}, context).at("model");
  f.trajectory_stage =
      harness::run_stage("simulation.trajectory", {{"scenario", scenario.string()}}, {}, context);
  const auto& track = f.trajectory_stage.at("trajectory");
  const auto& meta = f.trajectory_stage.at("meta");
  f.field = igrf;
  if (with_sheets) {
    std::vector<std::shared_ptr<const Product>> sheets;
    for (auto [enter, exit, J] : {std::tuple{"95", "170", "-5e-6"}, {"170", "220", "4e-6"}})
      sheets.push_back(
          harness::run_stage("fieldmodels.sheet_current",
                             {{"t_enter_s", enter}, {"t_exit_s", exit}, {"J_A_per_m2", J}},
                             {{"main", igrf}, {"trajectory", track}, {"flight", meta}}, context)
              .at("perturbation"));
    f.field = harness::run_stage_with_lists("fieldmodels.composite", {},
                                            {{"main", {igrf}}, {"perturbations", sheets}}, context)
                  .at("model");
  }
  extra["scenario"] = scenario.string();
  if (!folder_name.empty()) {
    f.folder = temporary_folder(folder_name);
    extra["output_folder"] = f.folder.string();
  }
  f.flight =
      harness::run_stage("simulation.flight", extra,
                         {{"field", f.field}, {"trajectory", track}, {"flight", meta}}, context);
  f.log = context.text();
  return f;
}

// The whole 1978 flight (its magnetometer: the scenario without the star sensor), once per
// test process.
const Flight& flight_1978() {
  static const Flight flight =
      simulate(edited_scenario(k1978, "poker-flat-1978-magnetometer", {}), true, "poker-flat-1978");
  return flight;
}

template <class T>
const T& get(const harness::Products& products, const std::string& name) {
  return harness::product<T>(products, name);
}

// Independent evaluation of the field at flight time t: the model through a FlightField of
// its own, at the trajectory product's (linearly interpolated, < 1 m) position.
struct IndependentField {
  const FieldModel& model;
  geo::FlightClock clock;
  harness::RecordingContext context;
  FlightField field;
  const Trajectory& track;
  IndependentField(const Flight& f)
      : model(dynamic_cast<const FieldModel&>(*f.field)),
        clock(get<FlightMeta>(f.flight, "meta").launch_utc),
        field(model,
              clock,
              get<Trajectory>(f.flight, "trajectory").first_time_s(),
              get<Trajectory>(f.flight, "trajectory").last_time_s(),
              context),
        track(get<Trajectory>(f.flight, "trajectory")) {}
  Eigen::Vector3d inertial_nT(double t) const {
    return field.at(t, track.geodetic_at(t)).inertial_nT;
  }
};

double wrap180(double deg) {
  return std::remainder(deg, 360.0);
}

// The 1978 scenario's attitude (pipelines/scenarios/poker-flat-1978.yaml, physics.md sec. 5)
// written out by hand from physics.md sec. 3, without the SDK's attitude code: the truth
// columns must agree with it.
struct HandAttitude1978 {
  static Eigen::Matrix3d Rz(double a) {
    Eigen::Matrix3d m;
    m << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
    return m;
  }
  static Eigen::Matrix3d Rx(double a) {
    Eigen::Matrix3d m;
    m << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
    return m;
  }
  double RA_deg(double t) const { return 243.75 - 1.72e-4 * t; }
  double DE_deg(double t) const { return 73.30 - 1.49e-4 * t; }
  double rho_deg(double t) const { return 0.22 + 0.000074 * t; }
  double CRA_deg(double t) const { return 348.29 + 44.32 * (t - 200); }
  double SRA_deg(double t) const {
    const double x = t - 200;
    return 135.72 + 847.97 * x - 4.6e-4 * x * x / 2;
  }
  // R_IK: z_K = C, y_K the celestial pole projected perpendicular to C, x_K = y_K x z_K.
  Eigen::Matrix3d coning_to_inertial(double t) const {
    const double ra = RA_deg(t) * degree, de = DE_deg(t) * degree;
    const Eigen::Vector3d z(std::cos(de) * std::cos(ra), std::cos(de) * std::sin(ra), std::sin(de));
    const Eigen::Vector3d y = (Eigen::Vector3d::UnitZ() - z.z() * z).normalized();
    Eigen::Matrix3d m;
    m.col(0) = y.cross(z);
    m.col(1) = y;
    m.col(2) = z;
    return m;
  }
  // R_KP = Rz(CRA - 180 deg) Rx(rho) (sec. 4.5); R_KB = R_KP Rz(SRA).
  Eigen::Matrix3d precessing_to_coning(double t) const {
    return Rz((CRA_deg(t) - 180) * degree) * Rx(rho_deg(t) * degree);
  }
};

}  // namespace

// --- The flight folder ------------------------------------------------------------------

TEST(SimulatedFlight, FolderReadsBackToExactlyTheProducts) {
  const auto& f = flight_1978();
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(f.folder))
    files.push_back(entry.path().filename().string());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files,
            (std::vector<std::string>{"flight.yaml", "magnetometer_spins.csv", "trajectory.csv",
                                      "truth_params.yaml", "truth_spins.csv"}));
  EXPECT_FALSE(fs::exists(f.folder.string() + ".partial-" + std::to_string(::getpid())));

  harness::RecordingContext context;
  const auto read =
      harness::run_stage("telemetry.flight_folder", {{"path", f.folder.string()}}, {}, context);
  const auto& a = get<SpinCounts>(read, "spins");
  const auto& b = get<SpinCounts>(f.flight, "spins");
  ASSERT_EQ(a.rows(), b.rows());
  ASSERT_EQ(a.columns().size(), b.columns().size());
  for (std::size_t c = 0; c < a.columns().size(); ++c) {
    EXPECT_EQ(a.columns()[c].name, b.columns()[c].name);
    EXPECT_EQ(a.columns()[c].unit, b.columns()[c].unit);
    EXPECT_TRUE(a.columns()[c].data == b.columns()[c].data) << a.columns()[c].name;
  }
  EXPECT_TRUE(std::equal(a.flags().begin(), a.flags().end(), b.flags().begin()));
  EXPECT_EQ(std::count(a.flags().begin(), a.flags().end(), 0u), std::ptrdiff_t(a.rows()))
      << "the reader flags none of the simulated spins";
  EXPECT_EQ(a.always_write_flags, b.always_write_flags);
  EXPECT_EQ(a.metadata.at("source"), b.metadata.at("source"));

  const auto& ta = get<Trajectory>(read, "trajectory");
  const auto& tb = get<Trajectory>(f.flight, "trajectory");
  for (const char* name : {"t_s", "lat_deg", "lon_deg", "height_m"}) {
    const auto x = ta.doubles(name), y = tb.doubles(name);
    EXPECT_TRUE(std::equal(x.begin(), x.end(), y.begin(), y.end())) << name;
  }
  std::ostringstream ma, mb;
  get<FlightMeta>(read, "meta").write(ma);
  get<FlightMeta>(f.flight, "meta").write(mb);
  EXPECT_EQ(ma.str(), mb.str());
  EXPECT_TRUE(get<FlightMeta>(read, "meta").magnetometer->f_ref_Hz.has_value());

  // truth_spins.csv reads back to exactly the truth product, every column; truth_params.yaml
  // is YAML with the scenario.
  const auto& truth = get<TruthSpins>(f.flight, "truth_spins");
  const auto& truth_read = get<TruthSpins>(read, "truth_spins");
  ASSERT_EQ(truth_read.rows(), truth.rows());
  ASSERT_EQ(truth_read.columns().size(), truth.columns().size());
  for (std::size_t c = 0; c < truth.columns().size(); ++c) {
    EXPECT_EQ(truth_read.columns()[c].name, truth.columns()[c].name);
    EXPECT_EQ(truth_read.columns()[c].unit, truth.columns()[c].unit);
    EXPECT_TRUE(truth_read.columns()[c].data == truth.columns()[c].data) << truth.columns()[c].name;
  }
  EXPECT_EQ(TruthSpins::kind_schema().problems_of(truth), std::vector<std::string>{});
  EXPECT_EQ(SpinCounts::kind_schema().problems_of(b), std::vector<std::string>{});
  const auto params = YAML::LoadFile((f.folder / "truth_params.yaml").string());
  EXPECT_EQ(params["seed"].as<int>(), 1978);
  EXPECT_EQ(params["f_ref_Hz"].as<double>(),
            *get<FlightMeta>(f.flight, "meta").magnetometer->f_ref_Hz);
  EXPECT_EQ(YAML::Load(params["scenario"].as<std::string>())["attitude"]["omega_c_deg_per_s"]
                .as<double>(),
            44.32);
  EXPECT_NE(params["field_model"]["source"].as<std::string>().find("sheet current"),
            std::string::npos);

  // The sheets are truth: the pipeline's two sheet stages, as rows of truth_sheets and as
  // truth_params.yaml's perturbations, read back to exactly the same numbers.
  const auto& sheets = get<TruthSheets>(f.flight, "truth_sheets");
  const auto& sheets_read = get<TruthSheets>(read, "truth_sheets");
  ASSERT_EQ(sheets.rows(), 2u);
  EXPECT_EQ(TruthSheets::kind_schema().problems_of(sheets), std::vector<std::string>{});
  const std::vector<double> enter{95, 170}, exit{170, 220}, J{-5e-6, 4e-6};
  EXPECT_EQ(std::vector<double>(sheets[TruthSheets::t_enter_s].begin(),
                                sheets[TruthSheets::t_enter_s].end()),
            enter);
  EXPECT_EQ(std::vector<double>(sheets[TruthSheets::t_exit_s].begin(),
                                sheets[TruthSheets::t_exit_s].end()),
            exit);
  EXPECT_EQ(std::vector<double>(sheets[TruthSheets::J_A_per_m2].begin(),
                                sheets[TruthSheets::J_A_per_m2].end()),
            J);
  for (std::size_t row = 0; row < 2; ++row) {
    // mu0 J w: the jump follows from the current and the thickness.
    const double mu0 = 4e-7 * std::numbers::pi;
    EXPECT_NEAR(sheets.value(TruthSheets::jump_nT, row),
                mu0 * J[row] * sheets.value(TruthSheets::thickness_m, row) * 1e9, 1e-6);
    EXPECT_GT(sheets.value(TruthSheets::thickness_m, row), 1e4);
  }
  ASSERT_EQ(sheets_read.rows(), sheets.rows());
  for (std::size_t c = 0; c < sheets.columns().size(); ++c)
    EXPECT_TRUE(sheets_read.columns()[c].data == sheets.columns()[c].data)
        << sheets.columns()[c].name;
  EXPECT_EQ(params["perturbations"].size(), 2u);
  EXPECT_EQ(params["perturbations"][1]["kind"].as<std::string>(), "sheet_current");
}

TEST(SimulatedFlight, HasThe1978SpinCountAndTruthColumns) {
  const auto& f = flight_1978();
  const auto& spins = get<SpinCounts>(f.flight, "spins");
  const auto numbers = spins.integers("spin");
  // About 1115 spins in 70-520 s (physics.md sec. 4.1).
  EXPECT_NEAR(double(numbers.back() + 1), 1115, 10);
  const auto& truth = get<TruthSpins>(f.flight, "truth_spins");
  std::vector<std::string> names;
  for (const auto& c : truth.columns()) names.push_back(c.name);
  EXPECT_EQ(names,
            (std::vector<std::string>{"spin", "t_max_s", "t_mid_s", "Bg_nT", "theta_deg",
                                      "theta_c_deg", "phi_c_deg", "SRA_deg", "CRA_deg", "rho_deg",
                                      "RA_C_deg", "DE_C_deg", "Bg_mid_nT", "theta_mid_deg"}));
  // The truth's spin counter against the times, not against the counts' column it was made
  // with: 0 for the first spin (formats.md), and each step the number of apparent spin
  // periods (R1+R2)/f_R between the peaks; each peak inside its spin's high half, about its
  // middle t1 + R1/(2 f_R) (physics.md sec. 4.2; t1 is the receiver time minus <= 2 ms).
  const auto truth_spin = truth[TruthSpins::spin];
  const auto t_max = truth[TruthSpins::t_max_s];
  const auto t1_rx = spins[SpinCounts::t1_rx_s];
  const auto R1 = spins[SpinCounts::R1], R2 = spins[SpinCounts::R2];
  ASSERT_EQ(truth_spin.size(), spins.rows());
  EXPECT_EQ(truth_spin[0], 0);
  double worst_peak = 0;
  for (std::size_t i = 0; i < truth_spin.size(); ++i) {
    const double half_s = double(R1[i]) / 1e6;
    worst_peak = std::max(worst_peak, std::abs(t_max[i] - (t1_rx[i] + half_s / 2)));
    if (i == 0) continue;
    const double period = double(R1[i - 1] + R2[i - 1]) / 1e6;
    EXPECT_EQ(truth_spin[i] - truth_spin[i - 1], std::lround((t_max[i] - t_max[i - 1]) / period))
        << i;
  }
  std::cout << "[ peaks ] worst |t_max - (t1_rx + R1/(2 f_R))| " << worst_peak << " s\n";
  EXPECT_LT(worst_peak, 3e-3);
  // theta about 45 deg, theta_c 45.2 deg in 1978 (physics.md sec. 3).
  EXPECT_NEAR(truth.doubles("theta_c_deg")[0], 45.2, 1.0);
  EXPECT_NE(f.log.find("simulated"), std::string::npos);
  std::cout << "[ log ] " << f.log << "\n";
}

// --- Truth against independent evaluations ------------------------------------------------

TEST(SimulatedFlight, TruthMatchesIndependentAttitudeAndField) {
  const auto& f = flight_1978();
  const auto& truth = get<TruthSpins>(f.flight, "truth_spins");
  const IndependentField field(f);
  const HandAttitude1978 attitude;
  const double alpha_bias = (90 + 22.6) * degree;  // body azimuth of the bias (sec. 4)
  double worst_theta = 0, worst_Bg = 0, worst_identity = 0, worst_spin_phase = 0;
  for (std::size_t i = 0; i < truth.rows(); i += 37) {
    const double t = truth.doubles("t_max_s")[i];
    // Attitude angles: the scenario's polynomials (physics.md sec. 5), by hand.
    EXPECT_NEAR(wrap180(truth.doubles("SRA_deg")[i] - attitude.SRA_deg(t)), 0, 1e-7);
    EXPECT_NEAR(wrap180(truth.doubles("CRA_deg")[i] - attitude.CRA_deg(t)), 0, 1e-9);
    EXPECT_NEAR(truth.doubles("rho_deg")[i], attitude.rho_deg(t), 1e-12);
    EXPECT_NEAR(truth.doubles("RA_C_deg")[i], attitude.RA_deg(t), 1e-9);
    EXPECT_NEAR(truth.doubles("DE_C_deg")[i], attitude.DE_deg(t), 1e-9);

    // theta, theta_c, phi_c from the definitions (sec. 3): angles of the tail u = -B.
    const Eigen::Vector3d B = field.inertial_nT(t);
    const Eigen::Vector3d u = -B.normalized();
    const Eigen::Matrix3d R_IK = attitude.coning_to_inertial(t);
    const Eigen::Matrix3d R_IP = R_IK * attitude.precessing_to_coning(t);
    const Eigen::Matrix3d R_IB = R_IP * HandAttitude1978::Rz(attitude.SRA_deg(t) * degree);
    const double theta = std::acos(u.dot(R_IB.col(2))) / degree;
    const double theta_c = std::acos(u.dot(R_IK.col(2))) / degree;
    const Eigen::Vector3d uK = R_IK.transpose() * u;
    const double phi_c = std::atan2(uK.y(), uK.x()) / degree;
    worst_theta = std::max(worst_theta, std::abs(truth.doubles("theta_deg")[i] - theta));
    EXPECT_NEAR(truth.doubles("theta_c_deg")[i], theta_c, 1e-5);
    EXPECT_NEAR(wrap180(truth.doubles("phi_c_deg")[i] - phi_c), 0, 1e-4);
    worst_Bg = std::max(worst_Bg, std::abs(truth.doubles("Bg_nT")[i] - B.norm()));

    // Hand-derived: with z_B^K = (-sin rho sin CRA, sin rho cos CRA, cos rho) and
    // u^K = (sin theta_c cos phi_c, sin theta_c sin phi_c, cos theta_c),
    // cos theta = cos theta_c cos rho + sin theta_c sin rho sin(phi_c - CRA).
    const double tc = truth.doubles("theta_c_deg")[i] * degree,
                 pc = truth.doubles("phi_c_deg")[i] * degree,
                 rho = truth.doubles("rho_deg")[i] * degree,
                 cra = truth.doubles("CRA_deg")[i] * degree;
    const double identity =
        std::acos(std::cos(tc) * std::cos(rho) + std::sin(tc) * std::sin(rho) * std::sin(pc - cra));
    worst_identity =
        std::max(worst_identity, std::abs(identity / degree - truth.doubles("theta_deg")[i]));

    // Spin phase at the peak of f (sec. 4.5): SRA(T_n) = lambda(T_n) - (90 deg + psi0), with
    // lambda the azimuth of the field's head about z_B in the precessing frame P.
    const Eigen::Vector3d BP = R_IP.transpose() * B;
    const double lambda = std::atan2(BP.y(), BP.x());
    worst_spin_phase = std::max(
        worst_spin_phase, std::abs(wrap180(attitude.SRA_deg(t) - (lambda - alpha_bias) / degree)));
  }
  std::cout << "[ truth ] worst theta " << worst_theta << " deg, Bg " << worst_Bg
            << " nT, identity " << worst_identity << " deg, spin phase at peak " << worst_spin_phase
            << " deg\n";
  EXPECT_LT(worst_theta, 1e-5);      // position interpolation of the product: < 1 m
  EXPECT_LT(worst_Bg, 0.1);          // ~40 nT/km gradient x < 1 m
  EXPECT_LT(worst_identity, 1e-9);   // exact identity
  EXPECT_LT(worst_spin_phase, 0.1);  // 0.04 deg in 1978 (field change within a spin)
}

TEST(SimulatedFlight, MidpointTruthIsAtTheSpinMidpoint) {
  const auto& f = flight_1978();
  const auto& truth = get<TruthSpins>(f.flight, "truth_spins");
  const auto& spins = get<SpinCounts>(f.flight, "spins");
  const IndependentField field(f);
  for (std::size_t i = 0; i < truth.rows(); i += 101) {
    const double t_mid = truth.doubles("t_mid_s")[i];
    EXPECT_NEAR(truth.doubles("Bg_mid_nT")[i], field.inertial_nT(t_mid).norm(), 0.1);
    // t_mid = (t1 + t3)/2 = t1 + (R1 + R2) / (2 f_R) up to the counts' +-1 us.
    const double period = double(spins.integers("R1")[i] + spins.integers("R2")[i]) / 1e6;
    const double t_max = truth.doubles("t_max_s")[i];
    EXPECT_GT(t_mid, t_max - period / 2);
    EXPECT_LT(t_mid, t_max + period / 2);
  }
}

// --- Reduction of the simulated counts ----------------------------------------------------

TEST(SimulatedFlight, PerSpinInversionReproducesTruth) {
  const auto& f = flight_1978();
  harness::RecordingContext context;
  const auto timed = harness::run_stage("magnetometer.light_time", {},
                                        {{"spins", f.flight.at("spins")},
                                         {"flight", f.flight.at("meta")},
                                         {"trajectory", f.flight.at("trajectory")}},
                                        context);
  const auto field =
      harness::run_stage("magnetometer.per_spin_elliptic", {},
                         {{"spins", timed.at("spins")}, {"flight", f.flight.at("meta")}}, context);
  const auto& per_spin = get<PerSpinField>(field, "per_spin");
  const auto& truth = get<TruthSpins>(f.flight, "truth_spins");
  std::map<std::int64_t, std::size_t> row_of;
  for (std::size_t i = 0; i < truth.rows(); ++i) row_of[truth.integers("spin")[i]] = i;
  double sum_Bg = 0, sum_theta = 0, max_Bg = 0, max_theta = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < per_spin.rows(); ++i) {
    if (per_spin.flags()[i] & per_spin_flag::no_solution) continue;
    const auto j = row_of.at(per_spin.integers("spin")[i]);
    EXPECT_NEAR(per_spin.doubles("t_mid_s")[i], truth.doubles("t_mid_s")[j], 2e-6);
    const double dBg = per_spin.doubles("Bg_nT")[i] - truth.doubles("Bg_mid_nT")[j];
    const double dtheta = per_spin.doubles("theta_deg")[i] - truth.doubles("theta_mid_deg")[j];
    sum_Bg += dBg * dBg;
    sum_theta += dtheta * dtheta;
    max_Bg = std::max(max_Bg, std::abs(dBg));
    max_theta = std::max(max_theta, std::abs(dtheta));
    ++n;
  }
  ASSERT_GT(n, truth.rows() * 99 / 100);
  const double rms_Bg = std::sqrt(sum_Bg / n), rms_theta = std::sqrt(sum_theta / n);
  std::cout << "[ inversion ] " << n << " spins: Bg RMS " << rms_Bg << " nT (max " << max_Bg
            << "), theta RMS " << rms_theta << " deg (max " << max_theta << ")\n";
  EXPECT_LE(rms_Bg, 2.0);
  EXPECT_LE(rms_theta, 0.03);
}

// --- Trajectory ------------------------------------------------------------------------

TEST(SimulatedTrajectory, ApogeeSpeedAndAzimuthOfPhysicsSection7) {
  const auto& f = flight_1978();
  const auto& track = get<Trajectory>(f.trajectory_stage, "trajectory");
  const auto t = track.doubles("t_s"), lat = track.doubles("lat_deg"),
             lon = track.doubles("lon_deg"), h = track.doubles("height_m");
  EXPECT_EQ(t.front(), 60.0);  // data window 70-520 s plus the 10 s margin
  EXPECT_EQ(t.back(), 530.0);
  const auto top = std::max_element(h.begin(), h.end()) - h.begin();
  EXPECT_EQ(t[top], 292.0);
  EXPECT_NEAR(h[top], 310e3, 1e-6);
  const auto& geodesic = GeographicLib::Geodesic::WGS84();
  double worst_speed = 0, worst_azimuth = 0, worst_height = 0;
  for (std::size_t i = 1; i + 1 < t.size(); ++i) {
    // Parabola through (0, 200 m) and the apogee (292 s, 310 km).
    const double x = 1 - t[i] / 292;
    worst_height = std::max(worst_height, std::abs(h[i] - (200 + (310e3 - 200) * (1 - x * x))));
    // Horizontal speed at the payload: central difference of ECEF positions, projected on
    // the local horizontal plane.
    auto ecef = [&](std::size_t k) {
      return geo::geodetic_to_ecef({lat[k] * degree, lon[k] * degree, h[k]});
    };
    const Eigen::Vector3d v = (ecef(i + 1) - ecef(i - 1)) / (t[i + 1] - t[i - 1]);
    const Eigen::Vector3d up = -geo::ned_to_ecef({lat[i] * degree, lon[i] * degree, h[i]}).col(2);
    worst_speed = std::max(worst_speed, std::abs((v - v.dot(up) * up).norm() - 469.0));
    // The ground point lies on the geodesic leaving the site at azimuth 28 deg.
    double s12 = 0, azi1 = 0, azi2 = 0;
    geodesic.Inverse(65.12, -147.48, lat[i], lon[i], s12, azi1, azi2);
    worst_azimuth = std::max(worst_azimuth, std::abs(azi1 - 28.0));
  }
  std::cout << "[ trajectory ] worst |V_H - 469| " << worst_speed << " m/s, azimuth "
            << worst_azimuth << " deg, height " << worst_height << " m\n";
  EXPECT_LT(worst_speed, 0.01);
  EXPECT_LT(worst_azimuth, 1e-7);
  EXPECT_LT(worst_height, 1e-6);
  // The flight stage passes the same trajectory on.
  const auto a = get<Trajectory>(f.flight, "trajectory").doubles("lat_deg");
  EXPECT_TRUE(std::equal(a.begin(), a.end(), lat.begin(), lat.end()));
}

// --- Light time and dropout ----------------------------------------------------------------

TEST(SimulatedFlight, TimeCodesAreCrossingsDelayedByTheLightTime) {
  // At the payload time t1 = t1_rx - R(t1)/c, f crosses f_ref upwards. f near the crossing
  // changes by ~3e5 Hz/s, so the ~1 ms light time is worth ~300 Hz: a few Hz checks it.
  const auto& f = flight_1978();
  const auto& spins = get<SpinCounts>(f.flight, "spins");
  const auto& meta = get<FlightMeta>(f.flight, "meta");
  const IndependentField field(f);
  const auto attitude = physics::star_sensor_attitude_1978();
  const physics::ScalarMagnetometer magnetometer{3.49854, physics::bias_1978_preflight()};
  const auto& s = meta.station;
  const Eigen::Vector3d station =
      geo::geodetic_to_ecef({s.lat_deg * degree, s.lon_deg * degree, s.height_m});
  auto frequency = [&](double t) {
    return magnetometer.frequency_Hz(attitude.body_to_inertial(t).transpose() *
                                     field.inertial_nT(t));
  };
  double worst = 0, without = INFINITY;
  for (std::size_t i = 0; i < spins.rows(); i += 53) {
    const double rx = spins.doubles("t1_rx_s")[i];
    double t = rx;
    for (int k = 0; k < 3; ++k)
      t = rx - (geo::geodetic_to_ecef(field.track.geodetic_at(t)) - station).norm() /
                   units::speed_of_light_m_per_s;
    EXPECT_GT(rx - t, 3e-4);  // the payload is 100-500 km away
    worst = std::max(worst, std::abs(frequency(t) - *meta.magnetometer->f_ref_Hz));
    without = std::min(without, std::abs(frequency(rx) - *meta.magnetometer->f_ref_Hz));
    EXPECT_GT(frequency(t + 1e-4), frequency(t - 1e-4));  // upward crossing
  }
  std::cout << "[ light time ] worst |f(t1) - f_ref| " << worst << " Hz; without the light "
            << "time at least " << without << " Hz\n";
  EXPECT_LT(worst, 5.0);
  EXPECT_GT(without, 20.0);
}

TEST(SimulatedFlight, DropoutRemovesTheSpinsOverlapping419s) {
  const auto& spins = get<SpinCounts>(flight_1978().flight, "spins");
  const auto n = spins.integers("spin");
  const auto t = spins.doubles("t1_rx_s");
  std::vector<std::size_t> jumps;
  for (std::size_t i = 1; i < n.size(); ++i) {
    if (n[i] != n[i - 1] + 1) jumps.push_back(i);
    EXPECT_GT(n[i], n[i - 1]);
  }
  ASSERT_EQ(jumps.size(), 1u);
  const std::size_t after = jumps[0], before = after - 1;
  const double period = t[before] - t[before - 1];
  const auto missing = n[after] - n[before] - 1;
  // The kept spin before ends by 419 s; the one after starts after 419 s + 1.5 periods; the
  // spins between (2 or 3 for a 1.5-spin outage) are gone.
  EXPECT_LE(t[before] + period, 419.0 + 1e-3);
  EXPECT_GE(t[after], 419.0 + 1.5 * period - 1e-3);
  EXPECT_GE(missing, 2);
  EXPECT_LE(missing, 3);
  EXPECT_NEAR(t[after] - t[before], double(missing + 1) * period, 1e-3);
  const auto params = YAML::LoadFile((flight_1978().folder / "truth_params.yaml").string());
  EXPECT_EQ(params["dropped_spins"].size(), std::size_t(missing));
}

// --- Scenario checks ------------------------------------------------------------------------

namespace {

std::string trajectory_error(const fs::path& scenario) {
  harness::RecordingContext context;
  try {
    harness::run_stage("simulation.trajectory", {{"scenario", scenario.string()}}, {}, context);
  } catch (const DataError& e) {
    return e.what();
  }
  return "no error";
}

// A 20 s window, quick to simulate.
fs::path short_scenario(const std::string& name,
                        std::vector<std::pair<std::string, std::string>> edits = {}) {
  edits.insert(edits.begin(), {"data_window_rx_s: [70, 520]", "data_window_rx_s: [100, 120]"});
  edits.insert(edits.begin() + 1, {"    - { start_rx_s: 419, duration_spins: 1.5 }\n", ""});
  return edited_scenario(k1978, name, edits);
}

}  // namespace

TEST(Scenario, FrefNotCrossedByEverySpinIsAClearErrorBeforeWriting) {
  const auto file = short_scenario("bad-fref", {{"f_ref_Hz: 188258", "f_ref_Hz: 150000"}});
  const auto folder = temporary_folder("bad-fref-folder");
  try {
    simulate(file, false, "bad-fref-folder");
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    const std::string message = e.what();
    EXPECT_NE(
        message.find(fmt::format("{}:{}:", file.string(), line_of(file, "  f_ref_Hz: 150000"))),
        std::string::npos)
        << message;
    EXPECT_NE(message.find("magnetometer.f_ref_Hz = 150000 Hz"), std::string::npos) << message;
    EXPECT_NE(message.find("< f_ref_Hz <"), std::string::npos) << message;
  }
  EXPECT_FALSE(fs::exists(folder));
}

TEST(Scenario, BadKeysNameFileLineAndWhatWasExpected) {
  struct Case {
    std::string from, to, line_needle, expect;
  };
  const std::vector<Case> cases{
      {"  apogee_time_s: 292", "  apogee_tim_s: 292", "apogee_tim_s",
       "unknown key 'trajectory.apogee_tim_s': expected one of apogee_time_s"},
      {"  rho_deg: [0.22, 0.000074]", "  rho_deg: [0.22, 0.000074, 1e-9]",
       "  rho_deg:", "'attitude.rho_deg' has 3 coefficients: expected at most 2"},
      {"  K_Hz_per_nT: 3.49854", "  K_Hz_per_nT: fast", "K_Hz_per_nT",
       "'magnetometer.K_Hz_per_nT' must be a number, got 'fast'"},
      {"  apogee_height_m: 310000", "  apogee_height_m: 100", "apogee_height_m",
       "'trajectory.apogee_height_m' = 100 is out of range"},
      {"seed: 1978", "seed: -3", "seed:", "'seed' must be a non-negative integer"},
      {"    - { start_rx_s: 419, duration_spins: 1.5 }",
       "    - { start_rx_s: 419, duration_spins: 1.5, duration_s: 1 }", "start_rx_s",
       "needs exactly one of duration_s and duration_spins"},
      {"seed: 1978", "seed: 1978\nsheets: []", "sheets:", "fieldmodels.sheet_current"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto& c = cases[i];
    const auto file = edited_scenario(k1978, "bad-key-" + std::to_string(i), {{c.from, c.to}});
    const auto message = trajectory_error(file);
    EXPECT_NE(message.find(fmt::format("{}:{}:", file.string(), line_of(file, c.line_needle))),
              std::string::npos)
        << message;
    EXPECT_NE(message.find(c.expect), std::string::npos) << message;
  }
  // A missing block names its parent's position and the key.
  const auto file =
      edited_scenario(k1978, "missing-station",
                      {{"station: { lat_deg: 65.12, lon_deg: -147.48, height_m: 200 }", ""}});
  EXPECT_NE(trajectory_error(file).find("missing required map 'station'"), std::string::npos);
}

TEST(Scenario, SameSeedSameCountsOtherSeedOtherCounts) {
  const auto a = simulate(short_scenario("seed-a"), false);
  const auto b = simulate(short_scenario("seed-b"), false);
  const auto c = simulate(short_scenario("seed-c", {{"seed: 1978", "seed: 7"}}), false);
  const auto& sa = get<SpinCounts>(a.flight, "spins");
  const auto& sb = get<SpinCounts>(b.flight, "spins");
  const auto& sc = get<SpinCounts>(c.flight, "spins");
  ASSERT_GT(sa.rows(), 40u);
  // Another seed moves the counters' phases: some floors change, by one count at most.
  std::size_t differ = 0;
  for (const char* name : {"R1", "R2", "C1", "C2"}) {
    const auto x = sa.integers(name), y = sb.integers(name), z = sc.integers(name);
    EXPECT_TRUE(std::equal(x.begin(), x.end(), y.begin(), y.end())) << name;
    ASSERT_EQ(x.size(), z.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      differ += x[i] != z[i];
      EXPECT_LE(std::abs(x[i] - z[i]), 1) << name << " differs by more than the floor";
    }
  }
  EXPECT_GT(differ, 0u);
  const auto tx = sa.doubles("t1_rx_s"), tz = sc.doubles("t1_rx_s");
  EXPECT_TRUE(std::equal(tx.begin(), tx.end(), tz.begin(), tz.end()));
}

TEST(Scenario, FieldGridMatchesDirectEvaluationToFarBelowACount) {
  // 160-180 s crosses the face between the two sheets at 170 s (a kink in the field).
  const std::vector<std::pair<std::string, std::string>> window{
      {"data_window_rx_s: [100, 120]", "data_window_rx_s: [160, 180]"},
      {"margin_s: 10", "margin_s: 70"}};  // the trajectory must hold both sheets (95-220 s)
  auto edits = window;
  const auto grid = simulate(short_scenario("grid", edits), true);
  edits.push_back({"field_step_s: 0.02", "field_step_s: 0"});
  const auto direct = simulate(short_scenario("direct", edits), true);
  const auto& a = get<SpinCounts>(grid.flight, "spins");
  const auto& b = get<SpinCounts>(direct.flight, "spins");
  ASSERT_EQ(a.rows(), b.rows());
  std::size_t differ = 0;
  for (const char* name : {"R1", "R2", "C1", "C2"}) {
    const auto x = a.integers(name), y = b.integers(name);
    for (std::size_t i = 0; i < x.size(); ++i) differ += x[i] != y[i];
  }
  const auto ta = get<TruthSpins>(grid.flight, "truth_spins").doubles("t_max_s");
  const auto tb = get<TruthSpins>(direct.flight, "truth_spins").doubles("t_max_s");
  double worst_t = 0;
  for (std::size_t i = 0; i < ta.size(); ++i) worst_t = std::max(worst_t, std::abs(ta[i] - tb[i]));
  std::cout << "[ field grid ] " << differ << " of " << 4 * a.rows()
            << " counts differ from direct evaluation; worst t_max difference " << worst_t << " s\n"
            << grid.log << "\n";
  // An unfloored count error e flips a floor with probability ~e: none expected at 1e-3.
  EXPECT_LE(differ, 1u);
  EXPECT_LT(worst_t, 1e-6);
}

TEST(Scenario, RiceConingScenarioRunsWithItsAttitude) {
  const auto file = edited_scenario(kScenarios / "rice-rho3.yaml", "rice-short",
                                    {{"data_window_rx_s: [70, 230]", "data_window_rx_s: [70, 115]"},
                                     {"start_rx_s: 150", "start_rx_s: 100"}});
  const auto f = simulate(file, false);
  const auto& truth = get<TruthSpins>(f.flight, "truth_spins");
  const auto theta = truth.doubles("theta_deg");
  EXPECT_NEAR(truth.doubles("rho_deg")[0], 3.0, 1e-12);
  // theta swings by +-rho around theta_c at the 40 s coning period (sec. 4.3).
  const auto [lo, hi] = std::minmax_element(theta.begin(), theta.end());
  EXPECT_NEAR(*hi - *lo, 6.0, 0.6);
  const auto cra = truth.doubles("CRA_deg"), t = truth.doubles("t_max_s");
  EXPECT_NEAR(wrap180(cra[1] - cra[0]), 9.0 * (t[1] - t[0]), 1e-9);
}

TEST(SimulatedFlight, ReplacesAnEarlierFolderAndRefusesOtherContent) {
  const auto file = short_scenario("replace");
  const auto first = simulate(file, false, "replace-folder");
  const auto second = simulate(file, false, "replace-folder");
  EXPECT_TRUE(fs::exists(second.folder / "magnetometer_spins.csv"));
  const auto other = temporary_folder("not-a-flight");
  fs::create_directories(other);
  std::ofstream(other / "notes.txt") << "keep me";
  harness::RecordingContext context;
  const auto igrf = harness::run_stage("fieldmodels.igrf", {}, {}, context).at("model");
  EXPECT_THROW(harness::run_stage("simulation.flight",
                                  {{"scenario", file.string()}, {"output_folder", other.string()}},
                                  {{"field", igrf}}, context),
               DataError);
  EXPECT_TRUE(fs::exists(other / "notes.txt"));
}

TEST(SimulatedFlight, RefusesATrajectoryFromAnotherScenario) {
  harness::RecordingContext context;
  const auto igrf = harness::run_stage("fieldmodels.igrf", {}, {}, context).at("model");
  const auto other =
      harness::run_stage("simulation.trajectory",
                         {{"scenario", (kScenarios / "rice-rho3.yaml").string()}}, {}, context);
  try {
    harness::run_stage("simulation.flight", {{"scenario", short_scenario("mismatch").string()}},
                       {{"field", igrf}, {"trajectory", other.at("trajectory")}}, context);
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("is not scenario"), std::string::npos) << e.what();
  }
}

// --- Truth quantities ----------------------------------------------------------------------

namespace {

// A least-squares line by the textbook sums (not the SDK's fit): slope and value at t = 0.
std::pair<double, double> line_by_sums(std::span<const double> t, const std::vector<double>& y) {
  double st = 0, sy = 0;
  for (std::size_t i = 0; i < t.size(); ++i) st += t[i], sy += y[i];
  const double mt = st / double(t.size()), my = sy / double(t.size());
  double stt = 0, sty = 0;
  for (std::size_t i = 0; i < t.size(); ++i)
    stt += (t[i] - mt) * (t[i] - mt), sty += (t[i] - mt) * (y[i] - my);
  const double slope = sty / stt;
  return {slope, my - slope * mt};
}

std::vector<double> unwrapped(std::span<const double> deg) {
  std::vector<double> out(deg.begin(), deg.end());
  for (std::size_t i = 1; i < out.size(); ++i) out[i] = out[i - 1] + wrap180(deg[i] - deg[i - 1]);
  return out;
}

// The rows of a Quantities table by (quantity, t_s); t_s NaN is keyed as -1. (Its cells are
// read with Table::value: the column key Quantities::number hides the inherited member.)
std::map<std::pair<std::string, double>, std::size_t> rows_of(const Quantities& q) {
  std::map<std::pair<std::string, double>, std::size_t> rows;
  for (std::size_t i = 0; i < q.rows(); ++i) {
    const double t = q[Quantities::t_s][i];
    rows[{q[Quantities::quantity][i], std::isnan(t) ? -1.0 : t}] = i;
  }
  return rows;
}

}  // namespace

TEST(TruthQuantities, RecoverTheParametersOfAKnownAttitude) {
  // A truth table written from chosen polynomials: CRA at 40 deg/s, SRA with a spin rate
  // 800 + 0.01 (t - 100) deg/s, rho, theta_c and RA/DE linear, phi_c at 0.5 deg/s, one row per
  // apparent spin (360 deg / 840 deg/s), two spins lost to a dropout.
  const auto cra = [](double t) { return 10 + 40 * t; };
  const auto sra = [](double t) { return 20 + 800 * (t - 100) + 0.005 * (t - 100) * (t - 100); };
  std::vector<std::int64_t> spin;
  std::vector<double> t_max, CRA, SRA, rho, theta_c, phi_c, RA, DE, zero;
  for (std::int64_t n = 0; n < 90; ++n) {
    if (n == 40 || n == 41) continue;  // the dropout
    const double t = 90 + double(n) * 360.0 / 840.0;
    spin.push_back(n);
    t_max.push_back(t);
    CRA.push_back(geo::wrap_360(cra(t)));
    SRA.push_back(geo::wrap_360(sra(t)));
    rho.push_back(0.5 + 0.001 * t);
    theta_c.push_back(45 - 0.01 * t);
    phi_c.push_back(geo::wrap_360(300 + 0.5 * t));
    RA.push_back(geo::wrap_360(359.99 + 1e-3 * (t - 100)));  // through 360 deg at 110 s
    DE.push_back(70 - 2e-3 * t);
    zero.push_back(0);
  }
  TruthSpins truth;
  truth.set(TruthSpins::spin, spin);
  for (const auto& [key, values] :
       std::vector<std::pair<RealColumn, std::vector<double>>>{{TruthSpins::t_max_s, t_max},
                                                               {TruthSpins::t_mid_s, t_max},
                                                               {TruthSpins::Bg_nT, zero},
                                                               {TruthSpins::theta_deg, zero},
                                                               {TruthSpins::theta_c_deg, theta_c},
                                                               {TruthSpins::phi_c_deg, phi_c},
                                                               {TruthSpins::SRA_deg, SRA},
                                                               {TruthSpins::CRA_deg, CRA},
                                                               {TruthSpins::rho_deg, rho},
                                                               {TruthSpins::RA_C_deg, RA},
                                                               {TruthSpins::DE_C_deg, DE},
                                                               {TruthSpins::Bg_mid_nT, zero},
                                                               {TruthSpins::theta_mid_deg, zero}})
    truth.set(key, values);
  const std::vector<double> times{95.3, 117.2, 200.0};  // 200 s is past the truth: no rows
  const auto q = truth_quantities(truth, times);
  EXPECT_EQ(Quantities::kind_schema().problems_of(*q), std::vector<std::string>{});
  const auto rows = rows_of(*q);
  const auto value = [&](const std::string& name, double t = -1) {
    const auto it = rows.find({name, t});
    if (it == rows.end()) throw std::out_of_range("no row " + name);
    EXPECT_EQ(q->value(Quantities::source, it->second), "truth");
    EXPECT_EQ(q->value(Quantities::status, it->second), "measured");
    EXPECT_EQ(q->value(Quantities::truth, it->second), q->value(Quantities::number, it->second));
    return q->value(Quantities::number, it->second);
  };
  EXPECT_NEAR(value("omega_c"), 40, 1e-9);
  EXPECT_NEAR(value("omega_theta"), 40 - 0.5, 1e-9);
  EXPECT_NEAR(value("rho_0"), 0.5, 1e-9);
  EXPECT_NEAR(value("rho_rate"), 0.001, 1e-12);
  EXPECT_NEAR(value("theta_c_0"), 45, 1e-9);
  EXPECT_NEAR(value("theta_c_rate"), -0.01, 1e-12);
  for (double t : {95.3, 117.2}) {
    EXPECT_NEAR(value("CRA", t), geo::wrap_360(cra(t)), 1e-7) << t;
    EXPECT_NEAR(value("SRA", t), geo::wrap_360(sra(t)), 1e-7) << t;
    EXPECT_NEAR(value("CRA_plus_SRA", t), geo::wrap_360(cra(t) + sra(t)), 1e-7) << t;
    EXPECT_NEAR(value("phi_c", t), geo::wrap_360(300 + 0.5 * t), 1e-7) << t;
    EXPECT_NEAR(value("RA_C", t), geo::wrap_360(359.99 + 1e-3 * (t - 100)), 1e-9) << t;
    EXPECT_NEAR(value("DE_C", t), 70 - 2e-3 * t, 1e-9) << t;
    EXPECT_NEAR(value("omega_s", t), 800 + 0.01 * (t - 100), 1e-6) << t;
    EXPECT_NEAR(value("omega_s_plus_omega_c", t), 840 + 0.01 * (t - 100), 1e-6) << t;
  }
  EXPECT_EQ(rows.count({"CRA", 200.0}), 0U);
  EXPECT_EQ(q->rows(), 6U + 2 * 8);

  // No truth, no rows; too little truth is a clear error.
  EXPECT_EQ(truth_quantities(truth, {})->rows(), 6U);
  TruthSpins empty;
  for (const auto& c : TruthSpins::kind_schema().columns) {
    if (c.type == ColumnType::integer)
      empty.add_column(c.name, c.unit, std::vector<std::int64_t>{});
    else
      empty.add_column(c.name, c.unit, std::vector<double>{});
  }
  EXPECT_EQ(truth_quantities(empty, times)->rows(), 0U);
  TruthSpins few;
  for (const auto& column : truth.columns()) {
    auto copy = column;
    std::visit([](auto& values) { values.resize(3); }, copy.data);
    few.add_column(std::move(copy));
  }
  EXPECT_THROW((void)truth_quantities(few, times), DataError);
}

TEST(SimulatedFlight, QuantitiesAreTheScenariosAttitude) {
  // The 1978 scenario's own numbers (physics.md sec. 5) at the default truth time, 200 s.
  const auto& f = flight_1978();
  const auto& q = get<Quantities>(f.flight, "quantities");
  EXPECT_EQ(Quantities::kind_schema().problems_of(q), std::vector<std::string>{});
  const auto rows = rows_of(q);
  const auto value = [&](const std::string& name, double t = -1) {
    return q.value(Quantities::number, rows.at({name, t}));
  };
  EXPECT_NEAR(value("omega_c"), 44.32, 1e-9);
  EXPECT_NEAR(value("rho_0"), 0.22, 1e-9);
  EXPECT_NEAR(value("rho_rate"), 0.000074, 1e-12);
  EXPECT_NEAR(value("CRA", 200), 348.29, 1e-7);
  EXPECT_NEAR(value("SRA", 200), 135.72, 1e-7);
  EXPECT_NEAR(value("CRA_plus_SRA", 200), 348.29 + 135.72 - 360, 1e-7);
  EXPECT_NEAR(value("omega_s", 200), 847.97, 1e-6);
  EXPECT_NEAR(value("omega_s_plus_omega_c", 200), 847.97 + 44.32, 1e-6);
  EXPECT_NEAR(value("RA_C", 200), 243.75 - 1.72e-4 * 200, 1e-9);
  EXPECT_NEAR(value("DE_C", 200), 73.30 - 1.49e-4 * 200, 1e-9);
  // theta_c follows the field, so its trend is checked against a line by the textbook sums,
  // and omega_theta = omega_c - dphi_c/dt (physics.md sec. 4.3) against the same.
  const auto& truth = get<TruthSpins>(f.flight, "truth_spins");
  const auto t = truth[TruthSpins::t_max_s];
  const auto theta_c = truth[TruthSpins::theta_c_deg];
  const auto [theta_c_rate, theta_c_0] =
      line_by_sums(t, std::vector<double>(theta_c.begin(), theta_c.end()));
  EXPECT_NEAR(value("theta_c_0"), theta_c_0, 1e-9);
  EXPECT_NEAR(value("theta_c_rate"), theta_c_rate, 1e-12);
  const auto cra = unwrapped(truth[TruthSpins::CRA_deg]);
  const auto phi_c = unwrapped(truth[TruthSpins::phi_c_deg]);
  std::vector<double> modulation(cra.size());
  for (std::size_t i = 0; i < cra.size(); ++i) modulation[i] = cra[i] - phi_c[i];
  EXPECT_NEAR(value("omega_theta"), line_by_sums(t, modulation).first, 1e-9);
  std::cout << "[ quantities ] omega_c - omega_theta = " << value("omega_c") - value("omega_theta")
            << " deg/s\n";
  // About 0.002 deg/s in 1978 (issue 8: the modulation rate is below the inertial rate).
  EXPECT_GT(value("omega_c") - value("omega_theta"), 0.001);
  EXPECT_LT(value("omega_c") - value("omega_theta"), 0.004);
}

TEST(SimulatedFlight, TruthTimesAreAParameter) {
  const auto f =
      simulate(short_scenario("truth-times"), false, "", {{"truth_times_s", "101, 110.5 119"}});
  const auto& q = get<Quantities>(f.flight, "quantities");
  std::set<double> times;
  for (std::size_t i = 0; i < q.rows(); ++i)
    if (q.value(Quantities::quantity, i) == "SRA") times.insert(q.value(Quantities::t_s, i));
  EXPECT_EQ(times, (std::set<double>{101, 110.5, 119}));
  try {
    simulate(short_scenario("truth-times-bad"), false, "", {{"truth_times_s", "101, soon"}});
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "parameter truth_times_s = '101, soon': 'soon' is not a time in seconds"),
              std::string::npos)
        << e.what();
  }
}
