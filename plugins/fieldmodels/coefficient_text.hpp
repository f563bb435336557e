#pragma once
// What every coefficient-file reader shares: reading a text file into numbered lines,
// DataErrors of the form "FILE:LINE: what was expected", strict numbers, and the check that a
// set of (n, m) rows fills the triangle 1 <= n <= N, 0 <= m <= n exactly once.

#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "larmor/context.hpp"

namespace larmor::fieldmodels {

struct TextLine {
  std::size_t number = 0;  ///< 1-based
  std::string text;
};

/// Every line of `file`; DataError "FILE:1: cannot read ..." when it cannot be opened.
std::vector<TextLine> read_lines(const std::filesystem::path& file);

/// Throws DataError("FILE:LINE: message").
[[noreturn]] void fail(const std::filesystem::path& file,
                       std::size_t line,
                       std::string_view message);

/// Whitespace-separated tokens.
std::vector<std::string_view> split_words(std::string_view text);

/// The whole token as a finite number, else DataError naming `what`
/// ("expected a number for g(2, 1) at 1975.0, found 'x'").
double parse_number(std::string_view token,
                    const std::filesystem::path& file,
                    std::size_t line,
                    std::string_view what);
/// The whole token as an integer in [min, max], else DataError naming `what`.
int parse_integer(std::string_view token,
                  const std::filesystem::path& file,
                  std::size_t line,
                  std::string_view what,
                  int min,
                  int max);

/// Records on which line each (n, m) was given, and checks the whole set at the end.
class DegreeOrderRows {
 public:
  /// `min_order` 1 for h coefficients, which have no m = 0 term.
  explicit DegreeOrderRows(std::filesystem::path file, int min_order = 0)
      : file_(std::move(file)), min_order_(min_order) {}
  /// DataError for m > n or a row given twice (naming the first line).
  void add(int n, int m, std::size_t line, std::string_view label = "");
  /// Highest n seen.
  [[nodiscard]] int degree() const { return degree_; }
  /// DataError at `end_line` listing the (n, m) missing up to `degree` (default: degree()),
  /// or for no rows at all.
  void check_complete(std::size_t end_line, std::string_view label = "", int degree = -1) const;

 private:
  std::filesystem::path file_;
  std::map<std::pair<int, int>, std::size_t> lines_;
  int min_order_ = 0;
  int degree_ = 0;
};

}  // namespace larmor::fieldmodels
