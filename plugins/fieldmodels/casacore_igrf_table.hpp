#pragma once
// Reading Debian's casacore IGRF table (casacore-data-igrf). This header is included from
// C++20 code and its implementation is compiled as C++17 (casacore's headers are not C++20),
// so it uses std types only.

#include <string>
#include <vector>

namespace larmor::fieldmodels::casacore_igrf {

struct Row {
  double mjd = 0;                       ///< epoch, Modified Julian Date (days)
  std::vector<double> coef_nT;          ///< g10 g11 h11 g20 g21 h21 g22 h22 ... (nT)
  std::vector<double> dcoef_nT_per_yr;  ///< the same order, secular variation (nT/yr)
};

struct Table {
  std::vector<Row> rows;  ///< in the table's order
};

/// Reads columns MJD, COEF and dCOEF of the casacore table at `path`. Throws
/// std::runtime_error with casacore's message when the table or a column cannot be read.
Table read(const std::string& path);

}  // namespace larmor::fieldmodels::casacore_igrf
