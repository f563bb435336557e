#pragma once
// A columnar table: named columns that carry their unit, and one flag word per row.
// Column names carry the unit as a suffix, as in the flight files (`t_s`, `Bg_nT`);
// the unit is also stored so code never has to parse names.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "larmor/product.hpp"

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

  [[nodiscard]] std::string_view product_kind() const override { return kind; }
  void write(std::ostream& out) const override;  // CSV with a `flag` column when flags are set
  [[nodiscard]] std::string_view file_extension() const override { return "csv"; }

  [[nodiscard]] std::size_t rows() const { return flags_.size(); }
  [[nodiscard]] const std::vector<Column>& columns() const { return columns_; }
  [[nodiscard]] bool has_column(std::string_view name) const;
  [[nodiscard]] const Column& column(std::string_view name) const;  // throws if absent

  // Typed access; throws std::out_of_range naming the column when absent or of another type.
  [[nodiscard]] std::span<const double> doubles(std::string_view name) const;
  [[nodiscard]] std::span<const std::int64_t> integers(std::string_view name) const;
  [[nodiscard]] std::span<const std::string> strings(std::string_view name) const;

  // Building. Every column must have rows() entries; the first column added sets rows().
  Table& add_column(std::string name, std::string unit, std::vector<double> values);
  Table& add_column(std::string name, std::string unit, std::vector<std::int64_t> values);
  Table& add_column(std::string name, std::string unit, std::vector<std::string> values);
  Table& add_column(Column column);

  // Row flags: 0 = good. Bits are defined by the product that uses them.
  [[nodiscard]] std::span<const std::uint32_t> flags() const { return flags_; }
  std::vector<std::uint32_t>& mutable_flags() { return flags_; }
  void set_flags(std::vector<std::uint32_t> flags);
  // Whether write() emits a `flag` column even when every flag is 0.
  bool always_write_flags = false;

 private:
  void check_length(const std::string& name, std::size_t n);
  std::vector<Column> columns_;
  std::vector<std::uint32_t> flags_;
  bool sized_ = false;
};

}  // namespace larmor
