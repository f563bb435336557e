// sdk/README.md, "A table with its schema": an output that declares its columns as data and
// fills them through typed keys. The page shows the lines between the example markers.

#include "examples.hpp"

namespace examples {

// [example]
inline constexpr larmor::RealColumn t_peak_s{"t_peak_s", "s", "payload time of the peak"};
inline constexpr larmor::RealColumn Bg_peak_nT{"Bg_peak_nT", "nT", "field at the peak"};
inline const larmor::Schema peaks_schema{
    .name = "peaks", .doc = "one row per spin", .columns = {t_peak_s, Bg_peak_nT.optional()}};

class Peaks final : public larmor::Stage {
 public:
  larmor::Input<larmor::PerSpinField> per_spin{this, "per_spin", "the per-spin field"};
  larmor::Output<larmor::Table> peaks{this, "peaks", "the peak times", peaks_schema};
  void run(larmor::StageContext&) override {
    const auto t = per_spin.get()[larmor::PerSpinField::t_max_s];  // checks type and unit
    auto table = peaks.make();  // empty, of peaks_schema; set() refuses undeclared columns
    table->set(t_peak_s, std::vector<double>(t.begin(), t.end()));
    peaks.put(std::move(table));
  }
};
// [example]

}  // namespace examples

LARMOR_STAGE(examples::Peaks, "example.peaks", "The peak times of every spin");
