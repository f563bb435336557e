#include "larmor/stats.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace larmor::stats {
namespace {

void check(const std::vector<double>& values, const char* caller) {
  if (values.empty()) throw std::invalid_argument(std::string(caller) + ": no values");
  for (const double v : values) {
    if (!std::isfinite(v)) {
      throw std::invalid_argument(std::string(caller) + ": non-finite value " + std::to_string(v));
    }
  }
}

}  // namespace

double quantile(std::vector<double> values, double q) {
  check(values, "stats::quantile");
  if (!(q >= 0.0 && q <= 1.0)) {
    throw std::invalid_argument("stats::quantile: q must be in [0, 1], got " + std::to_string(q));
  }
  const double position = q * static_cast<double>(values.size() - 1);
  const auto lower = static_cast<std::size_t>(std::floor(position));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(lower),
                   values.end());
  const double below = values[lower];
  if (lower + 1 >= values.size()) return below;
  const double above =
      *std::min_element(values.begin() + static_cast<std::ptrdiff_t>(lower) + 1, values.end());
  return below + (position - static_cast<double>(lower)) * (above - below);
}

double median(std::vector<double> values) {
  return quantile(std::move(values), 0.5);
}

double robust_sigma(std::vector<double> values) {
  check(values, "stats::robust_sigma");
  const double centre = median(values);
  for (double& v : values) v = std::abs(v - centre);
  return 1.4826 * median(std::move(values));
}

}  // namespace larmor::stats
