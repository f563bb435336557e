#include "digits.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace larmor::report {

Precision precision_of(double sigma, double magnitude) {
  if (!std::isfinite(sigma) || !(sigma > 0)) return {};
  int last = static_cast<int>(std::floor(std::log10(sigma))) - 1;
  // 0.0996 to two digits is 0.10: the last digit moves up one place.
  if (std::round(sigma / std::pow(10.0, last)) >= 100) ++last;
  Precision p{.from_sigma = true, .last_place = last, .power = 0};
  const double size = std::max(std::isfinite(magnitude) ? std::abs(magnitude) : 0.0, sigma);
  if (size < 1e-3 || size >= 1e6) p.power = static_cast<int>(std::floor(std::log10(size)));
  return p;
}

std::string format_number(double value, const Precision& precision) {
  if (std::isnan(value)) return {};
  if (!precision.from_sigma || !std::isfinite(value)) return format_plain(value);
  const double scaled = value / std::pow(10.0, precision.power);
  const int place = precision.last_place - precision.power;
  const double unit = std::pow(10.0, place);
  double rounded = std::round(scaled / unit) * unit;
  if (rounded == 0) rounded = 0;  // no "-0.00"
  std::string text = fmt::format("{:.{}f}", rounded, std::max(0, -place));
  if (precision.power != 0) text += fmt::format("e{}", precision.power);
  return text;
}

std::string format_plain(double value) {
  if (std::isnan(value)) return {};
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  return fmt::format("{:.6g}", value);
}

}  // namespace larmor::report
