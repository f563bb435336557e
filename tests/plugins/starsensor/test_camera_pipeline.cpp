// pipelines/solve-star-frames.yaml on the eight real ESA frames: telemetry.camera_frames reads a
// star_camera.csv that names them, starsensor.camera_attitude solves them lost in space over
// its default field-of-view range, and the attitudes written to the run folder agree with the
// reference solutions (../shared/data/real/tetra3_esa_images); a listed frame that is missing
// gets its row, solved 0 and the reason.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>

#include "harness.hpp"
#include "larmor/csv.hpp"
#include "larmor/flight/stars.hpp"

namespace larmor {
namespace {

namespace fs = std::filesystem;
constexpr double deg = std::numbers::pi / 180;
const fs::path kFrames = fs::path(LARMOR_SHARED_DATA_DIR) / "real" / "tetra3_esa_images";

double separation_arcsec(double ra1, double de1, double ra2, double de2) {
  const double c = std::sin(de1 * deg) * std::sin(de2 * deg) +
                   std::cos(de1 * deg) * std::cos(de2 * deg) * std::cos((ra1 - ra2) * deg);
  return std::acos(std::min(1.0, c)) / deg * 3600;
}

TEST(SolveStarFramesPipeline, TheRealFramesSolveAndAMissingFrameGetsItsReason) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const auto references = kFrames / "reference_solutions_tetra3.csv";
  if (!fs::exists(references)) GTEST_SKIP() << "the real frames are not in " << kFrames;
  const auto reference = harness::csv_rows(references);
  ASSERT_EQ(reference.size(), 8u);

  const fs::path folder =
      fs::temp_directory_path() / ("larmor-esa-frame-list-" + std::to_string(getpid()));
  fs::create_directories(folder);
  {
    std::ofstream csv(folder / "star_camera.csv");
    csv << "frame,t_rx_s,file,exposure_s\n";
    for (std::size_t i = 0; i < reference.size(); ++i)
      csv << i << ',' << i + 1 << ',' << (kFrames / reference[i].at("file")).string() << ",0.1\n";
    csv << "8,9,not-there.tiff,0.1\n";
  }
  const auto run = harness::run_pipeline_file(
      fs::path(LARMOR_SOURCE_DIR) / "pipelines" / "solve-star-frames.yaml",
      {"frames.path=" + (folder / "star_camera.csv").string()}, "esa-frames");
  ASSERT_TRUE(run.result.ok) << run.result.failed_stage << ": " << run.result.message;

  const auto attitudes = harness::csv_rows(run.folder / "camera.attitudes.csv");
  ASSERT_EQ(attitudes.size(), 9u);
  for (std::size_t i = 0; i < reference.size(); ++i) {
    const auto& row = attitudes[i];
    ASSERT_EQ(row.at("solved"), "1") << reference[i].at("file") << ": " << row.at("reason");
    EXPECT_EQ(row.at("mode"), "lost_in_space");
    const double error = separation_arcsec(
        std::stod(row.at("ra_deg")), std::stod(row.at("dec_deg")),
        std::stod(reference[i].at("ra_deg")), std::stod(reference[i].at("dec_deg")));
    EXPECT_LT(error, 36) << reference[i].at("file");
    EXPECT_LT(std::abs(std::remainder(
                  std::stod(row.at("roll_deg")) - std::stod(reference[i].at("roll_deg")), 360)),
              0.1)
        << reference[i].at("file");
    EXPECT_GE(std::stoi(row.at("matched")), 6);
  }
  EXPECT_EQ(attitudes[8].at("solved"), "0");
  EXPECT_NE(attitudes[8].at("reason").find("not-there.tiff"), std::string::npos)
      << attitudes[8].at("reason");
  fs::remove_all(folder);
}

}  // namespace
}  // namespace larmor
