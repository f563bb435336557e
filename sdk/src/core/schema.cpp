#include "larmor/schema.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "larmor/table.hpp"

namespace larmor {

const char* to_string(ColumnType type) {
  switch (type) {
    case ColumnType::real:
      return "real";
    case ColumnType::integer:
      return "integer";
    case ColumnType::text:
      return "text";
  }
  return "?";
}

const ColumnSpec* Schema::find(std::string_view column) const {
  for (const auto& c : columns)
    if (c.name == column) return &c;
  return nullptr;
}

const FlagBit* Schema::find_flag(std::string_view flag) const {
  for (const auto& f : flags)
    if (f.name == flag) return &f;
  return nullptr;
}

std::uint32_t Schema::flag(std::string_view flag) const {
  if (const auto* bit = find_flag(flag)) return bit->mask;
  throw std::logic_error(fmt::format("schema {} declares no flag bit '{}'", name, flag));
}

Schema Schema::extended(std::string new_name,
                        std::vector<ColumnSpec> more_columns,
                        std::vector<FlagBit> more_flags) const {
  Schema result = *this;
  result.name = std::move(new_name);
  for (auto& c : more_columns) {
    if (result.find(c.name) != nullptr)
      throw std::logic_error(fmt::format("schema {} already declares '{}'", name, c.name));
    result.columns.push_back(std::move(c));
  }
  for (auto& f : more_flags) result.flags.push_back(std::move(f));
  return result;
}

namespace {
ColumnType type_of(const Column& column) {
  return std::visit(
      [](const auto& values) {
        using V = typename std::decay_t<decltype(values)>::value_type;
        return detail::column_type_of<V>::value;
      },
      column.data);
}

std::string unit_text(const std::string& unit) {
  return unit.empty() ? "no unit" : "'" + unit + "'";
}
}  // namespace

std::vector<std::string> Schema::problems_of(const Table& table) const {
  std::vector<std::string> problems;
  for (const auto& c : columns)
    if (c.required && !table.has_column(c.name))
      problems.push_back(fmt::format("column '{}' ({}) is missing", c.name, c.doc));
  for (const auto& column : table.columns()) {
    const auto* declared = find(column.name);
    if (declared == nullptr) {
      if (!pass_through)
        problems.push_back(fmt::format("column '{}' is not declared", column.name));
      continue;
    }
    if (declared->type != type_of(column) || declared->unit != column.unit)
      problems.push_back(fmt::format("column '{}' is {} with {}; declared {} with {}", column.name,
                                     to_string(type_of(column)), unit_text(column.unit),
                                     to_string(declared->type), unit_text(declared->unit)));
  }
  if (!pass_through) {
    std::uint32_t declared_bits = 0;
    for (const auto& f : flags) declared_bits |= f.mask;
    std::uint32_t undeclared = 0;
    for (auto f : table.flags()) undeclared |= f & ~declared_bits;
    if (undeclared != 0)
      problems.push_back(fmt::format("row flags use undeclared bits 0x{:x}", undeclared));
  }
  return problems;
}

std::vector<std::string> schema_mismatches(const std::vector<ColumnSpec>& reads,
                                           const Schema& written) {
  std::vector<std::string> problems;
  for (const auto& wanted : reads) {
    const auto* declared = written.find(wanted.name);
    if (declared == nullptr) {
      if (wanted.required)
        problems.push_back(fmt::format("needs column '{}' ({}, {}), which {} does not declare",
                                       wanted.name, to_string(wanted.type), unit_text(wanted.unit),
                                       written.name));
      continue;
    }
    if (declared->type != wanted.type || declared->unit != wanted.unit) {
      problems.push_back(fmt::format("reads column '{}' as {} with {}, but {} declares {} with {}",
                                     wanted.name, to_string(wanted.type), unit_text(wanted.unit),
                                     written.name, to_string(declared->type),
                                     unit_text(declared->unit)));
      continue;
    }
    if (wanted.required && !declared->required)
      problems.push_back(
          fmt::format("needs column '{}', which {} declares as optional (it may be absent)",
                      wanted.name, written.name));
  }
  return problems;
}

const Schema& any_table_schema() {
  static const Schema schema{.name = "any table",
                             .doc = "columns of any name, unit and type",
                             .columns = {},
                             .flags = {},
                             .pass_through = true};
  return schema;
}

}  // namespace larmor
