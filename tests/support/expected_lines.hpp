#pragma once
// The non-empty lines of a test's expectation file (.expected, .args, .recipe): one message or
// argument per line.

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace larmor::test {

inline std::vector<std::string> nonempty_lines_of(const std::filesystem::path& file) {
  std::vector<std::string> lines;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) lines.push_back(line);
  return lines;
}

}  // namespace larmor::test
