#include "larmor/csv.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <fstream>

#include "larmor/context.hpp"

namespace larmor {

namespace {
std::string trim(std::string_view s) {
  const auto begin = s.find_first_not_of(" \t\r");
  if (begin == std::string_view::npos) return {};
  const auto end = s.find_last_not_of(" \t\r");
  return std::string(s.substr(begin, end - begin + 1));
}

std::vector<std::string> split_fields(std::string_view line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    fields.push_back(trim(line.substr(start, comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return fields;
}
}  // namespace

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
  std::ifstream in(file);
  if (!in) throw DataError(fmt::format("{}: cannot open file", file.string()));
  CsvDocument doc;
  doc.file = file;
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto content = trim(line);
    if (content.empty() || content.front() == '#') continue;
    if (doc.header.empty()) {
      doc.header = split_fields(content);
      doc.header_line = number;
      continue;
    }
    doc.rows.push_back({number, split_fields(content)});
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
