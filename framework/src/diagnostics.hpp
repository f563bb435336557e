#pragma once
// Problems found in a pipeline, each with the place it comes from.

#include <string>
#include <vector>

namespace larmor::host {

struct Location {
  std::string file;                        // pipeline file, or "--set"
  int line = 0;                            // 1-based; 0 when unknown
  int column = 0;                          // 1-based; 0 when unknown
  [[nodiscard]] std::string text() const;  // "file:line:column", "--set", ...
};

struct Diagnostic {
  Location where;
  std::string message;
  [[nodiscard]] std::string text() const;  // "file:line:column: error: message"
};

using Diagnostics = std::vector<Diagnostic>;

// The closest names to `word` among `candidates` (edit distance), best first, at most three.
std::vector<std::string> closest_names(const std::string& word,
                                       const std::vector<std::string>& candidates);
// " (closest: a, b)" or "" when nothing is close.
std::string closest_hint(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace larmor::host
