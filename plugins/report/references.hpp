#pragma once
// Reference values for the summary (a published reduction such as the 1978 thesis's), read
// from a YAML file the pipeline names:
//
//   larmor_references: 1
//   name: thesis-1978
//   doc: what the values are and where they come from
//   values:
//     - { quantity: omega_c, unit: deg/s, value: 44.25, sigma: 0.10 }
//     - { quantity: CRA, t_s: 200, unit: deg, value: 345.32 }
//
// A canonical quantity (larmor/flight/quantities.hpp) must be given in its canonical unit and,
// when timed, with its time t_s. Every problem names file:line:column and what was expected.

#include <filesystem>
#include <string>
#include <vector>

#include "larmor/flight/quantities.hpp"

namespace larmor::report {

struct References {
  std::string name;
  std::string doc;
  std::vector<QuantityRow> values;  // status measured; source = name
};

// Throws DataError naming the file, line and column of the first problem.
References read_references(const std::filesystem::path& file);

}  // namespace larmor::report
