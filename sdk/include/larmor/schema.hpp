#pragma once
// Table schemas: the columns a table product holds (name, unit, type, required or optional),
// its row-flag bits, and whether other columns may pass through. They are data, so the host
// checks every connection before anything runs, `larmor describe` prints them, and a stage
// reads and writes columns through typed keys instead of bare strings:
//
//   inline constexpr larmor::RealColumn t1_s{"t1_s", "s", "payload time of the first crossing"};
//   inline const larmor::Schema timed_spins{.name = "TimedSpinCounts", .columns = {t1_s, ...}};
//
//   std::span<const double> t = table[t1_s];   // checks the stored column's type and unit
//   table.set(t1_s, std::move(values));         // an error unless the schema declares t1_s
//
// A column name carries its unit as a suffix (`t_s`, `Bg_nT`) as the flight files do; the unit
// is also declared on its own, so nothing has to parse names.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace larmor {

class Table;

enum class ColumnType { real, integer, text };
const char* to_string(ColumnType type);

namespace detail {
template <class T>
struct column_type_of;
template <>
struct column_type_of<double> {
  static constexpr ColumnType value = ColumnType::real;
};
template <>
struct column_type_of<std::int64_t> {
  static constexpr ColumnType value = ColumnType::integer;
};
template <>
struct column_type_of<std::string> {
  static constexpr ColumnType value = ColumnType::text;
};
}  // namespace detail

// One column as a schema declares it.
struct ColumnSpec {
  std::string name;
  std::string unit;  // "" for dimensionless numbers, counts and labels
  ColumnType type = ColumnType::real;
  std::string doc;
  bool required = true;
};

// A typed key for one column: declared once (usually `inline constexpr` in the header of the
// product that holds it), used to declare schemas and to read and write the column.
template <class T>
struct ColumnKey {
  using value_type = T;
  std::string_view name;
  std::string_view unit;
  std::string_view doc;

  [[nodiscard]] ColumnSpec spec(bool required = true) const {
    return {std::string(name), std::string(unit), detail::column_type_of<T>::value,
            std::string(doc), required};
  }
  // The same column, declared as one that may be absent.
  [[nodiscard]] ColumnSpec optional() const { return spec(false); }
  // NOLINTNEXTLINE(google-explicit-constructor): a key stands for its required column.
  operator ColumnSpec() const { return spec(); }
};
using RealColumn = ColumnKey<double>;
using IntegerColumn = ColumnKey<std::int64_t>;
using TextColumn = ColumnKey<std::string>;

// One bit of a table's row-flag word. A row with any bit set is excluded from reductions
// unless a stage documents otherwise.
struct FlagBit {
  std::uint32_t mask = 0;
  std::string name;
  std::string doc;
};

struct Schema {
  std::string name;  // the product kind or the output it describes, for messages
  std::string doc;
  std::vector<ColumnSpec> columns;
  std::vector<FlagBit> flags;
  // Columns the schema does not name may be present and are kept (formats.md: extra columns
  // of a file are passed on). Undeclared flag bits are then allowed too.
  bool pass_through = false;

  [[nodiscard]] const ColumnSpec* find(std::string_view column) const;
  [[nodiscard]] const FlagBit* find_flag(std::string_view flag) const;
  // The mask of a declared flag bit; throws std::logic_error naming the schema when absent.
  [[nodiscard]] std::uint32_t flag(std::string_view flag) const;
  // This schema with more columns and flag bits, under another name.
  [[nodiscard]] Schema extended(std::string new_name,
                                std::vector<ColumnSpec> more_columns,
                                std::vector<FlagBit> more_flags = {}) const;
  // What is wrong with a table that claims to follow this schema: a missing required column,
  // an undeclared column or flag bit, a column of another type or unit. Empty when it follows.
  [[nodiscard]] std::vector<std::string> problems_of(const Table& table) const;
};

// How an input's reading of a table fits what the connected output declares: a column the
// input needs that the output does not declare (or declares only as optional), or a column
// both declare with different types or units. Empty when they fit.
std::vector<std::string> schema_mismatches(const std::vector<ColumnSpec>& reads,
                                           const Schema& written);

// The schema of a table that declares nothing: any columns, any flags.
const Schema& any_table_schema();

}  // namespace larmor
