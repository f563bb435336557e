// `larmor field` (a command of the fieldmodels plugin, run through the host's command line):
// the official WMM2015 test values through Debian's WMM.COF, the CSV input rules and their
// errors, the validity range, and relative paths in --set.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "harness.hpp"
#include "larmor/csv.hpp"

using namespace larmor;

namespace {

const std::string kWmm2015 = "/usr/share/morse/data/WMM.COF";
const std::string kOfficialValues =
    std::string(LARMOR_SHARED_DATA_DIR) + "/fieldmodels/wmm2015-official-test-values.csv";

struct Result {
  int code = 0;
  std::string out, errors;
};

Result evaluate(const std::string& input_text,
                std::vector<std::string> settings,
                bool rates = false,
                const std::string& model = "fieldmodels.cof") {
  const auto file = std::filesystem::temp_directory_path() /
                    ("larmor-field-" + std::to_string(::getpid()) + ".csv");
  {
    std::ofstream out(file);
    out << input_text;
  }
  std::vector<std::string> arguments{"field", file.string(), "--model", model};
  for (const auto& setting : settings) arguments.insert(arguments.end(), {"--set", setting});
  if (rates) arguments.push_back("--rates");
  const auto ran = harness::run_command(arguments);
  Result result{ran.code, ran.out, ran.errors};
  // Messages name the input file; tests compare them with the placeholder FILE.
  for (auto at = result.errors.find(file.string()); at != std::string::npos;
       at = result.errors.find(file.string()))
    result.errors.replace(at, file.string().size(), "FILE");
  std::filesystem::remove(file);
  return result;
}

std::vector<std::vector<double>> numbers_of(const std::string& csv) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::istringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) row.push_back(std::stod(field));
    rows.push_back(row);
  }
  return rows;
}

TEST(FieldCommand, ReproducesTheOfficialWmm2015TestValues) {
  const auto official = read_csv(kOfficialValues);
  std::string input = "year,lat_deg,lon_deg,height_m\n";
  for (const auto& row : official.rows)
    input += row.fields[0] + "," + row.fields[2] + "," + row.fields[3] + "," +
             std::to_string(std::stod(row.fields[1]) * 1000.0) + "\n";
  const auto result = evaluate(input, {"path=" + kWmm2015});
  ASSERT_EQ(result.code, 0) << result.errors;
  EXPECT_EQ(result.out.substr(0, result.out.find('\n')), "X_nT,Y_nT,Z_nT,H_nT,F_nT,I_deg,D_deg");
  const auto rows = numbers_of(result.out);
  ASSERT_EQ(rows.size(), official.rows.size());
  double worst_nT = 0, worst_deg = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    for (std::size_t k = 0; k < 5; ++k)  // X Y Z H F, published to 0.1 nT
      worst_nT =
          std::max(worst_nT, std::abs(rows[i][k] - std::stod(official.rows[i].fields[4 + k])));
    for (std::size_t k = 5; k < 7; ++k)  // I D, published to 0.01 deg
      worst_deg =
          std::max(worst_deg, std::abs(rows[i][k] - std::stod(official.rows[i].fields[4 + k])));
  }
  std::cout << "larmor field vs WMM2015 official values: max " << worst_nT << " nT, " << worst_deg
            << " deg\n";
  // Half the published rounding step, plus a hair for the rounding of the inputs.
  EXPECT_LE(worst_nT, 0.1);
  EXPECT_LE(worst_deg, 0.01);
}

TEST(FieldCommand, RatesAreTheSecularVariationOfEachElement) {
  // Two evaluations a tenth of a year apart, against the printed rate.
  const auto result = evaluate("2016.0,45,-100,0\n2016.1,45,-100,0\n", {"path=" + kWmm2015}, true);
  ASSERT_EQ(result.code, 0) << result.errors;
  const auto rows = numbers_of(result.out);
  ASSERT_EQ(rows.size(), 2U);
  ASSERT_EQ(rows[0].size(), 14U);
  for (std::size_t k = 0; k < 7; ++k) {
    const double difference = (rows[1][k] - rows[0][k]) / 0.1;
    // WMM's coefficients are linear in time, so X, Y, Z differ exactly by the rate; the
    // derived elements are curved only slightly over 0.1 year.
    EXPECT_NEAR(rows[0][7 + k], difference, k < 5 ? 0.05 : 2e-5) << "element " << k;
  }
}

TEST(FieldCommand, BadRowsNameTheLineAndTheField) {
  const std::vector<std::string> settings{"path=" + kWmm2015};
  EXPECT_EQ(
      evaluate("# points\nyear,lat_deg,lon_deg,height_m\n2016,45,10,0\n2016,x,10,0\n", settings)
          .errors,
      "error: FILE:4: field 2 (lat_deg): expected a number, got 'x'\n");
  EXPECT_EQ(evaluate("2016,45,10\n", settings).errors,
            "error: FILE:1: expected 4 values (year,lat_deg,lon_deg,height_m), got 3\n");
  EXPECT_EQ(evaluate("year,lat,lon,h\n", settings).errors,
            "error: FILE:1: header must be year,lat_deg,lon_deg,height_m; got 'year,lat,lon,h'\n");
  EXPECT_EQ(evaluate("2016 95 10 0\n", settings).errors,
            "error: FILE:1: lat_deg must be within [-90, 90], got 95\n");
  const auto bad = evaluate("2016,45,10,0\n2016,45,10\n", settings);
  EXPECT_EQ(bad.code, 2);
  EXPECT_TRUE(bad.out.empty()) << "no partial output";
}

TEST(FieldCommand, BadOptionsSayWhatIsExpected) {
  EXPECT_EQ(evaluate("2016,45,10,0\n", {"pth=/x"}).errors,
            "error: --set pth=/x: larmor field: unknown parameter 'pth' for fieldmodels.cof "
            "(closest: path)\n");
  EXPECT_EQ(evaluate("2016,45,10,0\n", {"path"}).errors,
            "error: --set 'path': expected PARAM=VALUE\n");
  EXPECT_NE(evaluate("2016,45,10,0\n", {}, false, "fieldmodels.cofx")
                .errors.find("unknown stage type 'fieldmodels.cofx' (closest: fieldmodels.cof"),
            std::string::npos);
}

TEST(FieldCommand, OutsideTheValidityWarnsOnceOrFailsWhenStrict) {
  const std::string rows = "2012,45,10,0\n2016,45,10,0\n2011,45,10,0\n";
  const auto lenient = evaluate(rows, {"path=" + kWmm2015});
  EXPECT_EQ(lenient.code, 0);
  EXPECT_EQ(numbers_of(lenient.out).size(), 3U);
  EXPECT_NE(lenient.errors.find("is valid from 2015.0000 to 2020.0000; asked for 2011.0000 to "
                                "2016.0000"),
            std::string::npos)
      << lenient.errors;
  std::size_t warnings = 0;
  for (auto at = lenient.errors.find("warning:"); at != std::string::npos;
       at = lenient.errors.find("warning:", at + 1))
    ++warnings;
  EXPECT_EQ(warnings, 1U) << lenient.errors;

  const auto strict = evaluate(rows, {"path=" + kWmm2015, "strict=true"});
  EXPECT_EQ(strict.code, 2);
  EXPECT_TRUE(strict.out.empty());
  EXPECT_NE(strict.errors.find("FILE:1: field model"), std::string::npos) << strict.errors;
}

}  // namespace

namespace {

// fieldmodels.file recognises each format and evaluates exactly as the format's own stage.
TEST(FieldCommand, ModelFileRecognisesEveryFormat) {
  const std::string data = std::string(LARMOR_SHARED_DATA_DIR) + "/fieldmodels/";
  const std::string points = "1978.2,65.12,-147.48,0\n2016.5,-30,20,100000\n";
  const std::vector<std::pair<std::string, std::string>> cases{
      {"fieldmodels.cof", kWmm2015},
      {"fieldmodels.iaga_table", data + "igrf14coeffs.txt"},
      {"fieldmodels.single_epoch_table", data + "igrf1975_IGRF2_epoch1975_n8.txt"},
      {"fieldmodels.igrf", "/usr/share/casacore/data/geodetic/IGRF"}};
  for (const auto& [stage, file] : cases) {
    const auto own = evaluate(points, {"path=" + file}, false, stage);
    const auto recognised = evaluate(points, {"path=" + file}, false, "fieldmodels.file");
    EXPECT_EQ(own.code, 0) << own.errors;
    EXPECT_EQ(recognised.out, own.out) << stage;
  }
  const auto unknown = evaluate(points, {"path=" + kOfficialValues}, false, "fieldmodels.file");
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.errors.find("not a field-model file this stage knows"), std::string::npos)
      << unknown.errors;
}

}  // namespace

namespace {

// `--set path=` resolves a relative path against the current folder, as `larmor run --set`
// does: the model's description names the absolute file.
TEST(FieldCommand, RelativeSetPathsAreRelativeToTheCurrentFolder) {
  const auto folder = std::filesystem::path(LARMOR_SHARED_DATA_DIR) / "fieldmodels";
  const auto before = std::filesystem::current_path();
  std::filesystem::current_path(folder);
  const auto result = harness::run_command(
      {"field", "--model", "fieldmodels.file", "--set", "path=igrf1975_IGRF2_epoch1975_n8.txt"},
      "1978.18,65.12,-147.48,0\n");
  std::filesystem::current_path(before);
  ASSERT_EQ(result.code, 0) << result.errors;
  const auto absolute =
      (std::filesystem::canonical(folder) / "igrf1975_IGRF2_epoch1975_n8.txt").string();
  EXPECT_NE(result.errors.find("(" + absolute + ")"), std::string::npos) << result.errors;
  EXPECT_EQ(numbers_of(result.out).size(), 1U);
}

// Standard input is read when no file is named; the command's options come from the plugin.
TEST(FieldCommand, ReadsStandardInputAndRejectsUnknownOptions) {
  const auto result =
      harness::run_command({"field", "--model", "fieldmodels.cof", "--set", "path=" + kWmm2015},
                           "year,lat_deg,lon_deg,height_m\n2016,45,10,0\n");
  ASSERT_EQ(result.code, 0) << result.errors;
  EXPECT_EQ(numbers_of(result.out).size(), 1U);
  const auto bad = harness::run_command({"field", "--modle", "fieldmodels.cof"});
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.errors.find("--modle"), std::string::npos) << bad.errors;
}

}  // namespace
