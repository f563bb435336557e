// sdk/README.md, "A parameter group": parameters declared once, members of several stages.

#include "examples.hpp"

namespace examples {

inline constexpr larmor::IntegerColumn spins_in_span{"spins", "", "spins in the span"};
inline const larmor::Schema count_schema{.name = "count", .columns = {spins_in_span}};

// [example]
struct TimeSpan : larmor::ParamGroup {
  using ParamGroup::ParamGroup;
  larmor::Param<double> from{owner(), {.name = "from_s", .unit = "s", .default_value = 0.0}};
  larmor::Param<double> to{owner(), {.name = "to_s", .unit = "s", .default_value = 1e9}};
  [[nodiscard]] bool contains(double t) const { return from() <= t && t <= to(); }
};

class CountSpins final : public larmor::Stage {
 public:
  TimeSpan span{this};  // from_s and to_s, set under `with:` like any parameter
  larmor::Input<larmor::PerSpinField> per_spin{this, "per_spin", "the per-spin field"};
  larmor::Output<larmor::Table> count{this, "count", "spins in the span", count_schema};
  void run(larmor::StageContext&) override;
};
// [example]

void CountSpins::run(larmor::StageContext&) {
  const auto t = per_spin.get()[larmor::PerSpinField::t_max_s];
  auto table = count.make();
  table->set(spins_in_span,
             {static_cast<std::int64_t>(std::count_if(
                 t.begin(), t.end(), [this](double time) { return span.contains(time); }))});
  count.put(std::move(table));
}

}  // namespace examples

LARMOR_STAGE(examples::CountSpins, "example.count_spins", "Spins between from_s and to_s");
