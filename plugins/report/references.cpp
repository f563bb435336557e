#include "references.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "larmor/context.hpp"
#include "larmor/csv.hpp"
#include "yaml_file.hpp"

namespace larmor::report {

namespace {

constexpr int format_version = 1;

class Reader : public plugin_support::YamlFile {
 public:
  using YamlFile::YamlFile;
  // Only these keys may appear in `map`.
  void only_keys(const YAML::Node& map, std::span<const std::string_view> allowed) const {
    for (const auto& item : map) {
      const auto key = item.first.as<std::string>();
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end())
        fail(item.first,
             fmt::format("unknown key '{}', expected one of: {}", key, fmt::join(allowed, ", ")));
    }
  }
  [[nodiscard]] std::string text(const YAML::Node& map, const char* key) const {
    const auto node = map[key];
    if (!node) fail(map, fmt::format("missing '{}'", key));
    if (!node.IsScalar()) fail(node, fmt::format("'{}' must be a single value", key));
    return node.Scalar();
  }
  [[nodiscard]] double number(const YAML::Node& map, const char* key, bool required) const {
    const auto node = map[key];
    if (!node) {
      if (required) fail(map, fmt::format("missing '{}' (a number)", key));
      return no_value;
    }
    if (node.IsScalar())
      if (const auto value = parse_csv_double(node.Scalar()); value && std::isfinite(*value))
        return *value;
    fail(node, fmt::format("'{}' must be a number, got '{}'", key,
                           node.IsScalar() ? node.Scalar() : std::string("a map or list")));
  }
};

}  // namespace

References read_references(const std::filesystem::path& file) {
  const Reader reader(file);
  const YAML::Node root = reader.load("cannot read the reference file", "not valid YAML");
  if (!root.IsMap())
    reader.fail(root, "expected a map with larmor_references, name, doc and values");
  static constexpr std::array<std::string_view, 5> top_keys{"larmor_references", "name", "doc",
                                                            "instrument", "values"};
  reader.only_keys(root, top_keys);
  if (reader.number(root, "larmor_references", true) != format_version)
    reader.fail(root["larmor_references"],
                fmt::format("larmor_references must be {}", format_version));
  References out;
  out.name = reader.text(root, "name");
  if (root["doc"]) out.doc = reader.text(root, "doc");
  const std::string default_instrument =
      root["instrument"] ? reader.text(root, "instrument") : std::string();
  const auto values = root["values"];
  if (!values || !values.IsSequence())
    reader.fail(values ? values : root, "'values' must be a list of quantities");

  static constexpr std::array<std::string_view, 6> value_keys{"quantity", "t_s",   "unit",
                                                              "value",    "sigma", "instrument"};
  for (const auto& node : values) {
    if (!node.IsMap())
      reader.fail(node, "expected a map { quantity, t_s, unit, value, sigma, instrument }");
    reader.only_keys(node, value_keys);
    QuantityRow row;
    row.quantity = reader.text(node, "quantity");
    row.unit = reader.text(node, "unit");
    row.t_s = reader.number(node, "t_s", false);
    row.value = reader.number(node, "value", true);
    row.sigma = reader.number(node, "sigma", false);
    row.source = out.name;
    if (const auto info = canonical_quantity(row.quantity)) {
      if (info->unit != row.unit)
        reader.fail(node["unit"], fmt::format("{} is given in {}, expected {}", row.quantity,
                                              row.unit, info->unit));
      if (info->timed && std::isnan(row.t_s))
        reader.fail(node, fmt::format("{} refers to a time: give t_s", row.quantity));
      if (!info->timed && !std::isnan(row.t_s))
        reader.fail(node["t_s"], fmt::format("{} is one value per flight: no t_s", row.quantity));
    }
    const std::string instrument =
        node["instrument"] ? reader.text(node, "instrument") : default_instrument;
    for (const auto& earlier : out.values)
      if (earlier.instrument == instrument && earlier.row.quantity == row.quantity &&
          (std::isnan(row.t_s) ? std::isnan(earlier.row.t_s)
                               : std::abs(earlier.row.t_s - row.t_s) <= 1e-6))
        reader.fail(node, fmt::format("{}{} is given twice{}", row.quantity,
                                      std::isnan(row.t_s) ? "" : fmt::format(" at {:g} s", row.t_s),
                                      instrument.empty() ? "" : " for " + instrument));
    out.values.push_back({std::move(row), instrument});
  }
  return out;
}

std::string instrument_of(const std::string& source) {
  return source.substr(0, source.find('.'));
}

}  // namespace larmor::report
