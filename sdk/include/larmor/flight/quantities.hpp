#pragma once
// The quantities table: what every family reports about a flight, in one shape, so a summary
// takes any number of them and pairs two instruments' rows of the same quantity.
//
// A row is one quantity, at one time where it refers to one (`t_s`), as measured, as an upper
// limit, or undetermined (the data cannot fix it; the rest of the reduction goes on). Real
// cells with no value (no time, no sigma, no truth, no limit) are NaN in memory and empty in
// the CSV file.
//
// The canonical quantities (physics.md sec. 3 and 5) are listed as data below; a producer
// names its rows with them so that rows from the magnetometer, the star sensor or the
// simulator's truth pair up. A family may add rows with other names; they are shown unpaired.

#include <cmath>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "larmor/table.hpp"

namespace larmor {

// How a quantity was determined.
namespace quantity_status {
inline constexpr std::string_view measured = "measured";
inline constexpr std::string_view upper_limit = "upper_limit";  // |value| <= limit
inline constexpr std::string_view undetermined = "undetermined";
}  // namespace quantity_status

// One canonical quantity.
struct QuantityInfo {
  std::string_view name;  // e.g. "omega_c"
  std::string_view unit;  // the unit every producer reports it in
  bool timed;             // refers to a time t_s (CRA(t)); else one value per flight
  std::string_view doc;
};

// The canonical list (physics.md sec. 3, 4.3-4.6, 5). Every rate is inertial.
std::span<const QuantityInfo> canonical_quantities();
// The canonical quantity of this name, if it is one.
std::optional<QuantityInfo> canonical_quantity(std::string_view name);

inline constexpr double no_value = std::numeric_limits<double>::quiet_NaN();

class Quantities : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "Quantities";
  static constexpr TextColumn quantity{"quantity", "", "canonical name (or a family's own)"};
  static constexpr RealColumn t_s{"t_s", "s", "flight time it refers to; empty for none"};
  static constexpr TextColumn unit{"unit", "", "unit of value, sigma, limit and truth"};
  // The key is `number` (the column is `value`), so it does not hide Table::value().
  static constexpr RealColumn number{"value", "", "the value (empty when undetermined)"};
  static constexpr RealColumn sigma{"sigma", "", "one-sigma uncertainty; empty when unknown"};
  static constexpr TextColumn status{"status", "", "measured, upper_limit or undetermined"};
  static constexpr RealColumn limit{"limit", "", "the upper limit; empty unless upper_limit"};
  static constexpr TextColumn source{"source", "", "instrument and method, e.g. magnetometer"};
  static constexpr RealColumn truth{"truth", "", "the true value where known (simulation)"};
  static const Schema& kind_schema();

  Quantities() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// One row while a stage collects its quantities.
struct QuantityRow {
  std::string quantity;
  double t_s = no_value;
  std::string unit;
  double value = no_value;
  double sigma = no_value;
  std::string status{quantity_status::measured};
  double limit = no_value;
  std::string source;
  double truth = no_value;
};

// Builds a Quantities table. A canonical quantity given in another unit is an error
// (std::logic_error): pairing needs one unit per quantity.
class QuantitiesBuilder {
 public:
  explicit QuantitiesBuilder(std::string source) : source_(std::move(source)) {}
  // A measured value with its sigma (NaN when unknown).
  QuantitiesBuilder& measured(std::string_view quantity,
                              double value,
                              double sigma,
                              std::string_view unit,
                              double t_s = no_value);
  // |quantity| <= limit: the data bound it but cannot measure it.
  QuantitiesBuilder& upper_limit(std::string_view quantity,
                                 double limit,
                                 std::string_view unit,
                                 double t_s = no_value);
  // The data cannot determine it at all.
  QuantitiesBuilder& undetermined(std::string_view quantity,
                                  std::string_view unit,
                                  double t_s = no_value);
  QuantitiesBuilder& add(QuantityRow row);
  // The rows as a table (the builder is left empty).
  [[nodiscard]] std::shared_ptr<Quantities> build();

 private:
  std::string source_;
  std::vector<QuantityRow> rows_;
};

}  // namespace larmor
