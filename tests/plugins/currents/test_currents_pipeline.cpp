// The sheet inversion on the simulated flights, against the targets (truth from the
// simulator's sheets): the 1978 main job with the sheet stages (pipelines/poker-flat-1978-
// sheets.yaml: star-sensor path J within 10 %, entry and exit within 2 s; the magnetometer-only
// values are printed beside them) and the large-scale sheet (pipelines/large-scale-sheet-1978.yaml:
// star-sensor path J within 25 %; the magnetometer-only path loses it into omega_s).

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>

#include "harness.hpp"
#include "larmor/csv.hpp"
#include "pipeline.hpp"
#include "runner.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

const fs::path kPipelines = fs::path(LARMOR_SOURCE_DIR) / "pipelines";

fs::path run(const std::string& pipeline, const std::string& name) {
  const auto run = harness::run_pipeline_file(kPipelines / pipeline, {}, name);
  EXPECT_TRUE(run.result.ok) << run.result.failed_stage << ": " << run.result.message;
  return run.folder;
}

double number(const std::map<std::string, std::string>& row, const std::string& column) {
  const auto& text = row.at(column);
  return text.empty() ? std::nan("") : std::stod(text);
}

// The score of the true sheet `truth_row` from `source`.
std::map<std::string, std::string> score(const fs::path& folder,
                                         const std::string& source,
                                         int truth_row) {
  for (const auto& row : harness::csv_rows(folder / "sheet_scores.scores.csv"))
    if (row.at("source") == source && std::stoi(row.at("truth_row")) == truth_row) return row;
  ADD_FAILURE() << "no score of " << source << " for true sheet " << truth_row;
  return {};
}

void print(const std::map<std::string, std::string>& row) {
  std::cout << row.at("source") << " true " << row.at("true_t_enter_s") << "-"
            << row.at("true_t_exit_s") << " s J " << row.at("true_J_A_per_m2") << ": found "
            << row.at("t_enter_s") << "-" << row.at("t_exit_s") << " s J " << row.at("J_A_per_m2")
            << " +- " << row.at("sigma_J_A_per_m2") << " (" << row.at("J_error_percent")
            << " %), entry " << row.at("entry_error_s") << " s, exit " << row.at("exit_error_s")
            << " s\n";
}

}  // namespace

TEST(CurrentsPipeline, The1978SheetsFromTheStarSensorPathAreWithinTheTargets) {
  const auto folder = run("poker-flat-1978.yaml", "sheets-1978");
  for (int sheet : {0, 1}) {
    const auto star = score(folder, "star_sensor", sheet);
    const auto magnetometer = score(folder, "magnetometer", sheet);
    if (star.empty() || magnetometer.empty()) continue;
    print(star);
    print(magnetometer);
    EXPECT_LT(std::abs(number(star, "J_error_percent")), 10.0) << "sheet " << sheet;
    EXPECT_LT(std::abs(number(star, "entry_error_s")), 2.0) << "sheet " << sheet;
    EXPECT_LT(std::abs(number(star, "exit_error_s")), 2.0) << "sheet " << sheet;
    EXPECT_GT(number(star, "sigma_J_A_per_m2"), 0.0);
    // The magnetometer-only path finds a current of the right sign in each sheet.
    EXPECT_GT(number(magnetometer, "J_ratio"), 0.0) << "sheet " << sheet;
  }
}

TEST(CurrentsPipeline, TheLargeScaleSheetIsSeenWithTheStarSensorAndLostWithoutIt) {
  const auto folder = run("large-scale-sheet-1978.yaml", "sheets-large");
  const auto star = score(folder, "star_sensor", 0);
  const auto magnetometer = score(folder, "magnetometer", 0);
  if (star.empty() || magnetometer.empty()) return;
  print(star);
  print(magnetometer);
  EXPECT_LT(std::abs(number(star, "J_error_percent")), 25.0);
  // The thesis's finding: the magnetometer-only spin fit absorbs the large-scale current.
  EXPECT_LT(std::abs(number(magnetometer, "J_ratio")), 0.25);
  // ... into omega_s: the star sensor's omega_s minus the magnetometer fit's has the sign of the
  // sheet's dphi_c/dt early in the flight, where the sheet turns phi_c fastest.
  for (const auto& row : harness::csv_rows(folder / "sheet_scores.spin_absorption.csv")) {
    std::cout << "t " << row.at("t_s") << " s: absorbed " << row.at("omega_s_absorbed_deg_per_s")
              << " deg/s, the sheet's dphi_c/dt " << row.at("sheet_dphi_c_dt_deg_per_s")
              << " deg/s\n";
    if (number(row, "t_s") <= 200) {
      EXPECT_LT(number(row, "omega_s_absorbed_deg_per_s"), 0.0);
      EXPECT_LT(number(row, "sheet_dphi_c_dt_deg_per_s"), 0.0);
    }
  }
}
