#include "larmor/csv.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>

#include "larmor/context.hpp"
#include "larmor/text_file.hpp"

namespace larmor {

namespace {
std::string trim(std::string_view s) {
  const auto begin = s.find_first_not_of(" \t\r");
  if (begin == std::string_view::npos) return {};
  const auto end = s.find_last_not_of(" \t\r");
  return std::string(s.substr(begin, end - begin + 1));
}

}  // namespace

void check_unique_columns(const std::filesystem::path& file,
                          std::size_t header_line,
                          const std::vector<std::string>& header) {
  for (std::size_t i = 0; i < header.size(); ++i)
    for (std::size_t j = i + 1; j < header.size(); ++j)
      if (!header[i].empty() && header[i] == header[j])
        throw DataError(fmt::format(
            "{}:{}: column '{}' appears twice in the header (columns {} and {}); expected each "
            "column name once",
            file.string(), header_line, header[i], i + 1, j + 1));
}

std::vector<std::string> split_csv_fields(std::string_view line) {
  // RFC 4180 quotes, as Table::write produces them for text with separators or quotes.
  std::vector<std::string> fields(1);
  bool quoted = false, was_quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
      fields.back() += '"';
      ++i;
    } else if (c == '"') {
      quoted = !quoted;
      was_quoted = true;
    } else if (c == ',' && !quoted) {
      if (!was_quoted) fields.back() = trim(fields.back());
      fields.emplace_back();
      was_quoted = false;
    } else {
      fields.back() += c;
    }
  }
  if (!was_quoted) fields.back() = trim(fields.back());
  return fields;
}

std::optional<std::size_t> CsvDocument::find_column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  return std::nullopt;
}

std::size_t CsvDocument::require_column(const std::string& name) const {
  if (auto index = find_column(name)) return *index;
  throw DataError(fmt::format("{}:{}: missing required column '{}' (header has: {})", file.string(),
                              header_line, name, fmt::join(header, ", ")));
}

CsvDocument read_csv(const std::filesystem::path& file) {
  TextFileLines lines(file, "a CSV file: UTF-8 text, a header row of column names, ',' separators");
  CsvDocument doc;
  doc.file = file;
  std::string line;
  while (lines.next(line)) {
    const auto content = trim(line);
    if (content.empty() || content.front() == '#') continue;
    if (doc.header.empty()) {
      doc.header = split_csv_fields(content);
      doc.header_line = lines.line_number();
      check_unique_columns(file, doc.header_line, doc.header);
      continue;
    }
    doc.rows.push_back({lines.line_number(), split_csv_fields(content)});
  }
  if (doc.header.empty())
    throw DataError(
        fmt::format("{}: no header row (expected column names on the first line)", file.string()));
  return doc;
}

std::optional<double> parse_csv_double(const std::string& field) {
  double value = 0;
  const char* begin = field.data();
  const char* end = begin + field.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value)) return std::nullopt;
  return value;
}

std::optional<std::int64_t> parse_csv_integer(const std::string& field) {
  std::int64_t value = 0;
  const char* begin = field.data();
  const char* end = begin + field.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec != std::errc() || ptr != end) return std::nullopt;
  return value;
}

}  // namespace larmor
