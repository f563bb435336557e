// Fuzz target: every coefficient-file format `fieldmodels.file` recognises, through the stage
// itself (run as the host runs it, on the build tree's plugins). The input is written as:
//   - model.wmm with the bytes after its first NUL as model.wmm.cof beside it, when it starts
//     with "WMMF-" (the GeographicLib reader's sniff wants the name and the signature);
//   - model.COF otherwise: the IAGA table, the single-epoch table and the NOAA .COF readers
//     recognise their files by the content alone, so one name reaches all three (and a file
//     none recognises tests the stage's "not a field-model file" message).
// The casacore IGRF reader takes a folder of casacore's binary table files and is not fuzzed
// here. A model the stage returns must give a finite field at the middle of its validity.

#include <cmath>
#include <string_view>

#include "fuzz_support.hpp"
#include "harness.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/units.hpp"

using namespace larmor;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::filesystem::path file;
  if (text.starts_with("WMMF-")) {
    const auto nul = std::min(text.find('\0'), text.size());
    file = fuzz::write_input(data, nul, "model.wmm");
    const std::size_t cof_start = std::min(nul + 1, size);
    fuzz::write_input(data + cof_start, size - cof_start, "model.wmm.cof");
  } else {
    file = fuzz::write_input(data, size, "model.COF");
  }
  harness::RecordingContext context;
  harness::Products products;
  LARMOR_FUZZ_EXPECTING_DOCUMENTED_ERRORS(
      file,
      products = harness::run_stage("fieldmodels.file", {{"path", file.string()}}, {}, context));
  if (products.empty()) return 0;
  const auto& model = harness::product<FieldModel>(products, "model");
  const auto& info = model.info();
  fuzz::require(std::isfinite(info.first_year) && std::isfinite(info.last_year) &&
                    info.first_year <= info.last_year,
                "a model whose validity is not an ordered pair of finite years");
  const geo::Geodetic poker_flat{65.1 * units::degree, -147.5 * units::degree, 100e3};
  const double year = info.first_year + 0.5 * (info.last_year - info.first_year);
  const auto field = model.field_with_rate(year, poker_flat);
  for (int k = 0; k < 3; ++k)
    fuzz::require(std::isfinite(field.field.ned_nT[k]) && std::isfinite(field.rate.ned_nT[k]),
                  fmt::format("{}: a NaN or inf field at {} from a model the reader accepted",
                              info.name, year));
  return 0;
}
