// The report plugin: report.summary pairs any number of Quantities tables by quantity and time
// (hand-made tables with known values), takes reference values from a YAML file (the thesis's,
// and bad files with their file:line), and report.truth_quantities / report.per_spin_scores
// give the example flight's truth and scores (its attitude is the 1978 star-sensor one,
// physics.md sec. 5, with the per-spin values offset by known amounts).

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "harness.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

const fs::path kThesis =
    fs::path(LARMOR_EXAMPLE_FLIGHT_DIR).parent_path().parent_path().parent_path() /
    "pipelines/references/thesis-1978.yaml";

// One summary row as text-free numbers; NaN for an empty cell.
struct SummaryRow {
  std::string source, status, unit;
  double t_s, value, sigma, limit, truth, value_minus_truth, reference, reference_minus_truth;
};

std::vector<SummaryRow> rows_of(const Table& table) {
  std::vector<SummaryRow> rows;
  for (std::size_t i = 0; i < table.rows(); ++i)
    rows.push_back({table.strings("source")[i], table.strings("status")[i],
                    table.strings("unit")[i], table.doubles("t_s")[i], table.doubles("value")[i],
                    table.doubles("sigma")[i], table.doubles("limit")[i], table.doubles("truth")[i],
                    table.doubles("value_minus_truth")[i], table.doubles("reference")[i],
                    table.doubles("reference_minus_truth")[i]});
  return rows;
}

struct Summary {
  std::shared_ptr<const Table> table;
  std::vector<std::string> quantity;
  std::vector<SummaryRow> rows;
  // The rows of one quantity at one time (NaN: untimed), in output order.
  [[nodiscard]] std::vector<SummaryRow> at(const std::string& name, double t_s = no_value) const {
    std::vector<SummaryRow> out;
    for (std::size_t i = 0; i < rows.size(); ++i)
      if (quantity[i] == name &&
          (std::isnan(t_s) ? std::isnan(rows[i].t_s) : std::abs(rows[i].t_s - t_s) < 1e-9))
        out.push_back(rows[i]);
    return out;
  }
};

Summary run_summary(std::vector<std::shared_ptr<const Product>> tables,
                    const std::map<std::string, std::string>& params = {}) {
  harness::RecordingContext context;
  const auto out = harness::run_stage_with_lists("report.summary", params,
                                                 {{"quantities", std::move(tables)}}, context);
  Summary summary;
  summary.table = std::dynamic_pointer_cast<const Table>(out.at("summary"));
  const auto q = summary.table->strings("quantity");
  summary.quantity.assign(q.begin(), q.end());
  summary.rows = rows_of(*summary.table);
  return summary;
}

std::shared_ptr<Quantities> truth_rows() {
  QuantitiesBuilder truth("truth");
  for (auto [name, value, unit, t] :
       std::vector<std::tuple<std::string, double, std::string, double>>{
           {"omega_c", 44.32, "deg/s", no_value},
           {"CRA", 348.29, "deg", 200},
           {"RA_C", 1.0, "deg", 200},
           {"RA_C", 250.0, "deg", 90},
           {"rho_0", 0.22, "deg", no_value}}) {
    QuantityRow row;
    row.quantity = name;
    row.unit = unit;
    row.t_s = t;
    row.value = row.truth = value;
    truth.add(row);
  }
  return truth.build();
}

TEST(Summary, PairsTwoInstrumentsRowsOfOneQuantityAndTimeWithTruth) {
  auto magnetometer = QuantitiesBuilder("magnetometer.coning_center")
                          .measured("omega_c", 44.30, 0.01, "deg/s")
                          .measured("RA_C", 359.0, 0.5, "deg", 200)
                          .measured("CRA", 347.0, no_value, "deg", 200)
                          .measured("rho_0", 0.21, no_value, "deg")
                          .build();
  std::shared_ptr<Quantities> star_sensor;
  // A family that knows its own truth (a simulated instrument) gives it in the row.
  QuantityRow own;
  own.quantity = "rho_0";
  own.unit = "deg";
  own.value = 0.3;
  own.truth = 0.25;
  own.source = "star_sensor.kalman";
  star_sensor = QuantitiesBuilder("star_sensor.kalman")
                    .measured("omega_c", 44.325, 0.002, "deg/s")
                    .measured("RA_C", 2.0, 0.02, "deg", 200.0000001)  // same time
                    .add(own)
                    .build();
  const auto summary = run_summary({truth_rows(), magnetometer, star_sensor});
  const auto rho = summary.at("rho_0");
  ASSERT_EQ(rho.size(), 2U);
  EXPECT_DOUBLE_EQ(rho[0].truth, 0.22);  // the truth rows'
  EXPECT_DOUBLE_EQ(rho[1].truth, 0.25);  // the row's own
  EXPECT_NEAR(rho[1].value_minus_truth, 0.05, 1e-12);

  const auto omega_c = summary.at("omega_c");
  ASSERT_EQ(omega_c.size(), 2U);  // one row per instrument, truth in both
  EXPECT_EQ(omega_c[0].source, "magnetometer.coning_center");
  EXPECT_EQ(omega_c[1].source, "star_sensor.kalman");
  EXPECT_DOUBLE_EQ(omega_c[0].truth, 44.32);
  EXPECT_NEAR(omega_c[0].value_minus_truth, -0.02, 1e-12);
  EXPECT_NEAR(omega_c[1].value_minus_truth, 0.005, 1e-12);
  EXPECT_DOUBLE_EQ(omega_c[1].sigma, 0.002);
  EXPECT_EQ(omega_c[0].unit, "deg/s");

  // Angles are differenced across 0/360: 359 - 1 is -2 deg, 2 - 1 is +1 deg.
  const auto ra = summary.at("RA_C", 200);
  ASSERT_EQ(ra.size(), 2U);
  EXPECT_NEAR(ra[0].value_minus_truth, -2.0, 1e-9);
  EXPECT_NEAR(ra[1].value_minus_truth, 1.0, 1e-9);
  // Truth at another time is not paired with the 200 s values; alone it is left out.
  EXPECT_TRUE(summary.at("RA_C", 90).empty());
  // No reference file: no reference values.
  for (const auto& row : summary.rows) EXPECT_TRUE(std::isnan(row.reference));
  EXPECT_EQ(summary.table->metadata.at("reference"), "none");
  // Canonical order: omega_c before rho_0 before RA_C(90 s) before RA_C(200 s) before CRA.
  EXPECT_EQ(summary.quantity.front(), "omega_c");
  const auto first = [&](const std::string& name) {
    return std::find(summary.quantity.begin(), summary.quantity.end(), name) -
           summary.quantity.begin();
  };
  EXPECT_LT(first("rho_0"), first("RA_C"));
  EXPECT_LT(first("RA_C"), first("CRA"));
}

TEST(Summary, UpperLimitsAndUndeterminedShowTheirStatusNotNumbers) {
  auto coning = QuantitiesBuilder("magnetometer.coning_fit")
                    .upper_limit("rho_0", 0.05, "deg")
                    .undetermined("omega_theta", "deg/s")
                    .build();
  const auto summary = run_summary({truth_rows(), coning});
  const auto rho = summary.at("rho_0");
  ASSERT_EQ(rho.size(), 1U);
  EXPECT_EQ(rho[0].status, "upper_limit");
  EXPECT_DOUBLE_EQ(rho[0].limit, 0.05);
  EXPECT_TRUE(std::isnan(rho[0].value));
  EXPECT_TRUE(std::isnan(rho[0].value_minus_truth));
  EXPECT_DOUBLE_EQ(rho[0].truth, 0.22);
  const auto omega_theta = summary.at("omega_theta");
  ASSERT_EQ(omega_theta.size(), 1U);
  EXPECT_EQ(omega_theta[0].status, "undetermined");
  EXPECT_TRUE(std::isnan(omega_theta[0].value));
  EXPECT_TRUE(std::isnan(omega_theta[0].limit));
}

TEST(Summary, OneQuantityInTwoUnitsIsAnErrorNamingTheInput) {
  QuantityRow row;
  row.quantity = "my_family_count";
  row.unit = "s";
  row.value = 1;
  auto a = QuantitiesBuilder("a").add(row).build();
  row.unit = "min";
  auto b = QuantitiesBuilder("b").add(row).build();
  try {
    run_summary({a, b});
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("quantities[1]: my_family_count is in min"),
              std::string::npos)
        << e.what();
  }
}

TEST(Summary, ThesisReferenceValuesKeepTheirOwnTimes) {
  auto spin = QuantitiesBuilder("magnetometer.spin_phase")
                  .measured("CRA", 346.66, no_value, "deg", 200)
                  .measured("RA_C", 246.56, no_value, "deg", 200)
                  .build();
  const auto summary = run_summary({truth_rows(), spin}, {{"references", kThesis.string()}});
  const auto cra = summary.at("CRA", 200);
  ASSERT_EQ(cra.size(), 1U);
  EXPECT_DOUBLE_EQ(cra[0].reference, 345.32);
  EXPECT_NEAR(cra[0].reference_minus_truth, 345.32 - 348.29, 1e-9);
  EXPECT_NEAR(cra[0].value_minus_truth, 346.66 - 348.29, 1e-9);
  // The thesis's C is at 90 s (physics.md sec. 4.6): not beside the 200 s value.
  EXPECT_TRUE(std::isnan(summary.at("RA_C", 200)[0].reference));
  const auto ra_90 = summary.at("RA_C", 90);
  ASSERT_EQ(ra_90.size(), 1U);
  EXPECT_TRUE(ra_90[0].source.empty());  // nothing measured at 90 s
  EXPECT_TRUE(std::isnan(ra_90[0].value));
  EXPECT_DOUBLE_EQ(ra_90[0].truth, 250.0);
  EXPECT_DOUBLE_EQ(ra_90[0].reference, 251.84);
  EXPECT_NEAR(ra_90[0].reference_minus_truth, 251.84 - 250.0, 1e-9);
  // The thesis's omega_s is eq. 3-8 at 200 s; omega_c carries its sigma in the file.
  EXPECT_NEAR(summary.at("omega_s", 200)[0].reference, 848.079 - 0.5999e-3 * 200 + 0.24e-6 * 4e4,
              1e-9);
  EXPECT_DOUBLE_EQ(summary.at("omega_c")[0].reference, 44.25);
  EXPECT_NE(summary.table->metadata.at("reference").find("thesis-1978"), std::string::npos);
}

// The comparison: every summary input's rows of a quantity at a time, the magnetometer's
// beside the star sensor's.
struct ComparisonRow {
  std::string quantity, m_source, m_status, s_source, s_status, sigmas;
  double t_s, m_value, m_sigma, s_value, s_sigma, difference, sigma_difference, in_sigmas,
      reference_m, reference_s, truth;
};

std::vector<ComparisonRow> run_comparison(std::vector<std::shared_ptr<const Product>> tables,
                                          const std::map<std::string, std::string>& params = {}) {
  harness::RecordingContext context;
  const auto out = harness::run_stage_with_lists("report.summary", params,
                                                 {{"quantities", std::move(tables)}}, context);
  const auto& t = dynamic_cast<const Table&>(*out.at("comparison"));
  std::vector<ComparisonRow> rows;
  for (std::size_t i = 0; i < t.rows(); ++i)
    rows.push_back({t.strings("quantity")[i], t.strings("magnetometer_source")[i],
                    t.strings("magnetometer_status")[i], t.strings("starsensor_source")[i],
                    t.strings("starsensor_status")[i], t.strings("sigmas")[i], t.doubles("t_s")[i],
                    t.doubles("magnetometer_value")[i], t.doubles("magnetometer_sigma")[i],
                    t.doubles("starsensor_value")[i], t.doubles("starsensor_sigma")[i],
                    t.doubles("magnetometer_minus_starsensor")[i], t.doubles("sigma_difference")[i],
                    t.doubles("difference_in_sigmas")[i], t.doubles("reference_magnetometer")[i],
                    t.doubles("reference_starsensor")[i], t.doubles("truth")[i]});
  return rows;
}

std::vector<ComparisonRow> rows_named(const std::vector<ComparisonRow>& rows,
                                      const std::string& quantity,
                                      double t_s = no_value) {
  std::vector<ComparisonRow> out;
  for (const auto& r : rows)
    if (r.quantity == quantity &&
        (std::isnan(t_s) ? std::isnan(r.t_s) : std::abs(r.t_s - t_s) < 1e-9))
      out.push_back(r);
  return out;
}

std::shared_ptr<Quantities> star_attitude_rows() {
  return QuantitiesBuilder("starsensor.attitude")
      .measured("omega_c", 44.3203, 0.0002, "deg/s")
      .measured("rho_0", 0.2201, 0.0005, "deg")
      .measured("RA_C", 243.7346, 0.001, "deg", 90)
      .measured("RA_C", 243.7157, 0.001, "deg", 200)  // the magnetometer gives C at 90 s only
      .measured("CRA", 348.31, 0.02, "deg", 200)
      .measured("SRA", 0.5, 0.02, "deg", 200)
      .build();
}

TEST(Comparison, PairsTheInstrumentsRowsWithDifferenceInCombinedSigmas) {
  auto center = QuantitiesBuilder("magnetometer.coning_center")
                    .measured("omega_c", 44.30, 0.01, "deg/s")
                    .measured("RA_C", 246.7346, 1.0, "deg", 90)
                    .build();
  auto coning =
      QuantitiesBuilder("magnetometer.coning_fit").measured("rho_0", 0.2301, 0.004, "deg").build();
  auto extrema =
      QuantitiesBuilder("magnetometer.coning_extrema").upper_limit("rho_0", 0.3, "deg").build();
  auto spin = QuantitiesBuilder("magnetometer.spin_phase")
                  .measured("CRA", 345.31, no_value, "deg", 200)
                  .measured("SRA", 359.5, no_value, "deg", 200)
                  .build();
  // Detection scores are star-sensor rows the magnetometer has no counterpart of.
  QuantityRow score;
  score.quantity = "detection_completeness";
  score.unit = "";
  score.value = 0.995;
  auto scores = QuantitiesBuilder("starsensor.detection_scores").add(score).build();
  const auto rows =
      run_comparison({truth_rows(), center, coning, extrema, spin, star_attitude_rows(), scores});

  const auto omega_c = rows_named(rows, "omega_c");
  ASSERT_EQ(omega_c.size(), 1U);
  EXPECT_EQ(omega_c[0].m_source, "magnetometer.coning_center");
  EXPECT_EQ(omega_c[0].s_source, "starsensor.attitude");
  EXPECT_NEAR(omega_c[0].difference, 44.30 - 44.3203, 1e-12);
  EXPECT_NEAR(omega_c[0].sigma_difference, std::hypot(0.01, 0.0002), 1e-15);
  EXPECT_NEAR(omega_c[0].in_sigmas, (44.30 - 44.3203) / std::hypot(0.01, 0.0002), 1e-9);
  EXPECT_EQ(omega_c[0].sigmas, "both");
  EXPECT_DOUBLE_EQ(omega_c[0].truth, 44.32);
  // No reference file: no reference values.
  EXPECT_TRUE(std::isnan(omega_c[0].reference_m));
  EXPECT_TRUE(std::isnan(omega_c[0].reference_s));

  // Two magnetometer methods give rho_0: one row each, an upper limit with no number.
  const auto rho = rows_named(rows, "rho_0");
  ASSERT_EQ(rho.size(), 2U);
  EXPECT_EQ(rho[0].m_source, "magnetometer.coning_fit");
  EXPECT_NEAR(rho[0].in_sigmas, 0.01 / std::hypot(0.004, 0.0005), 1e-9);
  EXPECT_EQ(rho[1].m_source, "magnetometer.coning_extrema");
  EXPECT_EQ(rho[1].m_status, "upper_limit");
  EXPECT_TRUE(std::isnan(rho[1].m_value));
  EXPECT_TRUE(std::isnan(rho[1].difference));
  EXPECT_DOUBLE_EQ(rho[1].s_value, 0.2201);

  // C at 90 s pairs; the star sensor's C at 200 s has no magnetometer row and is left out.
  ASSERT_EQ(rows_named(rows, "RA_C", 90).size(), 1U);
  EXPECT_NEAR(rows_named(rows, "RA_C", 90)[0].difference, 3.0, 1e-9);
  EXPECT_TRUE(rows_named(rows, "RA_C", 200).empty());
  // A magnetometer row without sigma: the star sensor's alone, and `sigmas` says so.
  const auto cra = rows_named(rows, "CRA", 200);
  ASSERT_EQ(cra.size(), 1U);
  EXPECT_NEAR(cra[0].difference, 345.31 - 348.31, 1e-9);
  EXPECT_NEAR(cra[0].in_sigmas, -3.0 / 0.02, 1e-6);
  EXPECT_EQ(cra[0].sigmas, "starsensor");
  // Angles across 0/360: 359.5 - 0.5 is -1 deg.
  EXPECT_NEAR(rows_named(rows, "SRA", 200)[0].difference, -1.0, 1e-9);
  EXPECT_TRUE(rows_named(rows, "detection_completeness").empty());
  // Summary order: omega_c, rho_0, RA_C, CRA, SRA.
  ASSERT_EQ(rows.size(), 6U);
  EXPECT_EQ(rows.front().quantity, "omega_c");
  EXPECT_EQ(rows.back().quantity, "SRA");
}

TEST(Comparison, AnUndeterminedStarAttitudeKeepsItsRowsWithoutNumbers) {
  // A magnetometer-only flight: the star stages report their quantities undetermined.
  auto center = QuantitiesBuilder("magnetometer.coning_center")
                    .measured("omega_c", 44.30, 0.01, "deg/s")
                    .build();
  auto star = QuantitiesBuilder("starsensor.attitude")
                  .undetermined("omega_c", "deg/s")
                  .undetermined("CRA", "deg", 200)
                  .build();
  const auto rows = run_comparison({center, star});
  ASSERT_EQ(rows.size(), 1U);
  EXPECT_EQ(rows[0].s_status, "undetermined");
  EXPECT_DOUBLE_EQ(rows[0].m_value, 44.30);
  EXPECT_TRUE(std::isnan(rows[0].s_value));
  EXPECT_TRUE(std::isnan(rows[0].difference));
  EXPECT_TRUE(std::isnan(rows[0].in_sigmas));
  EXPECT_TRUE(std::isnan(rows[0].sigma_difference));  // no difference, so no sigma of it
  EXPECT_EQ(rows[0].sigmas, "none");
  // Without any star-sensor input the comparison has its columns and no row.
  EXPECT_TRUE(run_comparison({center}).empty());
}

TEST(Comparison, ThesisValuesOfBothInstrumentsSitBesideTheirRows) {
  auto spin = QuantitiesBuilder("magnetometer.spin_phase")
                  .measured("CRA", 346.66, no_value, "deg", 200)
                  .measured("omega_s", 847.9, no_value, "deg/s", 200)
                  .build();
  auto center = QuantitiesBuilder("magnetometer.coning_center")
                    .measured("omega_c", 44.30, 0.01, "deg/s")
                    .measured("RA_C", 246.0, 1.0, "deg", 90)
                    .build();
  auto star = QuantitiesBuilder("starsensor.attitude")
                  .measured("omega_c", 44.3203, 0.0002, "deg/s")
                  .measured("CRA", 348.31, 0.02, "deg", 200)
                  .measured("omega_s", 847.97, 0.0001, "deg/s", 200)
                  .measured("RA_C", 243.7346, 0.001, "deg", 90)
                  .build();
  const std::map<std::string, std::string> params{{"references", kThesis.string()}};
  const auto rows = run_comparison({truth_rows(), spin, center, star}, params);
  // physics.md sec. 5: the thesis's magnetometer-only and star-sensor values.
  const auto cra = rows_named(rows, "CRA", 200);
  ASSERT_EQ(cra.size(), 1U);
  EXPECT_DOUBLE_EQ(cra[0].reference_m, 345.32);
  EXPECT_DOUBLE_EQ(cra[0].reference_s, 348.29);
  const auto omega_c = rows_named(rows, "omega_c");
  ASSERT_EQ(omega_c.size(), 1U);
  EXPECT_DOUBLE_EQ(omega_c[0].reference_m, 44.25);
  EXPECT_DOUBLE_EQ(omega_c[0].reference_s, 44.32);
  const auto omega_s = rows_named(rows, "omega_s", 200);
  ASSERT_EQ(omega_s.size(), 1U);
  EXPECT_NEAR(omega_s[0].reference_m, 848.079 - 0.5999e-3 * 200 + 0.24e-6 * 4e4, 1e-9);
  EXPECT_DOUBLE_EQ(omega_s[0].reference_s, 847.97);
  const auto ra = rows_named(rows, "RA_C", 90);
  ASSERT_EQ(ra.size(), 1U);
  EXPECT_DOUBLE_EQ(ra[0].reference_m, 251.84);
  EXPECT_NEAR(ra[0].reference_s, 243.75 - 1.72e-4 * 90, 1e-9);

  // In the summary each row shows its own instrument's value.
  const auto summary = run_summary({truth_rows(), spin, center, star}, params);
  const auto summary_omega_c = summary.at("omega_c");
  ASSERT_EQ(summary_omega_c.size(), 2U);
  EXPECT_EQ(summary_omega_c[0].source, "magnetometer.coning_center");
  EXPECT_DOUBLE_EQ(summary_omega_c[0].reference, 44.25);
  EXPECT_EQ(summary_omega_c[1].source, "starsensor.attitude");
  EXPECT_DOUBLE_EQ(summary_omega_c[1].reference, 44.32);
  EXPECT_NEAR(summary_omega_c[1].reference_minus_truth, 0.0, 1e-12);
  // A quantity nobody measured shows the file's first value (the magnetometer's here).
  const auto de = summary.at("DE_C", 90);
  ASSERT_EQ(de.size(), 1U);
  EXPECT_TRUE(de[0].source.empty());
  EXPECT_DOUBLE_EQ(de[0].reference, 75.11);
}

// A reference file with `content`; the summary's error message.
std::string reference_error(const std::string& content) {
  const auto file =
      fs::temp_directory_path() / ("larmor-references-" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(file) << content;
  std::string message;
  try {
    run_summary({truth_rows()}, {{"references", file.string()}});
  } catch (const DataError& e) {
    message = e.what();
  }
  fs::remove(file);
  return message;
}

TEST(Summary, AReferenceValueWithoutInstrumentIsEveryInstruments) {
  const auto file =
      fs::temp_directory_path() / ("larmor-references-any-" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(file) << "larmor_references: 1\nname: any\nvalues:\n"
                         "  - { quantity: omega_c, unit: deg/s, value: 44.0 }\n"
                         "  - { instrument: starsensor, quantity: rho_0, unit: deg, value: 0.2 }\n"
                         "  - { quantity: rho_0, unit: deg, value: 0.3 }\n";
  auto magnetometer = QuantitiesBuilder("magnetometer.coning_fit")
                          .measured("omega_c", 44.1, 0.1, "deg/s")
                          .measured("rho_0", 0.21, 0.01, "deg")
                          .build();
  const auto summary =
      run_summary({magnetometer, star_attitude_rows()}, {{"references", file.string()}});
  const auto rows =
      run_comparison({magnetometer, star_attitude_rows()}, {{"references", file.string()}});
  fs::remove(file);
  for (const auto& row : summary.at("omega_c")) EXPECT_DOUBLE_EQ(row.reference, 44.0);
  // The star sensor's own value wins over the one for every instrument, in either order.
  const auto rho = summary.at("rho_0");
  ASSERT_EQ(rho.size(), 2U);
  EXPECT_DOUBLE_EQ(rho[0].reference, 0.3);  // magnetometer.coning_fit
  EXPECT_DOUBLE_EQ(rho[1].reference, 0.2);  // starsensor.attitude
  const auto paired = rows_named(rows, "rho_0");
  ASSERT_EQ(paired.size(), 1U);
  EXPECT_DOUBLE_EQ(paired[0].reference_m, 0.3);
  EXPECT_DOUBLE_EQ(paired[0].reference_s, 0.2);
  EXPECT_DOUBLE_EQ(rows_named(rows, "omega_c")[0].reference_s, 44.0);
}

TEST(Summary, BadReferenceFilesNameFileLineAndWhatWasExpected) {
  const std::string head = "larmor_references: 1\nname: bad\nvalues:\n";
  const auto expect = [](const std::string& message, const std::string& where,
                         const std::string& what) {
    EXPECT_NE(message.find(where), std::string::npos) << message;
    EXPECT_NE(message.find(what), std::string::npos) << message;
  };
  expect(reference_error(head + "  - { quantity: omega_c, unit: rad/s, value: 1 }\n"),
         ".yaml:4:", "omega_c is given in rad/s, expected deg/s");
  expect(reference_error(head + "  - { quantity: CRA, unit: deg, value: 1 }\n"),
         ".yaml:4:", "CRA refers to a time: give t_s");
  expect(reference_error(head + "  - { quantity: rho_0, unit: deg, value: high }\n"),
         ".yaml:4:", "'value' must be a number, got 'high'");
  expect(reference_error(head + "  - { quantity: rho_0, unit: deg, valeu: 1 }\n"),
         ".yaml:4:", "unknown key 'valeu', expected one of: quantity, t_s, unit, value, sigma");
  expect(reference_error(head + "  - { quantity: rho_0, unit: deg, value: 1\n"),
         ".yaml:", "not valid YAML");
  expect(reference_error("larmor_references: 2\nname: x\nvalues: []\n"),
         ".yaml:1:", "larmor_references must be 1");
  // One instrument gives a quantity at one time once; two instruments may each give it.
  expect(reference_error(head + "  - { quantity: CRA, t_s: 200, unit: deg, value: 1 }\n" +
                         "  - { quantity: CRA, t_s: 200, unit: deg, value: 2 }\n"),
         ".yaml:5:", "CRA at 200 s is given twice");
  expect(reference_error(head + "  - { instrument: starsensor, quantity: rho_0, unit: deg, "
                                "value: 1 }\n  - { instrument: starsensor, quantity: rho_0, "
                                "unit: deg, value: 2 }\n"),
         ".yaml:5:", "rho_0 is given twice for starsensor");
  EXPECT_EQ(reference_error(head + "  - { instrument: starsensor, quantity: rho_0, unit: deg, "
                                   "value: 1 }\n  - { quantity: rho_0, unit: deg, value: 2 }\n"),
            "");
}

// The example flight's truth table, through the telemetry reader.
std::shared_ptr<const Product> example_truth() {
  harness::RecordingContext context;
  return harness::run_stage("telemetry.flight_folder", {{"path", LARMOR_EXAMPLE_FLIGHT_DIR}}, {},
                            context)
      .at("truth_spins");
}

TEST(TruthQuantities, GiveTheStarSensorAttitudeOfTheExampleFlight) {
  harness::RecordingContext context;
  const auto out = harness::run_stage("report.truth_quantities", {{"times_s", "145, 150, 90"}},
                                      {{"truth_spins", example_truth()}}, context);
  const auto& q = harness::product<Quantities>(out, "quantities");
  const auto value = [&](const std::string& name, double t_s) {
    for (std::size_t i = 0; i < q.rows(); ++i)
      if (q[Quantities::quantity][i] == name &&
          (std::isnan(t_s) ? std::isnan(q[Quantities::t_s][i]) : q[Quantities::t_s][i] == t_s)) {
        EXPECT_EQ(q[Quantities::source][i], "truth");
        EXPECT_EQ(q[Quantities::truth][i], q[Quantities::number][i]);
        return q[Quantities::number][i];
      }
    ADD_FAILURE() << "no truth row " << name << " at " << t_s;
    return no_value;
  };
  // physics.md sec. 5: omega_c 44.32 deg/s, rho = 0.22 + 7.4e-5 t deg, CRA(200) 348.29 deg,
  // SRA(200) 135.72 deg, omega_s = 847.97 - 4.6e-4 (t - 200) deg/s, RA/DE of C linear in t;
  // the example flight spans about 140-160 s, so CRA and SRA at 150 s follow by integrating
  // the rates back from 200 s.
  const double cra_150 = 348.29 - 44.32 * 50 + 6 * 360;
  const double sra_150 = 135.72 - 847.97 * 50 - 4.6e-4 * 50 * 50 / 2 + 118 * 360;
  EXPECT_NEAR(value("omega_c", no_value), 44.32, 1e-3);
  EXPECT_NEAR(value("rho_0", no_value), 0.22, 1e-4);
  EXPECT_NEAR(value("rho_rate", no_value), 7.4e-5, 2e-6);
  EXPECT_NEAR(value("CRA", 150), cra_150, 1e-3);
  EXPECT_NEAR(value("SRA", 150), sra_150, 1e-3);
  EXPECT_NEAR(value("CRA_plus_SRA", 150), cra_150 + sra_150 - 360, 2e-3);
  EXPECT_NEAR(value("omega_s", 150), 847.97 + 4.6e-4 * 50, 1e-3);
  EXPECT_NEAR(value("omega_s", 145), 847.97 + 4.6e-4 * 55, 1e-3);
  EXPECT_NEAR(value("omega_s_plus_omega_c", 150), 847.97 + 4.6e-4 * 50 + 44.32, 2e-3);
  EXPECT_NEAR(value("RA_C", 145), 243.75 - 1.72e-4 * 145, 1e-4);
  EXPECT_NEAR(value("DE_C", 150), 73.30 - 1.49e-4 * 150, 1e-4);
  // 90 s is outside the truth's span: no rows at that time.
  const auto t = q[Quantities::t_s];
  EXPECT_EQ(std::count(t.begin(), t.end(), 90.0), 0);
}

TEST(TruthQuantities, ARealFlightHasNoTruthRowsAndBadTimesAreNamed) {
  harness::RecordingContext context;
  const auto out = harness::run_stage("report.truth_quantities", {},
                                      {{"truth_spins", std::make_shared<TruthSpins>()}}, context);
  EXPECT_EQ(harness::product<Quantities>(out, "quantities").rows(), 0U);
  try {
    harness::run_stage("report.truth_quantities", {{"times_s", "90, 2OO"}},
                       {{"truth_spins", example_truth()}}, context);
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(
        std::string(e.what()).find("parameter times_s = '90, 2OO': '2OO' is not a time in seconds"),
        std::string::npos)
        << e.what();
  }
}

TEST(PerSpinScores, ScoreThePerSpinFieldAndTheSpinFitAgainstTruth) {
  const auto truth_product = example_truth();
  const auto& truth = dynamic_cast<const Table&>(*truth_product);
  auto per_spin = std::make_shared<PerSpinField>();
  const auto spin = truth.integers("spin");
  std::vector<double> Bg(truth.doubles("Bg_mid_nT").begin(), truth.doubles("Bg_mid_nT").end());
  std::vector<double> theta(truth.doubles("theta_mid_deg").begin(),
                            truth.doubles("theta_mid_deg").end());
  for (std::size_t i = 0; i < Bg.size(); ++i) {
    Bg[i] += (i % 2 == 0 ? 1.0 : -1.0);  // RMS error exactly 1 nT
    theta[i] += 0.02;                    // and 0.02 deg
  }
  per_spin->set(PerSpinField::spin, std::vector<std::int64_t>(spin.begin(), spin.end()))
      .set(PerSpinField::Bg_nT, std::move(Bg))
      .set(PerSpinField::theta_deg, std::move(theta));
  // The true omega_s(t) = 847.97 - 4.6e-4 (t - 200), offset by 0.01 deg/s.
  auto spin_fit = std::make_shared<SpinFit>();
  spin_fit->set(SpinFit::rate, {"omega_s"})
      .set(SpinFit::a0, {847.97 + 0.092 + 0.01})
      .set(SpinFit::a1, {-4.6e-4});
  harness::RecordingContext context;
  const auto out = harness::run_stage(
      "report.per_spin_scores", {},
      {{"per_spin", per_spin}, {"spin_fit", spin_fit}, {"truth_spins", truth_product}}, context);
  const auto summary = run_summary({out.at("quantities")});
  EXPECT_NEAR(summary.at("Bg_rms_vs_truth")[0].value, 1.0, 1e-9);
  EXPECT_NEAR(summary.at("theta_rms_vs_truth")[0].value, 0.02, 1e-9);
  EXPECT_NEAR(summary.at("omega_s_fit_max_error")[0].value, 0.01, 1e-3);
  EXPECT_DOUBLE_EQ(summary.at("Bg_rms_vs_truth")[0].truth, 0.0);
  EXPECT_NEAR(summary.at("Bg_rms_vs_truth")[0].value_minus_truth, 1.0, 1e-9);
}

}  // namespace
