// Both instruments end to end through the pipelines: poker-flat-1978.yaml reduces the simulated
// 1978 flight from its raw detector stream (and, with select.from=list, from its pulse list)
// and compares the star sensor with the magnetometer; reduce-flight.yaml reduces a flight
// folder from star_detector.f32 when it has one, else from star_pulses.csv, and runs
// unchanged on a folder without star data (tests/data/example-flight). The simulator's truth
// (the scenario's star-sensor attitude, physics.md sec. 5) scores the star sensor's results
// to the bounds, and the thesis's values sit in the comparison.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>

#include "harness.hpp"
#include "larmor/csv.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/units.hpp"
#include "pipeline.hpp"
#include "runner.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

const fs::path kPipelines = fs::path(LARMOR_SOURCE_DIR) / "pipelines";

fs::path temp_path(const std::string& name) {
  return fs::temp_directory_path() / ("larmor-star-" + name + "-" + std::to_string(::getpid()));
}

// Runs a pipeline with overrides into a fresh folder and returns that folder.
fs::path run(const std::string& pipeline,
             const std::vector<std::string>& overrides,
             const std::string& name) {
  const auto run = harness::run_pipeline_file(kPipelines / pipeline, overrides, "star-" + name);
  EXPECT_TRUE(run.result.ok) << run.result.failed_stage << ": " << run.result.message;
  return run.folder;
}

std::string log_of(const fs::path& folder) {
  std::ifstream in(folder / "larmor.log");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

double number(const std::string& text) {
  return text.empty() ? std::nan("") : std::stod(text);
}

// A CSV product of a run folder, its rows by column name.
class CsvTable {
 public:
  explicit CsvTable(const fs::path& file) : doc_(read_csv(file)) {}
  [[nodiscard]] std::size_t rows() const { return doc_.rows.size(); }
  [[nodiscard]] const std::string& text(std::size_t row, const std::string& column) const {
    return doc_.rows.at(row).fields.at(doc_.require_column(column));
  }
  [[nodiscard]] double value(std::size_t row, const std::string& column) const {
    return number(text(row, column));
  }
  // Rows whose `quantity` is `name` at `t_s` (NaN: untimed), optionally from one source column.
  [[nodiscard]] std::vector<std::size_t> find(const std::string& name,
                                              double t_s,
                                              const std::string& source_column = "",
                                              const std::string& source = "") const {
    std::vector<std::size_t> out;
    for (std::size_t r = 0; r < rows(); ++r) {
      if (text(r, "quantity") != name) continue;
      const double t = value(r, "t_s");
      if (std::isnan(t_s) ? !std::isnan(t) : !(std::abs(t - t_s) < 1e-6)) continue;
      if (!source_column.empty() && text(r, source_column) != source) continue;
      out.push_back(r);
    }
    return out;
  }

 private:
  CsvDocument doc_;
};

// The comparison row of a quantity at a time whose magnetometer side is `magnetometer_source`.
std::optional<std::size_t> comparison_row(const CsvTable& comparison,
                                          const std::string& quantity,
                                          double t_s,
                                          const std::string& magnetometer_source) {
  const auto rows = comparison.find(quantity, t_s, "magnetometer_source", magnetometer_source);
  if (rows.size() != 1) {
    ADD_FAILURE() << quantity << " at " << t_s << " from " << magnetometer_source << ": "
                  << rows.size() << " comparison rows";
    return std::nullopt;
  }
  return rows.front();
}

const std::string kAttitude = "starsensor.attitude";

// The star sensor's results in the comparison against truth, to the bounds (each
// error also within three of its reported sigmas).
void expect_star_attitude_within_the_bounds(const CsvTable& comparison, const std::string& what) {
  struct Bound {
    std::string quantity;
    double t_s, bound;
    std::string magnetometer_source;
  };
  const double untimed = std::nan("");
  for (const auto& b : std::vector<Bound>{
           {"omega_c", untimed, 0.0005, "magnetometer.coning_center"},
           {"rho_0", untimed, 0.002, "magnetometer.coning_fit"},
           {"CRA", 200, 0.05, "magnetometer.spin_phase"},
           {"SRA", 200, 0.05, "magnetometer.spin_phase"},
           {"CRA_plus_SRA", 200, 0.002, "magnetometer.spin_phase"},
           {"omega_s", 200, 0.001, "magnetometer.spin_phase"},
           {"RA_C", 90, 0.005 / std::cos(73.3 * units::degree), "magnetometer.coning_center"},
           {"DE_C", 90, 0.005, "magnetometer.coning_center"}}) {
    const auto row = comparison_row(comparison, b.quantity, b.t_s, b.magnetometer_source);
    if (!row) continue;
    EXPECT_EQ(comparison.text(*row, "starsensor_source"), kAttitude) << what << b.quantity;
    EXPECT_EQ(comparison.text(*row, "starsensor_status"), "measured") << what << b.quantity;
    const double value = comparison.value(*row, "starsensor_value");
    const double truth = comparison.value(*row, "truth");
    const double sigma = comparison.value(*row, "starsensor_sigma");
    const double error = std::remainder(value - truth, 360.0);
    std::cout << what << b.quantity << (std::isnan(b.t_s) ? "" : "(" + std::to_string(b.t_s) + ")")
              << ": star sensor error " << error << " (sigma " << sigma << ", bound " << b.bound
              << "); magnetometer - star sensor "
              << comparison.value(*row, "magnetometer_minus_starsensor") << " = "
              << comparison.value(*row, "difference_in_sigmas") << " sigma\n";
    EXPECT_LE(std::abs(error), b.bound) << what << b.quantity;
    EXPECT_LE(std::abs(error), 3 * sigma) << what << b.quantity << " beyond 3 sigma";
  }
}

// starsensor.select_pulses alone: which branch each setting takes.
std::shared_ptr<TimedStarPulses> pulses_at(std::vector<double> t) {
  auto table = std::make_shared<TimedStarPulses>();
  const auto n = t.size();
  table->set(TimedStarPulses::t_s, std::move(t))
      .set(TimedStarPulses::sigma_t_s, std::vector<double>(n, 1e-5))
      .set(TimedStarPulses::amplitude, std::vector<double>(n, 1e-4));
  return table;
}

std::pair<std::vector<double>, std::string> select(std::shared_ptr<const Product> detected,
                                                   std::shared_ptr<const Product> listed,
                                                   const std::string& from) {
  harness::RecordingContext context;
  const auto out = harness::run_stage("starsensor.select_pulses", {{"from", from}},
                                      {{"detected", detected}, {"listed", listed}}, context);
  const auto& chosen = harness::product<TimedStarPulses>(out, "pulses");
  const auto t = chosen[TimedStarPulses::t_s];
  return {{t.begin(), t.end()}, context.text()};
}

TEST(SelectPulses, AutoTakesTheRawStreamWhenItHasPulsesElseTheList) {
  const auto raw = pulses_at({100.0, 100.2, 100.4});
  const auto list = pulses_at({100.1, 100.3});
  const auto none = pulses_at({});
  EXPECT_EQ(select(raw, list, "auto").first, (std::vector<double>{100.0, 100.2, 100.4}));
  EXPECT_EQ(select(none, list, "auto").first, (std::vector<double>{100.1, 100.3}));
  EXPECT_EQ(select(raw, list, "list").first, (std::vector<double>{100.1, 100.3}));
  EXPECT_EQ(select(none, list, "raw").first, std::vector<double>{});
  const auto [empty, log] = select(none, none, "auto");
  EXPECT_TRUE(empty.empty());
  EXPECT_NE(log.find("no star data"), std::string::npos) << log;
  // A chosen branch without pulses beside one with pulses is worth a warning, not an error.
  EXPECT_NE(select(none, list, "raw")
                .second.find("the raw stream has no pulses, the other "
                             "source has 2"),
            std::string::npos);
  EXPECT_NE(select(raw, list, "auto").second.find("3 pulses detected in the raw stream"),
            std::string::npos);
}

TEST(StarSensorPipeline, PokerFlatReducesBothInstrumentsAndComparesThem) {
  const auto folder = run("poker-flat-1978.yaml", {}, "poker-flat");
  // The raw stream and the truth per transit stay out of the run folder.
  EXPECT_FALSE(fs::exists(folder / "flight.truth_stars.csv"));
  EXPECT_FALSE(fs::exists(folder / "flight.detector.yaml"));
  EXPECT_FALSE(fs::exists(folder / "flight.detector.csv"));
  EXPECT_TRUE(fs::exists(folder / "attitude.parameters.csv"));
  EXPECT_TRUE(fs::exists(folder / "summary.summary.csv"));
  const auto log = log_of(folder);
  EXPECT_NE(log.find("pulses detected in the raw stream"), std::string::npos) << log;

  const CsvTable comparison(folder / "summary.comparison.csv");
  ASSERT_GT(comparison.rows(), 8U);
  expect_star_attitude_within_the_bounds(comparison, "raw stream: ");
  // The thesis's two values beside each pair (physics.md sec. 5).
  if (const auto row =
          comparison_row(comparison, "omega_c", std::nan(""), "magnetometer.coning_center")) {
    EXPECT_DOUBLE_EQ(comparison.value(*row, "reference_magnetometer"), 44.25);
    EXPECT_DOUBLE_EQ(comparison.value(*row, "reference_starsensor"), 44.32);
  }
  if (const auto row = comparison_row(comparison, "CRA", 200, "magnetometer.spin_phase")) {
    EXPECT_DOUBLE_EQ(comparison.value(*row, "reference_magnetometer"), 345.32);
    EXPECT_DOUBLE_EQ(comparison.value(*row, "reference_starsensor"), 348.29);
  }

  // Delta phi_c with the star sensor's spin phase follows the truth over the sheets; the
  // magnetometer-only one loses their slow part (physics.md sec. 4.5).
  for (double t : {95.0, 170.0, 220.0}) {
    const auto row = comparison_row(comparison, "Delta_phi_c", t, "magnetometer.spin_phase");
    if (!row) continue;
    EXPECT_EQ(comparison.text(*row, "starsensor_source"), "starsensor.star_spin_phase");
    const double star_error =
        comparison.value(*row, "starsensor_value") - comparison.value(*row, "truth");
    const double magnetometer_error =
        comparison.value(*row, "magnetometer_value") - comparison.value(*row, "truth");
    std::cout << "Delta phi_c(" << t << " s): star spin phase error " << star_error
              << " deg, magnetometer only " << magnetometer_error << " deg\n";
    EXPECT_LE(std::abs(star_error), 0.01) << t;
  }
  const CsvTable star_spin(folder / "star_spin.star_spin_phase.csv");
  EXPECT_GT(star_spin.rows(), 1000U);

  // The scores of detection and identification are in the summary.
  const CsvTable summary(folder / "summary.summary.csv");
  std::size_t star_rows = 0;
  for (std::size_t r = 0; r < summary.rows(); ++r)
    if (summary.text(r, "source").rfind("starsensor.", 0) == 0) ++star_rows;
  EXPECT_GT(star_rows, 10U);
  fs::remove_all(folder);
}

TEST(StarSensorPipeline, PokerFlatFromThePulseListAlone) {
  const auto folder = run("poker-flat-1978.yaml", {"select.from=list"}, "poker-flat-list");
  const auto log = log_of(folder);
  EXPECT_NE(log.find("pulses of the pulse list"), std::string::npos) << log;
  const CsvTable comparison(folder / "summary.comparison.csv");
  expect_star_attitude_within_the_bounds(comparison, "pulse list: ");
  fs::remove_all(folder);
}

TEST(StarSensorPipeline, ReduceFlightRunsUnchangedWithoutStarData) {
  const auto folder = run("reduce-flight.yaml", {}, "reduce-example");
  const auto log = log_of(folder);
  EXPECT_NE(log.find("no star data"), std::string::npos) << log;
  const CsvTable comparison(folder / "summary.comparison.csv");
  // Every star-sensor quantity is undetermined; the magnetometer's stand.
  ASSERT_GT(comparison.rows(), 0U);
  for (std::size_t r = 0; r < comparison.rows(); ++r) {
    EXPECT_EQ(comparison.text(r, "starsensor_status"), "undetermined")
        << comparison.text(r, "quantity");
    EXPECT_TRUE(std::isnan(comparison.value(r, "magnetometer_minus_starsensor")));
    EXPECT_TRUE(std::isnan(comparison.value(r, "reference_starsensor")));  // no reference file
  }
  EXPECT_EQ(CsvTable(folder / "star_spin.star_spin_phase.csv").rows(), 0U);
  fs::remove_all(folder);
}

TEST(StarSensorPipeline, ReduceFlightTakesTheRawStreamWhenPresentElseTheList) {
  // A simulated 1978 flight folder (simulate-1978.yaml), then the same without its raw stream.
  const auto with_stream = temp_path("flight-folder");
  fs::remove_all(with_stream);
  const auto simulation =
      run("simulate-1978.yaml", {"sim.output_folder=" + with_stream.string()}, "simulate");
  fs::remove_all(simulation);
  ASSERT_TRUE(fs::exists(with_stream / "star_detector.f32"));
  ASSERT_TRUE(fs::exists(with_stream / "star_pulses.csv"));
  const auto list_only = temp_path("flight-folder-list");
  fs::remove_all(list_only);
  fs::create_directories(list_only);
  for (const auto& entry : fs::directory_iterator(with_stream))
    if (entry.path().filename() != "star_detector.f32")
      fs::copy(entry.path(), list_only / entry.path().filename());

  const auto raw = run("reduce-flight.yaml", {"flight.path=" + with_stream.string()}, "rf-raw");
  EXPECT_NE(log_of(raw).find("pulses detected in the raw stream"), std::string::npos);
  const auto list = run("reduce-flight.yaml", {"flight.path=" + list_only.string()}, "rf-list");
  EXPECT_NE(log_of(list).find("pulses of the pulse list"), std::string::npos) << log_of(list);
  // --set picks the list even where the raw stream is present.
  const auto picked = run("reduce-flight.yaml",
                          {"flight.path=" + with_stream.string(), "select.from=list"}, "rf-pick");
  EXPECT_NE(log_of(picked).find("from: list"), std::string::npos);
  for (const auto& folder : {raw, list, picked}) {
    const CsvTable comparison(folder / "summary.comparison.csv");
    if (const auto row =
            comparison_row(comparison, "CRA_plus_SRA", 200, "magnetometer.spin_phase")) {
      const double error = std::remainder(
          comparison.value(*row, "starsensor_value") - comparison.value(*row, "truth"), 360.0);
      EXPECT_LE(std::abs(error), 0.002) << folder;
    }
    fs::remove_all(folder);
  }
  fs::remove_all(with_stream);
  fs::remove_all(list_only);
}

}  // namespace
