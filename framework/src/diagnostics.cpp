#include "diagnostics.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <numeric>

namespace larmor::host {

std::string Location::text() const {
  if (line == 0) return file;
  return fmt::format("{}:{}:{}", file, line, column);
}

std::string Diagnostic::text() const {
  return fmt::format("{}: error: {}", where.text(), message);
}

namespace {
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  std::iota(row.begin(), row.end(), 0);
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      const std::size_t substitution =
          diagonal + (std::tolower(a[i - 1]) != std::tolower(b[j - 1]));
      row[j] = std::min({above + 1, row[j - 1] + 1, substitution});
      diagonal = above;
    }
  }
  return row[b.size()];
}
}  // namespace

std::vector<std::string> closest_names(const std::string& word,
                                       const std::vector<std::string>& candidates) {
  const std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  std::vector<std::pair<std::size_t, std::string>> scored;
  for (const auto& candidate : candidates) {
    const auto d = edit_distance(word, candidate);
    // A family prefix typed alone ("telemetry") still finds its stages.
    const bool prefix = candidate.starts_with(word) || word.starts_with(candidate + ".");
    if (d <= limit || prefix) scored.emplace_back(prefix ? std::min(d, limit) : d, candidate);
  }
  std::stable_sort(scored.begin(), scored.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<std::string> names;
  for (std::size_t i = 0; i < scored.size() && i < 3; ++i) names.push_back(scored[i].second);
  return names;
}

std::string closest_hint(const std::string& word, const std::vector<std::string>& candidates) {
  const auto names = closest_names(word, candidates);
  if (names.empty()) return {};
  return fmt::format(" (closest: {})", fmt::join(names, ", "));
}

}  // namespace larmor::host
