// The flight-folder readers: formats.md exactly, bad rows flagged or excluded and counted,
// clear errors for missing files, columns and fields.

#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "harness.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/flight/stars.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

const fs::path kExample = LARMOR_EXAMPLE_FLIGHT_DIR;

// A copy of the example flight with some files replaced.
class FlightCopy {
 public:
  explicit FlightCopy(const std::string& name)
      : dir_(fs::temp_directory_path() /
             ("larmor-telemetry-" + name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    for (const auto* file : {"flight.yaml", "trajectory.csv", "magnetometer_spins.csv"})
      fs::copy_file(kExample / file, dir_ / file);
  }
  ~FlightCopy() { fs::remove_all(dir_); }
  void write(const std::string& file, const std::string& text) const {
    std::ofstream(dir_ / file) << text;
  }
  [[nodiscard]] const fs::path& dir() const { return dir_; }

 private:
  fs::path dir_;
};

harness::Products read_folder(const fs::path& dir, harness::RecordingContext& context) {
  return harness::run_stage("telemetry.flight_folder", {{"path", dir.string()}}, {}, context);
}

std::string error_of(const fs::path& dir) {
  harness::RecordingContext context;
  try {
    read_folder(dir, context);
  } catch (const DataError& e) {
    return e.what();
  }
  return "no error";
}

TEST(FlightFolder, FlagsExactlyTheExampleFlightsBadRows) {
  harness::RecordingContext context;
  const auto products = read_folder(kExample, context);
  const auto& spins = harness::product<SpinCounts>(products, "spins");
  const auto bad = YAML::LoadFile((kExample / "truth_params.yaml").string())["bad_rows"];
  const auto spin = spins.integers("spin");
  const auto flags = spins.flags();
  std::map<std::int64_t, std::uint32_t> flagged;
  for (std::size_t i = 0; i < spins.rows(); ++i)
    if (flags[i] != 0) flagged[spin[i]] |= flags[i];
  const std::map<std::int64_t, std::uint32_t> expected{
      {bad["duplicate"].as<std::int64_t>(), spin_flag::duplicate},
      {bad["corrupted_C1"].as<std::int64_t>(), spin_flag::count_outlier}};
  EXPECT_EQ(flagged, expected);
  // The unreadable row is excluded and reported with its line; the dropout is just absent.
  for (auto missing : {bad["unreadable"].as<std::int64_t>(), bad["dropout"][0].as<std::int64_t>()})
    EXPECT_EQ(std::count(spin.begin(), spin.end(), missing), 0) << missing;
  EXPECT_NE(context.text().find("1 of 147 rows excluded"), std::string::npos) << context.text();
  EXPECT_NE(context.text().find("row excluded: C1 is not an integer"), std::string::npos);
  EXPECT_EQ(harness::product<FlightMeta>(products, "meta").magnetometer->bias.B0_nT, 9957);
}

TEST(FlightFolder, RowRulesOfTheFormat) {
  FlightCopy flight("rules");
  // Rows: good, negative count, period too long, field too weak, duplicate, out of order,
  // ground quality flag, good.
  flight.write("magnetometer_spins.csv",
               "spin,t1_rx_s,R1,R2,C1,C2,quality\n"
               "0,100.0,225000,178000,44900,29900,0\n"
               "1,100.4,-5,178000,44900,29900,0\n"
               "2,100.8,9000000,9000000,44900,29900,0\n"
               "3,101.2,225000,178000,400,300,0\n"
               "0,101.6,225000,178000,44900,29900,0\n"
               "# a comment between rows\n"
               "\n"
               "5,101.7,225000,178000,44900,29900,0\n"
               "6,100.1,225000,178000,44900,29900,0\n"
               "7,102.4,225000,178000,44900,29900,3\n"
               "8,102.8,225000,178000,44900,29900,0\n");
  harness::RecordingContext context;
  const auto products = read_folder(flight.dir(), context);
  const auto& spins = harness::product<SpinCounts>(products, "spins");
  const std::vector<std::uint32_t> expected{0,
                                            spin_flag::negative | spin_flag::field_range,
                                            spin_flag::period_range,
                                            spin_flag::field_range,
                                            spin_flag::duplicate,
                                            0,
                                            spin_flag::out_of_order,
                                            spin_flag::ground_quality,
                                            0};
  EXPECT_EQ(std::vector<std::uint32_t>(spins.flags().begin(), spins.flags().end()), expected);
  EXPECT_NE(context.text().find("9 spins read, 3 usable, 6 flagged"), std::string::npos)
      << context.text();
  // quality is the schema's integer column; the log names each flag bit as the schema does.
  EXPECT_EQ(spins.value(SpinCounts::quality, 7), 3);
  EXPECT_NE(context.text().find("1 rows flagged and excluded: duplicated spin"), std::string::npos)
      << context.text();
  EXPECT_EQ(SpinCounts::kind_schema().problems_of(spins), std::vector<std::string>{});
}

TEST(FlightFolder, ExtraSpinColumnsArePassedOnAndABadQualityIsUnreadable) {
  FlightCopy flight("extra");
  flight.write("magnetometer_spins.csv",
               "spin,frame,t1_rx_s,R1,R2,C1,C2,quality,note\n"
               "0,17,100.0,225000,178000,44900,29900,0,\"good, steady\"\n"
               "1,18,100.4,225000,178000,44900,29900,B,noisy\n"
               "2,19,100.8,225000,178000,44900,29900,0,ok\n");
  harness::RecordingContext context;
  const auto products = read_folder(flight.dir(), context);
  const auto& spins = harness::product<SpinCounts>(products, "spins");
  ASSERT_EQ(spins.rows(), 2U);
  EXPECT_NE(context.text().find(":3: row excluded: quality is not an integer: 'B'"),
            std::string::npos)
      << context.text();
  // Numbers stay numbers, text stays text (with its comma), in the rows kept.
  EXPECT_EQ(std::vector<double>(spins.doubles("frame").begin(), spins.doubles("frame").end()),
            (std::vector<double>{17, 19}));
  EXPECT_EQ(spins.strings("note")[0], "good, steady");
  EXPECT_EQ(spins.strings("note")[1], "ok");
  EXPECT_EQ(SpinCounts::kind_schema().problems_of(spins), std::vector<std::string>{});
  // Written back (Table::write quotes the comma) and read again, the columns are the same.
  FlightCopy again("extra-again");
  std::ostringstream text;
  spins.write(text);
  again.write("magnetometer_spins.csv", text.str());
  harness::RecordingContext second;
  const auto reread_products = read_folder(again.dir(), second);
  const auto& reread = harness::product<SpinCounts>(reread_products, "spins");
  EXPECT_EQ(reread.strings("note")[0], "good, steady");
  EXPECT_EQ(reread.value(SpinCounts::R1, 1), 225000);
}

TEST(FlightFolder, MissingColumnNamesFileLineAndColumn) {
  FlightCopy flight("column");
  flight.write("magnetometer_spins.csv", "# header on line 2\nspin,t1_rx_s,R1,R2,C1\n0,1,2,3,4\n");
  EXPECT_EQ(error_of(flight.dir()),
            (flight.dir() / "magnetometer_spins.csv").string() +
                ":2: missing required column 'C2' (header has: spin, t1_rx_s, R1, R2, C1)");
}

TEST(FlightFolder, MissingFileIsNamed) {
  FlightCopy flight("missing");
  fs::remove(flight.dir() / "trajectory.csv");
  EXPECT_EQ(error_of(flight.dir()),
            (flight.dir() / "trajectory.csv").string() +
                ": cannot open file (No such file or directory); expected a CSV file: UTF-8 "
                "text, a header row of column names, ',' separators");
}

TEST(FlightFolder, BadMetadataFieldNamesLineAndField) {
  FlightCopy flight("yaml");
  flight.write("flight.yaml",
               "name: x\nlaunch_utc: 1978-03-09T08:13:10Z\nstation: {lat_deg: 65, lon_deg: -147}\n"
               "magnetometer:\n  K_Hz_per_nT: 3.49854\n  f_R_Hz: 1e6\n  bias:\n    B0_nT: lots\n"
               "    gamma_deg: 7.78\n    psi0_deg: 22.6\n");
  EXPECT_EQ(error_of(flight.dir()),
            (flight.dir() / "flight.yaml").string() +
                ":8:12: field 'magnetometer.bias.B0_nT' must be a number, got 'lots'");
  flight.write("flight.yaml", "name: x\nstation: {lat_deg: 65, lon_deg: -147}\n");
  EXPECT_EQ(error_of(flight.dir()),
            (flight.dir() / "flight.yaml").string() + ":1:1: missing required field 'launch_utc'");
}

TEST(FlightFolder, TrajectoryRowsThatDoNotIncreaseAreExcluded) {
  FlightCopy flight("trajectory");
  flight.write(
      "trajectory.csv",
      "t_s,lat_deg,lon_deg,height_m,vu_mps\n90,65.1,-147.5,1000,10\n91,65.1,-147.5,1010,10\n"
      "91,65.1,-147.5,1010,10\n92,65.1,-147.5,abc,10\n93,65.1,-147.5,1030,10\n");
  harness::RecordingContext context;
  const auto products = read_folder(flight.dir(), context);
  const auto& trajectory = harness::product<Trajectory>(products, "trajectory");
  EXPECT_EQ(std::vector<double>(trajectory.doubles("t_s").begin(), trajectory.doubles("t_s").end()),
            (std::vector<double>{90, 91, 93}));
  // The optional velocity column carries its declared unit; the table follows the schema.
  EXPECT_EQ(trajectory.column("vu_mps").unit, "m/s");
  EXPECT_EQ(trajectory.value(Trajectory::vu_mps, 2), 10.0);
  EXPECT_EQ(Trajectory::kind_schema().problems_of(trajectory), std::vector<std::string>{});
  EXPECT_NE(context.text().find("2 of 5 rows excluded"), std::string::npos) << context.text();
  EXPECT_NEAR(trajectory.at(92).height_m, 1020, 1e-9);
  // Other columns are passed on: numbers as numbers, text as text.
  flight.write("trajectory.csv",
               "t_s,lat_deg,lon_deg,height_m,radar,elevation_deg\n90,65.1,-147.5,1000,PFRR,80\n"
               "91,65.1,-147.5,1010,PFRR,81\n");
  const auto passed_products = read_folder(flight.dir(), context);
  const auto& passed = harness::product<Trajectory>(passed_products, "trajectory");
  EXPECT_EQ(passed.strings("radar")[1], "PFRR");
  EXPECT_EQ(passed.doubles("elevation_deg")[1], 81.0);
  EXPECT_EQ(Trajectory::kind_schema().problems_of(passed), std::vector<std::string>{});
}

TEST(TrajectoryCursor, InterpolatesExactlyAsAtInAnyOrder) {
  // A track crossing the antimeridian, with uneven row spacing.
  auto track = std::make_shared<Trajectory>();
  track->set(Trajectory::t_s, {0, 1, 3, 4, 7});
  track->set(Trajectory::lat_deg, {10, 11, 12, 13, 14});
  track->set(Trajectory::lon_deg, {179.0, 179.6, -179.8, -179.0, -178.0});
  track->set(Trajectory::height_m, {0, 100, 300, 350, 500});
  const auto cursor = track->cursor();
  // By hand: at 2 s, half-way from (11, 179.6, 100) to (12, -179.8 = 180.2, 300).
  const auto mid = cursor.at(2.0);
  EXPECT_DOUBLE_EQ(mid.lat_deg, 11.5);
  EXPECT_DOUBLE_EQ(mid.lon_deg, 179.9);
  EXPECT_DOUBLE_EQ(mid.height_m, 200);
  EXPECT_NEAR(cursor.at(2.75).lon_deg, -179.875, 1e-12);  // past the antimeridian
  // Forwards, backwards, on the rows and at the ends: the same point as Trajectory::at.
  for (double t : {0.0, 0.5, 1.0, 3.0, 3.5, 7.0, 6.9, 0.1, 4.0, 2.2, 2.2, 7.0, 0.0}) {
    const auto a = cursor.at(t), b = track->at(t);
    EXPECT_EQ(a.lat_deg, b.lat_deg) << t;
    EXPECT_EQ(a.lon_deg, b.lon_deg) << t;
    EXPECT_EQ(a.height_m, b.height_m) << t;
    EXPECT_EQ(cursor.geodetic_at(t).latitude, track->geodetic_at(t).latitude) << t;
  }
  EXPECT_DOUBLE_EQ(cursor.at(7.0).height_m, 500);
  EXPECT_THROW((void)cursor.at(7.5), std::out_of_range);
  EXPECT_THROW((void)cursor.at(-0.5), std::out_of_range);
}

}  // namespace

TEST(FlightFolder, SimulatorTruthIsReadWhenPresentAndEmptyOtherwise) {
  harness::RecordingContext context;
  const auto products = read_folder(kExample, context);
  const auto& truth = harness::product<TruthSpins>(products, "truth_spins");
  // 146 spins, counted independently of the reader as the data lines of the file.
  std::ifstream file(kExample / "truth_spins.csv");
  std::size_t data_lines = 0;
  for (std::string line; std::getline(file, line);)
    if (!line.empty() && line[0] != '#' && line[0] != 's') ++data_lines;
  EXPECT_EQ(truth.rows(), data_lines);
  EXPECT_EQ(truth.value(TruthSpins::spin, 1), 1);
  EXPECT_NEAR(truth.value(TruthSpins::Bg_mid_nT, 0), 53219.127004, 1e-9);
  EXPECT_EQ(truth.column("theta_mid_deg").unit, "deg");
  EXPECT_EQ(TruthSpins::kind_schema().problems_of(truth), std::vector<std::string>{});

  // Without a truth file: every TruthSpins column, no row, and `truth: none`.
  const FlightCopy without("no-truth");  // copies only the three telemetry files
  const auto none = read_folder(without.dir(), context);
  const auto& no_truth = harness::product<TruthSpins>(none, "truth_spins");
  EXPECT_EQ(no_truth.rows(), 0U);
  EXPECT_EQ(no_truth.metadata.at("truth"), "none");
  EXPECT_EQ(no_truth.columns().size(), TruthSpins::kind_schema().columns.size());
  EXPECT_EQ(TruthSpins::kind_schema().problems_of(no_truth), std::vector<std::string>{});

  const FlightCopy bad("bad-truth");
  const std::string header =
      "spin,t_max_s,t_mid_s,Bg_nT,theta_deg,theta_c_deg,phi_c_deg,SRA_deg,CRA_deg,rho_deg,"
      "RA_C_deg,DE_C_deg,Bg_mid_nT,theta_mid_deg\n";
  bad.write("truth_spins.csv", header + "0,1,1.5,5e4,45,45,0,0,0,0.2,243,73,x,45\n");
  EXPECT_EQ(error_of(bad.dir()), (bad.dir() / "truth_spins.csv").string() +
                                     ":2: field 'Bg_mid_nT' is not a number: 'x'");
  bad.write("truth_spins.csv", "spin,t_mid_s,Bg_mid_nT,theta_mid_deg\n0,1.5,5e4,45\n");
  EXPECT_NE(error_of(bad.dir()).find(":1: missing required column 't_max_s'"), std::string::npos)
      << error_of(bad.dir());
}

// --- The star sensor's files ----------------------------------------------------------------

namespace {

const std::string kStarBlock =
    "star_sensor:\n"
    "  eta_deg: 45\n"
    "  fov_deg: 30\n"
    "  slit_width_deg: 0.1\n"
    "  sample_rate_Hz: 50000\n"
    "  t0_s: 70.0\n"
    "  limiting_magnitude: 5.0\n";

std::string example_flight_yaml() {
  std::ifstream in(kExample / "flight.yaml");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

TEST(FlightFolder, StarPulsesAreReadWithBadRowsFlaggedAndCounted) {
  const FlightCopy flight("star-pulses");
  flight.write("flight.yaml", example_flight_yaml() + kStarBlock);
  flight.write("star_pulses.csv",
               "# ground station list\n"
               "t_rx_s,amplitude,sigma_t_s,station_note\n"
               "70.10,2.5e-5,2e-5,a\n"    // good
               "70.20,3.0e-5,2e-5,b\n"    // good
               "70.15,3.0e-5,2e-5,c\n"    // out of order
               "70.20,3.0e-5,2e-5,d\n"    // duplicate of 70.20
               "70.30,nan,2e-5,e\n"       // not finite
               "70.35,-1e-6,2e-5,f\n"     // non-positive
               "70.40,0,2e-5,g\n"         // non-positive
               "70.45,1e-5,inf,h\n"       // not finite (sigma)
               "70.50,x,2e-5,i\n"         // unreadable: excluded
               "70.60,4.0e-5,2e-5,j\n");  // good
  harness::RecordingContext context;
  const auto products = read_folder(flight.dir(), context);
  const auto& pulses = harness::product<StarPulses>(products, "star_pulses");
  ASSERT_EQ(pulses.rows(), 9U);
  using namespace star_pulse_flag;
  const std::vector<std::uint32_t> expected{
      0, 0, out_of_order, duplicate, not_finite, non_positive, non_positive, not_finite, 0};
  EXPECT_EQ(std::vector<std::uint32_t>(pulses.flags().begin(), pulses.flags().end()), expected);
  EXPECT_NEAR(pulses.value(StarPulses::t_rx_s, 8), 70.60, 1e-12);
  EXPECT_NEAR(pulses.value(StarPulses::sigma_t_s, 0), 2e-5, 1e-18);
  EXPECT_EQ(pulses.strings("station_note")[8], "j");  // the file's own column is passed on
  const auto log = context.text();
  EXPECT_NE(log.find("star_pulses.csv:11: row excluded: field 'amplitude' is not a number"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("2 rows flagged and excluded: amplitude is not positive"), std::string::npos)
      << log;
  EXPECT_NE(log.find("1 rows flagged and excluded: time not increasing"), std::string::npos);
  EXPECT_NE(log.find("9 star pulses read, 3 usable, 6 flagged"), std::string::npos) << log;

  flight.write("star_pulses.csv", "t_rx_s,area\n70.1,1e-5\n");
  EXPECT_NE(error_of(flight.dir()).find("star_pulses.csv:1: missing required column 'amplitude'"),
            std::string::npos)
      << error_of(flight.dir());
}

TEST(FlightFolder, TheDetectorStreamIsMappedAndItsDefectsCounted) {
  const FlightCopy flight("star-stream");
  flight.write("flight.yaml", example_flight_yaml() + kStarBlock);
  std::vector<float> samples(1000, 0.25f);
  samples[10] = NAN;
  samples[11] = INFINITY;
  {
    std::ofstream out(flight.dir() / "star_detector.f32", std::ios::binary);
    out.write(reinterpret_cast<const char*>(samples.data()),
              static_cast<std::streamsize>(samples.size() * sizeof(float)));
    out.write("\x01\x02", 2);  // a truncated last sample
  }
  harness::RecordingContext context;
  const auto products = read_folder(flight.dir(), context);
  const auto& stream = harness::product<DetectorStream>(products, "detector");
  EXPECT_EQ(stream.samples().size(), 1000U);
  EXPECT_EQ(stream.trailing_bytes(), 2U);
  EXPECT_EQ(stream.non_finite_samples(), 2U);
  EXPECT_EQ(stream.sample_rate_Hz(), 50000);
  EXPECT_EQ(stream.t0_s(), 70.0);
  EXPECT_EQ(stream.samples()[999], 0.25f);
  EXPECT_EQ(stream.source(), (flight.dir() / "star_detector.f32").string());  // mapped, not copied
  const auto log = context.text();
  EXPECT_NE(log.find("2 trailing bytes"), std::string::npos) << log;
  EXPECT_NE(log.find("2 NaN or inf samples"), std::string::npos) << log;
  // A pulse list is not needed beside the stream: it is empty, with its columns.
  EXPECT_EQ(harness::product<StarPulses>(products, "star_pulses").rows(), 0U);

  // The stream needs the sample rate.
  std::string yaml = example_flight_yaml() + kStarBlock;
  yaml.replace(yaml.find("  sample_rate_Hz: 50000\n"), 24, "");
  flight.write("flight.yaml", yaml);
  EXPECT_NE(error_of(flight.dir()).find("star_sensor.sample_rate_Hz is missing"), std::string::npos)
      << error_of(flight.dir());
  // Star data without the star_sensor block: a clear error.
  flight.write("flight.yaml", example_flight_yaml());
  EXPECT_NE(error_of(flight.dir()).find("has no star_sensor: block"), std::string::npos)
      << error_of(flight.dir());
}

TEST(FlightFolder, AStarSensorBlockMissingAKeyNamesFileLineAndKey) {
  const FlightCopy flight("star-block");
  std::string block = kStarBlock;
  block.replace(block.find("  slit_width_deg: 0.1\n"), 21, "");
  const std::string yaml = example_flight_yaml();
  flight.write("flight.yaml", yaml + block);
  const auto block_line = std::count(yaml.begin(), yaml.end(), '\n') + 2;  // its first key
  const auto error = error_of(flight.dir());
  EXPECT_NE(error.find((flight.dir() / "flight.yaml").string() + ":" + std::to_string(block_line)),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("missing required field 'star_sensor.slit_width_deg'"), std::string::npos)
      << error;
}

TEST(FlightFolder, TruthStarsAreReadWhenPresentAndAFolderWithoutStarDataGivesEmptyProducts) {
  const FlightCopy flight("truth-stars");
  harness::RecordingContext context;
  {
    const auto products = read_folder(flight.dir(), context);
    const auto& pulses = harness::product<StarPulses>(products, "star_pulses");
    EXPECT_EQ(pulses.rows(), 0U);
    EXPECT_TRUE(pulses.has(StarPulses::t_rx_s) && pulses.has(StarPulses::amplitude));
    EXPECT_TRUE(harness::product<DetectorStream>(products, "detector").empty());
    const auto& truth = harness::product<TruthStars>(products, "truth_stars");
    EXPECT_EQ(truth.rows(), 0U);
    EXPECT_EQ(truth.metadata.at("truth"), "none");
    EXPECT_EQ(TruthStars::kind_schema().problems_of(truth), std::vector<std::string>{});
    EXPECT_NE(context.text().find("no star data"), std::string::npos);
  }
  flight.write("flight.yaml", example_flight_yaml() + kStarBlock);
  const std::string header =
      "bsn,name,mag,ra_deg,de_deg,t_s,t_rx_s,t_rx_noisy_s,polar_deg,amplitude_true,"
      "amplitude_noisy,width_s\n";
  flight.write("truth_stars.csv",
               "# truth\n" + header +
                   "2491,9Alp CMa,-1.46,101.287,-16.716,70.5,70.5000031,70.5000102,44.1,3.8e-3,"
                   "3.9e-3,1.9e-4\n"
                   "0,\"false, pulse\",0,0,0,71.25,71.25,71.25,0,1e-5,1e-5,2e-4\n"
                   // Not in the pulse list: the simulator leaves the noisy values empty.
                   "6847,,6.29,273.89,45.21,72.0,72.0004,,31.4,3.0e-6,,2.1e-4\n");
  const auto products = read_folder(flight.dir(), context);
  const auto& truth = harness::product<TruthStars>(products, "truth_stars");
  ASSERT_EQ(truth.rows(), 3U);
  EXPECT_TRUE(std::isnan(truth.value(TruthStars::t_rx_noisy_s, 2)));
  EXPECT_TRUE(std::isnan(truth.value(TruthStars::amplitude_noisy, 2)));
  EXPECT_EQ(truth.value(TruthStars::name, 2), "");
  EXPECT_EQ(truth.value(TruthStars::bsn, 0), 2491);
  EXPECT_EQ(truth.value(TruthStars::name, 0), "9Alp CMa");
  EXPECT_EQ(truth.value(TruthStars::name, 1), "false, pulse");
  EXPECT_DOUBLE_EQ(truth.value(TruthStars::t_rx_s, 0), 70.5000031);
  EXPECT_DOUBLE_EQ(truth.value(TruthStars::width_s, 1), 2e-4);
  flight.write("truth_stars.csv", header + "1,a,1,2,3,4,5,6,7,8,9,x\n");
  EXPECT_NE(
      error_of(flight.dir()).find("truth_stars.csv:2: field 'width_s' is not a finite number"),
      std::string::npos)
      << error_of(flight.dir());
}

// --- The star camera's files ----------------------------------------------------------------

namespace {

const std::string kCameraBlock =
    "star_camera:\n"
    "  q_body_from_camera: [0.5, 0.5, -0.5, 0.5]\n"
    "  fov_min_deg: 8\n"
    "  fov_max_deg: 15\n";

}  // namespace

TEST(FlightFolder, CameraFramesAreReadWithBadRowsFlaggedAndCounted) {
  const FlightCopy flight("camera-frames");
  flight.write("flight.yaml", example_flight_yaml() + kCameraBlock);
  fs::create_directories(flight.dir() / "frames");
  for (const auto* name : {"frames/f1.tiff", "frames/f2.tiff", "frames/f4.tiff", "frames/f5.tiff",
                           "frames/f6.tiff", "frames/f7.tiff"})
    flight.write(name, "not read here");
  flight.write("star_camera.csv",
               "# camera frames\n"
               "frame,t_rx_s,file,exposure_s,fov_deg,gain_db\n"
               "1,100.05,frames/f1.tiff,0.05,11.4,12\n"  // good
               "2,100.15,frames/f2.tiff,0.05,,12\n"      // good, fov unknown
               "3,100.25,frames/f3.tiff,0.05,,12\n"      // file not there
               "4,100.35,frames/f4.tiff,0,,12\n"         // exposure not positive
               "5,nan,frames/f5.tiff,0.05,,12\n"         // time not finite
               "6,100.20,frames/f6.tiff,0.05,,12\n"      // before frame 2
               "7,100.55,frames/f7.tiff,0.05\n"          // too few fields: excluded
               "8,100.65,frames/f7.tiff,0.05,-3,12\n");  // fov not positive
  harness::RecordingContext context;
  const auto products = read_folder(flight.dir(), context);
  const auto& frames = harness::product<CameraFrames>(products, "camera_frames");
  ASSERT_EQ(frames.rows(), 7U);
  const std::vector<std::uint32_t> expected{0,
                                            0,
                                            camera_frame_flag::missing,
                                            camera_frame_flag::bad_row,
                                            camera_frame_flag::bad_row,
                                            camera_frame_flag::out_of_order,
                                            camera_frame_flag::bad_row};
  EXPECT_EQ(std::vector<std::uint32_t>(frames.flags().begin(), frames.flags().end()), expected);
  EXPECT_EQ(frames.value(CameraFrames::frame, 6), 8);
  EXPECT_EQ(frames.value(CameraFrames::file, 1), "frames/f2.tiff");
  EXPECT_DOUBLE_EQ(frames.value(CameraFrames::t_rx_s, 0), 100.05);
  EXPECT_DOUBLE_EQ(frames.value(CameraFrames::exposure_s, 0), 0.05);
  EXPECT_DOUBLE_EQ(frames.value(CameraFrames::fov_deg, 0), 11.4);
  EXPECT_TRUE(std::isnan(frames.value(CameraFrames::fov_deg, 1)));
  EXPECT_EQ(frames.metadata.at("folder"), flight.dir().string());
  ASSERT_TRUE(frames.has_column("gain_db"));
  EXPECT_EQ(frames.doubles("gain_db")[0], 12);
  EXPECT_EQ(CameraFrames::kind_schema().problems_of(frames), std::vector<std::string>{});
  const auto log = context.text();
  EXPECT_NE(log.find("star_camera.csv:9: row excluded: 4 fields, the header has 6"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("1 frames flagged: the frame's file is not there (missing"), std::string::npos)
      << log;
  EXPECT_NE(log.find("3 frames flagged: t_rx_s or exposure_s not finite or not positive (bad_row"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("7 camera frames listed, 2 usable, 5 flagged"), std::string::npos) << log;
  EXPECT_NE(log.find("f3.tiff is not there"), std::string::npos) << log;
  const auto& meta = harness::product<FlightMeta>(products, "meta");
  ASSERT_TRUE(meta.star_camera.has_value());
  EXPECT_DOUBLE_EQ(meta.star_camera->fov_min_deg, 8);
  EXPECT_DOUBLE_EQ(meta.star_camera->q_body_from_camera[2], -0.5);
  EXPECT_FALSE(meta.star_camera->fov_deg.has_value());
}

TEST(FlightFolder, CameraFileErrorsNameFileLineAndField) {
  const FlightCopy flight("camera-errors");
  // A frame list without the camera's block.
  flight.write("star_camera.csv", "frame,t_rx_s,file,exposure_s\n1,1.0,a.tiff,0.1\n");
  EXPECT_NE(error_of(flight.dir()).find("has no star_camera: block"), std::string::npos)
      << error_of(flight.dir());
  flight.write("flight.yaml", example_flight_yaml() + kCameraBlock);
  flight.write("star_camera.csv", "frame,t_rx_s,file\n1,1.0,a.tiff\n");
  EXPECT_NE(error_of(flight.dir()).find("star_camera.csv:1: missing required column 'exposure_s'"),
            std::string::npos)
      << error_of(flight.dir());
  flight.write("star_camera.csv", "frame,t_rx_s,file,exposure_s\n");

  // The block's fields: each bad one named with its line.
  const std::string base = example_flight_yaml();
  const auto line_of_block = std::count(base.begin(), base.end(), '\n') + 1;
  auto error_with = [&](const std::string& block) {
    flight.write("flight.yaml", base + "star_camera:\n" + block);
    return error_of(flight.dir());
  };
  auto expect_error = [&](const std::string& block, const std::string& message) {
    const auto error = error_with(block);
    EXPECT_NE(error.find(message), std::string::npos) << block << " -> " << error;
    EXPECT_NE(error.find("flight.yaml:"), std::string::npos) << error;
  };
  expect_error("  q_body_from_camera: [0, 0, 0, 0]\n",
               "'star_camera.q_body_from_camera' is a zero quaternion");
  expect_error("  q_body_from_camera: [1, .nan, 0, 0]\n",
               "'star_camera.q_body_from_camera[1]' must be a finite number");
  expect_error("  q_body_from_camera: [1, 0, 0]\n", "must be a list of 4 numbers [w, x, y, z]");
  expect_error("  fov_deg: 10\n", "missing required field 'star_camera.q_body_from_camera'");
  expect_error("  q_body_from_camera: [1, 0, 0, 0]\n  pixel_size_um: 6.9\n",
               "give pixel_size_um and focal_length_mm together, or neither");
  expect_error(
      "  q_body_from_camera: [1, 0, 0, 0]\n  pixel_size_um: 6.9\n  focal_length_mm: 35\n"
      "  fov_deg: 11\n",
      "not both");
  expect_error("  q_body_from_camera: [1, 0, 0, 0]\n  fov_min_deg: 20\n  fov_max_deg: 5\n",
               "0 < fov_min_deg < fov_max_deg < 180, got 20 .. 5");
  expect_error("  q_body_from_camera: [1, 0, 0, 0]\n  focal_length_mm: -35\n  pixel_size_um: 6\n",
               "'star_camera.focal_length_mm' must be a positive number");
  expect_error("  q_body_from_camera: [1, 0, 0, 0]\n  distortion_k1: x\n",
               "field 'star_camera.distortion_k1' must be a number, got 'x'");
  // The line of the bad quaternion is the block's second line.
  EXPECT_NE(error_with("  q_body_from_camera: [0, 0, 0, 0]\n")
                .find(fmt::format("flight.yaml:{}:", line_of_block + 1)),
            std::string::npos)
      << error_with("  q_body_from_camera: [0, 0, 0, 0]\n");
}

TEST(FlightFolder, CameraBlockRoundTripsThroughFlightMetaWrite) {
  const FlightCopy flight("camera-roundtrip");
  // Not normalised in the file: the reader normalises.
  flight.write("flight.yaml", example_flight_yaml() +
                                  "star_camera:\n  q_body_from_camera: [2, 0, 0, 2]\n"
                                  "  pixel_size_um: 6.9\n  focal_length_mm: 34.87\n"
                                  "  distortion_k1: -0.0123\n");
  harness::RecordingContext context;
  const auto first = harness::product<FlightMeta>(read_folder(flight.dir(), context), "meta");
  ASSERT_TRUE(first.star_camera.has_value());
  const auto& c = *first.star_camera;
  EXPECT_DOUBLE_EQ(c.q_body_from_camera[0], std::sqrt(0.5));
  EXPECT_DOUBLE_EQ(c.q_body_from_camera[3], std::sqrt(0.5));
  EXPECT_EQ(c.q_body_from_camera[1], 0);
  EXPECT_EQ(c.pixel_size_um, 6.9);
  EXPECT_EQ(c.focal_length_mm, 34.87);
  EXPECT_EQ(c.distortion_k1, -0.0123);
  EXPECT_EQ(c.fov_min_deg, 5);  // the defaults
  EXPECT_EQ(c.fov_max_deg, 20);
  // Written back and read again: the same values, bit for bit.
  std::ostringstream text;
  first.write(text);
  flight.write("flight.yaml", text.str());
  const auto second = harness::product<FlightMeta>(read_folder(flight.dir(), context), "meta");
  ASSERT_TRUE(second.star_camera.has_value());
  const auto& d = *second.star_camera;
  for (std::size_t k = 0; k < 4; ++k)
    EXPECT_DOUBLE_EQ(d.q_body_from_camera[k], c.q_body_from_camera[k]) << k;
  EXPECT_EQ(d.pixel_size_um, c.pixel_size_um);
  EXPECT_EQ(d.focal_length_mm, c.focal_length_mm);
  EXPECT_EQ(d.fov_deg, c.fov_deg);
  EXPECT_EQ(d.fov_min_deg, c.fov_min_deg);
  EXPECT_EQ(d.fov_max_deg, c.fov_max_deg);
  EXPECT_EQ(d.distortion_k1, c.distortion_k1);
  // And a field of view with a range, no focal length.
  flight.write("flight.yaml", example_flight_yaml() +
                                  "star_camera:\n  q_body_from_camera: [1, 0, 0, 0]\n"
                                  "  fov_deg: 11.43\n  fov_min_deg: 10\n  fov_max_deg: 13\n");
  const auto third = harness::product<FlightMeta>(read_folder(flight.dir(), context), "meta");
  std::ostringstream again;
  third.write(again);
  flight.write("flight.yaml", again.str());
  const auto fourth = harness::product<FlightMeta>(read_folder(flight.dir(), context), "meta");
  EXPECT_EQ(fourth.star_camera->fov_deg, 11.43);
  EXPECT_EQ(fourth.star_camera->fov_min_deg, 10);
  EXPECT_EQ(fourth.star_camera->fov_max_deg, 13);
  EXPECT_FALSE(fourth.star_camera->pixel_size_um.has_value());
  EXPECT_FALSE(fourth.star_camera->distortion_k1.has_value());
}

TEST(FlightFolder, AFolderWithoutACameraGivesAnEmptyFrameList) {
  const FlightCopy flight("no-camera");
  harness::RecordingContext context;
  const auto products = read_folder(flight.dir(), context);
  const auto& frames = harness::product<CameraFrames>(products, "camera_frames");
  EXPECT_EQ(frames.rows(), 0U);
  EXPECT_EQ(frames.metadata.at("camera"), "none");
  EXPECT_EQ(CameraFrames::kind_schema().problems_of(frames), std::vector<std::string>{});
  EXPECT_FALSE(harness::product<FlightMeta>(products, "meta").star_camera.has_value());
}
