// fieldmodels.uniform_perturbation: a constant field offset in the local geodetic north-east-
// down basis (the same X, Y, Z at every position, so its ECEF direction follows the local
// vertical); e.g. a crustal or instrument offset in a what-if comparison.

#include <Eigen/Core>
#include <cmath>

#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/sdk.hpp"

namespace larmor::fieldmodels {

namespace {

class UniformNedField final : public FieldPerturbation {
 public:
  UniformNedField(std::string description, Eigen::Vector3d ned_nT)
      : FieldPerturbation(std::move(description)), ned_nT_(std::move(ned_nT)) {}

  using FieldPerturbation::ecef_nT;
  [[nodiscard]] Eigen::Vector3d ecef_nT(const EarthFixedPoint& point) const override {
    return point.ned_to_ecef * ned_nT_;
  }

 private:
  Eigen::Vector3d ned_nT_;
};

}  // namespace

class UniformPerturbation final : public Stage {
 public:
  Output<FieldPerturbation> perturbation{this, "perturbation",
                                         "constant north, east, down components"};

  Param<double> north{this,
                      {.name = "north_nT",
                       .unit = "nT",
                       .doc = "X, geodetic north component",
                       .default_value = 0.0}};
  Param<double> east{
      this, {.name = "east_nT", .unit = "nT", .doc = "Y, east component", .default_value = 0.0}};
  Param<double> down{
      this, {.name = "down_nT", .unit = "nT", .doc = "Z, down component", .default_value = 0.0}};

  void run(StageContext& context) override {
    const Eigen::Vector3d ned_nT(north(), east(), down());
    const auto description =
        fmt::format("uniform (north {:g}, east {:g}, down {:g}) nT", north(), east(), down());
    context.info("{}", description);
    auto product = std::make_shared<UniformNedField>(description, ned_nT);
    product->metadata["ned_nT"] = fmt::format("[{}, {}, {}]", north(), east(), down());
    perturbation.put(std::move(product));
  }
};

}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::UniformPerturbation,
             "fieldmodels.uniform_perturbation",
             "Constant field offset in the local north-east-down basis");
