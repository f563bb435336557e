// magnetometer.light_time: payload times of the telemetry time codes (physics.md sec. 1).
// t = t' - R(t)/c, with R the distance from the receiving station to the payload; solved by
// fixed-point iteration (larmor/flight/light_time.hpp, shared with the star sensor's pulses).

#include "larmor/flight/light_time.hpp"

#include "larmor/flight/flight.hpp"
#include "larmor/sdk.hpp"

namespace larmor::magnetometer {

class LightTime final : public Stage {
 public:
  Input<SpinCounts> spins{this, "spins", "per-spin counts with receiver time codes t1_rx_s"};
  Input<FlightMeta> flight{this, "flight", "flight metadata (the receiving station)"};
  Input<Trajectory> trajectory{this, "trajectory", "payload track"};
  Output<TimedSpinCounts> corrected{this, "spins",
                                    "the same rows plus t1_s (payload time) and light_time_s"};

  void run(StageContext& context) override {
    const auto& input = spins.get();
    const auto& track = trajectory.get();
    const flight::LightTimeSolver light_time_of(flight->station, track);  // spins in time order

    const auto receiver_time = input[SpinCounts::t1_rx_s];
    std::vector<double> payload_time(receiver_time.size()), light_time(receiver_time.size());
    std::vector<std::uint32_t> flags(input.flags().begin(), input.flags().end());
    std::size_t outside = 0;
    for (std::size_t i = 0; i < receiver_time.size(); ++i) {
      const auto solution = light_time_of.solve(receiver_time[i]);
      if (!solution.inside) {
        flags[i] |= spin_flag::no_trajectory;
        ++outside;
      }
      light_time[i] = solution.light_time_s;
      payload_time[i] = solution.t_s;
    }
    if (outside > 0)
      context.warn("{} spins flagged and excluded: time code outside the trajectory ({} to {} s)",
                   outside, track.first_time_s(), track.last_time_s());
    track.warn_interpolation_across_gaps(context, payload_time, "spin times");

    auto output = std::make_shared<TimedSpinCounts>(input, TimedSpinCounts::kind_schema());
    output->set(TimedSpinCounts::t1_s, std::move(payload_time));
    output->set(TimedSpinCounts::light_time_s, std::move(light_time));
    output->set_flags(std::move(flags));
    corrected.put(std::move(output));
  }
};

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::LightTime,
             "magnetometer.light_time",
             "Light-time correction of telemetry time codes to payload time");
