#pragma once
// A list of numbers given as one text parameter ("200", "90, 200", "90 200"), as the stages
// that report quantities at several times take them. Header-only, for the in-tree plugins.

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "larmor/csv.hpp"
#include "larmor/sdk.hpp"

namespace larmor::plugins {

// The numbers of `parameter`, separated by commas or spaces; a word that is not a finite
// number is a DataError naming the parameter, its value and the word, with `expected` (e.g.
// "a time in seconds").
inline std::vector<double> number_list(const Param<std::string>& parameter,
                                       std::string_view expected = "a time in seconds") {
  std::string text = parameter();
  std::replace(text.begin(), text.end(), ',', ' ');
  std::istringstream words(text);
  std::vector<double> numbers;
  for (std::string word; words >> word;) {
    const auto value = parse_csv_double(word);
    if (!value || !std::isfinite(*value))
      throw DataError(fmt::format("parameter {} = '{}': '{}' is not {}", parameter.spec().name,
                                  parameter(), word, expected));
    numbers.push_back(*value);
  }
  return numbers;
}

}  // namespace larmor::plugins
