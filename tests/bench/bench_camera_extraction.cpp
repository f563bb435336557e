// Star extraction on the 8 real 1024x768 16-bit frames of the ESA tetra3 test set
// (../shared/data/real/tetra3_esa_images), one core (OpenCV's threads off). Target: median
// under 20 ms per frame for extract_stars. The frames are read once, outside the timing;
// BM_LoadTiff times the reading on its own.
//
// BM_ExtractEachFrame/i: one frame per benchmark (the median over repetitions is Google
// Benchmark's). BM_ExtractAllFrames: the 8 in turn, and the counters median_cpu_ms and
// max_cpu_ms: the CPU time of each frame's extraction, median and largest over the 8 frames
// of the last pass.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <opencv2/core.hpp>
#include <vector>

#include "extraction.hpp"
#include "image_io.hpp"

namespace {

namespace fs = std::filesystem;
using namespace larmor::starcamera;

struct Frames {
  std::vector<fs::path> files;
  std::vector<LoadedImage> images;
};

const Frames& frames() {
  static const Frames loaded = [] {
    Frames f;
    const fs::path dir = fs::path(LARMOR_SHARED_DATA_DIR) / "real" / "tetra3_esa_images";
    if (fs::is_directory(dir))
      for (const auto& entry : fs::directory_iterator(dir))
        if (entry.path().extension() == ".tiff") f.files.push_back(entry.path());
    std::sort(f.files.begin(), f.files.end());
    for (const auto& file : f.files) f.images.push_back(load_image(file));
    return f;
  }();
  return loaded;
}

double cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

void BM_ExtractEachFrame(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto& f = frames();
  const auto index = static_cast<std::size_t>(state.range(0));
  if (index >= f.images.size() || f.images[index].pixels.empty()) {
    state.SkipWithError("the real frames are not in ../shared/data/real/tetra3_esa_images");
    return;
  }
  const auto& image = f.images[index];
  std::size_t stars = 0;
  for (auto _ : state) {
    auto result = extract_stars(image.pixels, image.bits, {});
    stars = result.stars.size();
    benchmark::DoNotOptimize(result);
  }
  state.SetLabel(f.files[index].filename().string());
  state.counters["stars"] = static_cast<double>(stars);
}
BENCHMARK(BM_ExtractEachFrame)->DenseRange(0, 7)->Unit(benchmark::kMillisecond);

void BM_ExtractAllFrames(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto& f = frames();
  if (f.images.size() != 8) {
    state.SkipWithError("the real frames are not in ../shared/data/real/tetra3_esa_images");
    return;
  }
  std::vector<double> per_frame(f.images.size());
  for (auto _ : state) {
    for (std::size_t i = 0; i < f.images.size(); ++i) {
      const double start = cpu_ms();
      auto result = extract_stars(f.images[i].pixels, f.images[i].bits, {});
      benchmark::DoNotOptimize(result);
      per_frame[i] = cpu_ms() - start;
    }
  }
  std::sort(per_frame.begin(), per_frame.end());
  state.counters["median_cpu_ms"] = 0.5 * (per_frame[3] + per_frame[4]);
  state.counters["max_cpu_ms"] = per_frame.back();
}
BENCHMARK(BM_ExtractAllFrames)->Unit(benchmark::kMillisecond);

void BM_LoadTiff(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto& f = frames();
  if (f.files.empty()) {
    state.SkipWithError("the real frames are not in ../shared/data/real/tetra3_esa_images");
    return;
  }
  for (auto _ : state) {
    auto image = load_image(f.files.front());
    if (image.flags != 0 || image.pixels.cols != 1024) {
      state.SkipWithError(image.reason.c_str());
      return;
    }
    benchmark::DoNotOptimize(image);
  }
}
BENCHMARK(BM_LoadTiff)->Unit(benchmark::kMillisecond);

}  // namespace
