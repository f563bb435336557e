// fieldmodels.geographiclib: a GeographicLib magnetic model (NAME.wmm + NAME.wmm.cof, e.g. the
// wmm2020 or igrf13 files of GeographicLib's magnetic-model distribution) as a field model.
// GeographicLib evaluates it; its east, north, up components are turned into north, east, down.

#include <fmt/format.h>

#include <GeographicLib/Constants.hpp>
#include <GeographicLib/MagneticModel.hpp>
#include <memory>
#include <numbers>

#include "larmor/geo/fieldmodel.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::fieldmodels {
namespace {

std::shared_ptr<FieldModel> load_geographiclib_model(const std::string& name,
                                                     const std::string& directory,
                                                     bool strict);

class GeographicLibModelStage final : public Stage {
 public:
  Param<std::string> name{
      this, {.name = "name", .doc = "model name: the file NAME.wmm (with NAME.wmm.cof beside it)"}};
  Param<Path> directory{this,
                        {.name = "directory",
                         .doc = "folder of the model files (default: GeographicLib's magnetic "
                                "path, $MAGNETIC_PATH or its installation's)",
                         .optional = true}};
  Param<bool> strict{this,
                     {.name = "strict",
                      .doc = "use outside the model's MinTime..MaxTime is an error",
                      .default_value = false}};
  Output<FieldModel> model{this, "model", "the GeographicLib magnetic model"};

  void run(StageContext& context) override {
    const auto folder = directory.get() ? directory.get()->value.string()
                                        : GeographicLib::MagneticModel::DefaultMagneticPath();
    auto result = load_geographiclib_model(name(), folder, strict());
    context.record_input_file(std::filesystem::path(folder) / (name() + ".wmm"));
    context.record_input_file(std::filesystem::path(folder) / (name() + ".wmm.cof"));
    const auto& info = result->info();
    context.info("{}: degree {}, {:.1f} to {:.1f}", info.name, info.degree, info.first_year,
                 info.last_year);
    model.put(std::move(result));
  }
};

class GeographicLibMagneticModel final : public FieldModel {
 public:
  GeographicLibMagneticModel(FieldModelInfo info,
                             std::unique_ptr<const GeographicLib::MagneticModel> model)
      : FieldModel(std::move(info)), model_(std::move(model)) {}

  [[nodiscard]] FieldVector field(double year, const geo::Geodetic& position) const override {
    double east = 0, north = 0, up = 0;
    (*model_)(year, position.latitude / units::degree, position.longitude / units::degree,
              position.height, east, north, up);
    return to_vector(position, north, east, up);
  }

  [[nodiscard]] FieldWithRate field_with_rate(double year,
                                              const geo::Geodetic& position) const override {
    double east = 0, north = 0, up = 0, east_rate = 0, north_rate = 0, up_rate = 0;
    (*model_)(year, position.latitude / units::degree, position.longitude / units::degree,
              position.height, east, north, up, east_rate, north_rate, up_rate);
    return {to_vector(position, north, east, up),
            to_vector(position, north_rate, east_rate, up_rate)};
  }

 private:
  static FieldVector to_vector(const geo::Geodetic& position,
                               double north,
                               double east,
                               double up) {
    FieldVector out;
    out.ned_nT = {north, east, -up};
    out.ecef_nT = geo::ned_to_ecef(position) * out.ned_nT;
    return out;
  }

  std::unique_ptr<const GeographicLib::MagneticModel> model_;
};

std::shared_ptr<FieldModel> load_geographiclib_model(const std::string& name,
                                                     const std::string& directory,
                                                     bool strict) {
  std::unique_ptr<const GeographicLib::MagneticModel> model;
  try {
    model = std::make_unique<const GeographicLib::MagneticModel>(name, directory);
  } catch (const GeographicLib::GeographicErr& error) {
    // GeographicLib names no line; the metadata file is where a reader looks first.
    throw DataError(fmt::format(
        "{}/{}.wmm:1: expected a GeographicLib magnetic model ({}.wmm and {}.wmm.cof): {}",
        directory, name, name, name, error.what()));
  }
  FieldModelInfo info;
  info.name = model->MagneticModelName();
  info.source = model->MagneticFile();
  info.first_year = model->MinTime();
  info.last_year = model->MaxTime();
  info.degree = model->Degree();
  info.has_secular_variation = true;
  info.strict = strict;
  return std::make_shared<GeographicLibMagneticModel>(std::move(info), std::move(model));
}

}  // namespace
}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::GeographicLibModelStage,
             "fieldmodels.geographiclib",
             "GeographicLib magnetic model (NAME.wmm + NAME.wmm.cof) as a field model");
