// sdk/README.md, "An optional input": get() is null when the pipeline leaves it unconnected.
// The fourth argument lists exactly the columns the input reads, which validation checks
// against what the connected output declares.

#include "examples.hpp"

namespace examples {

inline constexpr larmor::RealColumn offset_nT{"offset_nT", "nT", "subtracted from Bg"};
inline constexpr larmor::RealColumn mean_Bg_nT{"mean_Bg_nT", "nT", "mean of Bg - offset"};
inline const larmor::Schema mean_schema{.name = "mean", .columns = {mean_Bg_nT}};

// [example]
class MeanField final : public larmor::Stage {
 public:
  larmor::Input<larmor::PerSpinField> per_spin{this, "per_spin", "the per-spin field"};
  larmor::OptionalInput<larmor::Table> offset{this, "offset", "one row", {offset_nT}};
  larmor::Output<larmor::Table> mean{this, "mean", "mean Bg, one row", mean_schema};
  void run(larmor::StageContext&) override {
    const auto Bg = per_spin.get()[larmor::PerSpinField::Bg_nT];
    const double sum = std::accumulate(Bg.begin(), Bg.end(), 0.0);
    const double subtract = offset.get() ? offset.get()->value(offset_nT) : 0.0;
    auto table = mean.make();
    table->set(mean_Bg_nT, {sum / static_cast<double>(Bg.size()) - subtract});
    mean.put(std::move(table));
  }
};
// [example]

}  // namespace examples

LARMOR_STAGE(examples::MeanField, "example.mean_field", "Mean Bg, less an optional offset");
