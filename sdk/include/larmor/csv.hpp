#pragma once
// Reading the project's CSV files (docs/formats.md): one header row, `,` separators, `#`
// comment lines anywhere, blank lines ignored, units in column names.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace larmor {

struct CsvRow {
  std::size_t line = 0;  // 1-based line in the file
  std::vector<std::string> fields;
};

struct CsvDocument {
  std::filesystem::path file;
  std::size_t header_line = 0;
  std::vector<std::string> header;
  std::vector<CsvRow> rows;  // rows whose field count differs from the header are kept too

  // Index of a column; throws a DataError naming the file, the header line and the column.
  [[nodiscard]] std::size_t require_column(const std::string& name) const;
  [[nodiscard]] std::optional<std::size_t> find_column(const std::string& name) const;
};

// Reads a whole CSV file (text_file.hpp: a UTF-8 byte-order mark and CRLF line ends are
// accepted); throws DataError for a missing file, one that is not UTF-8 text (naming the line
// and what was found) or one without a header.
CsvDocument read_csv(const std::filesystem::path& file);

// Throws DataError naming the file, the header line and both columns when a column name
// (other than an empty one) appears twice.
void check_unique_columns(const std::filesystem::path& file,
                          std::size_t header_line,
                          const std::vector<std::string>& header);

// The fields of one CSV line, trimmed, with RFC 4180 quoting ("a, b" and "" inside quotes).
std::vector<std::string> split_csv_fields(std::string_view line);

// Strict number parsing of one field (no trailing garbage, finite values only).
std::optional<double> parse_csv_double(const std::string& field);
std::optional<std::int64_t> parse_csv_integer(const std::string& field);

}  // namespace larmor
