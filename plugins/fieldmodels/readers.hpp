#pragma once
// Field-model file formats as data. Each format is one file that declares a ModelFormat (its
// FieldModelReader: name, sniff, read, larmor/geo/fieldmodel.hpp) and expands
// LARMOR_FIELD_MODEL_FORMAT once. That registers the reader, so `fieldmodels.file` recognises
// the format by its sniff, and makes the format's own stage from it (path, strict and, for
// formats that state no validity, valid_from_year and valid_to_year):
//
//   const ModelFormat kCof{.reader = {.name = "cof", .doc = "a NOAA .COF file",
//                                     .sniff = is_cof, .read = read_cof},
//                          .path_doc = "NOAA .COF file"};
//   LARMOR_FIELD_MODEL_FORMAT(kCof, "fieldmodels.cof", "NOAA .COF file as a field model")

#include <filesystem>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <string_view>

#include "larmor/geo/fieldmodel.hpp"
#include "larmor/sdk.hpp"

namespace larmor::fieldmodels {

struct ModelFormat {
  FieldModelReader reader;
  std::string path_doc;              // the stage's `path` parameter
  std::optional<Path> default_path;  // unset: the stage needs a path
  // The files state no validity: the stage offers valid_from_year and valid_to_year.
  bool validity_parameters = false;
};

// The parameters every model-file stage has.
struct ModelFileParams : ParamGroup {
  ModelFileParams(Stage* stage, std::string path_doc, std::optional<Path> default_path)
      : ParamGroup(stage),
        path{owner(),
             {.name = "path",
              .doc = std::move(path_doc),
              .default_value = std::move(default_path)}} {}
  Param<Path> path;
  Param<bool> strict{owner(),
                     {.name = "strict",
                      .doc = "use outside the model's validity is an error instead of a warning",
                      .default_value = false}};
};

// The validity of a model whose file states none.
struct ValidityParams : ParamGroup {
  using ParamGroup::ParamGroup;
  Param<double> valid_from_year{owner(),
                                {.name = "valid_from_year",
                                 .unit = "yr",
                                 .doc = "start of validity (default: the epoch)",
                                 .optional = true}};
  Param<double> valid_to_year{owner(),
                              {.name = "valid_to_year",
                               .unit = "yr",
                               .doc = "end of validity (default: epoch + 5)",
                               .optional = true}};
};

// Reads `file` with `reader`, records what it read and logs what the model is (with the
// file's path when `name_the_file`: a stage that recognises formats says what it read).
std::shared_ptr<FieldModel> read_model(const FieldModelReader& reader,
                                       const std::filesystem::path& file,
                                       const FieldModelReadOptions& options,
                                       StageContext& context,
                                       bool name_the_file = false);

// The stage of one format, made from its ModelFormat.
template <const ModelFormat& format>
class FormatStage final : public Stage {
 public:
  FormatStage() {
    if (format.validity_parameters) validity.emplace(this);
  }

  ModelFileParams file{this, format.path_doc, format.default_path};
  std::optional<ValidityParams> validity;
  Output<FieldModel> model{this, "model", "the field model the file holds"};

  void run(StageContext& context) override {
    FieldModelReadOptions options{.strict = file.strict()};
    if (validity) {
      options.valid_from_year = validity->valid_from_year.get();
      options.valid_to_year = validity->valid_to_year.get();
    }
    model.put(read_model(format.reader, file.path().value, options, context));
  }
};

// Sniffing helpers. Whether the first line that is neither empty nor a '#' comment matches.
bool first_data_line_matches(const FieldModelFileHead& head, const std::regex& pattern);
// The leading run of '#' comment lines (and empty lines) before it.
std::vector<std::string_view> leading_comments(const FieldModelFileHead& head);

}  // namespace larmor::fieldmodels

#define LARMOR_FIELD_MODEL_FORMAT(format, stage_type, stage_doc)                                \
  LARMOR_STAGE(::larmor::fieldmodels::FormatStage<format>, stage_type, stage_doc)               \
  namespace {                                                                                   \
  const ::larmor::FieldModelReaderRegistration LARMOR_DETAIL_CONCAT(larmor_reader_,             \
                                                                    __LINE__){(format).reader}; \
  }
