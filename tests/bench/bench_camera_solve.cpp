// The star camera's identification and attitude (plugins/starsensor/README.md, "Star camera:
// identification and attitude") on the stars extracted from the 8 real frames of ESA's tetra3
// test set: lost in space with the field-of-view range 5-20 deg, and tracking with a prior
// 0.1 deg off, one benchmark per frame (the target is the median over frames, under
// 5 ms on one core); and the pattern database loaded from its cache.

#include <benchmark/benchmark.h>

#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "extraction.hpp"
#include "image_io.hpp"
#include "pattern_solver.hpp"

namespace {

using namespace larmor;
using namespace larmor::starcamera;
namespace fs = std::filesystem;

const fs::path kRealFrames = fs::path(LARMOR_SHARED_DATA_DIR) / "real" / "tetra3_esa_images";
const fs::path kCache = fs::temp_directory_path() / "larmor-bench-camera-solve";

struct Frame {
  std::vector<ExtractedStar> stars;
  int width = 0, height = 0;
  CameraSolution lost_in_space;
};

struct Setup {
  std::shared_ptr<StarCatalogue> catalogue;
  std::shared_ptr<const PatternDatabase> database;
  std::vector<Frame> frames;
};

const Setup& setup() {
  static const Setup s = [] {
    Setup made;
    made.catalogue = read_star_catalogue(debian_bsc5_path, 6.5);
    made.database = PatternDatabase::build_or_load(*made.catalogue, {}, kCache, {});
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(kRealFrames))
      if (entry.path().extension() == ".tiff") files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& file : files) {
      const LoadedImage image = load_image(file);
      if (image.flags != 0) throw std::runtime_error(image.reason);
      Frame frame{extract_stars(image.pixels, image.bits, {}).stars,
                  image.pixels.cols,
                  image.pixels.rows,
                  {}};
      frame.lost_in_space =
          solve_frame(frame.stars, frame.width, frame.height, *made.catalogue, *made.database, {});
      made.frames.push_back(std::move(frame));
    }
    return made;
  }();
  return s;
}

void LostInSpace(benchmark::State& state) {
  const Setup& s = setup();
  const Frame& frame = s.frames.at(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    CameraSolution solution =
        solve_frame(frame.stars, frame.width, frame.height, *s.catalogue, *s.database, {});
    benchmark::DoNotOptimize(solution);
    if (!solution.solved) state.SkipWithError(solution.reason.c_str());
  }
  state.counters["stars"] = static_cast<double>(frame.stars.size());
}

void Tracking(benchmark::State& state) {
  const Setup& s = setup();
  const Frame& frame = s.frames.at(static_cast<std::size_t>(state.range(0)));
  SolveOptions options;
  const Eigen::Quaterniond off =
      frame.lost_in_space.q_inertial_from_camera *
      Eigen::AngleAxisd(0.1 * std::numbers::pi / 180, Eigen::Vector3d(1, 1, 0).normalized());
  options.prior = AttitudePrior{off, 0.5, frame.lost_in_space.camera.focal_px};
  for (auto _ : state) {
    CameraSolution solution =
        solve_frame(frame.stars, frame.width, frame.height, *s.catalogue, *s.database, options);
    benchmark::DoNotOptimize(solution);
    if (solution.mode != "tracking") state.SkipWithError("did not track");
  }
}

// A field of 50 random dots: no pattern is credible, so every 4-set of the 30 brightest is
// tried (the cost of a frame that does not solve).
void RandomDotsNeverSolve(benchmark::State& state) {
  const Setup& s = setup();
  std::mt19937_64 random(1);
  std::uniform_real_distribution<double> x(0, 1023), y(0, 767), flux(0.01, 1);
  std::vector<ExtractedStar> dots(50);
  for (auto& dot : dots) {
    dot.x_px = x(random);
    dot.y_px = y(random);
    dot.sigma_x_px = dot.sigma_y_px = 0.2;
    dot.flux = flux(random);
  }
  for (auto _ : state) {
    CameraSolution solution = solve_frame(dots, 1024, 768, *s.catalogue, *s.database, {});
    benchmark::DoNotOptimize(solution);
    if (solution.solved) state.SkipWithError("random dots solved");
  }
}

void LoadDatabaseFromCache(benchmark::State& state) {
  const Setup& s = setup();
  for (auto _ : state) {
    auto database = PatternDatabase::build_or_load(*s.catalogue, {}, kCache, {});
    if (!database->loaded_from_cache()) state.SkipWithError("not loaded from the cache");
    benchmark::DoNotOptimize(database);
  }
}

BENCHMARK(LostInSpace)->DenseRange(0, 7)->Unit(benchmark::kMillisecond);
BENCHMARK(Tracking)->DenseRange(0, 7)->Unit(benchmark::kMillisecond);
BENCHMARK(RandomDotsNeverSolve)->Unit(benchmark::kMillisecond);
BENCHMARK(LoadDatabaseFromCache)->Unit(benchmark::kMillisecond);

}  // namespace
