// A field-model format that only the tests know, registered from this file alone as any new
// format would be: "# toy field model" on the first line, then one row "X Y Z" (nT, north,
// east, down), the same field everywhere and at every time.

#include "toy_format_reader.hpp"

#include <fmt/format.h>

#include <fstream>
#include <sstream>

#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"

namespace larmor::test_fixtures {
namespace {

class ToyModel final : public FieldModel {
 public:
  ToyModel(FieldModelInfo info, Eigen::Vector3d ned_nT)
      : FieldModel(std::move(info)), ned_nT_(std::move(ned_nT)) {}
  [[nodiscard]] FieldVector field(double, const geo::Geodetic& position) const override {
    return {ned_nT_, geo::ned_to_ecef(position) * ned_nT_};
  }
  [[nodiscard]] FieldWithRate field_with_rate(double year,
                                              const geo::Geodetic& position) const override {
    return {field(year, position), {}};
  }

 private:
  Eigen::Vector3d ned_nT_;
};

std::shared_ptr<FieldModel> read_toy(const std::filesystem::path& file,
                                     const FieldModelReadOptions& options) {
  std::ifstream in(file);
  std::string signature, row;
  std::getline(in, signature);
  std::getline(in, row);
  std::istringstream numbers(row);
  Eigen::Vector3d ned_nT;
  if (!(numbers >> ned_nT.x() >> ned_nT.y() >> ned_nT.z()))
    throw DataError(fmt::format("{}:2: expected 'X Y Z' in nT", file.string()));
  FieldModelInfo info{.name = "toy",
                      .source = file.string(),
                      .first_year = 1900,
                      .last_year = 2100,
                      .degree = 0,
                      .has_secular_variation = false,
                      .strict = options.strict};
  return std::make_shared<ToyModel>(std::move(info), ned_nT);
}

const FieldModelReaderRegistration registration{
    {.name = std::string(toy_format_name),
     .doc = "a toy field model ('# toy field model', then 'X Y Z' nT)",
     .sniff =
         [](const FieldModelFileHead& head) {
           return !head.lines.empty() && head.lines.front() == toy_format_signature;
         },
     .read = read_toy,
     .input_files = {}}};

}  // namespace
}  // namespace larmor::test_fixtures
