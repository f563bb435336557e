// starsensor.catalogue and read_star_catalogue: Debian's BSC5 as published, and bad rows.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "harness.hpp"
#include "larmor/flight/stars.hpp"

namespace larmor {
namespace {

namespace fs = std::filesystem;

fs::path write_file(const std::string& name, const std::string& text) {
  const auto file = fs::path(testing::TempDir()) / name;
  std::ofstream(file) << text;
  return file;
}

TEST(StarCatalogue, DebianBsc5HoldsTheStarsAsPublished) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const auto all = read_star_catalogue(debian_bsc5_path);
  // physics.md sec. 5.1: 9,096 rows, 692 fainter than 6.5.
  EXPECT_EQ(all->rows(), 9096u);
  const auto bright = read_star_catalogue(debian_bsc5_path, 6.5);
  EXPECT_EQ(all->rows() - bright->rows(), 692u);
  // Sirius (HR 2491): BSC5 gives RA 06h 45m 08.9s, Dec -16 42' 58" (J2000), V -1.46.
  const auto numbers = (*all)[StarCatalogue::bsn];
  const auto row =
      static_cast<std::size_t>(std::find(numbers.begin(), numbers.end(), 2491) - numbers.begin());
  ASSERT_LT(row, all->rows());
  EXPECT_NEAR(all->value(StarCatalogue::ra_deg, row), (6 + 45 / 60.0 + 8.9 / 3600) * 15, 0.002);
  EXPECT_NEAR(all->value(StarCatalogue::de_deg, row), -(16 + 42 / 60.0 + 58 / 3600.0), 0.001);
  EXPECT_DOUBLE_EQ(all->value(StarCatalogue::V_mag, row), -1.46);
  EXPECT_EQ(all->value(StarCatalogue::name, row), "9Alp CMa");
}

TEST(StarCatalogue, ABadRowNamesFileLineAndField) {
  const auto file = write_file("bad-catalogue.txt",
                               "# Dec RA Mag Name BSN HD SAO\n"
                               "-16.7161  6.7525 -1.46 \"  9Alp CMa\" 2491  48915 151881\n"
                               "-52.6958  x.3992 -0.72 \"   Alp Car\" 2326  45348 234480\n");
  try {
    (void)read_star_catalogue(file);
    FAIL() << "a malformed RA was accepted";
  } catch (const DataError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("bad-catalogue.txt:3"), std::string::npos) << message;
    EXPECT_NE(message.find("field RA is 'x.3992'"), std::string::npos) << message;
    EXPECT_NE(message.find("hours"), std::string::npos) << message;
  }
  const auto out_of_range = write_file("bad-ra.txt", "10.0 24.5 3.0 \"Foo\" 1 2 3\n");
  EXPECT_THROW((void)read_star_catalogue(out_of_range), DataError);
  const auto no_name = write_file("bad-name.txt", "10.0 12.5 3.0 \"Foo 1 2 3\n");
  EXPECT_THROW((void)read_star_catalogue(no_name), DataError);
  EXPECT_THROW((void)read_star_catalogue(fs::path(testing::TempDir()) / "absent.txt"), DataError);
}

TEST(StarCatalogue, StageReadsAnotherFileAndAMagnitudeLimit) {
  const auto file = write_file("two-stars.txt",
                               "  5.0 1.0 2.0 \"A\" 10 0 0\n"
                               "-20.0 13.0 4.5 \"B\" 11 0 0\n");
  harness::RecordingContext context;
  const auto out = harness::run_stage(
      "starsensor.catalogue", {{"path", file.string()}, {"faintest_V_mag", "4"}}, {}, context);
  const auto& stars = harness::product<StarCatalogue>(out, "catalogue");
  ASSERT_EQ(stars.rows(), 1u);
  EXPECT_EQ(stars.value(StarCatalogue::bsn), 10);
  EXPECT_DOUBLE_EQ(stars.value(StarCatalogue::ra_deg), 15.0);
}

}  // namespace
}  // namespace larmor
