#pragma once
// A columnar table: named columns that carry their unit, one flag word per row, and the schema
// it follows (schema.hpp). Stages read and write columns through typed keys, which check the
// type and the unit; writing a column the schema does not declare is an error.
// Column names carry the unit as a suffix, as in the flight files (`t_s`, `Bg_nT`); the unit is
// also stored so code never has to parse names.

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "larmor/product.hpp"
#include "larmor/schema.hpp"

namespace larmor {

struct Column {
  using Data =
      std::variant<std::vector<double>, std::vector<std::int64_t>, std::vector<std::string>>;
  std::string name;
  std::string unit;  // "" for dimensionless numbers, counts and labels
  Data data;

  [[nodiscard]] std::size_t size() const;
};

class Table : public Product {
 public:
  using Base = Product;
  static constexpr std::string_view kind = "Table";
  // The columns every table of this kind holds; a derived kind declares its own.
  static const Schema& kind_schema() { return any_table_schema(); }

  Table() : schema_(std::make_shared<Schema>(any_table_schema())) {}
  explicit Table(const Schema& schema) : schema_(std::make_shared<Schema>(schema)) {}
  // The same rows, columns and metadata under another schema (e.g. a table that gains
  // columns on its way through a stage).
  Table(const Table& other, const Schema& schema);

  [[nodiscard]] std::string_view product_kind() const override { return kind; }
  void write(std::ostream& out) const override;  // CSV with a `flag` column when flags are set
  [[nodiscard]] std::string_view file_extension() const override { return "csv"; }

  [[nodiscard]] const Schema& schema() const { return *schema_; }
  [[nodiscard]] std::size_t rows() const { return flags_.size(); }
  [[nodiscard]] const std::vector<Column>& columns() const { return columns_; }

  // Typed access through a key: the column's values. Throws std::out_of_range naming the
  // table and the column when it is absent or of another type or unit (a connection that
  // validation accepted always has the columns its input needs).
  template <class T>
  [[nodiscard]] std::span<const T> operator[](const ColumnKey<T>& key) const {
    return std::get<std::vector<T>>(checked_column(key.spec()).data);
  }
  // The column when present (an optional column), else nothing.
  template <class T>
  [[nodiscard]] std::optional<std::span<const T>> find(const ColumnKey<T>& key) const {
    if (!has_column(key.name)) return std::nullopt;
    return (*this)[key];
  }
  template <class T>
  [[nodiscard]] bool has(const ColumnKey<T>& key) const {
    return has_column(key.name);
  }
  // One cell, e.g. of a one-row result table. Throws DataError naming the table and the
  // column when the table has no such row.
  template <class T>
  [[nodiscard]] T value(const ColumnKey<T>& key, std::size_t row = 0) const {
    const auto values = (*this)[key];
    if (row >= values.size()) throw_no_row(key.name, row);
    return values[row];
  }
  // Adds a column the schema declares (or any column under a pass-through schema); throws
  // std::logic_error for an undeclared column or one declared with another type or unit.
  template <class T>
  Table& set(const ColumnKey<T>& key, std::vector<T> values) {
    check_declared(key.spec());
    return add_column(std::string(key.name), std::string(key.unit), std::move(values));
  }

  // Generic access by name, for code that handles columns it does not know in advance
  // (readers keeping a file's extra columns, writers, the host). Stages use the keys above.
  [[nodiscard]] bool has_column(std::string_view name) const;
  [[nodiscard]] const Column& column(std::string_view name) const;  // throws if absent
  [[nodiscard]] std::span<const double> doubles(std::string_view name) const;
  [[nodiscard]] std::span<const std::int64_t> integers(std::string_view name) const;
  [[nodiscard]] std::span<const std::string> strings(std::string_view name) const;

  // Building. Every column must have rows() entries; the first column added sets rows().
  Table& add_column(std::string name, std::string unit, std::vector<double> values);
  Table& add_column(std::string name, std::string unit, std::vector<std::int64_t> values);
  Table& add_column(std::string name, std::string unit, std::vector<std::string> values);
  Table& add_column(Column column);

  // Row flags: 0 = good. The bits are the schema's `flags`.
  [[nodiscard]] std::span<const std::uint32_t> flags() const { return flags_; }
  std::vector<std::uint32_t>& mutable_flags() { return flags_; }
  void set_flags(std::vector<std::uint32_t> flags);
  // Whether write() emits a `flag` column even when every flag is 0.
  bool always_write_flags = false;

 private:
  [[nodiscard]] const Column& checked_column(const ColumnSpec& wanted) const;
  void check_declared(const ColumnSpec& column) const;
  [[noreturn]] void throw_no_row(std::string_view column, std::size_t row) const;
  void check_length(const std::string& name, std::size_t n);
  std::shared_ptr<const Schema> schema_;
  std::vector<Column> columns_;
  std::vector<std::uint32_t> flags_;
  bool sized_ = false;
};

}  // namespace larmor
