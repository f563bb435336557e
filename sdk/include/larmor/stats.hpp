// Small robust statistics that stages share: the median, quantiles and the Gaussian-equivalent
// width of the median absolute deviation. Values are taken by value (they are reordered).
// Non-finite values are the caller's to remove: these functions throw for them, so that a NaN
// never passes into a median silently.
#pragma once

#include <vector>

namespace larmor::stats {

/// Median (the mean of the two middle values for an even count). Throws std::invalid_argument
/// for an empty list or a non-finite value.
double median(std::vector<double> values);

/// Quantile q in [0, 1] with linear interpolation between order statistics (q = 0.5 is the
/// median). Throws std::invalid_argument as median does, and for q outside [0, 1].
double quantile(std::vector<double> values, double q);

/// 1.4826 times the median absolute deviation from the median: the standard deviation of a
/// Gaussian sample, robust to a minority of outliers. Same throws as median.
double robust_sigma(std::vector<double> values);

}  // namespace larmor::stats
