#include "spin.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "larmor/stats.hpp"

namespace larmor_fluxgate {

std::vector<SampleRange> split_at_gaps(std::span<const double> t, double max_gap_s) {
  std::vector<SampleRange> ranges;
  if (t.empty()) return ranges;
  std::size_t begin = 0;
  for (std::size_t i = 1; i < t.size(); ++i) {
    if (t[i] - t[i - 1] > max_gap_s) {
      ranges.push_back({begin, i});
      begin = i;
    }
  }
  ranges.push_back({begin, t.size()});
  return ranges;
}

std::vector<double> upward_zero_crossings(std::span<const double> t,
                                          std::span<const double> y,
                                          double max_step_s) {
  std::vector<double> crossings;
  if (y.size() < 2) return crossings;
  const double mean = std::accumulate(y.begin(), y.end(), 0.0) / static_cast<double>(y.size());
  for (std::size_t i = 1; i < y.size(); ++i) {
    const double before = y[i - 1] - mean, after = y[i] - mean;
    if (!(before < 0 && after >= 0) || t[i] - t[i - 1] > max_step_s) continue;
    crossings.push_back(t[i - 1] + (t[i] - t[i - 1]) * (-before) / (after - before));
  }
  return crossings;
}

double CrossingLine::crossing_near(double t) const {
  return t0_s + period_s * std::round((t - t0_s) / period_s);
}

CrossingLine fit_crossing_line(const std::vector<double>& crossing_times) {
  CrossingLine line;
  if (crossing_times.size() < 3) return line;
  std::vector<double> steps;
  for (std::size_t k = 1; k < crossing_times.size(); ++k)
    steps.push_back(crossing_times[k] - crossing_times[k - 1]);
  // Most steps are one spin; a gap makes a few of two. The median is one spin.
  double period = larmor::stats::median(steps);
  if (!(period > 0)) return line;
  const double first = crossing_times.front();
  std::vector<double> numbers(crossing_times.size());
  double t0 = first;
  for (int iteration = 0; iteration < 3; ++iteration) {
    for (std::size_t k = 0; k < crossing_times.size(); ++k)
      numbers[k] = std::round((crossing_times[k] - t0) / period);
    const double m = static_cast<double>(numbers.size());
    const double n_mean = std::accumulate(numbers.begin(), numbers.end(), 0.0) / m;
    const double t_mean = std::accumulate(crossing_times.begin(), crossing_times.end(), 0.0) / m;
    double snn = 0, snt = 0;
    for (std::size_t k = 0; k < numbers.size(); ++k) {
      snn += (numbers[k] - n_mean) * (numbers[k] - n_mean);
      snt += (numbers[k] - n_mean) * (crossing_times[k] - t_mean);
    }
    if (!(snn > 0)) return line;
    period = snt / snn;
    t0 = t_mean - period * n_mean;
    double ssr = 0;
    for (std::size_t k = 0; k < numbers.size(); ++k) {
      const double r = crossing_times[k] - (t0 + period * numbers[k]);
      ssr += r * r;
    }
    line.sigma_period_s = std::sqrt(ssr / (m - 2) / snn);
    line.rms_s = std::sqrt(ssr / m);
  }
  line.solved = true;
  line.t0_s = t0;
  line.period_s = period;
  line.crossings = static_cast<int>(crossing_times.size());
  line.spins_spanned = std::lround(numbers.back() - numbers.front());
  return line;
}

}  // namespace larmor_fluxgate
