#include "coefficient_text.hpp"

#include <fmt/format.h>

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>

#include "larmor/text_file.hpp"

namespace larmor::fieldmodels {

void fail(const std::filesystem::path& file, std::size_t line, std::string_view message) {
  throw DataError(fmt::format("{}:{}: {}", file.string(), line, message));
}

std::vector<TextLine> read_lines(const std::filesystem::path& file) {
  if (!std::ifstream(file))
    fail(file, 1, fmt::format("cannot read the file ({})", std::strerror(errno)));
  TextFileLines in(file, "a field-model coefficient file (UTF-8 text)");
  std::vector<TextLine> lines;
  std::string text;
  while (in.next(text)) lines.push_back({in.line_number(), std::move(text)});
  return lines;
}

std::vector<std::string_view> split_words(std::string_view text) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    const std::size_t begin = i;
    while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i > begin) words.push_back(text.substr(begin, i - begin));
  }
  return words;
}

double parse_number(std::string_view token,
                    const std::filesystem::path& file,
                    std::size_t line,
                    std::string_view what) {
  // from_chars rejects a leading '+', which some tables write.
  const std::string_view digits = token.starts_with('+') ? token.substr(1) : token;
  double value = 0;
  const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (error != std::errc() || end != digits.data() + digits.size() || digits.empty() ||
      !std::isfinite(value))
    fail(file, line, fmt::format("expected a number for {}, found '{}'", what, token));
  return value;
}

int parse_integer(std::string_view token,
                  const std::filesystem::path& file,
                  std::size_t line,
                  std::string_view what,
                  int min,
                  int max) {
  int value = 0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size() || token.empty())
    fail(file, line, fmt::format("expected an integer for {}, found '{}'", what, token));
  if (value < min || value > max)
    fail(file, line, fmt::format("expected {} in {}..{}, found {}", what, min, max, value));
  return value;
}

void DegreeOrderRows::add(int n, int m, std::size_t line, std::string_view label) {
  if (m > n)
    fail(file_, line, fmt::format("expected order m <= degree n, found {}n={} m={}", label, n, m));
  if (m < min_order_)
    fail(
        file_, line,
        fmt::format("expected order m >= {} for {}coefficients, found m={}", min_order_, label, m));
  const auto [it, inserted] = lines_.emplace(std::pair{n, m}, line);
  if (!inserted)
    fail(file_, line,
         fmt::format("expected each (n, m) once, found {}n={} m={} again (first on line {})", label,
                     n, m, it->second));
  degree_ = std::max(degree_, n);
}

void DegreeOrderRows::check_complete(std::size_t end_line,
                                     std::string_view label,
                                     int degree) const {
  if (degree < 0) degree = degree_;
  if (lines_.empty() && degree < 1)
    fail(file_, end_line, fmt::format("expected {}coefficient rows, found none", label));
  std::string missing;
  std::size_t count = 0;
  for (int n = 1; n <= degree; ++n)
    for (int m = min_order_; m <= n; ++m)
      if (!lines_.contains({n, m})) {
        if (count < 8) missing += fmt::format("{}({}, {})", count == 0 ? "" : " ", n, m);
        ++count;
      }
  if (count == 0) return;
  fail(file_, end_line,
       fmt::format("expected a {}row for every (n, m) with 1 <= n <= {} and {} <= m <= n; "
                   "{} missing: {}{}",
                   label, degree, min_order_, count, missing, count > 8 ? " ..." : ""));
}

}  // namespace larmor::fieldmodels
