// Star-camera frames: reading (image_io) and star extraction (extraction). Synthetic frames are
// drawn here by an independent renderer (a Gaussian integrated over each pixel with erf, shot
// and read noise), so the extractor's centroids and sigmas are checked against known truth;
// the 8 real frames of the ESA tetra3 test set check it on a real sky.

#include <fitsio.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <vector>

#include "extraction.hpp"
#include "image_io.hpp"
#include "larmor/flight/star_camera.hpp"

namespace fs = std::filesystem;
using namespace larmor;
using namespace larmor::starcamera;

namespace {

const fs::path kRealFrames = fs::path(LARMOR_SHARED_DATA_DIR) / "real" / "tetra3_esa_images";

std::vector<fs::path> real_frames() {
  std::vector<fs::path> files;
  if (fs::is_directory(kRealFrames))
    for (const auto& entry : fs::directory_iterator(kRealFrames))
      if (entry.path().extension() == ".tiff") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : dir_(fs::temp_directory_path() /
             ("larmor-camextract-" + name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~TempDir() { fs::remove_all(dir_); }
  [[nodiscard]] fs::path operator/(const std::string& file) const { return dir_ / file; }

 private:
  fs::path dir_;
};

void write_bytes(const fs::path& file, const std::vector<unsigned char>& bytes) {
  std::ofstream(file, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
}
std::vector<unsigned char> read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// ---- the independent renderer: expected electrons per pixel, then noise

// The fraction of a 1-D Gaussian (centre c, sigma s) that falls on pixel i (i - 0.5 .. i + 0.5).
double pixel_fraction(int i, double c, double s) {
  const double k = 1 / (s * std::sqrt(2.0));
  return 0.5 * (std::erf((i + 0.5 - c) * k) - std::erf((i - 0.5 - c) * k));
}

struct Scene {
  int width = 1024, height = 768;
  double background_e = 200;  // sky per pixel, electrons
  double read_noise_e = 5;
  double gain_e_per_dn = 1;
  double psf_sigma_px = 1.2;
  cv::Mat expected;  // CV_64F, electrons (no noise)
  Scene() { expected = cv::Mat(height, width, CV_64F, cv::Scalar(background_e)); }

  void add_star(double x, double y, double electrons) {
    const int r = static_cast<int>(std::ceil(6 * psf_sigma_px));
    const int xi = static_cast<int>(std::lround(x)), yi = static_cast<int>(std::lround(y));
    for (int py = std::max(0, yi - r); py <= std::min(height - 1, yi + r); ++py) {
      const double fy = pixel_fraction(py, y, psf_sigma_px);
      for (int px = std::max(0, xi - r); px <= std::min(width - 1, xi + r); ++px)
        expected.at<double>(py, px) += electrons * fy * pixel_fraction(px, x, psf_sigma_px);
    }
  }
  // A star moving uniformly from p0 to p1 during the exposure: the same light in each of many
  // sub-steps along the segment.
  void add_streak(cv::Point2d p0, cv::Point2d p1, double electrons) {
    const int steps = 400;
    for (int s = 0; s < steps; ++s) {
      const double t = (s + 0.5) / steps;
      add_star(p0.x + t * (p1.x - p0.x), p0.y + t * (p1.y - p0.y), electrons / steps);
    }
  }
  // 16-bit DN with shot noise (Poisson in electrons) and Gaussian read noise.
  [[nodiscard]] cv::Mat render(std::mt19937& random, double offset_dn = 100) const {
    cv::Mat image(height, width, CV_16UC1);
    std::normal_distribution<double> read(0, read_noise_e);
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        const double mean = expected.at<double>(y, x);
        const double electrons =
            mean > 1e4 ? mean + std::sqrt(mean) * std::normal_distribution<double>(0, 1)(random)
                       : static_cast<double>(std::poisson_distribution<long>(mean)(random));
        const double dn = offset_dn + (electrons + read(random)) / gain_e_per_dn;
        image.at<std::uint16_t>(y, x) =
            static_cast<std::uint16_t>(std::clamp(std::lround(dn), 0L, 65535L));
      }
    return image;
  }
};

struct TrueStar {
  double x, y, electrons;
};

// Stars on a jittered grid (no two closer than ~100 px), sub-pixel positions, a range of
// brightness from about 20 to 500 times the noise of a star's window.
std::vector<TrueStar> grid_stars(std::mt19937& random, int columns, int rows, const Scene& scene) {
  std::uniform_real_distribution<double> jitter(-20, 20);
  std::uniform_real_distribution<double> log_flux(std::log(4e3), std::log(1e5));
  std::vector<TrueStar> stars;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < columns; ++i)
      stars.push_back({(i + 0.5) * scene.width / columns + jitter(random),
                       (j + 0.5) * scene.height / rows + jitter(random),
                       std::exp(log_flux(random))});
  return stars;
}

// The extracted star nearest to (x, y), if any within max_px.
const ExtractedStar* nearest(const FrameExtraction& found, double x, double y, double max_px) {
  const ExtractedStar* best = nullptr;
  double best_d = max_px;
  for (const auto& s : found.stars) {
    const double d = std::hypot(s.x_px - x, s.y_px - y);
    if (d < best_d) {
      best_d = d;
      best = &s;
    }
  }
  return best;
}

double stddev(const std::vector<double>& v) {
  double mean = 0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double sum = 0;
  for (double x : v) sum += (x - mean) * (x - mean);
  return std::sqrt(sum / static_cast<double>(v.size() - 1));
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Extraction on synthetic frames

TEST(CameraExtraction, CentroidsAgainstTruthWithHonestSigmas) {
  std::mt19937 random(11);
  ExtractionOptions options;
  options.gain_e_per_dn = 1;
  std::vector<double> pull_x, pull_y, error;
  int rendered = 0, found = 0;
  for (int frame = 0; frame < 6; ++frame) {
    Scene scene;
    const auto stars = grid_stars(random, 8, 6, scene);
    for (const auto& s : stars) scene.add_star(s.x, s.y, s.electrons);
    const auto result = extract_stars(scene.render(random), 16, options);
    ASSERT_EQ(result.flags, 0u) << result.reason;
    // Every rendered star is found, and nothing else (no false detections from the noise).
    EXPECT_EQ(result.stars.size(), stars.size()) << "frame " << frame;
    rendered += static_cast<int>(stars.size());
    for (const auto& s : stars) {
      const auto* match = nearest(result, s.x, s.y, 2);
      if (match == nullptr) continue;
      ++found;
      pull_x.push_back((match->x_px - s.x) / match->sigma_x_px);
      pull_y.push_back((match->y_px - s.y) / match->sigma_y_px);
      error.push_back(std::hypot(match->x_px - s.x, match->y_px - s.y));
    }
    // The noise estimate: sky shot noise and read noise, in DN.
    EXPECT_NEAR(result.noise_sigma, std::sqrt(200.0 + 25.0), 0.05 * std::sqrt(225.0));
  }
  EXPECT_EQ(found, rendered);
  std::sort(error.begin(), error.end());
  const double median_error = error[error.size() / 2];
  EXPECT_LT(median_error, 0.05) << "median centroid error, px";
  // Sigmas honest within 30 %: the pulls' spread is near 1.
  const double sx = stddev(pull_x), sy = stddev(pull_y);
  EXPECT_GT(sx, 0.7);
  EXPECT_LT(sx, 1.3);
  EXPECT_GT(sy, 0.7);
  EXPECT_LT(sy, 1.3);
  std::cout << "centroid error median " << median_error << " px over " << found
            << " stars; pull widths x " << sx << ", y " << sy << "\n";
}

TEST(CameraExtraction, FaintStarsSigmasFromTheBackgroundAlone) {
  // Stars near the sky: the sigma without the gain (background noise only) is close to right.
  std::mt19937 random(12);
  ExtractionOptions options;  // gain unknown
  std::vector<double> pull_x;
  for (int frame = 0; frame < 6; ++frame) {
    Scene scene;
    scene.background_e = 2000;
    auto stars = grid_stars(random, 8, 6, scene);
    for (auto& s : stars) {
      s.electrons = 6000;  // about 25 sigma in the sum
      scene.add_star(s.x, s.y, s.electrons);
    }
    const auto result = extract_stars(scene.render(random), 16, options);
    ASSERT_EQ(result.flags, 0u) << result.reason;
    EXPECT_EQ(result.stars.size(), stars.size());
    for (const auto& s : stars)
      if (const auto* match = nearest(result, s.x, s.y, 2))
        pull_x.push_back((match->x_px - s.x) / match->sigma_x_px);
  }
  ASSERT_GT(pull_x.size(), 250u);
  EXPECT_GT(stddev(pull_x), 0.7);
  EXPECT_LT(stddev(pull_x), 1.3);
}

TEST(CameraExtraction, BackgroundGradientDoesNotMakeStars) {
  // A sky brightening by a factor of 3 across the frame (twilight, moonlight): the per-cell
  // background follows it, so only the rendered stars are found and their fluxes are right.
  std::mt19937 random(13);
  Scene scene;
  for (int y = 0; y < scene.height; ++y)
    for (int x = 0; x < scene.width; ++x)
      scene.expected.at<double>(y, x) = 200 + 400.0 * x / scene.width + 100.0 * y / scene.height;
  const auto stars = grid_stars(random, 6, 4, scene);
  for (const auto& s : stars) scene.add_star(s.x, s.y, s.electrons);
  const auto result = extract_stars(scene.render(random), 16, {});
  ASSERT_EQ(result.flags, 0u) << result.reason;
  EXPECT_EQ(result.stars.size(), stars.size());
  for (const auto& f : result.stars) {
    bool known = false;
    for (const auto& s : stars) known = known || std::hypot(f.x_px - s.x, f.y_px - s.y) < 1;
    if (!known)
      std::cout << "spurious at " << f.x_px << ", " << f.y_px << " snr " << f.snr << " pixels "
                << f.pixels << "\n";
  }
  for (const auto& s : stars) {
    const auto* match = nearest(result, s.x, s.y, 1);
    ASSERT_NE(match, nullptr) << s.x << " " << s.y;
    EXPECT_NEAR(match->flux, s.electrons, 0.05 * s.electrons + 5 * match->flux / match->snr);
  }
}

TEST(CameraExtraction, HotPixelsLargeBlobAndLineAreRejected) {
  std::mt19937 random(14);
  Scene scene;
  const auto stars = grid_stars(random, 5, 4, scene);
  for (const auto& s : stars) scene.add_star(s.x, s.y, s.electrons);
  // A 30x30 uniform blob (a reflection, the Moon's glint) and a long thin line (a satellite
  // or an aircraft) in the gaps between the stars' rows and columns.
  const cv::Rect block(0 * 1024 / 5 + 170, 60, 30, 30);
  scene.expected(block) += 3000;
  for (int x = 100; x < 900; ++x) scene.expected.at<double>(768 / 2, x) += 2000;
  // Hot pixels: single pixels far above their neighbours.
  std::uniform_int_distribution<int> column(5, 1018), row(5, 762);
  std::vector<cv::Point> hot;
  while (hot.size() < 25) {
    const cv::Point p(column(random), row(random));
    bool clear =
        std::abs(p.y - 768 / 2) > 8 && !(block + cv::Size(8, 8) - cv::Point(4, 4)).contains(p);
    for (const auto& s : stars) clear = clear && std::hypot(p.x - s.x, p.y - s.y) > 12;
    if (clear) hot.push_back(p);
  }
  cv::Mat image = scene.render(random);
  for (const auto& p : hot) image.at<std::uint16_t>(p) = 20000;
  const auto result = extract_stars(image, 16, {});
  ASSERT_EQ(result.flags, 0u) << result.reason;
  EXPECT_EQ(result.stars.size(), stars.size());
  for (const auto& s : stars) EXPECT_NE(nearest(result, s.x, s.y, 1), nullptr);
  // The 25 hot pixels, and perhaps the line's two end pixels (one neighbour on the line: a
  // spike to the neighbour test; the line is rejected as a blob either way).
  EXPECT_GE(result.hot_pixels, 25);
  EXPECT_LE(result.hot_pixels, 27);
  EXPECT_GE(result.rejected_blobs, 2);
  for (const auto& s : result.stars) {
    EXPECT_FALSE(cv::Rect(block.x - 10, block.y - 10, 50, 50).contains(cv::Point(s.x_px, s.y_px)));
    EXPECT_GT(std::abs(s.y_px - 768 / 2), 5);
  }
}

TEST(CameraExtraction, SmearedStarCentresOnTheMidExposurePoint) {
  std::mt19937 random(15);
  Scene scene;
  const cv::Point2d p0(300.3, 400.6), p1(321.9, 388.1);  // 25 px at -30 deg
  scene.add_streak(p0, p1, 80000);
  scene.add_star(700.4, 200.7, 30000);  // a point star too, for the unsmeared case
  const cv::Mat image = scene.render(random);
  const cv::Point2d mid = (p0 + p1) * 0.5;

  ExtractionOptions smeared;
  smeared.smear_px = {p1.x - p0.x, p1.y - p0.y};
  const auto with_smear = extract_stars(image, 16, smeared);
  ASSERT_EQ(with_smear.flags, 0u) << with_smear.reason;
  const auto* streak = nearest(with_smear, mid.x, mid.y, 3);
  ASSERT_NE(streak, nullptr);
  // The intensity-weighted centre of a uniform streak is its midpoint.
  EXPECT_NEAR(streak->x_px, mid.x, std::max(0.1, 4 * streak->sigma_x_px));
  EXPECT_NEAR(streak->y_px, mid.y, std::max(0.1, 4 * streak->sigma_y_px));
  EXPECT_NEAR(streak->flux, 80000, 0.05 * 80000);

  // Without the smear the streak is 25 px long on a 1.2 px PSF: far too elongated for a
  // star, so it is rejected (not reported at a wrong place); the point star stays.
  const auto without = extract_stars(image, 16, {});
  ASSERT_EQ(without.flags, 0u) << without.reason;
  EXPECT_EQ(nearest(without, mid.x, mid.y, 20), nullptr);
  EXPECT_NE(nearest(without, 700.4, 200.7, 0.5), nullptr);
  EXPECT_GE(without.rejected_blobs, 1);
}

TEST(CameraExtraction, BlankFrames) {
  cv::Mat flat(768, 1024, CV_16UC1, cv::Scalar(1234));
  const auto constant = extract_stars(flat, 16, {});
  EXPECT_EQ(constant.flags, camera_frame_flag::blank);
  EXPECT_NE(constant.reason.find("no signal"), std::string::npos) << constant.reason;
  EXPECT_TRUE(constant.stars.empty());

  // Sky and noise only, several noise draws (before min_snr, one frame in five kept a
  // blob of the noise's skewed tail; 60 of 60 were blank with it).
  for (int seed = 16; seed < 22; ++seed) {
    std::mt19937 random(seed);
    Scene scene;
    const auto noise = extract_stars(scene.render(random), 16, {});
    EXPECT_EQ(noise.flags, camera_frame_flag::blank)
        << seed << ": " << noise.stars.size() << " stars";
    EXPECT_NE(noise.reason.find("blank"), std::string::npos) << noise.reason;
    EXPECT_NEAR(noise.noise_sigma, 15, 0.75);
  }
}

TEST(CameraExtraction, SaturatedEightBitFrame) {
  cv::Mat white(480, 640, CV_8UC1, cv::Scalar(255));
  white(cv::Rect(0, 0, 200, 100)) = 40;  // a little dark corner
  const auto result = extract_stars(white, 8, {});
  EXPECT_EQ(result.flags, camera_frame_flag::saturated);
  EXPECT_NE(result.reason.find("full scale"), std::string::npos) << result.reason;
  // A 16-bit frame at its full scale too.
  cv::Mat full(100, 100, CV_16UC1, cv::Scalar(65535));
  EXPECT_EQ(extract_stars(full, 16, {}).flags, camera_frame_flag::saturated);
  // 12 bits in a 16-bit container: full scale 4095.
  cv::Mat twelve(100, 100, CV_16UC1, cv::Scalar(4095));
  EXPECT_EQ(extract_stars(twelve, 12, {}).flags, camera_frame_flag::saturated);
}

TEST(CameraExtraction, BrightestFirstAndMaxStars) {
  std::mt19937 random(17);
  Scene scene;
  const auto stars = grid_stars(random, 8, 6, scene);
  for (const auto& s : stars) scene.add_star(s.x, s.y, s.electrons);
  ExtractionOptions options;
  options.max_stars = 10;
  const auto result = extract_stars(scene.render(random), 16, options);
  ASSERT_EQ(result.stars.size(), 10u);
  std::vector<double> truth;
  for (const auto& s : stars) truth.push_back(s.electrons);
  std::sort(truth.rbegin(), truth.rend());
  for (std::size_t i = 0; i + 1 < result.stars.size(); ++i)
    EXPECT_GE(result.stars[i].flux, result.stars[i + 1].flux);
  // The tenth kept is as bright as the tenth rendered (within its noise and 5 %).
  EXPECT_NEAR(result.stars[9].flux, truth[9], 0.05 * truth[9] + 5 * truth[9] / result.stars[9].snr);
}

// ---------------------------------------------------------------------------------------
// Real frames

TEST(CameraExtraction, RealFramesGiveAtLeastTenStars) {
  const auto files = real_frames();
  if (files.size() != 8) GTEST_SKIP() << "the real frames are not at " << kRealFrames;
  for (const auto& file : files) {
    const auto image = load_image(file);
    ASSERT_EQ(image.flags, 0u) << image.reason;
    EXPECT_EQ(image.bits, 16);
    EXPECT_EQ(image.pixels.cols, 1024);
    EXPECT_EQ(image.pixels.rows, 768);
    const auto result = extract_stars(image.pixels, image.bits, {});
    EXPECT_EQ(result.flags, 0u) << result.reason;
    EXPECT_GE(result.stars.size(), 10u) << file.filename();
    std::cout << file.filename().string() << ": " << result.stars.size() << " stars, background "
              << result.background << " DN, noise " << result.noise_sigma << " DN, "
              << result.hot_pixels << " hot pixels, " << result.rejected_blobs
              << " blobs rejected; brightest at (" << result.stars.front().x_px << ", "
              << result.stars.front().y_px << ") snr " << result.stars.front().snr << "\n";
  }
}

// ---------------------------------------------------------------------------------------
// Reading frames: good and bad files

TEST(CameraImageIo, MissingFile) {
  const auto image = load_image("/nonexistent/frame_0001.tiff");
  EXPECT_EQ(image.flags, camera_frame_flag::missing);
  EXPECT_TRUE(image.pixels.empty());
  EXPECT_NE(image.reason.find("/nonexistent/frame_0001.tiff"), std::string::npos) << image.reason;
}

TEST(CameraImageIo, TruncatedTiffIsUnreadableNotHalfBlack) {
  const auto files = real_frames();
  if (files.empty()) GTEST_SKIP() << "the real frames are not at " << kRealFrames;
  TempDir dir("truncated-tiff");
  auto bytes = read_bytes(files.front());
  bytes.resize(bytes.size() / 2);
  write_bytes(dir / "half.tiff", bytes);
  const auto image = load_image(dir / "half.tiff");
  EXPECT_EQ(image.flags, camera_frame_flag::unreadable) << image.reason;
  EXPECT_TRUE(image.pixels.empty());
  EXPECT_NE(image.reason.find("half.tiff"), std::string::npos) << image.reason;
  EXPECT_NE(image.reason.find("truncated"), std::string::npos) << image.reason;
}

TEST(CameraImageIo, TruncatedPngAndJpegAreUnreadable) {
  TempDir dir("truncated-png");
  std::mt19937 random(18);
  Scene scene;
  scene.add_star(500, 400, 50000);
  const cv::Mat frame = scene.render(random);
  ASSERT_TRUE(cv::imwrite((dir / "whole.png").string(), frame));
  cv::Mat eight;
  frame.convertTo(eight, CV_8U, 1.0 / 4);
  ASSERT_TRUE(cv::imwrite((dir / "whole.jpg").string(), eight));
  for (const std::string name : {"png", "jpg"}) {
    const auto whole = load_image(dir / ("whole." + name));
    ASSERT_EQ(whole.flags, 0u) << whole.reason;
    auto bytes = read_bytes(dir / ("whole." + name));
    bytes.resize(bytes.size() / 2);
    write_bytes(dir / ("half." + name), bytes);
    const auto half = load_image(dir / ("half." + name));
    EXPECT_EQ(half.flags, camera_frame_flag::unreadable) << name << ": " << half.reason;
    EXPECT_TRUE(half.pixels.empty()) << name;
  }
  // The whole PNG reads back exactly (16-bit, lossless).
  const auto back = load_image(dir / "whole.png");
  EXPECT_EQ(back.bits, 16);
  EXPECT_EQ(cv::norm(back.pixels, frame, cv::NORM_INF), 0);
}

TEST(CameraImageIo, GarbageBytesAndEmptyFileAreUnreadable) {
  TempDir dir("garbage");
  std::mt19937 random(19);
  std::vector<unsigned char> garbage(100000);
  for (auto& b : garbage) b = static_cast<unsigned char>(random());
  for (const std::string name : {"noise.tiff", "noise.png", "noise.jpg", "noise.fits"}) {
    write_bytes(dir / name, garbage);
    const auto image = load_image(dir / name);
    EXPECT_EQ(image.flags, camera_frame_flag::unreadable) << name << ": " << image.reason;
    EXPECT_NE(image.reason.find(name), std::string::npos) << image.reason;
  }
  write_bytes(dir / "empty.tiff", {});
  EXPECT_EQ(load_image(dir / "empty.tiff").flags, camera_frame_flag::unreadable);
  fs::create_directories(dir / "folder.png");
  EXPECT_EQ(load_image(dir / "folder.png").flags, camera_frame_flag::unreadable);
}

TEST(CameraImageIo, ColourPngBecomesGrey) {
  TempDir dir("colour");
  cv::Mat colour(60, 80, CV_8UC3);
  cv::randu(colour, 0, 256);
  ASSERT_TRUE(cv::imwrite((dir / "colour.png").string(), colour));
  const auto image = load_image(dir / "colour.png");
  ASSERT_EQ(image.flags, 0u) << image.reason;
  EXPECT_EQ(image.bits, 8);
  ASSERT_EQ(image.pixels.type(), CV_8UC1);
  // Luma Y = 0.299 R + 0.587 G + 0.114 B, computed here independently (OpenCV stores B, G, R).
  for (int y = 0; y < colour.rows; ++y)
    for (int x = 0; x < colour.cols; ++x) {
      const auto bgr = colour.at<cv::Vec3b>(y, x);
      const double luma = 0.299 * bgr[2] + 0.587 * bgr[1] + 0.114 * bgr[0];
      ASSERT_NEAR(image.pixels.at<std::uint8_t>(y, x), luma, 1.0) << x << "," << y;
    }
}

TEST(CameraImageIo, FloatTiffIsRefusedWithTheReason) {
  TempDir dir("float");
  cv::Mat real(40, 50, CV_32FC1, cv::Scalar(0.5));
  ASSERT_TRUE(cv::imwrite((dir / "float.tiff").string(), real));
  const auto image = load_image(dir / "float.tiff");
  EXPECT_EQ(image.flags, camera_frame_flag::unreadable);
  EXPECT_NE(image.reason.find("expected an 8- or 16-bit greyscale image, got 32-bit float"),
            std::string::npos)
      << image.reason;
}

namespace {
// Writes a 2-D FITS image with CFITSIO: BITPIX 16 with BZERO 32768 (unsigned) or BITPIX 8.
void write_fits(const fs::path& file, const cv::Mat& image) {
  fitsfile* fits = nullptr;
  int status = 0;
  const std::string name = "!" + file.string();  // '!' overwrites
  fits_create_file(&fits, name.c_str(), &status);
  long axes[2] = {image.cols, image.rows};
  const bool bytes = image.type() == CV_8UC1;
  fits_create_img(fits, bytes ? BYTE_IMG : USHORT_IMG, 2, axes, &status);
  long first[2] = {1, 1};
  cv::Mat copy = image.clone();
  fits_write_pix(fits, bytes ? TBYTE : TUSHORT, first, static_cast<long>(image.total()), copy.data,
                 &status);
  fits_close_file(fits, &status);
  ASSERT_EQ(status, 0) << "CFITSIO status " << status;
}
}  // namespace

TEST(CameraImageIo, FitsRoundTrip) {
  TempDir dir("fits");
  cv::Mat sixteen(77, 101, CV_16UC1);
  cv::randu(sixteen, 0, 65536);
  sixteen.at<std::uint16_t>(0, 0) = 65535;
  sixteen.at<std::uint16_t>(0, 1) = 0;
  sixteen.at<std::uint16_t>(76, 100) = 32768;
  write_fits(dir / "frame.fits", sixteen);
  const auto image = load_image(dir / "frame.fits");
  ASSERT_EQ(image.flags, 0u) << image.reason;
  EXPECT_EQ(image.bits, 16);
  ASSERT_EQ(image.pixels.type(), CV_16UC1);
  ASSERT_EQ(image.pixels.size(), sixteen.size());
  EXPECT_EQ(cv::norm(image.pixels, sixteen, cv::NORM_INF), 0);  // first row stays row 0

  cv::Mat eight(30, 40, CV_8UC1);
  cv::randu(eight, 0, 256);
  write_fits(dir / "frame8.fit", eight);
  const auto image8 = load_image(dir / "frame8.fit");
  ASSERT_EQ(image8.flags, 0u) << image8.reason;
  EXPECT_EQ(image8.bits, 8);
  EXPECT_EQ(cv::norm(image8.pixels, eight, cv::NORM_INF), 0);

  // Truncated FITS: unreadable.
  auto bytes = read_bytes(dir / "frame.fits");
  bytes.resize(bytes.size() / 2);
  write_bytes(dir / "half.fits", bytes);
  EXPECT_EQ(load_image(dir / "half.fits").flags, camera_frame_flag::unreadable);
}

TEST(CameraImageIo, FitsOtherDepthsAreRefused) {
  TempDir dir("fits-float");
  fitsfile* fits = nullptr;
  int status = 0;
  const std::string name = "!" + (dir / "float.fits").string();
  fits_create_file(&fits, name.c_str(), &status);
  long axes[2] = {10, 10};
  fits_create_img(fits, FLOAT_IMG, 2, axes, &status);
  std::vector<float> values(100, 1.5f);
  long first[2] = {1, 1};
  fits_write_pix(fits, TFLOAT, first, 100, values.data(), &status);
  fits_close_file(fits, &status);
  ASSERT_EQ(status, 0);
  const auto image = load_image(dir / "float.fits");
  EXPECT_EQ(image.flags, camera_frame_flag::unreadable);
  EXPECT_NE(image.reason.find("BITPIX = -32 refused"), std::string::npos) << image.reason;
}

TEST(CameraImageIo, ImageViewWrapsWithoutCopy) {
  CameraImages::Image frame;
  frame.width = 4;
  frame.height = 3;
  frame.pixels = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  const cv::Mat view = image_view(frame);
  ASSERT_EQ(view.type(), CV_16UC1);
  EXPECT_EQ(view.cols, 4);
  EXPECT_EQ(view.rows, 3);
  EXPECT_EQ(static_cast<const void*>(view.data), static_cast<const void*>(frame.pixels.data()));
  EXPECT_EQ(view.at<std::uint16_t>(2, 1), 10);
  frame.pixels.pop_back();  // inconsistent size: an empty view, not a read past the end
  EXPECT_TRUE(image_view(frame).empty());
}

// ---------------------------------------------------------------------------------------
// Real frames against the sky: the reference attitudes (tetra3, README: good to 10-20 arcsec)
// put BSC5 stars on each frame through the pinhole model; the brightest extracted stars must
// fall on them. This checks detection and centroids on a real sky, independently of any
// identification code (a pixel is about 40 arcsec).

#include "camera_model.hpp"
#include "larmor/flight/stars.hpp"

namespace {
struct Reference {
  std::string file;
  double ra_deg, dec_deg, roll_deg, fov_deg;
};
std::vector<Reference> reference_solutions() {
  std::vector<Reference> out;
  std::ifstream in(kRealFrames / "reference_solutions_tetra3.csv");
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream text(line);
    for (std::string field; std::getline(text, field, ',');) fields.push_back(field);
    if (fields.size() < 7) continue;
    out.push_back({fields[0], std::stod(fields[3]), std::stod(fields[4]), std::stod(fields[5]),
                   std::stod(fields[6])});
  }
  return out;
}

// How many of the `brightest` extracted stars have a catalogue star (projected with the
// reference attitude) within 2 px, and their rms distance.
struct SkyCheck {
  int matched = 0;
  std::size_t brightest = 0;
  double rms_px = 0;
};
SkyCheck check_against_sky(const FrameExtraction& found,
                           const Reference& reference,
                           const StarCatalogue& catalogue,
                           std::size_t brightest) {
  const auto ra = catalogue[StarCatalogue::ra_deg];
  const auto de = catalogue[StarCatalogue::de_deg];
  const double to_rad = M_PI / 180;
  const auto camera = CameraIntrinsics::from_fov(1024, 768, reference.fov_deg);
  const Eigen::Quaterniond q =
      attitude_of({reference.ra_deg, reference.dec_deg, reference.roll_deg});
  std::vector<Eigen::Vector2d> projected;
  for (std::size_t i = 0; i < ra.size(); ++i) {
    const Eigen::Vector3d v_inertial(std::cos(de[i] * to_rad) * std::cos(ra[i] * to_rad),
                                     std::cos(de[i] * to_rad) * std::sin(ra[i] * to_rad),
                                     std::sin(de[i] * to_rad));
    if (const auto pixel = pixel_of(camera, q.conjugate() * v_inertial))
      if (inside(camera, *pixel, -5)) projected.push_back(*pixel);
  }
  SkyCheck check;
  check.brightest = std::min(brightest, found.stars.size());
  double sum2 = 0;
  for (std::size_t k = 0; k < check.brightest; ++k) {
    double best = 1e9;
    for (const auto& p : projected)
      best = std::min(best, std::hypot(p.x() - found.stars[k].x_px, p.y() - found.stars[k].y_px));
    if (best < 2) {
      ++check.matched;
      sum2 += best * best;
    } else if (std::getenv("LARMOR_DEBUG_EXTRACTION") != nullptr) {
      const auto& s = found.stars[k];
      std::cout << "  unmatched #" << k << " at (" << s.x_px << ", " << s.y_px << ") snr " << s.snr
                << " pixels " << s.pixels << " flux " << s.flux << "\n";
    }
  }
  check.rms_px = check.matched > 0 ? std::sqrt(sum2 / check.matched) : 0;
  return check;
}

const fs::path kBsc = "/usr/share/xplanet/stars/BSC";

}  // namespace

TEST(CameraExtraction, RealFramesBrightestStarsLieOnCatalogueStars) {
  const auto references = reference_solutions();
  if (references.size() != 8 || !fs::exists(kBsc))
    GTEST_SKIP() << "needs " << kRealFrames << " and " << kBsc;
  const auto catalogue = read_star_catalogue(kBsc, 7.0);
  int total_matched = 0;
  for (const auto& reference : references) {
    const auto image = load_image(kRealFrames / reference.file);
    ASSERT_EQ(image.flags, 0u) << image.reason;
    const auto found = extract_stars(image.pixels, image.bits, {});
    const auto check = check_against_sky(found, reference, *catalogue, 15);
    std::cout << reference.file << ": " << check.matched << " of the " << check.brightest
              << " brightest on a catalogue star, rms " << check.rms_px << " px\n";
    // Measured: 8-15 of 15 (the others fainter than V 7, or noise, at snr 9-37), rms
    // 0.17-0.48 px (6-19 arcsec, the references' own accuracy).
    EXPECT_GE(check.matched, 7) << reference.file;
    EXPECT_LT(check.rms_px, 0.6) << reference.file;
    total_matched += check.matched;
  }
  EXPECT_GE(total_matched, 95);
}

TEST(CameraExtraction, RealFramesAsEightBitJpegStillShowTheirStars) {
  // Another camera's kind of frame: 8 bits, a stretched sky, lossy JPEG blocks.
  const auto references = reference_solutions();
  if (references.size() != 8 || !fs::exists(kBsc))
    GTEST_SKIP() << "needs " << kRealFrames << " and " << kBsc;
  const auto catalogue = read_star_catalogue(kBsc, 7.0);
  TempDir dir("jpeg");
  int total_matched = 0;
  for (const auto& reference : references) {
    const auto image = load_image(kRealFrames / reference.file);
    ASSERT_EQ(image.flags, 0u) << image.reason;
    // The sky at about 20 DN, its noise about 3 DN.
    const double background = cv::mean(image.pixels)[0];
    cv::Mat eight;
    image.pixels.convertTo(eight, CV_8U, 0.02, 20 - 0.02 * background);
    ASSERT_TRUE(cv::imwrite((dir / "frame.jpg").string(), eight, {cv::IMWRITE_JPEG_QUALITY, 90}));
    const auto jpeg = load_image(dir / "frame.jpg");
    ASSERT_EQ(jpeg.flags, 0u) << jpeg.reason;
    EXPECT_EQ(jpeg.bits, 8);
    const auto found = extract_stars(jpeg.pixels, jpeg.bits, {});
    EXPECT_EQ(found.flags, 0u) << found.reason;
    const auto check = check_against_sky(found, reference, *catalogue, 10);
    std::cout << reference.file << " as JPEG: " << found.stars.size() << " stars, " << check.matched
              << " of the " << check.brightest << " brightest on a catalogue star, rms "
              << check.rms_px << " px\n";
    total_matched += check.matched;
  }
  EXPECT_GE(total_matched, 65);  // measured: 74 of 80
}

TEST(CameraExtraction, OddSizesAndTypesNeverCrash) {
  std::mt19937 random(20);
  for (const auto& size : {cv::Size(1, 1), cv::Size(5, 3), cv::Size(17, 9), cv::Size(2000, 1),
                           cv::Size(1, 700), cv::Size(130, 70)}) {
    for (const int type : {CV_8UC1, CV_16UC1}) {
      cv::Mat image(size, type);
      cv::randn(image, 100, 10);
      if (size.area() > 20) image.at<std::uint8_t>(0) = 200;  // something to find, or not
      const auto result = extract_stars(image, type == CV_8UC1 ? 8 : 16, {});
      EXPECT_EQ(result.flags & ~(camera_frame_flag::blank), 0u) << size << ": " << result.reason;
      for (const auto& s : result.stars) {
        EXPECT_TRUE(std::isfinite(s.x_px) && std::isfinite(s.sigma_x_px)) << size;
        EXPECT_TRUE(s.x_px >= -0.5 && s.x_px <= size.width - 0.5) << size;
      }
    }
  }
  // Not an 8- or 16-bit single-channel image: a flag, not a crash.
  const auto colour = extract_stars(cv::Mat(10, 10, CV_8UC3, cv::Scalar(1, 2, 3)), 8, {});
  EXPECT_EQ(colour.flags, camera_frame_flag::unreadable);
  EXPECT_EQ(extract_stars(cv::Mat(), 16, {}).flags, camera_frame_flag::unreadable);
}

TEST(CameraImageIo, SignedFitsWithNegativePixelsIsRefused) {
  TempDir dir("fits-signed");
  fitsfile* fits = nullptr;
  int status = 0;
  const std::string name = "!" + (dir / "signed.fits").string();
  fits_create_file(&fits, name.c_str(), &status);
  long axes[2] = {4, 2};
  fits_create_img(fits, SHORT_IMG, 2, axes, &status);
  std::vector<short> values{1, 2, 3, -4, 5, 6, 7, 8};
  long first[2] = {1, 1};
  fits_write_pix(fits, TSHORT, first, 8, values.data(), &status);
  fits_close_file(fits, &status);
  ASSERT_EQ(status, 0);
  const auto image = load_image(dir / "signed.fits");
  EXPECT_EQ(image.flags, camera_frame_flag::unreadable);
  EXPECT_NE(image.reason.find("signed frames are refused"), std::string::npos) << image.reason;
}

TEST(CameraExtraction, SmearOfARateIsTheStarsMotionOverTheExposure) {
  const auto camera = CameraIntrinsics::from_fov(1024, 768, 12);
  const double rate = 0.4 * M_PI / 180, exposure = 0.05;
  // A cross-axis rate about +y_C: d v_C / dt = -omega x v_C, at the boresight (-omega_y, 0, 0),
  // so the centre's star moves by -f omega_y T along x (to first order; tan for the rest).
  const auto about_y = smear_px(camera, {0, rate, 0}, exposure);
  EXPECT_NEAR(about_y.x(), -2 * camera.focal_px * std::tan(rate * exposure / 2), 1e-9);
  EXPECT_NEAR(about_y.y(), 0, 1e-9);
  const auto about_x = smear_px(camera, {rate, 0, 0}, exposure);
  EXPECT_NEAR(about_x.y(), 2 * camera.focal_px * std::tan(rate * exposure / 2), 1e-9);
  // A roll rate leaves the centre still and turns a corner about it.
  EXPECT_LT(smear_px(camera, {0, 0, rate}, exposure).norm(), 1e-9);
  const Eigen::Vector2d corner(1023, 767);
  const auto roll = smear_px(camera, {0, 0, rate}, exposure, corner);
  const Eigen::Vector2d radius = corner - Eigen::Vector2d(camera.cx, camera.cy);
  EXPECT_NEAR(roll.norm(), radius.norm() * rate * exposure, 1e-3);
  EXPECT_NEAR(roll.dot(radius), 0, 1e-6);
  EXPECT_EQ(smear_px(camera, {0, 0, 0}, exposure), Eigen::Vector2d::Zero());
}

TEST(CameraExtraction, SharpAndWidePointSpreadFunctions) {
  // Other cameras: a nearly undersampled PSF (0.5 px sigma: the hot-pixel test must leave it
  // alone) and a soft one (2.5 px, wider than the matched filter).
  for (const double psf : {0.5, 2.5}) {
    std::mt19937 random(21);
    Scene scene;
    scene.psf_sigma_px = psf;
    const auto stars = grid_stars(random, 8, 6, scene);
    for (const auto& s : stars) scene.add_star(s.x, s.y, 3 * s.electrons);
    const auto result = extract_stars(scene.render(random), 16, {});
    ASSERT_EQ(result.flags, 0u) << result.reason;
    EXPECT_EQ(result.stars.size(), stars.size()) << "psf " << psf;
    EXPECT_EQ(result.hot_pixels, 0) << "psf " << psf;
    std::vector<double> error;
    for (const auto& s : stars)
      if (const auto* match = nearest(result, s.x, s.y, 2))
        error.push_back(std::hypot(match->x_px - s.x, match->y_px - s.y));
    ASSERT_EQ(error.size(), stars.size()) << "psf " << psf;
    std::sort(error.begin(), error.end());
    EXPECT_LT(error[error.size() / 2], 0.1) << "psf " << psf;
  }
}
