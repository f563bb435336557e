// Star extraction from one frame (extraction.hpp). The steps, in order:
//
//  1. Frame checks: a frame with most pixels at full scale is saturated, one whose pixels are
//     all equal is blank; neither is searched.
//  2. Background: the median of each cell of a coarse grid (stars fill a small part of a cell,
//     so they do not move its median), a 3x3 median over the grid against a cell covered by a
//     bright object, bilinear between cell centres and extrapolated along the slope of the
//     last two cells to the edges; subtracted.
//  3. Noise: the robust per-pixel sigma of each cell, 1.4826 times the median absolute
//     deviation of its pixels, on the same grid (the sky's shot noise varies with the sky);
//     the frame is divided by it, so the detection statistic is in noise units everywhere.
//  4. Hot pixels: a pixel above the threshold with at most one neighbour above a small
//     fraction of it is a spike (a star spreads over its neighbours; a line or a blob has at
//     least two on it); it is replaced by its neighbours' median, so it neither makes a blob
//     nor biases a neighbouring star.
//  5. Detection: the normalised frame smoothed by the point-spread function (a Gaussian), or,
//     when the smear is known, by the streak a star draws (that Gaussian swept along the
//     smear), thresholded at threshold_sigma times the smoothed frame's own robust sigma;
//     8-connected components.
//  6. Each blob: intensity-weighted centroid of the background-subtracted pixels in a window
//     centred on it (re-centred twice, pixels of other blobs left out), sigmas propagated from
//     the noise model; rejected when too few pixels (a spike), too large, too wide or too
//     elongated for a star once the smear is taken out, or too faint in its sum (min_snr).
//
// The centroid of a streak: a star moving at a constant rate across the exposure lays down
// equal light per unit length, so its intensity-weighted centre is the streak's midpoint,
// the star's position at mid-exposure. That is the time star_camera.csv's t_rx_s stands for.

#include "extraction.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "larmor/flight/star_camera.hpp"

namespace larmor::starcamera {

namespace {

constexpr double kMadToSigma = 1.4826;
// One DN of quantisation has a sigma of 1/sqrt(12): the floor on the noise of a frame whose
// background is a single value.
constexpr double kQuantisationSigma = 0.28867513459481287;

// The median of every step-th pixel of a float image (both directions), and its MAD.
struct RobustLevel {
  double median = 0, mad = 0;
};
RobustLevel robust_level(const cv::Mat& image, int step, std::vector<float>& samples) {
  samples.clear();
  for (int y = step / 2; y < image.rows; y += step) {
    const auto* row = image.ptr<float>(y);
    for (int x = step / 2; x < image.cols; x += step) samples.push_back(row[x]);
  }
  if (samples.empty()) return {};
  auto middle = samples.begin() + static_cast<std::ptrdiff_t>(samples.size() / 2);
  std::nth_element(samples.begin(), middle, samples.end());
  const double median = *middle;
  for (auto& s : samples) s = static_cast<float>(std::abs(s - median));
  std::nth_element(samples.begin(), middle, samples.end());
  return {median, *middle};
}

// One axis of bilinear interpolation between cell centres: for each pixel the lower cell and
// the weight of the upper one. Beyond the outer centres the weight goes below 0 or above 1:
// the edge half-cells are extrapolated along the slope of the last two cells (holding the
// edge value would leave a gradient's or a vignetting's last half cell under-subtracted).
struct AxisWeights {
  std::vector<int> lower;
  std::vector<float> upper_weight;
};
AxisWeights axis_weights(int pixels, int cells) {
  AxisWeights weights;
  weights.lower.resize(static_cast<std::size_t>(pixels));
  weights.upper_weight.resize(static_cast<std::size_t>(pixels));
  const double cell = double(pixels) / cells;
  for (int p = 0; p < pixels; ++p) {
    const double u = (p + 0.5) / cell - 0.5;  // in cell-centre units
    const int lower = cells < 2 ? 0 : std::clamp(static_cast<int>(std::floor(u)), 0, cells - 2);
    weights.lower[static_cast<std::size_t>(p)] = lower;
    weights.upper_weight[static_cast<std::size_t>(p)] =
        cells < 2 ? 0.0f : static_cast<float>(u - lower);
  }
  return weights;
}

// A 3x3 median over a grid, the grid first extended by one cell each side along its own
// slope (2 g_0 - g_1): with a replicated edge the median of a sloping sky would be pulled
// toward the inner cells at the edges (by one cell's rise), and the extrapolation to the
// frame's edge would double that.
cv::Mat median_3x3(const cv::Mat& grid) {
  cv::Mat padded(grid.rows + 2, grid.cols + 2, CV_32F);
  grid.copyTo(padded(cv::Rect(1, 1, grid.cols, grid.rows)));
  for (int j = 1; j <= grid.rows; ++j) {
    auto* row = padded.ptr<float>(j);
    row[0] = 2 * row[1] - row[2];
    row[grid.cols + 1] = 2 * row[grid.cols] - row[grid.cols - 1];
  }
  for (int i = 0; i < padded.cols; ++i) {
    padded.at<float>(0, i) = 2 * padded.at<float>(1, i) - padded.at<float>(2, i);
    padded.at<float>(grid.rows + 1, i) =
        2 * padded.at<float>(grid.rows, i) - padded.at<float>(grid.rows - 1, i);
  }
  cv::Mat filtered;
  cv::medianBlur(padded, filtered, 3);
  return filtered(cv::Rect(1, 1, grid.cols, grid.rows)).clone();
}

// The sky on a coarse grid: each cell's median (the background) and robust sigma (1.4826
// MAD), each filtered by a 3x3 median over the grid.
struct SkyGrid {
  cv::Mat level, sigma;  // CV_32F, cells_y x cells_x
  AxisWeights x, y;      // from the grid to the pixels
  double median_level = 0, median_sigma = 0;
};

template <class Pixel>
SkyGrid sky_grid(const cv::Mat& image, int cell_px, std::vector<float>& samples) {
  const int cells_x = std::max(1, static_cast<int>(std::lround(image.cols / double(cell_px))));
  const int cells_y = std::max(1, static_cast<int>(std::lround(image.rows / double(cell_px))));
  cv::Mat level(cells_y, cells_x, CV_32F), spread(cells_y, cells_x, CV_32F);
  for (int j = 0; j < cells_y; ++j) {
    const int y0 = j * image.rows / cells_y, y1 = (j + 1) * image.rows / cells_y;
    for (int i = 0; i < cells_x; ++i) {
      const int x0 = i * image.cols / cells_x, x1 = (i + 1) * image.cols / cells_x;
      // About 500 samples per cell: the median's own error is then 1.25 / sqrt(500), about
      // 0.06 of the noise sigma.
      const int area = (x1 - x0) * (y1 - y0);
      const int step = std::max(1, static_cast<int>(std::lround(std::sqrt(area / 512.0))));
      samples.clear();
      for (int y = y0 + step / 2; y < y1; y += step) {
        const auto* row = image.ptr<Pixel>(y);
        for (int x = x0 + step / 2; x < x1; x += step) samples.push_back(row[x]);
      }
      auto middle = samples.begin() + static_cast<std::ptrdiff_t>(samples.size() / 2);
      std::nth_element(samples.begin(), middle, samples.end());
      const float median = *middle;
      for (auto& v : samples) v = std::abs(v - median);
      std::nth_element(samples.begin(), middle, samples.end());
      level.at<float>(j, i) = median;
      spread.at<float>(j, i) = std::max(static_cast<float>(kMadToSigma * *middle),
                                        static_cast<float>(kQuantisationSigma));
    }
  }
  SkyGrid grid;
  if (cells_x >= 3 && cells_y >= 3) {
    grid.level = median_3x3(level);
    grid.sigma = median_3x3(spread);
  } else {
    grid.level = level;
    grid.sigma = spread;
  }
  auto median_of = [&](const cv::Mat& m) {
    samples.assign(m.begin<float>(), m.end<float>());
    auto middle = samples.begin() + static_cast<std::ptrdiff_t>(samples.size() / 2);
    std::nth_element(samples.begin(), middle, samples.end());
    return double(*middle);
  };
  grid.median_level = median_of(grid.level);
  grid.median_sigma = median_of(grid.sigma);
  grid.x = axis_weights(image.cols, cells_x);
  grid.y = axis_weights(image.rows, cells_y);
  return grid;
}

// A grid's rows interpolated along x to the image's width (cells_y x width).
void rows_along_x(const cv::Mat& grid, const AxisWeights& wx, cv::Mat& rows) {
  const int width = static_cast<int>(wx.lower.size());
  rows.create(grid.rows, width, CV_32F);
  for (int j = 0; j < grid.rows; ++j) {
    const auto* g = grid.ptr<float>(j);
    auto* out = rows.ptr<float>(j);
    for (int x = 0; x < width; ++x) {
      const int i = wx.lower[static_cast<std::size_t>(x)];
      const float t = wx.upper_weight[static_cast<std::size_t>(x)];
      out[x] = grid.cols < 2 ? g[0] : g[i] + t * (g[i + 1] - g[i]);
    }
  }
}

// The sky's sigma at a pixel, interpolated as the maps are.
double sky_sigma_at(const SkyGrid& grid, int x, int y) {
  const int i = grid.x.lower[static_cast<std::size_t>(x)];
  const int j = grid.y.lower[static_cast<std::size_t>(y)];
  const double tx = grid.x.upper_weight[static_cast<std::size_t>(x)];
  const double ty = grid.y.upper_weight[static_cast<std::size_t>(y)];
  auto at = [&](int jj, int ii) {
    return double(
        grid.sigma.at<float>(std::min(jj, grid.sigma.rows - 1), std::min(ii, grid.sigma.cols - 1)));
  };
  const double lower = at(j, i) + tx * (at(j, i + 1) - at(j, i));
  const double upper = at(j + 1, i) + tx * (at(j + 1, i + 1) - at(j + 1, i));
  return std::max(lower + ty * (upper - lower), kQuantisationSigma);
}

// Buffers kept between calls on a thread: a frame's float images are megabytes, and fresh
// allocations of that size cost more in page faults than the arithmetic on them.
struct Workspace {
  cv::Mat level_rows, sigma_rows, residual, normalised, smooth, mask, labels, stats, centroids;
  std::vector<float> samples;
  std::vector<cv::Point> candidates;
};

// One pass: the background-subtracted frame, the same in units of the local sigma, and the
// pixels of the latter above the threshold.
template <class Pixel>
void subtract_sky(const cv::Mat& image, const SkyGrid& grid, float threshold, Workspace& w) {
  rows_along_x(grid.level, grid.x, w.level_rows);
  cv::Mat inverse_sigma;
  cv::divide(1.0, grid.sigma, inverse_sigma);
  rows_along_x(inverse_sigma, grid.x, w.sigma_rows);
  w.residual.create(image.size(), CV_32F);
  w.normalised.create(image.size(), CV_32F);
  w.candidates.clear();
  const int last = grid.level.rows - 1;
  for (int y = 0; y < image.rows; ++y) {
    const int j = grid.y.lower[static_cast<std::size_t>(y)];
    const float t = grid.y.upper_weight[static_cast<std::size_t>(y)];
    const float* __restrict a = w.level_rows.ptr<float>(j);
    const float* __restrict b = w.level_rows.ptr<float>(std::min(j + 1, last));
    const float* __restrict ia = w.sigma_rows.ptr<float>(j);
    const float* __restrict ib = w.sigma_rows.ptr<float>(std::min(j + 1, last));
    const Pixel* __restrict source = image.ptr<Pixel>(y);
    float* __restrict residual = w.residual.ptr<float>(y);
    float* __restrict normalised = w.normalised.ptr<float>(y);
    for (int x = 0; x < image.cols; ++x) {
      const float r = static_cast<float>(source[x]) - (a[x] + t * (b[x] - a[x]));
      residual[x] = r;
      normalised[x] = r * (ia[x] + t * (ib[x] - ia[x]));
    }
    for (int x = 0; x < image.cols; ++x)
      if (normalised[x] > threshold) w.candidates.emplace_back(x, y);
  }
}

// The detection kernel: a Gaussian of the point-spread function's sigma swept along the
// smear vector (sampled finely along the segment), unit sum.
cv::Mat streak_kernel(const Eigen::Vector2d& smear, double psf_sigma) {
  const int half_x = static_cast<int>(std::ceil(std::abs(smear.x()) / 2 + 3 * psf_sigma));
  const int half_y = static_cast<int>(std::ceil(std::abs(smear.y()) / 2 + 3 * psf_sigma));
  cv::Mat kernel = cv::Mat::zeros(2 * half_y + 1, 2 * half_x + 1, CV_32F);
  const int steps = std::max(2, static_cast<int>(std::ceil(4 * smear.norm())) + 1);
  for (int s = 0; s < steps; ++s) {
    const Eigen::Vector2d p = smear * (double(s) / (steps - 1) - 0.5);
    for (int y = 0; y < kernel.rows; ++y)
      for (int x = 0; x < kernel.cols; ++x) {
        const double dx = x - half_x - p.x(), dy = y - half_y - p.y();
        kernel.at<float>(y, x) +=
            static_cast<float>(std::exp(-(dx * dx + dy * dy) / (2 * psf_sigma * psf_sigma)));
      }
  }
  kernel /= cv::sum(kernel)[0];
  return kernel;
}

struct Moments {
  double flux = 0, x = 0, y = 0, xx = 0, yy = 0, xy = 0;
};

}  // namespace

FrameExtraction extract_stars(const cv::Mat& image, int bits, const ExtractionOptions& options) {
  FrameExtraction result;
  if (image.empty() || image.dims != 2 || (image.type() != CV_8UC1 && image.type() != CV_16UC1)) {
    result.flags = camera_frame_flag::unreadable;
    result.reason = "extraction needs an 8- or 16-bit single-channel image";
    return result;
  }
  if (bits <= 0 || bits > 16) bits = image.type() == CV_8UC1 ? 8 : 16;
  const double full_scale = std::ldexp(1.0, bits) - 1;
  const double pixels_total = static_cast<double>(image.total());

  thread_local Workspace w;

  // 1. Frame checks.
  cv::compare(image, cv::Scalar(full_scale), w.mask, cv::CMP_GE);
  const double saturated = cv::countNonZero(w.mask) / pixels_total;
  if (saturated > options.saturated_fraction) {
    result.flags = camera_frame_flag::saturated;
    result.reason = fmt::format("saturated: {:.1f} % of the pixels at full scale ({} DN, {}-bit)",
                                100 * saturated, full_scale, bits);
    return result;
  }
  double lowest = 0, highest = 0;
  cv::minMaxLoc(image, &lowest, &highest);
  if (lowest == highest) {
    result.flags = camera_frame_flag::blank;
    result.background = lowest;
    result.reason = fmt::format("blank: no signal, every pixel is {} DN", lowest);
    return result;
  }

  // 2.-3. Background and noise, subtracted and divided out.
  const int cell_px = std::max(8, options.background_cell_px);
  const bool eight_bit = image.type() == CV_8UC1;
  const SkyGrid sky = eight_bit ? sky_grid<std::uint8_t>(image, cell_px, w.samples)
                                : sky_grid<std::uint16_t>(image, cell_px, w.samples);
  const auto threshold = static_cast<float>(options.threshold_sigma);
  if (eight_bit)
    subtract_sky<std::uint8_t>(image, sky, threshold, w);
  else
    subtract_sky<std::uint16_t>(image, sky, threshold, w);
  cv::Mat& residual = w.residual;
  cv::Mat& normalised = w.normalised;
  result.background = sky.median_level;
  result.noise_sigma = sky.median_sigma;

  // 4. Hot pixels: above the threshold, with fewer than two neighbours carrying a fair share
  // of its light (a pixel of a star, a streak or a blob has at least two).
  {
    const auto& points = w.candidates;
    std::array<float, 8> around{};
    struct Repair {
      cv::Point at;
      float residual, normalised;
    };
    std::vector<Repair> repairs;
    for (const auto& p : points) {
      if (p.x == 0 || p.y == 0 || p.x == residual.cols - 1 || p.y == residual.rows - 1) continue;
      std::size_t n = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (dx != 0 || dy != 0) around[n++] = residual.at<float>(p.y + dy, p.x + dx);
      std::sort(around.begin(), around.end());
      const float second_brightest = around[6];
      const float value = residual.at<float>(p);
      if (second_brightest < options.hot_pixel_neighbour_fraction * value) {
        const float median = 0.5f * (around[3] + around[4]);
        repairs.push_back({p, median, static_cast<float>(median / sky_sigma_at(sky, p.x, p.y))});
      }
    }
    for (const auto& repair : repairs) {
      residual.at<float>(repair.at) = repair.residual;
      normalised.at<float>(repair.at) = repair.normalised;
    }
    result.hot_pixels = static_cast<int>(repairs.size());
  }

  // 5. Detection.
  const double smear_length = options.smear_px.norm();
  const bool smeared = smear_length >= 0.5;
  cv::Mat& smooth = w.smooth;
  const int kernel_size =
      2 * static_cast<int>(std::ceil(3 * options.psf_sigma_px)) + 1;  // +-3 sigma
  if (smeared)
    cv::filter2D(normalised, smooth, CV_32F, streak_kernel(options.smear_px, options.psf_sigma_px),
                 cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
  else
    cv::GaussianBlur(normalised, smooth, cv::Size(kernel_size, kernel_size), options.psf_sigma_px,
                     0, cv::BORDER_CONSTANT);
  // Outside the frame is zero (the normalised frame's mean): a replicated or mirrored edge
  // would count its pixels twice and raise the smoothed noise along the border.
  // The smoothed frame's own robust sigma (smoothing averages the noise down, by a factor the
  // data tell better than a white-noise formula).
  const auto smooth_level = robust_level(smooth, 5, w.samples);
  const double smooth_sigma = std::max(kMadToSigma * smooth_level.mad, 1e-3);
  const double detection_threshold = smooth_level.median + options.threshold_sigma * smooth_sigma;
  cv::compare(smooth, cv::Scalar(detection_threshold), w.mask, cv::CMP_GT);
  const cv::Mat& labels = w.labels;
  const cv::Mat& stats = w.stats;
  const int blobs =
      cv::connectedComponentsWithStats(w.mask, w.labels, w.stats, w.centroids, 8, CV_32S);
  if (blobs <= 1) {
    result.flags = camera_frame_flag::blank;
    result.reason = fmt::format(
        "blank: nothing above {} sigma of the noise ({:.3g} DN per pixel; {} hot pixels removed)",
        options.threshold_sigma, result.noise_sigma, result.hot_pixels);
    return result;
  }

  // 6. Each blob.
  const Eigen::Vector2d smear_direction =
      smeared ? Eigen::Vector2d(options.smear_px / smear_length) : Eigen::Vector2d(1, 0);
  const double smear_variance = smeared ? smear_length * smear_length / 12 : 0;
  // A streak of length L sweeps the star's disc (of diameter D) along it: area A + L D.
  const double max_area =
      options.max_pixels + smear_length * 2 * std::sqrt(options.max_pixels / M_PI);
  const double variance_floor = 1.0 / 12;  // a point on one pixel
  for (int label = 1; label < blobs; ++label) {
    const int area = stats.at<int>(label, cv::CC_STAT_AREA);
    const int left = stats.at<int>(label, cv::CC_STAT_LEFT);
    const int top = stats.at<int>(label, cv::CC_STAT_TOP);
    const int width = stats.at<int>(label, cv::CC_STAT_WIDTH);
    const int height = stats.at<int>(label, cv::CC_STAT_HEIGHT);
    if (area < options.min_pixels) {  // a noise spike
      ++result.rejected_blobs;
      continue;
    }
    if (area > max_area) {
      ++result.rejected_blobs;
      continue;
    }
    // First pass: the blob's own pixels, positive weights: a centre and a shape.
    Moments shape;
    for (int y = top; y < top + height; ++y) {
      const auto* lab = labels.ptr<int>(y);
      const auto* r = residual.ptr<float>(y);
      for (int x = left; x < left + width; ++x) {
        if (lab[x] != label || r[x] <= 0) continue;
        shape.flux += r[x];
        shape.x += r[x] * x;
        shape.y += r[x] * y;
        shape.xx += r[x] * double(x) * x;
        shape.yy += r[x] * double(y) * y;
        shape.xy += r[x] * double(x) * y;
      }
    }
    if (!(shape.flux > 0)) {
      ++result.rejected_blobs;
      continue;
    }
    const double cx0 = shape.x / shape.flux, cy0 = shape.y / shape.flux;
    Eigen::Matrix2d covariance;
    covariance << shape.xx / shape.flux - cx0 * cx0, shape.xy / shape.flux - cx0 * cy0,
        shape.xy / shape.flux - cx0 * cy0, shape.yy / shape.flux - cy0 * cy0;
    covariance -= smear_variance * smear_direction * smear_direction.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> axes(covariance);
    const double minor = std::max(axes.eigenvalues()(0), variance_floor);
    const double major = std::max(axes.eigenvalues()(1), variance_floor);
    if (std::sqrt(major / minor) > options.max_elongation ||
        std::sqrt(minor) > options.max_sigma_px) {
      ++result.rejected_blobs;
      continue;
    }

    // Second pass: a window centred on the star, large enough for its wings (the blob's
    // extent and two pixels more each side), all background-subtracted pixels, negative ones
    // too (leaving them out would pull the centroid to the window's centre).
    const double half_x = width / 2.0 + 2, half_y = height / 2.0 + 2;
    double cx = cx0, cy = cy0;
    double flux = 0, variance_x = 0, variance_y = 0, variance_sum = 0;
    bool inside_frame = true;
    for (int iteration = 0; iteration < 3; ++iteration) {
      const int x0 = static_cast<int>(std::ceil(cx - half_x));
      const int x1 = static_cast<int>(std::floor(cx + half_x));
      const int y0 = static_cast<int>(std::ceil(cy - half_y));
      const int y1 = static_cast<int>(std::floor(cy + half_y));
      inside_frame = x0 >= 0 && y0 >= 0 && x1 < residual.cols && y1 < residual.rows;
      double f = 0, sx = 0, sy = 0;
      for (int y = std::max(y0, 0); y <= std::min(y1, residual.rows - 1); ++y) {
        const auto* lab = labels.ptr<int>(y);
        const auto* r = residual.ptr<float>(y);
        for (int x = std::max(x0, 0); x <= std::min(x1, residual.cols - 1); ++x) {
          if (lab[x] != 0 && lab[x] != label) continue;
          f += r[x];
          sx += r[x] * x;
          sy += r[x] * y;
        }
      }
      if (!(f > 0)) break;
      const double nx = sx / f, ny = sy / f;
      // A window too small or a neighbour's light can walk the centre off the blob: stop.
      if (std::abs(nx - cx0) > half_x || std::abs(ny - cy0) > half_y) break;
      cx = nx;
      cy = ny;
      flux = f;
    }
    if (!(flux > 0)) {
      ++result.rejected_blobs;
      continue;
    }
    const double local_sigma =
        sky_sigma_at(sky, std::clamp(static_cast<int>(std::lround(cx)), 0, residual.cols - 1),
                     std::clamp(static_cast<int>(std::lround(cy)), 0, residual.rows - 1));
    const double sky_variance = local_sigma * local_sigma;
    // Sigmas: x_c = sum(r_i x_i) / sum(r_i), so d x_c / d r_i = (x_i - x_c) / F, and each
    // pixel's variance is the background's (read noise and the sky's shot noise, measured)
    // plus the star's own shot noise when the gain is known.
    {
      const int x0 = static_cast<int>(std::ceil(cx - half_x));
      const int x1 = static_cast<int>(std::floor(cx + half_x));
      const int y0 = static_cast<int>(std::ceil(cy - half_y));
      const int y1 = static_cast<int>(std::floor(cy + half_y));
      double f = 0;
      for (int y = std::max(y0, 0); y <= std::min(y1, residual.rows - 1); ++y) {
        const auto* lab = labels.ptr<int>(y);
        const auto* r = residual.ptr<float>(y);
        for (int x = std::max(x0, 0); x <= std::min(x1, residual.cols - 1); ++x) {
          if (lab[x] != 0 && lab[x] != label) continue;
          double v = sky_variance;
          if (options.gain_e_per_dn > 0 && r[x] > 0) v += r[x] / options.gain_e_per_dn;
          f += r[x];
          variance_x += (x - cx) * (x - cx) * v;
          variance_y += (y - cy) * (y - cy) * v;
          variance_sum += v;
        }
      }
      flux = f;
    }
    if (!(flux > 0)) {
      ++result.rejected_blobs;
      continue;
    }
    ExtractedStar star;
    star.x_px = cx;
    star.y_px = cy;
    star.sigma_x_px = std::sqrt(variance_x) / flux;
    star.sigma_y_px = std::sqrt(variance_y) / flux;
    star.flux = flux;
    star.snr = flux / std::sqrt(variance_sum);
    star.pixels = area;
    star.on_edge = !inside_frame;
    // The matched filter's noise tail (shot noise is skewed) leaves about one blob in five
    // pure-noise frames just over the threshold; its sum has a signal-to-noise ratio of 4-5.
    if (star.snr < options.min_snr) {
      ++result.rejected_blobs;
      continue;
    }
    result.stars.push_back(star);
  }

  std::sort(result.stars.begin(), result.stars.end(),
            [](const ExtractedStar& a, const ExtractedStar& b) { return a.flux > b.flux; });
  if (result.stars.size() > options.max_stars) result.stars.resize(options.max_stars);
  if (result.stars.empty()) {
    result.flags = camera_frame_flag::blank;
    result.reason = fmt::format(
        "blank: no star-like blob above {} sigma ({} blobs, {} rejected as too small, too "
        "large or too elongated; {} hot pixels removed)",
        options.threshold_sigma, blobs - 1, result.rejected_blobs, result.hot_pixels);
  }
  return result;
}

Eigen::Vector2d smear_px(const CameraIntrinsics& camera,
                         const Eigen::Vector3d& rate_camera_rad_s,
                         double exposure_s,
                         std::optional<Eigen::Vector2d> at_px) {
  const Eigen::Vector2d centre = at_px.value_or(Eigen::Vector2d(camera.cx, camera.cy));
  const double angle = rate_camera_rad_s.norm() * exposure_s;
  if (!(angle > 0) || !std::isfinite(angle)) return Eigen::Vector2d::Zero();
  // The camera turns by R(omega t): a fixed star's direction in the camera frame turns by the
  // inverse, v_C(t) = R(omega t)^T v_C(0), with t = 0 at mid-exposure.
  const Eigen::Vector3d axis = rate_camera_rad_s.normalized();
  const Eigen::Vector3d v = camera_vector(camera, centre.x(), centre.y());
  const Eigen::Vector3d start = Eigen::AngleAxisd(angle / 2, axis) * v;
  const Eigen::Vector3d end = Eigen::AngleAxisd(-angle / 2, axis) * v;
  const auto p0 = pixel_of(camera, start), p1 = pixel_of(camera, end);
  if (!p0 || !p1) return Eigen::Vector2d::Zero();
  return *p1 - *p0;
}

}  // namespace larmor::starcamera
