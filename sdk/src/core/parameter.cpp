#include "larmor/parameter.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>

#include "larmor/csv.hpp"

namespace larmor {

const char* to_string(ParamType type) {
  switch (type) {
    case ParamType::real:
      return "number";
    case ParamType::integer:
      return "integer";
    case ParamType::boolean:
      return "boolean";
    case ParamType::text:
      return "text";
    case ParamType::path:
      return "path";
  }
  return "?";
}

std::string ParamBase::check_range(double value) const {
  const auto& unit = spec_.unit.empty() ? std::string() : " " + spec_.unit;
  if (spec_.min && value < *spec_.min)
    return fmt::format("{} is below the minimum {}{}", detail::format_value(value), *spec_.min,
                       unit);
  if (spec_.max && value > *spec_.max)
    return fmt::format("{} is above the maximum {}{}", detail::format_value(value), *spec_.max,
                       unit);
  return {};
}

std::string ParamBase::check_choice(const std::string& value) const {
  if (spec_.choices.empty()) return {};
  for (const auto& c : spec_.choices)
    if (c == value) return {};
  return fmt::format("'{}' is not one of: {}", value, fmt::join(spec_.choices, ", "));
}

namespace detail {

std::optional<double> parse_real(const std::string& text) {
  return parse_csv_double(text);
}
std::optional<std::int64_t> parse_integer(const std::string& text) {
  return parse_csv_integer(text);
}
std::optional<bool> parse_boolean(const std::string& text) {
  if (text == "true" || text == "yes" || text == "on") return true;
  if (text == "false" || text == "no" || text == "off") return false;
  return std::nullopt;
}
std::string format_value(double value) {
  return fmt::format("{}", value);
}
std::string format_value(std::int64_t value) {
  return fmt::format("{}", value);
}
std::string format_value(bool value) {
  return value ? "true" : "false";
}
std::string format_value(const std::string& value) {
  return value;
}
std::string format_value(const Path& value) {
  return value.value.string();
}

}  // namespace detail
}  // namespace larmor
