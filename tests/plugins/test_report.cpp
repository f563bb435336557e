// report.summary: truth derived from the simulator's per-spin table, the reduced values and
// the thesis's, and their differences, on the example flight's truth with reduced tables
// offset by known amounts.

#include <gtest/gtest.h>

#include <cmath>

#include "harness.hpp"
#include "larmor/flight/flight.hpp"

using namespace larmor;

namespace {

std::shared_ptr<Table> one_row(const std::vector<std::pair<std::string, double>>& cells) {
  auto table = std::make_shared<Table>();
  for (const auto& [name, value] : cells) table->add_column(name, "", std::vector<double>{value});
  return table;
}

struct SummaryRows {
  std::map<std::string, std::array<std::string, 5>> by_quantity;  // truth reduced thesis diffs
};

SummaryRows run_summary(const harness::Products& inputs) {
  harness::RecordingContext context;
  const auto out = harness::run_stage("report.summary", {}, inputs, context);
  const auto& table = harness::product<Table>(out, "summary");
  SummaryRows rows;
  for (std::size_t i = 0; i < table.rows(); ++i)
    rows.by_quantity[table.strings("quantity")[i]] = {
        table.strings("truth")[i], table.strings("reduced")[i], table.strings("thesis")[i],
        table.strings("reduced_minus_truth")[i], table.strings("thesis_minus_truth")[i]};
  return rows;
}

TEST(Summary, TruthComesFromTheSimulatorTableAndDifferencesAreReducedMinusTruth) {
  harness::RecordingContext context;
  const auto flight = harness::run_stage("telemetry.flight_folder",
                                         {{"path", LARMOR_EXAMPLE_FLIGHT_DIR}}, {}, context);
  const auto& truth = harness::product<Table>(flight, "truth_spins");
  // The example flight's attitude is the 1978 star-sensor one (physics.md sec. 5): omega_c
  // 44.32 deg/s, rho = 0.22 + 7.4e-5 t deg, omega_s = 847.97 - 4.6e-4 (t - 200) deg/s.
  const double t_ref = 200;
  auto per_spin = std::make_shared<PerSpinField>();
  per_spin->add_column(
      "spin", "",
      std::vector<std::int64_t>(truth.integers("spin").begin(), truth.integers("spin").end()));
  std::vector<double> Bg(truth.doubles("Bg_mid_nT").begin(), truth.doubles("Bg_mid_nT").end());
  std::vector<double> theta(truth.doubles("theta_mid_deg").begin(),
                            truth.doubles("theta_mid_deg").end());
  for (std::size_t i = 0; i < Bg.size(); ++i) {
    Bg[i] += (i % 2 == 0 ? 1.0 : -1.0);  // RMS error exactly 1 nT
    theta[i] += 0.02;                    // and 0.02 deg
  }
  per_spin->add_column("Bg_nT", "nT", Bg).add_column("theta_deg", "deg", theta);

  const auto rows =
      run_summary({{"per_spin", per_spin},
                   {"truth_spins", flight.at("truth_spins")},
                   {"coning", one_row({{"rho_deg", 0.22}})},
                   {"center", one_row({{"omega_c_deg_per_s", 44.33}})},  // BRIDGE (a2)
                   {"spin_fit", one_row({{"omega_s_a0_deg_per_s", 847.97 + 4.6e-4 * t_ref},
                                         {"omega_s_a1_deg_per_s2", -4.6e-4}})}});
  auto number = [](const std::string& text) { return std::stod(text); };
  const auto& omega_c = rows.by_quantity.at("omega_c");
  EXPECT_NEAR(number(omega_c[0]), 44.32, 1e-3);
  EXPECT_NEAR(number(omega_c[3]), 0.01, 1e-3);
  EXPECT_NEAR(number(omega_c[4]), 44.25 - 44.32, 1e-3);
  EXPECT_NEAR(number(rows.by_quantity.at("rho(0 s)")[0]), 0.22, 1e-4);
  EXPECT_NEAR(number(rows.by_quantity.at("rho rate")[0]), 7.4e-5, 2e-6);
  EXPECT_NEAR(number(rows.by_quantity.at("omega_s(200 s)")[0]), 847.97, 1e-3);
  EXPECT_LT(number(rows.by_quantity.at("max |omega_s fit - truth| over 100-450 s")[1]), 1e-3);
  EXPECT_NEAR(number(rows.by_quantity.at("CRA(200 s)")[0]), 348.29, 1e-3);
  EXPECT_NEAR(number(rows.by_quantity.at("SRA(200 s)")[0]), 135.72, 1e-3);
  EXPECT_NEAR(number(rows.by_quantity.at("RA of C (200 s)")[0]), 243.75 - 1.72e-4 * t_ref, 1e-4);
  EXPECT_NEAR(number(rows.by_quantity.at("DE of C (200 s)")[0]), 73.30 - 1.49e-4 * t_ref, 1e-4);
  EXPECT_NEAR(number(rows.by_quantity.at("per-spin Bg RMS error vs midpoint truth")[1]), 1.0, 1e-9);
  EXPECT_NEAR(number(rows.by_quantity.at("per-spin theta RMS error vs midpoint truth")[1]), 0.02,
              1e-9);
  // Not reduced here: the row keeps truth and thesis and leaves the reduced value empty.
  EXPECT_TRUE(rows.by_quantity.at("CRA(200 s)")[1].empty());
  EXPECT_NEAR(number(rows.by_quantity.at("CRA(200 s)")[4]), 345.32 - 348.29, 1e-3);
}

TEST(Summary, WithoutTruthKeepsReducedAndThesisValues) {
  auto per_spin = std::make_shared<PerSpinField>();
  per_spin->add_column("spin", "", std::vector<std::int64_t>{0, 1})
      .add_column("Bg_nT", "nT", std::vector<double>{1, 2})
      .add_column("theta_deg", "deg", std::vector<double>{1, 2});
  const auto rows = run_summary({{"per_spin", per_spin},
                                 {"truth_spins", std::make_shared<Table>()},
                                 {"center", one_row({{"RA_deg", 359.0}, {"DE_deg", 75.0}})}});
  const auto& ra = rows.by_quantity.at("RA of C (200 s)");
  EXPECT_TRUE(ra[0].empty());
  EXPECT_EQ(ra[1], "359");
  EXPECT_EQ(ra[2], "251.84");
  EXPECT_EQ(rows.by_quantity.count("per-spin Bg RMS error vs midpoint truth"), 0U);
}

}  // namespace
