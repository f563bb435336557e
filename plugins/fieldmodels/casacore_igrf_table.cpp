// Compiled as C++17: see casacore_igrf_table.hpp.
#include "casacore_igrf_table.hpp"

#include <casacore/casa/Arrays/Vector.h>
#include <casacore/casa/Exceptions/Error.h>
#include <casacore/tables/Tables/ArrayColumn.h>
#include <casacore/tables/Tables/ScalarColumn.h>
#include <casacore/tables/Tables/Table.h>
#include <casacore/tables/Tables/TableDesc.h>

#include <stdexcept>

namespace larmor::fieldmodels::casacore_igrf {

namespace {
std::vector<double> to_std(const casacore::Vector<double>& values) {
  return std::vector<double>(values.begin(), values.end());
}
}  // namespace

Table read(const std::string& path) {
  try {
    const casacore::Table table(path, casacore::Table::Old);
    for (const char* column : {"MJD", "COEF", "dCOEF"})
      if (!table.tableDesc().isColumn(column))
        throw std::runtime_error(std::string("the table has no column ") + column);
    const casacore::ScalarColumn<double> mjd(table, "MJD");
    const casacore::ArrayColumn<double> coef(table, "COEF");
    const casacore::ArrayColumn<double> dcoef(table, "dCOEF");
    Table out;
    for (casacore::rownr_t row = 0; row < table.nrow(); ++row) {
      const casacore::Vector<double> c = coef(row), d = dcoef(row);
      out.rows.push_back({mjd(row), to_std(c), to_std(d)});
    }
    return out;
  } catch (const casacore::AipsError& error) {
    throw std::runtime_error(error.getMesg());
  }
}

}  // namespace larmor::fieldmodels::casacore_igrf
