// fieldmodels.igrf: the IGRF table Debian installs with casacore-data-igrf (IGRF-12, 1900-2015
// + SV 2015-20), the IGRF available on a fresh machine. Read through casacore's table library
// (casacore_igrf_table.cpp, compiled as C++17); interpolated like the IAGA table.

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

#include "casacore_igrf_table.hpp"
#include "coefficient_text.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/sdk.hpp"
#include "readers.hpp"
#include "spherical_harmonic_model.hpp"

namespace larmor::fieldmodels {
namespace {

// The table's MJDs are 1900.0 (MJD 15020) plus whole multiples of 5 Julian years of days
// (1826.25), so this gives the epochs exactly.
double decimal_year(double mjd) {
  return 1900.0 + (mjd - 15020.0) / 365.25;
}

// COEF and dCOEF order: g10 g11 h11 g20 g21 h21 g22 h22 ...
GaussCoefficients from_packed(const std::vector<double>& packed, int degree) {
  GaussCoefficients out(degree);
  std::size_t i = 0;
  for (int n = 1; n <= degree; ++n) {
    out.set(n, 0, packed[i++], 0);
    for (int m = 1; m <= n; ++m, i += 2) out.set(n, m, packed[i], packed[i + 1]);
  }
  return out;
}

// n (n + 2) values hold degrees 1..n; -1 when the count is not of that form.
int degree_of_count(std::size_t count) {
  const int n = static_cast<int>(std::lround(std::sqrt(static_cast<double>(count) + 1.0))) - 1;
  return n >= 1 && static_cast<std::size_t>(n * (n + 2)) == count ? n : -1;
}

std::shared_ptr<FieldModel> read_casacore_igrf(const std::filesystem::path& table,
                                               const FieldModelReadOptions& options) {
  casacore_igrf::Table contents;
  try {
    contents = casacore_igrf::read(table.string());
  } catch (const std::exception& error) {
    fail(table, 1,
         fmt::format("expected a casacore table with columns MJD, COEF, dCOEF: {}", error.what()));
  }
  if (contents.rows.empty()) fail(table, 1, "expected at least one row, found none");
  // Rows stand for lines in messages: "TABLE:ROW:".
  const int degree = degree_of_count(contents.rows[0].coef_nT.size());
  std::vector<double> epochs;
  std::vector<GaussCoefficients> fields;
  for (std::size_t r = 0; r < contents.rows.size(); ++r) {
    const auto& row = contents.rows[r];
    const std::size_t row_number = r + 1;
    if (degree < 0 || row.coef_nT.size() != contents.rows[0].coef_nT.size())
      fail(table, row_number,
           fmt::format("expected COEF to hold n (n + 2) values (195 for degree 13) like row 1, "
                       "found {} in row {}",
                       row.coef_nT.size(), row_number));
    if (row.dcoef_nT_per_yr.size() != row.coef_nT.size())
      fail(table, row_number,
           fmt::format("expected dCOEF with as many values as COEF ({}), found {} in row {}",
                       row.coef_nT.size(), row.dcoef_nT_per_yr.size(), row_number));
    const double year = decimal_year(row.mjd);
    if (!std::isfinite(year) || (!epochs.empty() && !(year > epochs.back())))
      fail(table, row_number,
           fmt::format("expected MJD increasing from row to row, found {} in row {}", row.mjd,
                       row_number));
    epochs.push_back(year);
    fields.push_back(from_packed(row.coef_nT, degree));
  }
  // Between rows the COEF values are interpolated (dCOEF there is their rounded slope);
  // after the last row its dCOEF is the only secular variation there is.
  const auto secular_variation = from_packed(contents.rows.back().dcoef_nT_per_yr, degree);

  FieldModelInfo info;
  const int last_epoch = static_cast<int>(std::lround(epochs.back()));
  // IGRF generation g has its last (provisional) epoch at 1955 + 5 g, from IGRF-10 on.
  info.name = last_epoch >= 2005 ? fmt::format("IGRF-{} (casacore)", (last_epoch - 1955) / 5)
                                 : fmt::format("IGRF to {} (casacore)", last_epoch);
  info.source = table.string();
  info.first_year = epochs.front();
  info.last_year = epochs.back() + 5;
  for (const auto& field : fields) info.degree = std::max(info.degree, field.nonzero_degree());
  info.has_secular_variation = true;
  info.strict = options.strict;
  return std::make_shared<SphericalHarmonicModel>(
      std::move(info), igrf_reference_radius_m,
      piecewise_linear_segments(epochs, fields, secular_variation));
}

// A folder with a casacore table's table.dat.
bool is_casacore_table(const FieldModelFileHead& head) {
  return head.is_directory && std::filesystem::exists(head.path / "table.dat");
}

const ModelFormat kCasacoreIgrf{
    .reader = {.name = "igrf",
               .doc = "a casacore IGRF table folder (with table.dat; columns MJD, COEF, dCOEF)",
               .sniff = is_casacore_table,
               .read = read_casacore_igrf,
               .input_files =
                   [](const std::filesystem::path& table) {
                     return std::vector<std::filesystem::path>{table / "table.dat"};
                   }},
    .path_doc = "casacore IGRF table folder (columns MJD, COEF, dCOEF)",
    .default_path = Path{"/usr/share/casacore/data/geodetic/IGRF"},
    .validity_parameters = false};

}  // namespace
}  // namespace larmor::fieldmodels

LARMOR_FIELD_MODEL_FORMAT(larmor::fieldmodels::kCasacoreIgrf,
                          "fieldmodels.igrf",
                          "IGRF from Debian's casacore table (IGRF-12 from casacore-data-igrf)")
