#pragma once
// Reference values for the summary (a published reduction such as the 1978 thesis's), read
// from a YAML file the pipeline names:
//
//   larmor_references: 1
//   name: thesis-1978
//   doc: what the values are and where they come from
//   instrument: magnetometer      # optional: the instrument of every value without its own
//   values:
//     - { quantity: omega_c, unit: deg/s, value: 44.25, sigma: 0.10 }
//     - { quantity: CRA, t_s: 200, unit: deg, value: 345.32 }
//     - { instrument: starsensor, quantity: omega_c, unit: deg/s, value: 44.32, sigma: 0.002 }
//
// A canonical quantity (larmor/flight/quantities.hpp) must be given in its canonical unit and,
// when timed, with its time t_s. An instrument is a family of sources: the part of a
// quantities row's `source` before its first '.' (`magnetometer`, `starsensor`); a value with
// no instrument (and no file default) applies to every source. One instrument gives a
// quantity at one time once. Every problem names file:line:column and what was expected.

#include <filesystem>
#include <string>
#include <vector>

#include "larmor/flight/quantities.hpp"

namespace larmor::report {

struct ReferenceValue {
  QuantityRow row;         // status measured; source = the file's name
  std::string instrument;  // empty: any
};

struct References {
  std::string name;
  std::string doc;
  std::vector<ReferenceValue> values;  // in file order
};

// The instrument (family) of a quantities row's source: "magnetometer" for
// "magnetometer.coning_fit"; the whole source when it has no '.'.
std::string instrument_of(const std::string& source);

// Throws DataError naming the file, line and column of the first problem.
References read_references(const std::filesystem::path& file);

}  // namespace larmor::report
