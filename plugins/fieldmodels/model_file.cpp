// fieldmodels.file: any coefficient file or table the other model stages read, its format
// recognised from its content, so a pipeline swaps its model with one `--set STAGE.path=...`:
// a casacore table folder (Debian's IGRF-12, the default), an IAGA table (igrfNNcoeffs.txt), a
// single-epoch table (formats.md) or a NOAA .COF file.

#include <fmt/format.h>

#include <fstream>
#include <regex>

#include "larmor/geo/fieldmodel.hpp"
#include "larmor/sdk.hpp"
#include "readers.hpp"

namespace larmor::fieldmodels {
namespace {

enum class Format { casacore_table, iaga_table, single_epoch_table, cof };

Format format_of(const std::filesystem::path& path);

class ModelFile final : public Stage {
 public:
  Param<Path> path{this,
                   {.name = "path",
                    .doc = "coefficient file or table: casacore IGRF table folder, IAGA "
                           "igrfNNcoeffs.txt, single-epoch table (formats.md) or NOAA .COF",
                    .default_value = Path{"/usr/share/casacore/data/geodetic/IGRF"}}};
  Param<bool> strict{this,
                     {.name = "strict",
                      .doc = "use outside the model's years is an error instead of a warning",
                      .default_value = false}};
  Output<FieldModel> model{this, "model", "the field model the file holds"};

  void run(StageContext& context) override {
    const auto& file = path().value;
    context.record_input_file(file);
    std::shared_ptr<FieldModel> result;
    switch (format_of(file)) {
      case Format::casacore_table:
        result = read_casacore_igrf(file, strict());
        break;
      case Format::iaga_table:
        result = read_iaga_table(file, strict());
        break;
      case Format::single_epoch_table:
        result = read_single_epoch_table(file, {}, strict());
        break;
      case Format::cof:
        result = read_cof(file, strict());
        break;
    }
    const auto& info = result->info();
    context.info("{} ({}): degree {}, {:.1f} to {:.1f}", info.name, file.string(), info.degree,
                 info.first_year, info.last_year);
    model.put(std::move(result));
  }
};

// The first lines decide: a folder is a casacore table; "# key: value" headers with an epoch
// make a single-epoch table; "c/s" or "g/h" header rows an IAGA table; a first row of
// "EPOCH NAME DATE" a .COF file.
Format format_of(const std::filesystem::path& path) {
  if (std::filesystem::is_directory(path)) {
    if (std::filesystem::exists(path / "table.dat")) return Format::casacore_table;
    throw DataError(
        fmt::format("{}: a folder, but not a casacore table (no table.dat)", path.string()));
  }
  std::ifstream in(path);
  if (!in) throw DataError(fmt::format("{}: cannot open the field-model file", path.string()));
  static const std::regex epoch_key(R"(#\s*epoch\s*:.*)");
  static const std::regex iaga_header(R"(\s*(c/s|g/h)\s.*)");
  static const std::regex cof_header(R"(\s*\d{4}(\.\d*)?\s+\S+\s+\S+\s*)");
  std::string line;
  for (int number = 1; number <= 50 && std::getline(in, line); ++number) {
    if (std::regex_match(line, epoch_key)) return Format::single_epoch_table;
    if (std::regex_match(line, iaga_header)) return Format::iaga_table;
    if (!line.empty() && line[0] != '#') {
      if (std::regex_match(line, cof_header)) return Format::cof;
      break;
    }
  }
  throw DataError(fmt::format(
      "{}: not a field-model file this stage knows: expected a casacore table folder, an IAGA "
      "table ('c/s ...' and 'g/h ...' header rows), a single-epoch table ('# epoch: ...' "
      "header) or a NOAA .COF file (first row 'EPOCH NAME DATE')",
      path.string()));
}

}  // namespace
}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::ModelFile,
             "fieldmodels.file",
             "Field model from any coefficient file or table, its format recognised");
