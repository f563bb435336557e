// fieldmodels.geographiclib: a GeographicLib magnetic model (NAME.wmm + NAME.wmm.cof, e.g. the
// wmm2020 or igrf13 files of GeographicLib's magnetic-model distribution) as a field model.
// GeographicLib evaluates it; its east, north, up components are turned into north, east, down.

#include <fmt/format.h>

#include <GeographicLib/Constants.hpp>
#include <GeographicLib/MagneticModel.hpp>
#include <bit>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <memory>
#include <numbers>

#include "larmor/geo/fieldmodel.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"
#include "readers.hpp"

namespace larmor::fieldmodels {
namespace {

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

// The largest Gauss coefficient of any real model is about 3e4 nT (g10); 1e9 nT leaves every
// real or test model its values and keeps the field sums far from overflow.
constexpr double kLargestCoefficient_nT = 1e9;

// GeographicLib sizes each coefficient set's vectors from its int32 N and M before reading
// the set, so a damaged header asks for gigabytes: every set must fit in the file first.
void check_coefficient_sets(const std::filesystem::path& metadata) {
  const auto cof = std::filesystem::path(metadata.string() + ".cof");
  std::ifstream in(cof, std::ios::binary);
  if (!in) return;  // GeographicLib says it cannot open it
  bool big_endian = false;
  {
    std::ifstream meta(metadata);
    for (std::string line; std::getline(meta, line);)
      if (line.starts_with("ByteOrder") && line.find("big") != std::string::npos) big_endian = true;
  }
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
  auto int32_at = [&](std::size_t at) {
    std::uint32_t value = 0;
    for (std::size_t k = 0; k < 4; ++k)
      value |= std::uint32_t(static_cast<unsigned char>(bytes[at + (big_endian ? 3 - k : k)]))
               << (8 * k);
    return static_cast<std::int32_t>(value);
  };
  for (std::size_t at = 8; at + 8 <= bytes.size();) {
    const std::int64_t N = int32_at(at), M = int32_at(at + 4);
    const std::int64_t cosines = (M + 1) * (2 * N - M + 2) / 2;
    const std::int64_t values = 2 * cosines - (N + 1);
    if (!(N >= -1 && M >= -1 && M <= N) || values < 0 ||
        values > static_cast<std::int64_t>((bytes.size() - at - 8) / 8))
      throw DataError(fmt::format(
          "{}: a coefficient set at byte {} says N = {}, M = {}: expected -1 <= M <= N and its "
          "coefficients within the file's {} bytes",
          cof.string(), at, N, M, bytes.size()));
    // A coefficient that is not finite, or so large that the sum overflows, would give a
    // model that evaluates to NaN or inf everywhere (found by fuzzing).
    for (std::int64_t k = 0; k < values; ++k) {
      const std::size_t offset = at + 8 + static_cast<std::size_t>(k) * 8;
      std::uint64_t raw = 0;
      for (std::size_t b = 0; b < 8; ++b)
        raw |= std::uint64_t(static_cast<unsigned char>(bytes[offset + (big_endian ? 7 - b : b)]))
               << (8 * b);
      const double value = std::bit_cast<double>(raw);
      if (!(std::abs(value) <= kLargestCoefficient_nT))
        throw DataError(fmt::format(
            "{}: the coefficient at byte {} is {}: expected a finite value within +-{:g} nT",
            cof.string(), offset, value, kLargestCoefficient_nT));
    }
    at += 8 + static_cast<std::size_t>(values) * 8;
  }
}

// NAME.wmm (with NAME.wmm.cof beside it).
std::shared_ptr<FieldModel> read_geographiclib_model(const std::filesystem::path& metadata,
                                                     const FieldModelReadOptions& options) {
  const auto name = metadata.stem().string();
  const auto directory = metadata.parent_path().string();
  check_coefficient_sets(metadata);
  std::unique_ptr<const GeographicLib::MagneticModel> model;
  try {
    model = std::make_unique<const GeographicLib::MagneticModel>(name, directory);
  } catch (const GeographicLib::GeographicErr& error) {
    // GeographicLib names no line; the metadata file is where a reader looks first.
    throw DataError(fmt::format(
        "{}/{}.wmm:1: expected a GeographicLib magnetic model ({}.wmm and {}.wmm.cof): {}",
        directory, name, name, name, error.what()));
  } catch (const std::exception& error) {
    // A damaged NAME.wmm.cof (a negative or huge degree) fails inside GeographicLib's
    // containers (std::length_error), not with a GeographicErr.
    throw DataError(fmt::format(
        "{}/{}.wmm.cof: expected the binary coefficients {}.wmm describes (an 8-byte ID, then "
        "per set int32 N, int32 M and the coefficients): {}",
        directory, name, name, error.what()));
  }
  // Without MinTime or MaxTime GeographicLib gives NaN: the validity must be stated.
  if (!(std::isfinite(model->MinTime()) && std::isfinite(model->MaxTime()) &&
        model->MinTime() <= model->MaxTime()))
    throw DataError(fmt::format(
        "{}/{}.wmm:1: expected MinTime <= MaxTime, both decimal years, in the metadata; found "
        "MinTime {} and MaxTime {}",
        directory, name, model->MinTime(), model->MaxTime()));
  FieldModelInfo info;
  info.name = model->MagneticModelName();
  info.source = model->MagneticFile();
  info.first_year = model->MinTime();
  info.last_year = model->MaxTime();
  info.degree = model->Degree();
  info.has_secular_variation = true;
  info.strict = options.strict;
  return std::make_shared<GeographicLibMagneticModel>(std::move(info), std::move(model));
}

// Its metadata file starts with the "WMMF-<version>" signature.
bool is_geographiclib_model(const FieldModelFileHead& head) {
  return !head.is_directory && head.path.extension() == ".wmm" && !head.lines.empty() &&
         head.lines.front().starts_with("WMMF-");
}

const FieldModelReader kGeographicLibReader{
    .name = "geographiclib",
    .doc =
        "a GeographicLib magnetic model NAME.wmm (first line 'WMMF-...', NAME.wmm.cof beside "
        "it)",
    .sniff = is_geographiclib_model,
    .read = read_geographiclib_model,
    .input_files = [](const std::filesystem::path& metadata) {
      auto coefficients = metadata;
      coefficients += ".cof";
      return std::vector<std::filesystem::path>{metadata, coefficients};
    }};
const FieldModelReaderRegistration kRegistration{kGeographicLibReader};

// The format's stage names the model as GeographicLib does, by name and folder, not by path.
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
    const std::filesystem::path folder =
        directory.get()
            ? directory.get()->value
            : std::filesystem::path(GeographicLib::MagneticModel::DefaultMagneticPath());
    model.put(read_model(kGeographicLibReader, folder / (name() + ".wmm"), {.strict = strict()},
                         context));
  }
};

}  // namespace
}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::GeographicLibModelStage,
             "fieldmodels.geographiclib",
             "GeographicLib magnetic model (NAME.wmm + NAME.wmm.cof) as a field model");
