#include "larmor/table.hpp"

#include <fmt/format.h>

#include <cmath>
#include <ostream>
#include <stdexcept>

#include "larmor/context.hpp"

namespace larmor {

Product::~Product() = default;

std::size_t Column::size() const {
  return std::visit([](const auto& values) { return values.size(); }, data);
}

Table::Table(const Table& other, const Schema& schema) : Table(other) {
  schema_ = std::make_shared<Schema>(schema);
}

const Column& Table::checked_column(const ColumnSpec& wanted) const {
  const auto& c = column(wanted.name);
  const bool type_matches = std::visit(
      [&](const auto& values) {
        using V = typename std::decay_t<decltype(values)>::value_type;
        return detail::column_type_of<V>::value == wanted.type;
      },
      c.data);
  if (!type_matches || c.unit != wanted.unit)
    throw std::out_of_range(fmt::format("column '{}' of {} ({}) is not a {} column in '{}'",
                                        wanted.name, product_kind(), schema_->name,
                                        to_string(wanted.type), wanted.unit));
  return c;
}

void Table::check_declared(const ColumnSpec& column) const {
  const auto* declared = schema_->find(column.name);
  if (declared == nullptr) {
    if (schema_->pass_through) return;
    throw std::logic_error(fmt::format("{} ({}) does not declare a column '{}'", product_kind(),
                                       schema_->name, column.name));
  }
  if (declared->type != column.type || declared->unit != column.unit)
    throw std::logic_error(fmt::format("{} ({}) declares column '{}' as {} in '{}', not {} in '{}'",
                                       product_kind(), schema_->name, column.name,
                                       to_string(declared->type), declared->unit,
                                       to_string(column.type), column.unit));
}

void Table::throw_no_row(std::string_view column, std::size_t row) const {
  throw DataError(fmt::format("{} ({}) has {} rows: no row {} for column '{}'", product_kind(),
                              schema_->name, rows(), row + 1, column));
}

bool Table::has_column(std::string_view name) const {
  for (const auto& c : columns_)
    if (c.name == name) return true;
  return false;
}

const Column& Table::column(std::string_view name) const {
  for (const auto& c : columns_)
    if (c.name == name) return c;
  throw std::out_of_range(fmt::format("{} has no column '{}'", product_kind(), name));
}

namespace {
template <class T>
std::span<const T> typed_column(const Table& table, std::string_view name, const char* type) {
  const auto& c = table.column(name);
  if (const auto* values = std::get_if<std::vector<T>>(&c.data)) return *values;
  throw std::out_of_range(
      fmt::format("column '{}' of {} is not a {} column", name, table.product_kind(), type));
}
}  // namespace

std::span<const double> Table::doubles(std::string_view name) const {
  return typed_column<double>(*this, name, "real");
}
std::span<const std::int64_t> Table::integers(std::string_view name) const {
  return typed_column<std::int64_t>(*this, name, "integer");
}
std::span<const std::string> Table::strings(std::string_view name) const {
  return typed_column<std::string>(*this, name, "text");
}

void Table::check_length(const std::string& name, std::size_t n) {
  if (has_column(name))
    throw std::invalid_argument(fmt::format("{} already has a column '{}'", product_kind(), name));
  if (!sized_) {
    flags_.assign(n, 0);
    sized_ = true;
  } else if (n != flags_.size()) {
    throw std::invalid_argument(
        fmt::format("column '{}' has {} rows, the table has {}", name, n, flags_.size()));
  }
}

Table& Table::add_column(Column column) {
  check_length(column.name, column.size());
  columns_.push_back(std::move(column));
  return *this;
}
Table& Table::add_column(std::string name, std::string unit, std::vector<double> values) {
  return add_column(Column{std::move(name), std::move(unit), std::move(values)});
}
Table& Table::add_column(std::string name, std::string unit, std::vector<std::int64_t> values) {
  return add_column(Column{std::move(name), std::move(unit), std::move(values)});
}
Table& Table::add_column(std::string name, std::string unit, std::vector<std::string> values) {
  return add_column(Column{std::move(name), std::move(unit), std::move(values)});
}

void Table::set_flags(std::vector<std::uint32_t> flags) {
  if (sized_ && flags.size() != flags_.size())
    throw std::invalid_argument(
        fmt::format("{} flags for a table of {} rows", flags.size(), flags_.size()));
  flags_ = std::move(flags);
  sized_ = true;
}

namespace {
// Text with a separator, quote or line break is quoted as RFC 4180 says, so a label can never
// shift the columns after it.
void append_text_field(std::string& line, const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) {
    line += text;
    return;
  }
  line += '"';
  for (char c : text) line += c == '"' ? std::string("\"\"") : std::string(1, c);
  line += '"';
}
}  // namespace

void Table::write(std::ostream& out) const {
  for (const auto& [key, value] : metadata) out << "# " << key << ": " << value << '\n';
  bool any_flag = always_write_flags;
  for (auto f : flags_) any_flag = any_flag || f != 0;
  const bool flag_column = any_flag && !has_column("flag");

  for (std::size_t c = 0; c < columns_.size(); ++c) out << (c ? "," : "") << columns_[c].name;
  if (flag_column) out << (columns_.empty() ? "" : ",") << "flag";
  out << '\n';
  std::string line;
  for (std::size_t r = 0; r < rows(); ++r) {
    line.clear();
    for (std::size_t c = 0; c < columns_.size(); ++c) {
      if (c) line += ',';
      std::visit(
          [&](const auto& values) {
            using V = std::decay_t<decltype(values[0])>;
            if constexpr (std::is_same_v<V, std::string>)
              append_text_field(line, values[r]);
            else if constexpr (std::is_same_v<V, double>) {
              // A real cell with no value (NaN) is an empty field: "missing" in CSV.
              if (!std::isnan(values[r])) fmt::format_to(std::back_inserter(line), "{}", values[r]);
            } else
              fmt::format_to(std::back_inserter(line), "{}", values[r]);
          },
          columns_[c].data);
    }
    if (flag_column)
      fmt::format_to(std::back_inserter(line), "{}{}", columns_.empty() ? "" : ",", flags_[r]);
    line += '\n';
    out << line;
  }
}

}  // namespace larmor
