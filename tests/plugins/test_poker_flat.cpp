// The 1978 flight end to end (pipelines/poker-flat-1978.yaml): the simulated flight carries
// the star sensor's attitude as truth, and the magnetometer reduction must recover it to the
// acceptance bounds of the issue; the same pipeline on the rho = 3 deg scenario checks the
// Ceres coning fit where coning is large and slow; reduce-flight.yaml reduces a flight folder
// with bad telemetry rows.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>

#include "harness.hpp"
#include "larmor/csv.hpp"
#include "larmor/units.hpp"
#include "pipeline.hpp"
#include "runner.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

const fs::path kPipelines = fs::path(LARMOR_SOURCE_DIR) / "pipelines";
// The star sensor reports omega_c and C too: the magnetometer's rows are named by source.
const std::string kCenter = "magnetometer.coning_center";

// Runs a pipeline with overrides into a fresh folder and returns that folder.
fs::path run(const std::string& pipeline,
             const std::vector<std::string>& overrides,
             const std::string& name) {
  const auto run = harness::run_pipeline_file(kPipelines / pipeline, overrides, name);
  EXPECT_TRUE(run.result.ok) << run.result.failed_stage << ": " << run.result.message;
  return run.folder;
}

// summary.summary.csv: one row per quantity, time and source.
struct SummaryRow {
  double truth, value, reference, value_minus_truth;
};
class SummaryFile {
 public:
  explicit SummaryFile(const fs::path& folder) : doc_(read_csv(folder / "summary.summary.csv")) {}
  // The row of `quantity` at `t_s` (NaN: untimed) from `source`; with source "", its only
  // row. A missing or ambiguous row fails the test.
  [[nodiscard]] SummaryRow at(const std::string& quantity,
                              double t_s = std::nan(""),
                              const std::string& source = "") const {
    const auto column = [&](const char* name) { return doc_.require_column(name); };
    const auto number = [](const std::string& text) {
      return text.empty() ? std::nan("") : std::stod(text);
    };
    std::vector<SummaryRow> found;
    for (const auto& row : doc_.rows) {
      const double t = number(row.fields[column("t_s")]);
      const auto& from = row.fields[column("source")];
      if (row.fields[column("quantity")] != quantity) continue;
      if (std::isnan(t_s) ? !std::isnan(t) : !(std::abs(t - t_s) < 1e-6)) continue;
      if (!source.empty() && from != source) continue;
      found.push_back({number(row.fields[column("truth")]), number(row.fields[column("value")]),
                       number(row.fields[column("reference")]),
                       number(row.fields[column("value_minus_truth")])});
    }
    if (found.size() != 1)
      throw std::runtime_error(quantity + ": " + std::to_string(found.size()) + " summary rows");
    return found.front();
  }
  void print() const {
    for (const auto& row : doc_.rows) {
      for (const auto& field : row.fields) std::cout << field << ",";
      std::cout << "\n";
    }
  }

 private:
  CsvDocument doc_;
};

// One test, so the pipeline runs once per process (ctest runs each test in a process of its
// own, and the sanitizer build is slow); each bound is its own assertion with its message.
TEST(PokerFlat1978, ReductionRecoversTheStarSensorAttitudeWithinTheIssueBounds) {
  const auto folder = run("poker-flat-1978.yaml", {}, "poker-flat");
  const SummaryFile summary(folder);
  summary.print();

  EXPECT_NEAR(summary.at("omega_c", std::nan(""), kCenter).truth, 44.32,
              1e-6);  // truth is the star sensor's value
  EXPECT_LE(std::abs(summary.at("omega_c", std::nan(""), kCenter).value_minus_truth), 0.01)
      << "omega_c";
  EXPECT_LE(
      std::abs(summary.at("rho_0", std::nan(""), "magnetometer.coning_fit").value_minus_truth),
      0.01)
      << "rho";
  EXPECT_LE(summary.at("Bg_rms_vs_truth").value, 2.0);
  EXPECT_LE(summary.at("theta_rms_vs_truth").value, 0.03);
  EXPECT_LE(summary.at("omega_s_fit_max_error").value, 0.02);
  // The thesis's values, each at its own time (pipelines/references/thesis-1978.yaml).
  EXPECT_DOUBLE_EQ(summary.at("CRA", 200, "magnetometer.spin_phase").reference, 345.32);
  EXPECT_DOUBLE_EQ(summary.at("RA_C", 90, kCenter).reference, 251.84);

  // The thesis's magnetometer-only C was about 3 deg from the star sensor's; ours must do
  // no worse (the figure itself is reported in the closing note).
  using units::degree;
  const auto ra_row = summary.at("RA_C", 90, kCenter), de_row = summary.at("DE_C", 90, kCenter);
  const double ra = ra_row.value * degree, de = de_row.value * degree;
  const double ra0 = ra_row.truth * degree, de0 = de_row.truth * degree;
  const double cosine =
      std::sin(de) * std::sin(de0) + std::cos(de) * std::cos(de0) * std::cos(ra - ra0);
  const double center_error_deg = std::acos(std::min(1.0, cosine)) / degree;
  std::cout << "coning center error vs truth: " << center_error_deg << " deg\n";
  EXPECT_LT(center_error_deg, 3.0);

  // 95-170 s: current into the ionosphere (J < 0); 170-220 s: out of it. In the conventions
  // of physics.md the first lowers phi_c and the second raises it (the exact forward model's
  // truth changes by -0.54 and +0.24 deg); the polynomial spin fit absorbs part of each.
  const auto doc = read_csv(folder / "spin.spin_phase.csv");
  const auto t_col = doc.require_column("t_max_s");
  const auto phi_col = doc.require_column("delta_phi_c_corrected_deg");
  const auto at = [&](double t) {
    double best = 1e9, value = 0;
    for (const auto& r : doc.rows)
      if (std::abs(std::stod(r.fields[t_col]) - t) < best) {
        best = std::abs(std::stod(r.fields[t_col]) - t);
        value = std::stod(r.fields[phi_col]);
      }
    return value;
  };
  const double first = at(170) - at(95), second = at(220) - at(170);
  std::cout << "Delta phi_c over 95-170 s: " << first << " deg; over 170-220 s: " << second
            << " deg\n";
  EXPECT_LT(first, -0.1);
  EXPECT_GT(second, 0.1);
  fs::remove_all(folder);
}

TEST(Rice1984Scenario, CeresConingFitRecoversLargeSlowConing) {
  const auto folder =
      run("poker-flat-1978.yaml",
          {"scenario.scenario=" + (kPipelines / "scenarios/rice-rho3.yaml").string(),
           "flight.scenario=" + (kPipelines / "scenarios/rice-rho3.yaml").string()},
          "rice");
  const SummaryFile summary(folder);
  const auto omega_c = summary.at("omega_c", std::nan(""), kCenter);
  const auto rho = summary.at("rho_0", std::nan(""), "magnetometer.coning_fit");
  std::cout << "rho = 3 deg scenario: omega_c error " << omega_c.value_minus_truth
            << " deg/s, rho error " << rho.value_minus_truth << " deg\n";
  EXPECT_NEAR(omega_c.truth, 9.0, 1e-6);
  EXPECT_NEAR(rho.truth, 3.0, 1e-6);
  EXPECT_LE(std::abs(omega_c.value_minus_truth), 0.1);
  EXPECT_LE(std::abs(rho.value_minus_truth), 0.05);
  fs::remove_all(folder);
}

TEST(ReduceFlight, BadTelemetryRowsAreExcludedAndTheFlightStillReduces) {
  // The example flight holds a dropout, a duplicated row, a corrupted count and an
  // unreadable row (tests/data/example-flight/truth_params.yaml lists them).
  const auto folder = run("reduce-flight.yaml", {}, "reduce-flight");
  std::ifstream log(folder / "larmor.log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("146 spins read, 144 usable, 2 flagged"), std::string::npos) << text;
  EXPECT_NE(text.find("duplicated spin"), std::string::npos);
  const SummaryFile summary(folder);
  EXPECT_LE(summary.at("Bg_rms_vs_truth").value, 2.0);
  EXPECT_LE(std::abs(summary.at("omega_c", std::nan(""), kCenter).value_minus_truth), 0.05);
  // reduce-flight.yaml names no reference file: no thesis column for a flight that is not 1978.
  EXPECT_TRUE(std::isnan(summary.at("omega_c", std::nan(""), kCenter).reference));
  fs::remove_all(folder);
}

}  // namespace
