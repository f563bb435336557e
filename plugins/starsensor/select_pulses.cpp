// starsensor.select_pulses: which star pulses the reduction uses, the ones detected in the raw
// stream (starsensor.detect_pulses) or the ground station's list after its light time
// (starsensor.light_time). A pipeline runs both branches on any flight folder (each gives an
// empty table when its file is absent) and this stage picks, so `reduce-flight.yaml` works on a
// folder with star_detector.f32, with only star_pulses.csv, or with neither, and
// `--set select.from=list` overrides the choice.
//
// `auto` takes the detected pulses when the raw stream gave any, else the list: the raw stream
// holds every star to the catalogue's limit with measured timing sigmas, the list only the
// stars the ground station kept. Asking for a branch that is empty is not an error (the star
// stages after it report "no star data"), but it is logged as a warning, since the other branch
// had pulses.

#include <string>

#include "larmor/flight/stars.hpp"
#include "larmor/sdk.hpp"

namespace larmor::starsensor {

class SelectPulses final : public Stage {
 public:
  Input<TimedStarPulses> detected{this, "detected",
                                  "pulses detected in the raw stream (starsensor.detect_pulses)"};
  Input<TimedStarPulses> listed{
      this, "listed", "the ground station's pulse list on payload time (starsensor.light_time)"};
  Output<TimedStarPulses> pulses{this, "pulses", "the chosen pulses, unchanged"};
  Param<std::string> from{
      this,
      {.name = "from",
       .doc = "auto: the detected pulses when the raw stream gave any, else the list; raw: the "
              "detected pulses; list: the pulse list",
       .default_value = "auto",
       .choices = {"auto", "raw", "list"}}};

  void run(StageContext& context) override {
    const auto& raw = detected.get();
    const auto& list = listed.get();
    const std::string choice = from();
    const bool use_raw = choice == "raw" || (choice == "auto" && raw.rows() > 0);
    const auto& chosen = use_raw ? raw : list;
    const auto& other = use_raw ? list : raw;
    const char* chosen_name = use_raw ? "detected in the raw stream" : "of the pulse list";
    const char* source_name = use_raw ? "the raw stream" : "the pulse list";
    if (raw.rows() == 0 && list.rows() == 0)
      context.info("no star data: neither the raw stream nor the pulse list has pulses");
    else if (chosen.rows() == 0)
      context.warn(
          "from: {}: {} has no pulses, the other source has {}; the star stages will "
          "report no star data",
          choice, source_name, other.rows());
    else
      context.info("from: {}: using the {} pulses {} (the {} has {})", choice, chosen.rows(),
                   chosen_name, use_raw ? "pulse list" : "raw stream", other.rows());
    auto table = std::make_shared<TimedStarPulses>(chosen, TimedStarPulses::kind_schema());
    table->metadata["pulse_source"] = use_raw ? "raw" : "list";
    pulses.put(std::move(table));
  }
};

}  // namespace larmor::starsensor

LARMOR_STAGE(larmor::starsensor::SelectPulses,
             "starsensor.select_pulses",
             "The star pulses to reduce: detected in the raw stream, or the ground station's list");
