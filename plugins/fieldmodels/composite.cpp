// fieldmodels.composite: a main field plus static perturbations (sheet currents, offsets),
// itself a FieldModel, so every consumer of a model can take the perturbed field unchanged.
// The perturbations are summed in ECEF (where they are defined) and the sum is rotated to the
// local north-east-down basis once; the position's ECEF form and local basis are computed
// once per evaluation and shared by every perturbation (EarthFixedPoint). The rate is the main
// field's: perturbations are static.

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/sdk.hpp"

namespace larmor::fieldmodels {

namespace {

// Shares ownership of its parts, so it stays valid however long a consumer keeps it.
class CompositeModel final : public FieldModel {
 public:
  CompositeModel(FieldModelInfo info,
                 std::shared_ptr<const FieldModel> main,
                 std::vector<std::shared_ptr<const FieldPerturbation>> perturbations)
      : FieldModel(std::move(info)),
        main_(std::move(main)),
        perturbations_(std::move(perturbations)) {}

  [[nodiscard]] FieldVector field(double year, const geo::Geodetic& position) const override {
    return with_perturbations(main_->field(year, position), position);
  }

  [[nodiscard]] FieldWithRate field_with_rate(double year,
                                              const geo::Geodetic& position) const override {
    auto result = main_->field_with_rate(year, position);
    result.field = with_perturbations(result.field, position);
    return result;
  }

  [[nodiscard]] std::vector<std::shared_ptr<const FieldPerturbation>> perturbations()
      const override {
    return perturbations_;
  }

 private:
  [[nodiscard]] FieldVector with_perturbations(FieldVector field,
                                               const geo::Geodetic& position) const {
    const EarthFixedPoint point(position);
    Eigen::Vector3d sum_ecef_nT = Eigen::Vector3d::Zero();
    for (const auto& perturbation : perturbations_) sum_ecef_nT += perturbation->ecef_nT(point);
    field.ecef_nT += sum_ecef_nT;
    field.ned_nT += point.ned_to_ecef.transpose() * sum_ecef_nT;
    return field;
  }

  std::shared_ptr<const FieldModel> main_;
  std::vector<std::shared_ptr<const FieldPerturbation>> perturbations_;
};

}  // namespace

class Composite final : public Stage {
 public:
  Input<FieldModel> main{this, "main", "the main field"};
  InputList<FieldPerturbation> perturbations{this, "perturbations",
                                             "perturbations added to the main field"};
  Output<FieldModel> model{this, "model", "the main field plus every perturbation"};

  void run(StageContext& context) override {
    const auto& main_model = main.get();
    std::vector<std::shared_ptr<const FieldPerturbation>> parts;
    std::string listing;
    for (std::size_t i = 0; i < perturbations.size(); ++i) {
      parts.push_back(perturbations.shared(i));
      listing += fmt::format("{}{}: {}", i == 0 ? "" : "; ", perturbations.source(i),
                             perturbations[i].description());
    }
    FieldModelInfo info = main_model.info();
    info.name = fmt::format("{} + {} perturbation{}", main_model.info().name, parts.size(),
                            parts.size() == 1 ? "" : "s");
    info.source = fmt::format("{} with {}", main_model.info().source, listing);
    auto product = std::make_shared<CompositeModel>(info, main.shared(), std::move(parts));
    product->metadata["main"] = main_model.info().name;
    product->metadata["perturbations"] = listing;
    context.info("{} ({})", info.name, listing);
    model.put(std::move(product));
  }
};

}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::Composite,
             "fieldmodels.composite",
             "Main field model plus static perturbations (sheet currents, offsets)");
