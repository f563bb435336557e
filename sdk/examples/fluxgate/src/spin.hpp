// Science zones and the apparent spin from zero crossings (README.md, "Spin period and phase").
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace larmor_fluxgate {

// A run of samples [begin, end) whose neighbours are never more than max_gap_s apart.
struct SampleRange {
  std::size_t begin = 0, end = 0;
};
std::vector<SampleRange> split_at_gaps(std::span<const double> t, double max_gap_s);

// Upward zero crossings of one axis, its mean removed, linearly interpolated between the two
// samples around each; none across a step longer than max_step_s (a gap inside the zone).
std::vector<double> upward_zero_crossings(std::span<const double> t,
                                          std::span<const double> y,
                                          double max_step_s);

// The straight line t_k = t0 + P n_k through the crossing times against their spin numbers n_k
// (counting the spins missed in gaps: n_k = round((t_k - t_first) / P), iterated with the
// fitted P).
struct CrossingLine {
  bool solved = false;
  double t0_s = 0;  // the line at n = 0 (the first crossing's number)
  double period_s = 0;
  double sigma_period_s = 0;
  double rms_s = 0;  // of the crossings about the line
  int crossings = 0;
  long spins_spanned = 0;  // n of the last crossing
  // The line's crossing nearest t.
  [[nodiscard]] double crossing_near(double t) const;
};
CrossingLine fit_crossing_line(const std::vector<double>& crossing_times);

}  // namespace larmor_fluxgate
