// starsensor.detect_pulses: star transits found in the raw detector stream (physics.md sec. 5.1
// "Detection"): payload time of each pulse centre with its sigma, area, width and SNR.
//
// The pulse of a star is a boxcar of width w = slit_width / (omega sin polar) and area A. In
// white noise of sigma per sample at fs, the matched filter of a boxcar of u samples is the
// background-subtracted sum of u samples over sigma sqrt(u); for u = w fs it reaches
// SNR = (A / w) sqrt(w fs) / sigma. The width depends on the spin rate and the star's polar
// angle, so the filter is a bank of widths from the flight.yaml star_sensor block (eta, fov,
// slit width) and a spin-rate range (parameters; 1-5 rev/s by default).
//
// The method, built to run at memory speed (the stream is tens of millions of samples):
//
// 1. Background and noise per chunk of `background_chunk_s` (0.1 s), from 512 of its samples
//    (8 runs of 64): the median and the median absolute deviation, then the mean and the
//    standard deviation of the samples within 3 MAD-sigma of the median (robust to the
//    bright pulses and the spikes; the mean, not the median, because the faint stars below
//    the noise skew the samples and a boxcar sums the mean). The noise is smoothed over five
//    chunks; the background is interpolated linearly between chunk centres (it wanders by 0.2
//    over 10-60 s: at most 0.002 per chunk, 0.04 sigma).
// 2. The bank over the whole stream in blocks of 1024 positions: a vectorised prefix sum of the
//    background-subtracted samples, then for every position and width one subtraction, one
//    multiplication and one maximum. A position whose best width is within 0.3 sigma of the
//    threshold is a hit; runs of hits, with the widest window and four samples either side,
//    are the candidate regions (only there does anything else run: a few hundred per second).
// 3. In each candidate region: single-sample spikes are removed (a sample above both
//    neighbours by more than `spike_sigma` noise sigmas: a boxcar of three or more samples
//    has a neighbour at least as high for every sample, so its samples are never taken for
//    spikes, while a spike of 0.3-3 (6-60 sigma) stands alone), then the bank of boxcars is
//    evaluated at every sample offset from prefix sums. The best (offset, width) above the
//    threshold is a pulse; its two edges are fitted to the samples (each sample is the mean
//    of the boxcar over its interval, so the partly covered sample at an edge fixes the edge
//    to a fraction of a sample), the fitted pulse is subtracted and the region is searched
//    again (blends and close pairs). A fit wider than the widest pulse, or whose interior
//    holds two levels (chi^2 gain over `split_chi2`), is two pulses side by side: it is
//    refitted as two, and the stronger kept (the other is found on the next search). NaN/inf
//    samples are gaps: the region is cut at them and no window spans one.
//
// The bank. The spin-rate range gives pulses of 3.2-28 samples at 50 kHz; in a sky as dense
// as 1978's a boxcar much wider than the pulses sums a bright pulse with its neighbours and
// misplaces it. So the first `probe_s` (10 s) are searched with the whole bank, and the
// fitted widths of the clear pulses (SNR >= 15) narrow it: from 0.9 times their 5th percentile
// to that times the field of view's sin(polar) range (1.73 for 30-60 deg) and 1.1. Fewer
// than 30 clear pulses leave the whole bank.
//
// Sub-sample timing. With height h = A/w and left and right edges a, b (in samples), the
// partly covered edge sample k has mean h (k + 1 - a) (left) or h (b - k) (right) plus noise
// sigma, so each edge has sigma sigma / h samples and the centre (a + b)/2 has
// sigma_t = sigma / (h sqrt 2) / fs (against a neighbour of level h' beside an edge, that
// edge's sigma is sigma / |h - h'|). The width (b - a)/fs and the area h (b - a)/fs follow,
// sigma_amplitude = sigma sqrt(b - a) / fs.
//
// The threshold. `false_alarm_rate_per_s` F (default 0.1/s) sets the matched-filter threshold
// t. On white noise the bank's output Z(i, u) = (sum of samples i .. i+u-1) / (sigma sqrt u)
// is a unit Gaussian field over position and width; a false alarm is an excursion of its
// maximum above t. For this scan statistic of a Gaussian random walk Siegmund and Yakir give
// (The Statistics of Gene Mapping, 2007, ch. 7; discrete sampling through the overshoot
// function nu of Siegmund 1985) the rate of excursions per sample
//   t^3 phi(t) / 2  integral_{w0}^{w1} nu^2(t / sqrt(w)) / w^2 dw,
// phi the unit Gaussian density, widths w in samples: each of the window's two ends is a random
// walk of step variance 1/w in Z with drift -t/(2w) near the maximum, hence nu's argument
// t/sqrt(w). Times fs, equal to F, this is solved for t. The integral runs over the widths
// continuously, while the bank has widths 20 % apart: on pure noise with the background wander
// and spikes (test_detection.cpp) the measured rate is 0.6-0.8 of the setting at 10, 1 and
// 0.1/s (372, 36 and 5 in 60 s), so the threshold is on the safe side by about 0.1 sigma.
// (1978 defaults, bank 3-28 samples: t = 5.08; narrowed to the pulses, 5-12: t = 4.87.)

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <optional>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::starsensor {

namespace {

// --- The matched-filter bank -----------------------------------------------------------------

struct Bank {
  std::vector<int> widths;              // boxcar widths in samples, increasing
  double min_width = 0, max_width = 0;  // expected pulse widths in samples
};

Bank bank_between(double min_width, double max_width);

// Widths from the narrowest to the widest expected pulse, in steps of at most 20 % (a boxcar
// of u samples on a pulse of w loses the factor sqrt(min(u,w)/max(u,w)): under 5 %).
Bank make_bank(const FlightMeta::StarSensor& sensor,
               double fs,
               double spin_min_rev_per_s,
               double spin_max_rev_per_s) {
  const double polar_low = std::max(1e-3, (sensor.eta_deg - sensor.fov_deg / 2) * units::degree);
  const double polar_high =
      std::min(std::numbers::pi - 1e-3, (sensor.eta_deg + sensor.fov_deg / 2) * units::degree);
  const double sin_max = (polar_low <= std::numbers::pi / 2 && polar_high >= std::numbers::pi / 2)
                             ? 1.0
                             : std::max(std::sin(polar_low), std::sin(polar_high));
  const double sin_min = std::min(std::sin(polar_low), std::sin(polar_high));
  const double slit = sensor.slit_width_deg * units::degree;
  return bank_between(slit / (2 * std::numbers::pi * spin_max_rev_per_s * sin_max) * fs,
                      slit / (2 * std::numbers::pi * spin_min_rev_per_s * sin_min) * fs);
}

Bank bank_between(double min_width, double max_width) {
  Bank bank;
  bank.min_width = min_width;
  bank.max_width = max_width;
  double u = std::max(1.0, std::floor(bank.min_width));
  while (true) {
    const int width = static_cast<int>(std::lround(u));
    if (bank.widths.empty() || width > bank.widths.back()) bank.widths.push_back(width);
    if (u >= bank.max_width) break;
    u = std::min(u * 1.2, std::max(u + 1, bank.max_width * 1.0001));
  }
  return bank;
}

// Siegmund's overshoot correction nu(x) of a Gaussian random walk (Siegmund, Sequential
// Analysis, 1985; the approximation of Siegmund and Yakir 2007, The Statistics of Gene Mapping).
double overshoot(double x) {
  if (x <= 0) return 1.0;
  const double half = 0.5 * x;
  const double cdf = 0.5 * std::erfc(-half / std::numbers::sqrt2);
  const double density = std::exp(-0.5 * half * half) / std::sqrt(2 * std::numbers::pi);
  return (2 / x) * (cdf - 0.5) / (half * cdf + density);
}

// The rate of false alarms per second of the scan over positions and widths [w0, w1] (in
// samples) at threshold t (see the file's head).
double false_alarm_rate(double t, double fs, double min_width, double max_width) {
  const double density = std::exp(-0.5 * t * t) / std::sqrt(2 * std::numbers::pi);
  const double w0 = std::max(1.0, min_width), w1 = std::max(w0 * 1.0001, max_width);
  constexpr int steps = 200;
  double integral = 0;  // over log w: nu^2(t / sqrt w) / w^2 dw = nu^2 / w d(log w)
  const double step = std::log(w1 / w0) / steps;
  for (int k = 0; k < steps; ++k) {
    const double w = w0 * std::exp((k + 0.5) * step);
    const double nu = overshoot(t / std::sqrt(w));
    integral += nu * nu / w * step;
  }
  return fs * 0.5 * t * t * t * density * integral;
}

double threshold_for(double rate_per_s, double fs, double min_width, double max_width) {
  double low = 0.5, high = 40;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (low + high);
    if (false_alarm_rate(mid, fs, min_width, max_width) > rate_per_s)
      low = mid;
    else
      high = mid;
  }
  return 0.5 * (low + high);
}

// --- Background and noise per chunk ----------------------------------------------------------

struct Level {
  double background = 0;  // per sample
  double sigma = 0;       // white-noise sigma per sample
  bool usable = false;    // enough finite samples
};

Level robust_level(std::span<const float> chunk) {
  // 8 groups of 64 consecutive samples spread over the chunk: the statistics of 512 samples
  // for a tenth of the memory traffic of a strided subset (white noise: neighbours are as
  // good as any). The finite ones, in order, on the stack.
  constexpr std::size_t groups = 8, group = 64;
  std::array<float, groups * group> finite;
  std::size_t count = 0;
  const std::size_t step = chunk.size() > group ? (chunk.size() - group) / (groups - 1) : 0;
  for (std::size_t g = 0; g < groups; ++g) {
    const std::size_t from = std::min(g * step, chunk.size());
    const std::size_t to = std::min(chunk.size(), from + group);
    for (std::size_t i = from; i < to; ++i) {
      finite[count] = chunk[i];
      count += std::isfinite(chunk[i]) ? 1 : 0;
    }
  }
  Level level;
  if (count < 32) return level;
  // The median and MAD only place the clip, so every fourth value is enough for them.
  std::array<float, groups * group / 4> subset;
  std::size_t kept_for_median = 0;
  for (std::size_t i = 0; i < count; i += 4) subset[kept_for_median++] = finite[i];
  const auto begin = subset.begin(), end = begin + static_cast<std::ptrdiff_t>(kept_for_median);
  auto middle = begin + static_cast<std::ptrdiff_t>(kept_for_median / 2);
  std::nth_element(begin, middle, end);
  const double median = *middle;
  for (auto it = begin; it != end; ++it) *it = std::abs(*it - static_cast<float>(median));
  std::nth_element(begin, middle, end);
  const double mad_sigma = 1.4826 * *middle;
  // The level is the mean of the values within 3 sigma of the median, not the median: the
  // sea of faint stars below the noise makes the samples skewed, and a boxcar of u samples
  // sums the mean, so a median baseline would bias every long window upwards. Spikes and the
  // bright pulses stay out of the clipped mean. (Selects, not branches: adding 0 leaves the
  // sums as they are.)
  double sum = 0, sum2 = 0;
  std::size_t kept = 0;
  const double clip = 3 * mad_sigma;
  for (std::size_t i = 0; i < count; ++i) {
    const double value = finite[i];
    const bool in = !(std::abs(value - median) > clip);
    sum += in ? value : 0.0;
    sum2 += in ? value * value : 0.0;
    kept += in ? 1 : 0;
  }
  if (kept < 16) return level;
  level.background = sum / static_cast<double>(kept);
  // The standard deviation of a Gaussian clipped at +-3 sigma is 0.9866 sigma.
  const double variance = sum2 / static_cast<double>(kept) - level.background * level.background;
  level.sigma = std::sqrt(std::max(0.0, variance)) / 0.9866;
  level.usable = level.sigma > 0;
  return level;
}

// --- The streaming bank ----------------------------------------------------------------------

using Vector4 = float __attribute__((vector_size(16)));
using Mask4 = int __attribute__((vector_size(16)));

inline Vector4 load4(const float* p) {
  Vector4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline Vector4 splat4(float v) {
  return Vector4{v, v, v, v};
}

// The bank on one block of the stream: for the `count` positions i of `x` (which holds
// count + widest samples, all finite), whether any width u of the bank has
// (sum of x[i .. i+u) - u bg) / (sigma sqrt u) above `threshold`; the positions that do are
// appended to `hits` (offset by `first`). `prefix` is scratch. Vectorised over positions; the
// prefix sum is the only serial step.
void scan_block(const float* x,
                std::size_t count,
                float background,
                std::span<const int> widths,
                std::span<const float> scales,  // 1 / (sigma sqrt u)
                float threshold,
                std::size_t first,
                std::vector<float>& prefix,
                std::vector<std::size_t>& hits) {
  const std::size_t widest = static_cast<std::size_t>(widths.back());
  const std::size_t length = count + widest;
  prefix.resize(length + 8);
  prefix[0] = 0;
  const Vector4 bg = splat4(background), zero{};
  Vector4 carry{};
  std::size_t k = 0;
  for (; k + 4 <= length; k += 4) {
    Vector4 v = load4(x + k) - bg;
#if defined(__clang__)
    v += __builtin_shufflevector(zero, v, 0, 4, 5, 6);
    v += __builtin_shufflevector(zero, v, 0, 1, 4, 5);
#else
    v += __builtin_shuffle(zero, v, Mask4{0, 4, 5, 6});
    v += __builtin_shuffle(zero, v, Mask4{0, 1, 4, 5});
#endif
    v += carry;
    std::memcpy(prefix.data() + k + 1, &v, sizeof v);
    carry = splat4(v[3]);
  }
  for (; k < length; ++k) prefix[k + 1] = prefix[k] + (x[k] - background);
  const Vector4 limit = splat4(threshold);
  const float* p = prefix.data();
  for (std::size_t i = 0; i < count; i += 4) {
    const Vector4 start = load4(p + i);
    Vector4 best = (load4(p + i + static_cast<std::size_t>(widths[0])) - start) * splat4(scales[0]);
    for (std::size_t w = 1; w < widths.size(); ++w) {
      const Vector4 statistic =
          (load4(p + i + static_cast<std::size_t>(widths[w])) - start) * splat4(scales[w]);
      best = statistic > best ? statistic : best;
    }
    const Mask4 over = best > limit;
    if ((over[0] | over[1] | over[2] | over[3]) == 0) continue;
    for (std::size_t lane = 0; lane < 4 && i + lane < count; ++lane)
      if (over[lane] != 0) hits.push_back(first + i + lane);
  }
}

// --- The candidate stage ---------------------------------------------------------------------

struct Pulse {
  double centre = 0;  // sample-index coordinate (sample j covers [j, j+1))
  double width = 0;   // samples
  double height = 0;
  double snr = 0;
  double sigma_centre = 0;  // samples
};

// Coverage of sample j by the boxcar [a, b).
inline double coverage(double a, double b, double j) {
  return std::max(0.0, std::min(b, j + 1) - std::max(a, j));
}

// One edge of a boxcar between level `outside` and level `inside`, near sample boundary
// `boundary`: least squares over the samples boundary-2 .. boundary+1, cell by cell (with the
// edge in the cell of sample k only sample k is partly covered, so the best position in the
// cell is closed-form). `rising`: the edge opens the pulse (outside to the left). Returns the
// edge position in samples.
double fit_edge(
    std::span<const double> y, int boundary, double inside, double outside, bool rising) {
  const int first = std::max(0, boundary - 2);
  const int last = std::min<int>(static_cast<int>(y.size()) - 1, boundary + 1);
  const double step = inside - outside;
  if (std::abs(step) <= 0 || first > last) return boundary;
  // The squared residuals of each sample against the two levels, once (at most four samples).
  std::array<double, 4> inside2{}, outside2{};
  for (int j = first; j <= last; ++j) {
    const double r_in = y[static_cast<std::size_t>(j)] - inside;
    const double r_out = y[static_cast<std::size_t>(j)] - outside;
    inside2[static_cast<std::size_t>(j - first)] = r_in * r_in;
    outside2[static_cast<std::size_t>(j - first)] = r_out * r_out;
  }
  double best_cost = INFINITY, best = boundary;
  for (int k = std::max(first, boundary - 1); k <= std::min(last, boundary + 1); ++k) {
    // f: the fraction of sample k inside the pulse.
    const double f = std::clamp((y[static_cast<std::size_t>(k)] - outside) / step, 0.0, 1.0);
    const double r_k = y[static_cast<std::size_t>(k)] - (outside + step * f);
    double cost = 0;
    for (int j = first; j <= last; ++j) {
      const bool in = rising ? j > k : j < k;
      const auto m = static_cast<std::size_t>(j - first);
      cost += j == k ? r_k * r_k : in ? inside2[m] : outside2[m];
    }
    if (cost < best_cost) {
      best_cost = cost;
      best = rising ? k + 1 - f : k + f;
    }
  }
  return best;
}

struct Counters {
  std::size_t candidates = 0, spikes = 0, pulses = 0, splits = 0;
};

struct SearchSettings {
  std::vector<int> widths;  // the bank
  double threshold = 5;     // matched-filter SNR
  double spike_sigma = 5;
  double max_single_width = 0;  // samples: a wider fit is two pulses side by side
  double split_chi2 = 25;       // chi^2 gain of two levels over one that splits a pulse
  std::size_t max_pulses = 16;  // per segment
};

// Searches one gap-free stretch of background-subtracted samples for pulses.
class SegmentSearch {
 public:
  explicit SegmentSearch(const SearchSettings& settings) : settings_(settings) {}

  // y: the samples minus the background (modified: spikes and found pulses removed).
  void run(std::vector<double>& y, double sigma, std::vector<Pulse>& found, Counters& counters) {
    const int n = static_cast<int>(y.size());
    if (n < 3) return;
    sigma_ = sigma;
    // Spikes: a sample above both neighbours by more than spike_sigma (at the ends: above its
    // one neighbour and the background).
    const double jump = settings_.spike_sigma * sigma;
    for (int i = 0; i < n; ++i) {
      const double left = i > 0 ? y[static_cast<std::size_t>(i - 1)] : 0.0;
      const double right = i + 1 < n ? y[static_cast<std::size_t>(i + 1)] : 0.0;
      const double here = y[static_cast<std::size_t>(i)];
      if (here - left > jump && here - right > jump) {
        y[static_cast<std::size_t>(i)] = i == 0 ? right : i + 1 == n ? left : 0.5 * (left + right);
        ++counters.spikes;
      }
    }
    prefix_.resize(y.size() + 1);
    prefix_[0] = 0;
    for (std::size_t i = 0; i < y.size(); ++i) prefix_[i + 1] = prefix_[i] + y[i];
    best_statistic_.resize(y.size());
    best_width_.resize(y.size());
    if (scales_sigma_ != sigma) {
      scales_.resize(settings_.widths.size());
      for (std::size_t w = 0; w < scales_.size(); ++w)
        scales_[w] = 1.0 / (sigma * std::sqrt(static_cast<double>(settings_.widths[w])));
      scales_sigma_ = sigma;
    }
    update_positions(0, n);
    for (std::size_t pass = 0; pass < settings_.max_pulses; ++pass) {
      int start = -1;
      double statistic = settings_.threshold;
      for (int i = 0; i < n; ++i)
        if (best_statistic_[static_cast<std::size_t>(i)] > statistic) {
          statistic = best_statistic_[static_cast<std::size_t>(i)];
          start = i;
        }
      if (start < 0) return;
      const int width = static_cast<int>(best_width_[static_cast<std::size_t>(start)]);
      Pulse pulse = fit(y, start, width, 0.0, 0.0, statistic);
      if (const auto part = split_pair(y, pulse)) {
        // Two pulses side by side: keep the stronger; the other is found on the next pass
        // once this one is subtracted.
        ++counters.splits;
        pulse = *part;
      }
      found.push_back(pulse);
      ++counters.pulses;
      // Remove the fitted pulse and look again (a close neighbour, the other star of a blend).
      const double a = pulse.centre - pulse.width / 2, b = pulse.centre + pulse.width / 2;
      const int first = std::max(0, static_cast<int>(std::floor(a)));
      const int last = std::min(n - 1, static_cast<int>(std::floor(b)));
      for (int j = first; j <= last; ++j)
        y[static_cast<std::size_t>(j)] -= pulse.height * coverage(a, b, j);
      // Only the windows over the changed samples change.
      for (int j = first; j < n; ++j)
        prefix_[static_cast<std::size_t>(j + 1)] =
            prefix_[static_cast<std::size_t>(j)] + y[static_cast<std::size_t>(j)];
      update_positions(std::max(0, first - settings_.widths.back()), std::min(n, last + 1));
    }
  }

 private:
  struct Window {
    int start = -1, width = 0;
    double statistic = 0;
  };

  // The best width of each window start in [from, to): four positions at a time (two vectors
  // of two doubles) with the bank inner and the maximum in registers, the same double
  // arithmetic as one by one. Ties keep the narrower width (the widths increase and only a
  // strictly larger statistic replaces the best); widths that do not fit before the segment's
  // end are skipped lane by lane.
  void update_positions(int from, int to) {
    using Double2 = double __attribute__((vector_size(16)));
    using Long2 = long long __attribute__((vector_size(16)));
    const int n = static_cast<int>(best_statistic_.size());
    const auto widths = std::span<const int>(settings_.widths);
    const int bank = static_cast<int>(widths.size());
    const double* p = prefix_.data();
    double* best = best_statistic_.data();
    long long* best_width = best_width_.data();
    auto load = [](const double* q) {
      Double2 v;
      std::memcpy(&v, q, sizeof v);
      return v;
    };
    int i = from;
    for (; i + 4 <= to; i += 4) {
      const Double2 start0 = load(p + i), start1 = load(p + i + 2);
      Double2 best0{-INFINITY, -INFINITY}, best1 = best0;
      Long2 width0{0, 0}, width1 = width0;
      int w = 0;
      for (; w < bank && i + 3 + widths[w] <= n; ++w) {  // fits for all four lanes
        const int u = widths[w];
        const Double2 scale{scales_[w], scales_[w]};
        const Long2 width{u, u};
        const Double2 statistic0 = (load(p + i + u) - start0) * scale;
        const Double2 statistic1 = (load(p + i + 2 + u) - start1) * scale;
        const Long2 better0 = statistic0 > best0, better1 = statistic1 > best1;
        best0 = better0 ? statistic0 : best0;
        width0 = better0 ? width : width0;
        best1 = better1 ? statistic1 : best1;
        width1 = better1 ? width : width1;
      }
      std::memcpy(best + i, &best0, sizeof best0);
      std::memcpy(best + i + 2, &best1, sizeof best1);
      std::memcpy(best_width + i, &width0, sizeof width0);
      std::memcpy(best_width + i + 2, &width1, sizeof width1);
      for (; w < bank; ++w) {  // the segment's end: lane by lane
        const int u = widths[w];
        for (int lane = i; lane < i + 4 && lane + u <= n; ++lane) {
          const double statistic = (p[lane + u] - p[lane]) * scales_[w];
          if (statistic > best[lane]) {
            best[lane] = statistic;
            best_width[lane] = u;
          }
        }
      }
    }
    for (; i < to; ++i) {
      double best_here = -INFINITY;
      long long width_here = 0;
      for (int w = 0; w < bank && i + widths[w] <= n; ++w) {
        const double statistic = (p[i + widths[w]] - p[i]) * scales_[w];
        if (statistic > best_here) {
          best_here = statistic;
          width_here = widths[w];
        }
      }
      best[i] = best_here;
      best_width[i] = width_here;
    }
  }

  [[nodiscard]] double sum(int from, int to) const {
    return prefix_[static_cast<std::size_t>(to)] - prefix_[static_cast<std::size_t>(from)];
  }
  [[nodiscard]] double mean(int from, int to) const {
    return to > from ? sum(from, to) / (to - from) : 0.0;
  }

  // A fitted pulse wider than one pulse can be, or whose interior holds two levels (a step
  // of more than split_chi2 in chi^2), is tried as two pulses side by side: for each split
  // point inside it, each side's best boxcar fitted on that side alone. The split that lowers
  // the chi^2 of the samples most wins when the gain exceeds split_chi2 (or always, for a too
  // wide pulse); its stronger side is returned when it passes the threshold.
  [[nodiscard]] std::optional<Pulse> split_pair(std::span<const double> y,
                                                const Pulse& merged) const {
    const int n = static_cast<int>(y.size());
    const double a = merged.centre - merged.width / 2, b = merged.centre + merged.width / 2;
    const int inner_a = static_cast<int>(std::ceil(a)), inner_b = static_cast<int>(std::floor(b));
    if (inner_b - inner_a < 4) return std::nullopt;
    const bool too_wide =
        settings_.max_single_width > 0 && merged.width > settings_.max_single_width;
    if (!too_wide && two_level_gain(inner_a, inner_b) <= settings_.split_chi2) return std::nullopt;
    const int from = std::max(0, static_cast<int>(std::floor(a)) - 2);
    const int to = std::min(n, static_cast<int>(std::ceil(b)) + 2);
    auto chi2_of = [&](std::initializer_list<const Pulse*> pulses) {
      double chi2 = 0;
      for (int j = from; j < to; ++j) {
        double model = 0;
        for (const Pulse* p : pulses)
          model += p->height * coverage(p->centre - p->width / 2, p->centre + p->width / 2, j);
        const double r = y[static_cast<std::size_t>(j)] - model;
        chi2 += r * r;
      }
      return chi2 / (sigma_ * sigma_);
    };
    const double single = chi2_of({&merged});
    double best = too_wide ? INFINITY : single - settings_.split_chi2;
    std::optional<Pulse> stronger;
    for (int split = inner_a + 2; split <= inner_b - 2; ++split) {
      const auto left = fit_part(y, from, split);
      const auto right = fit_part(y, split, to);
      if (!left || !right) continue;
      const double chi2 = chi2_of({&*left, &*right});
      if (chi2 < best) {
        best = chi2;
        stronger = left->snr >= right->snr ? *left : *right;
      }
    }
    if (stronger && stronger->snr < settings_.threshold) return std::nullopt;
    return stronger;
  }

  // chi^2 gain of two means over one inside [a, b), at the best split.
  [[nodiscard]] double two_level_gain(int a, int b) const {
    double best = 0;
    // n1 n2 / (n1 + n2) (m1 - m2)^2 = (n2 S1 - n1 S2)^2 / (n1 n2 (n1 + n2)): one division.
    const double total = sum(a, b);
    const double n = b - a;
    for (int split = a + 2; split <= b - 2; ++split) {
      const double n1 = split - a, n2 = b - split;
      const double s1 = sum(a, split);
      const double numerator = n2 * s1 - n1 * (total - s1);
      best = std::max(best, numerator * numerator / (n1 * n2));
    }
    return best / (n * sigma_ * sigma_);
  }

  // The best boxcar of samples [from, to) alone (edges fitted against zero outside).
  [[nodiscard]] std::optional<Pulse> fit_part(std::span<const double> y, int from, int to) const {
    Window best{.start = -1, .width = 0, .statistic = 0};
    for (std::size_t w = 0; w < settings_.widths.size(); ++w) {
      const int u = settings_.widths[w];
      if (u > to - from) continue;
      const double scale = scales_[w];  // 1 / (sigma sqrt u), set by run()
      for (int i = from; i + u <= to; ++i) {
        const double statistic = sum(i, i + u) * scale;
        if (statistic > best.statistic) best = {.start = i, .width = u, .statistic = statistic};
      }
    }
    if (best.start < 0) return std::nullopt;
    const auto part =
        y.subspan(static_cast<std::size_t>(from), static_cast<std::size_t>(to - from));
    Pulse pulse = fit(part, best.start - from, best.width, 0.0, 0.0, best.statistic);
    pulse.centre += from;
    return pulse;
  }

  // Edges and height by alternating least squares from the window [start, start + width).
  Pulse fit(std::span<const double> y,
            int start,
            int width,
            double left_outside,
            double right_outside,
            double snr) const {
    double a = start, b = start + width;
    double h = 0;
    for (int j = start; j < start + width; ++j) h += y[static_cast<std::size_t>(j)];
    h /= width;
    for (int iteration = 0; iteration < 3 && h > 0; ++iteration) {
      const auto cell_a = static_cast<int>(std::lround(a)),
                 cell_b = static_cast<int>(std::lround(b));
      const double previous_h = h;
      a = fit_edge(y, cell_a, h, left_outside, true);
      b = fit_edge(y, cell_b, h, right_outside, false);
      if (b - a < 1) {
        const double centre = 0.5 * (a + b);
        a = centre - 0.5;
        b = centre + 0.5;
      }
      double numerator = 0, denominator = 0;
      for (int j = std::max(0, static_cast<int>(std::floor(a)));
           j <= std::min<int>(static_cast<int>(y.size()) - 1, static_cast<int>(std::floor(b)));
           ++j) {
        const double c = coverage(a, b, j);
        const double outside = j < a + 0.5 * (b - a) ? left_outside : right_outside;
        numerator += c * (y[static_cast<std::size_t>(j)] - (1 - c) * outside);
        denominator += c * c;
      }
      if (denominator > 0 && numerator > 0) h = numerator / denominator;
      // Converged: the next iteration would start from the same cells and height, so it
      // would return exactly these edges and height again.
      if (h == previous_h && std::lround(a) == cell_a && std::lround(b) == cell_b) break;
    }
    // Each edge's sigma is sigma / |step| samples (one partly covered sample fixes it).
    const double left_step = std::max(std::abs(h - left_outside), 1e-300);
    const double right_step = std::max(std::abs(h - right_outside), 1e-300);
    const double sigma_centre =
        0.5 * sigma_ * std::sqrt(1 / (left_step * left_step) + 1 / (right_step * right_step));
    return {.centre = 0.5 * (a + b),
            .width = b - a,
            .height = h,
            .snr = snr,
            .sigma_centre = sigma_centre};
  }

  const SearchSettings& settings_;
  double sigma_ = 1;
  std::vector<double> prefix_;
  std::vector<double> best_statistic_;  // of each window start: the best width's statistic
  std::vector<long long> best_width_;
  std::vector<double> scales_;  // 1 / (sigma sqrt u) of each width, for sigma scales_sigma_
  double scales_sigma_ = NAN;
};

}  // namespace

class DetectPulses final : public Stage {
  // The stream scan keeps the positions within this of the threshold for the candidate stage
  // (its background is the block's, the candidate stage's is interpolated per region).
  static constexpr double scan_slack_sigma = 0.3;

 public:
  Input<DetectorStream> detector{this, "detector", "the raw star-sensor stream (payload time)"};
  Input<FlightMeta> flight{this, "flight", "flight metadata: the star_sensor block"};
  Output<TimedStarPulses> pulses{this, "pulses",
                                 "detected pulses: t_s, sigma_t_s, amplitude, sigma_amplitude, "
                                 "width_s, snr (payload time)"};
  Output<Quantities> quantities{this, "quantities",
                                "pulses_detected, spikes_rejected, gap_samples, threshold_snr, "
                                "false_alarm_rate_setting"};

  Param<double> false_alarm_rate_per_s{
      this,
      {.name = "false_alarm_rate_per_s",
       .unit = "1/s",
       .doc = "rate of noise detections on white noise that sets the matched-filter threshold",
       .default_value = 0.1,
       .min = 1e-9}};
  Param<double> spin_min{this,
                         {.name = "spin_rate_min_rev_per_s",
                          .unit = "rev/s",
                          .doc = "slowest spin the filter bank covers (the widest pulse)",
                          .default_value = 1.0,
                          .min = 0.01}};
  Param<double> spin_max{this,
                         {.name = "spin_rate_max_rev_per_s",
                          .unit = "rev/s",
                          .doc = "fastest spin the filter bank covers (the narrowest pulse)",
                          .default_value = 5.0,
                          .min = 0.01}};
  Param<double> chunk_s{this,
                        {.name = "background_chunk_s",
                         .unit = "s",
                         .doc = "stretch of stream over which background and noise are taken "
                                "as one robust median and deviation",
                         .default_value = 0.1,
                         .min = 1e-3}};
  Param<bool> narrow_bank{this,
                          {.name = "narrow_bank",
                           .doc = "narrow the filter bank to the widths of the clear pulses of "
                                  "the first probe_s seconds",
                           .default_value = true}};
  Param<double> probe_s{this,
                        {.name = "probe_s",
                         .unit = "s",
                         .doc = "stretch of stream searched with the whole bank to find the "
                                "pulse widths",
                         .default_value = 10.0,
                         .min = 0.1}};
  Param<double> split_chi2{this,
                           {.name = "split_chi2",
                            .doc = "chi^2 gain of two levels over one inside a fitted pulse that "
                                   "makes it two pulses side by side",
                            .default_value = 25.0,
                            .min = 1.0}};
  Param<double> spike_sigma{this,
                            {.name = "spike_sigma",
                             .unit = "sigma",
                             .doc = "a sample above both neighbours by this many noise sigmas is "
                                    "a single-sample spike and is removed",
                             .default_value = 5.0,
                             .min = 1.0}};

  void run(StageContext& context) override {
    const auto& stream = detector.get();
    auto table = pulses.make();
    QuantitiesBuilder report("starsensor.detect_pulses");
    if (stream.empty()) {
      context.info("no star data: the detector stream is empty");
      set_columns(*table, {});
      table->metadata["star_data"] = "none";
      pulses.put(std::move(table));
      quantities.put(
          report.undetermined("pulses_detected", "")
              .measured("false_alarm_rate_setting", false_alarm_rate_per_s(), no_value, "1/s")
              .build());
      return;
    }
    if (!flight->star_sensor)
      throw DataError(fmt::format(
          "flight '{}': the detector stream needs the flight.yaml star_sensor: block (slit "
          "width, eta, fov)",
          flight->name));
    if (spin_min() > spin_max())
      throw DataError(fmt::format("spin_rate_min_rev_per_s {} exceeds spin_rate_max_rev_per_s {}",
                                  spin_min(), spin_max()));
    const double fs = stream.sample_rate_Hz();
    Bank bank = make_bank(*flight->star_sensor, fs, spin_min(), spin_max());
    if (bank.min_width < 2.5)
      context.warn(
          "the narrowest expected pulse is {:.2f} samples: pulses under about 3 samples look "
          "like single-sample spikes and may be removed as spikes",
          bank.min_width);
    context.info(
        "filter bank for spin {}-{} rev/s: {} widths, {}-{} samples (pulses of {:.2f}-{:.2f} "
        "samples)",
        spin_min(), spin_max(), bank.widths.size(), bank.widths.front(), bank.widths.back(),
        bank.min_width, bank.max_width);
    if (narrow_bank()) bank = narrowed_bank(stream, bank, context);
    const double threshold =
        threshold_for(false_alarm_rate_per_s(), fs, bank.min_width, bank.max_width);
    context.info("threshold {:.3f} sigma for {} false alarms/s (bank {}-{} samples)", threshold,
                 false_alarm_rate_per_s(), bank.widths.front(), bank.widths.back());

    auto found = detect(stream, bank, threshold, context);
    const double noise = found.noise;
    const std::size_t detections = found.t.size(), spikes = found.spikes;
    set_columns(*table, std::move(found));
    table->metadata["noise_per_sample"] = fmt::format("{}", noise);
    table->metadata["sample_rate_Hz"] = fmt::format("{}", fs);
    table->metadata["threshold_snr"] = fmt::format("{}", threshold);
    table->metadata["false_alarm_rate_per_s"] = fmt::format("{}", false_alarm_rate_per_s());
    pulses.put(std::move(table));
    const double duration = static_cast<double>(stream.samples().size()) / fs;
    quantities.put(
        report.measured("pulses_detected", static_cast<double>(detections), no_value, "")
            .measured("pulses_per_s", static_cast<double>(detections) / duration, no_value, "1/s")
            .measured("spikes_rejected", static_cast<double>(spikes), no_value, "")
            .measured("noise_per_sample", noise, no_value, "")
            .measured("gap_samples", static_cast<double>(stream.non_finite_samples()), no_value, "")
            .measured("threshold_snr", threshold, no_value, "")
            .measured("false_alarm_rate_setting", false_alarm_rate_per_s(), no_value, "1/s")
            .build());
  }

 private:
  struct Found {
    std::vector<double> t, sigma_t, area, sigma_area, width, snr;
    std::size_t spikes = 0;
    double noise = NAN;  // median noise sigma per sample over the stream
  };

  // The widths the pulses actually have. A bank much wider than the pulses costs more than
  // threshold: in a sky as dense as the 1978 one (a V < 5.5 pulse is present a quarter of the
  // time) a long boxcar sums a bright pulse with its faint neighbours and wins, misplacing the
  // centre. So the first `probe_s` seconds are searched with the whole bank, and the widths of
  // the clear pulses (SNR >= 15: their fitted widths are good to a few per cent) set the bank:
  // from 0.85 times their 2nd percentile to 1.15 times their 98th. Too few clear pulses (a
  // sensor that saw little) leave the whole bank.
  Bank narrowed_bank(const DetectorStream& stream, const Bank& full, StageContext& context) const {
    const double fs = stream.sample_rate_Hz();
    const auto limit =
        std::min(stream.samples().size(), static_cast<std::size_t>(std::max(1.0, probe_s() * fs)));
    const double threshold =
        threshold_for(false_alarm_rate_per_s(), fs, full.min_width, full.max_width);
    const auto probe = detect(stream, full, threshold, context, limit, true);
    std::vector<double> widths;
    for (std::size_t k = 0; k < probe.t.size(); ++k)
      if (probe.snr[k] >= 15) widths.push_back(probe.width[k] * fs);
    if (widths.size() < 30) {
      context.info(
          "{} clear pulses (SNR >= 15) in the first {} s: too few to narrow the filter bank",
          widths.size(), probe_s());
      return full;
    }
    std::sort(widths.begin(), widths.end());
    const auto quantile = [&](double q) {
      return widths[static_cast<std::size_t>(q * static_cast<double>(widths.size() - 1))];
    };
    // The narrowest pulses are the stars at the polar angle nearest 90 deg; the widest can be
    // sin_max / sin_min times wider (the field of view's polar range). Composite pulses (two
    // stars side by side) make the widest fitted widths unreliable, so the range is anchored
    // on the narrow end.
    const double low = std::max(full.min_width, 0.9 * quantile(0.05));
    const double high =
        std::min(full.max_width, std::max(low, 1.1 * quantile(0.05) * full.max_width /
                                                   full.min_width * spin_min() / spin_max()));
    context.info(
        "{} clear pulses in the first {} s have widths {:.2f}-{:.2f} samples (5th-98th "
        "percentile): filter bank narrowed to pulses of {:.2f}-{:.2f} samples",
        widths.size(), probe_s(), quantile(0.05), quantile(0.98), low, high);
    return bank_between(low, high);
  }

  static void set_columns(TimedStarPulses& table, Found found) {
    table.set(TimedStarPulses::t_s, std::move(found.t));
    table.set(TimedStarPulses::sigma_t_s, std::move(found.sigma_t));
    table.set(TimedStarPulses::amplitude, std::move(found.area));
    table.set(TimedStarPulses::sigma_amplitude, std::move(found.sigma_area));
    table.set(TimedStarPulses::width_s, std::move(found.width));
    table.set(TimedStarPulses::snr, std::move(found.snr));
  }

  // Searches the first `limit` samples (quiet: no log, for the bank probe).
  Found detect(const DetectorStream& stream,
               const Bank& bank,
               double threshold,
               StageContext& context,
               std::size_t limit = std::numeric_limits<std::size_t>::max(),
               bool quiet = false) const {
    const auto x = stream.samples().first(std::min(limit, stream.samples().size()));
    const std::size_t n = x.size();
    const double fs = stream.sample_rate_Hz();

    const std::size_t chunk =
        std::max<std::size_t>(1024, static_cast<std::size_t>(std::llround(chunk_s() * fs)));
    const std::size_t chunks = (n + chunk - 1) / chunk;

    // 1. Background and noise per chunk.
    std::vector<Level> levels(chunks);
    for (std::size_t c = 0; c < chunks; ++c)
      levels[c] = robust_level(x.subspan(c * chunk, std::min(chunk, n - c * chunk)));
    std::vector<double> sigma(chunks, 0.0);
    std::size_t unusable = 0;
    for (std::size_t c = 0; c < chunks; ++c) {
      double sum = 0;
      int count = 0;
      for (std::size_t d = c >= 2 ? c - 2 : 0; d <= std::min(chunks - 1, c + 2); ++d)
        if (levels[d].usable) {
          sum += levels[d].sigma;
          ++count;
        }
      sigma[c] = count > 0 ? sum / count : 0.0;
      unusable += levels[c].usable ? 0 : 1;
    }
    auto background_at = [&](double sample) {
      const double position = sample / static_cast<double>(chunk) - 0.5;
      auto c0 = static_cast<std::ptrdiff_t>(std::floor(position));
      const double f = position - static_cast<double>(c0);
      auto level_of = [&](std::ptrdiff_t c) {
        c = std::clamp<std::ptrdiff_t>(c, 0, static_cast<std::ptrdiff_t>(chunks) - 1);
        return levels[static_cast<std::size_t>(c)];
      };
      const Level l0 = level_of(c0), l1 = level_of(c0 + 1);
      if (!l0.usable) return l1.background;
      if (!l1.usable) return l0.background;
      return (1 - f) * l0.background + f * l1.background;
    };

    // 2. The bank over the whole stream, block by block, at a threshold a little below the
    // final one (the candidate stage's own background and prefix sums decide). Each block's
    // hits become candidate regions at once: runs of hits with the widest window and a few
    // samples of margin for the edge fits, merged.
    const auto widest = static_cast<std::size_t>(bank.widths.back());
    constexpr std::size_t block = 1024;
    const std::size_t margin = 4;
    // 3. The candidate stage, region by region as soon as the scan has passed a region (its
    // samples are still in the cache): every region but the last is final.
    Found found;
    Counters counters;
    std::size_t region_samples = 0, processed = 0;
    const SearchSettings settings{.widths = bank.widths,
                                  .threshold = threshold,
                                  .spike_sigma = spike_sigma(),
                                  .max_single_width = 1.1 * bank.max_width + 1,
                                  .split_chi2 = split_chi2(),
                                  .max_pulses = 16};
    SegmentSearch search(settings);
    std::vector<double> y;
    std::vector<Pulse> in_segment;
    auto process = [&](const std::pair<std::size_t, std::size_t>& region) {
      const auto [from, to] = region;
      region_samples += to - from;
      const double bg = background_at(0.5 * static_cast<double>(from + to));
      const std::size_t c = std::min(chunks - 1, (from + to) / 2 / chunk);
      const double s = sigma[c];
      if (!(s > 0)) return;
      // Gap-free segments of the region.
      std::size_t i = from;
      while (i < to) {
        while (i < to && !std::isfinite(x[i])) ++i;
        y.clear();
        std::size_t j = i;
        for (; j < to && std::isfinite(x[j]); ++j) y.push_back(static_cast<double>(x[j]) - bg);
        if (j > i) {
          in_segment.clear();
          search.run(y, s, in_segment, counters);
          for (const auto& pulse : in_segment) {
            const double area = pulse.height * pulse.width / fs;
            found.t.push_back(stream.t0_s() + (static_cast<double>(i) + pulse.centre) / fs);
            found.sigma_t.push_back(pulse.sigma_centre / fs);
            found.area.push_back(area);
            found.sigma_area.push_back(s * std::sqrt(pulse.width) / fs);
            found.width.push_back(pulse.width / fs);
            found.snr.push_back(pulse.snr);
          }
        }
        i = j;
      }
    };
    std::vector<std::pair<std::size_t, std::size_t>> regions;
    std::vector<std::size_t> hits;
    auto take_hits = [&] {
      for (const std::size_t i : hits) {
        const std::size_t a = i > margin ? i - margin : 0;
        const std::size_t b = std::min(n, i + widest + margin);
        if (!regions.empty() && a <= regions.back().second)
          regions.back().second = std::max(regions.back().second, b);
        else
          regions.emplace_back(a, b);
      }
      hits.clear();
      while (processed + 1 < regions.size()) process(regions[processed++]);
    };
    std::vector<float> prefix, scales(bank.widths.size());
    const auto scan_threshold = static_cast<float>(threshold - scan_slack_sigma);
    for (std::size_t begin = 0; begin < n; begin += block) {
      const std::size_t count = std::min(block, n - begin);
      if (begin + count + widest > n) {
        // The stream's end: fewer than `widest` samples after the block. The last windows
        // are left to the candidate stage of a hit before them, or to nothing (a pulse cut
        // by the end of the stream).
        if (n - begin <= widest) break;
      }
      const std::size_t positions = std::min(count, n - widest - begin);
      const auto c = std::min(chunks - 1, (begin + block / 2) / chunk);
      if (!(sigma[c] > 0)) continue;
      const double bg = background_at(static_cast<double>(begin + block / 2));
      for (std::size_t w = 0; w < bank.widths.size(); ++w)
        scales[w] = static_cast<float>(1.0 / (sigma[c] * std::sqrt(bank.widths[w])));
      // A NaN or inf sample makes the block's prefix sum non-finite from there on: then the
      // block is scanned again window by window, and the windows that touch one are skipped
      // (gaps).
      scan_block(x.data() + begin, positions, static_cast<float>(bg), bank.widths, scales,
                 scan_threshold, begin, prefix, hits);
      if (std::isfinite(prefix[positions + widest])) {
        take_hits();
        continue;
      }
      hits.clear();
      for (std::size_t i = begin; i < begin + positions; ++i) {
        double sum = 0;
        for (std::size_t u = 0, w = 0; w < bank.widths.size(); ++w) {
          for (; u < static_cast<std::size_t>(bank.widths[w]); ++u) sum += x[i + u] - bg;
          if (sum * scales[w] > scan_threshold) {  // NaN compares false: a gap never hits
            hits.push_back(i);
            break;
          }
        }
      }
      take_hits();
    }

    while (processed < regions.size()) process(regions[processed++]);
    counters.candidates = regions.size();

    // Regions are in time order, pulses within a region are not: sort by time.
    std::vector<std::size_t> order(found.t.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](auto p, auto q) { return found.t[p] < found.t[q]; });
    auto reorder = [&](std::vector<double>& v) {
      std::vector<double> sorted(v.size());
      for (std::size_t k = 0; k < order.size(); ++k) sorted[k] = v[order[k]];
      v = std::move(sorted);
    };
    for (auto* column :
         {&found.t, &found.sigma_t, &found.area, &found.sigma_area, &found.width, &found.snr})
      reorder(*column);
    found.spikes = counters.spikes;
    std::vector<double> usable_sigma;
    for (std::size_t c = 0; c < chunks; ++c)
      if (sigma[c] > 0) usable_sigma.push_back(sigma[c]);
    if (!usable_sigma.empty()) {
      auto middle = usable_sigma.begin() + static_cast<std::ptrdiff_t>(usable_sigma.size() / 2);
      std::nth_element(usable_sigma.begin(), middle, usable_sigma.end());
      found.noise = *middle;
    }

    if (quiet) return found;
    const double duration = static_cast<double>(n) / fs;
    context.info(
        "{} samples ({} s): {} candidate regions ({:.1f} % of the samples), {} pulses "
        "({:.1f}/s; {} split from a neighbour side by side), {} single-sample spikes removed",
        n, duration, counters.candidates,
        100.0 * static_cast<double>(region_samples) / static_cast<double>(n), found.t.size(),
        static_cast<double>(found.t.size()) / duration, counters.splits, counters.spikes);
    if (stream.non_finite_samples() > 0)
      context.warn("{} NaN/inf samples treated as gaps (no detection straddles one)",
                   stream.non_finite_samples());
    if (stream.trailing_bytes() > 0)
      context.warn("{} trailing bytes of the stream (not a whole sample) ignored",
                   stream.trailing_bytes());
    if (unusable > 0)
      context.warn("{} of {} background chunks had too few finite samples and were skipped",
                   unusable, chunks);
    return found;
  }
};

}  // namespace larmor::starsensor

LARMOR_STAGE(larmor::starsensor::DetectPulses,
             "starsensor.detect_pulses",
             "Star pulses from the raw detector stream: matched-filter bank, robust background, "
             "spike rejection, threshold at a false-alarm rate, sub-sample timing");
