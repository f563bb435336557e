// sdk/README.md, "Rows in the summary": a `quantities` output with canonical quantity names,
// which report.summary pairs with every other family's rows of the same quantity and time.

#include "examples.hpp"

namespace examples {

// [example]
class SpinRate final : public larmor::Stage {
 public:
  larmor::Input<larmor::PerSpinField> per_spin{this, "per_spin", "the per-spin field"};
  larmor::Output<larmor::Quantities> quantities{this, "quantities", "omega_s at the first spin"};
  void run(larmor::StageContext&) override {
    const auto& field = per_spin.get();
    const double t = field.value(larmor::PerSpinField::t_max_s);  // DataError when no row
    const double rate_deg_per_s = 360.0 / field.value(larmor::PerSpinField::period_s);
    quantities.put(larmor::QuantitiesBuilder("example.spin_rate")
                       .measured("omega_s", rate_deg_per_s, larmor::no_value, "deg/s", t)
                       .undetermined("CRA", "deg", t)  // a magnetometer alone cannot tell
                       .build());
  }
};
// [example]

}  // namespace examples

LARMOR_STAGE(examples::SpinRate, "example.spin_rate", "omega_s at the first spin, as quantities");
