// fieldmodels.file: any field-model file or folder a registered reader recognises (readers.hpp:
// here a casacore IGRF table folder, the default, an IAGA table, a single-epoch table, a NOAA
// .COF file or a GeographicLib .wmm file; a reader of another plugin counts as well), so a
// pipeline swaps its model with one `--set STAGE.path=...`.

#include <fmt/format.h>

#include "larmor/geo/fieldmodel.hpp"
#include "larmor/sdk.hpp"
#include "readers.hpp"

namespace larmor::fieldmodels {
namespace {

class ModelFile final : public Stage {
 public:
  ModelFileParams file{this,
                       "field-model file or folder of any registered format (`fieldmodels.file` "
                       "names them when none recognises the file)",
                       Path{"/usr/share/casacore/data/geodetic/IGRF"}};
  Output<FieldModel> model{this, "model", "the field model the file holds"};

  void run(StageContext& context) override {
    const auto& path = file.path().value;
    model.put(read_model(field_model_reader_for(path), path, {.strict = file.strict()}, context,
                         /*name_the_file=*/true));
  }
};

}  // namespace

std::shared_ptr<FieldModel> read_model(const FieldModelReader& reader,
                                       const std::filesystem::path& file,
                                       const FieldModelReadOptions& options,
                                       StageContext& context,
                                       bool name_the_file) {
  auto result = reader.read(file, options);
  if (reader.input_files)
    for (const auto& input : reader.input_files(file)) context.record_input_file(input);
  else
    context.record_input_file(file);
  const auto& info = result->info();
  const auto name = name_the_file ? fmt::format("{} ({})", info.name, file.string()) : info.name;
  context.info("{}: degree {}, {:.1f} to {:.1f}", name, info.degree, info.first_year,
               info.last_year);
  return result;
}

bool first_data_line_matches(const FieldModelFileHead& head, const std::regex& pattern) {
  for (const auto& line : head.lines)
    if (!line.empty() && line[0] != '#') return std::regex_match(line, pattern);
  return false;
}

std::vector<std::string_view> leading_comments(const FieldModelFileHead& head) {
  std::vector<std::string_view> comments;
  for (const auto& line : head.lines) {
    if (!line.empty() && line[0] != '#') break;
    comments.push_back(line);
  }
  return comments;
}

}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::ModelFile,
             "fieldmodels.file",
             "Field model from any registered format's file, its format recognised");
