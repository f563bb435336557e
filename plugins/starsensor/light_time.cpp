// starsensor.light_time: the ground station's pulse list (star_pulses.csv, receiver time) on
// payload time, t_s = t_rx - R(t)/c, by the same solve as the magnetometer's time codes
// (larmor/flight/light_time.hpp; physics.md sec. 1 and 5.1 "Time scales").
//
// The timing sigma: the file's sigma_t_s column when it has one, else the parameter
// `sigma_t_s`. Its default, 2e-5 s, is the receiver-time jitter of the 1978 ground station
// (physics.md sec. 5.1, "receiver-time jitter sigma 2e-5 s"); the light time itself adds no
// error that matters (the track's few metres are 1e-8 s).

#include "larmor/flight/light_time.hpp"

#include <cmath>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/sdk.hpp"

namespace larmor::starsensor {

class LightTime final : public Stage {
 public:
  Input<StarPulses> pulses{this, "pulses", "the pulse list on receiver time (t_rx_s, amplitude)"};
  Input<FlightMeta> flight{this, "flight", "flight metadata (the receiving station)"};
  Input<Trajectory> trajectory{this, "trajectory", "payload track"};
  Output<TimedStarPulses> timed{this, "pulses",
                                "the same rows on payload time: t_s, sigma_t_s, amplitude, "
                                "t_rx_s, light_time_s (+ the list's other columns), flag"};

  Param<double> sigma_t{this,
                        {.name = "sigma_t_s",
                         .unit = "s",
                         .doc = "timing sigma of a pulse when the list has no sigma_t_s column "
                                "(default: the 1978 ground station's receiver-time jitter)",
                         .default_value = 2e-5,
                         .min = 0.0}};

  void run(StageContext& context) override {
    const auto& input = pulses.get();
    auto output = std::make_shared<TimedStarPulses>(input, TimedStarPulses::kind_schema());
    const auto receiver_time = input[StarPulses::t_rx_s];
    const std::size_t n = receiver_time.size();
    if (n == 0) {
      context.info("no star data: the pulse list is empty");
      output->set(TimedStarPulses::t_s, {});
      output->set(TimedStarPulses::sigma_t_s, {});
      output->set(TimedStarPulses::light_time_s, {});
      output->metadata["star_data"] = "none";
      timed.put(std::move(output));
      return;
    }

    const auto& track = trajectory.get();
    const flight::LightTimeSolver light_time_of(flight->station, track);
    std::vector<double> payload_time(n), light_time(n);
    std::vector<std::uint32_t> flags(input.flags().begin(), input.flags().end());
    flags.resize(n, 0);
    std::size_t outside = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(receiver_time[i])) {  // flagged not_finite by the reader already
        payload_time[i] = light_time[i] = receiver_time[i];
        flags[i] |= star_pulse_flag::not_finite;
        continue;
      }
      const auto solution = light_time_of.solve(receiver_time[i]);
      if (!solution.inside) {
        flags[i] |= star_pulse_flag::no_trajectory;
        ++outside;
      }
      payload_time[i] = solution.t_s;
      light_time[i] = solution.light_time_s;
    }
    if (outside > 0)
      context.warn(
          "{} of {} star pulses flagged and excluded: time outside the trajectory ({} to {} s)",
          outside, n, track.first_time_s(), track.last_time_s());
    track.warn_interpolation_across_gaps(context, payload_time, "star pulse times");

    const bool listed_sigma = input.has(StarPulses::sigma_t_s);
    if (!listed_sigma) {
      output->set(TimedStarPulses::sigma_t_s, std::vector<double>(n, sigma_t()));
      context.info("{} star pulses on payload time; sigma_t_s {} s for every pulse (parameter)", n,
                   sigma_t());
    } else {
      context.info("{} star pulses on payload time; sigma_t_s from the list", n);
    }
    output->set(TimedStarPulses::t_s, std::move(payload_time));
    output->set(TimedStarPulses::light_time_s, std::move(light_time));
    output->set_flags(std::move(flags));
    output->always_write_flags = true;
    timed.put(std::move(output));
  }
};

}  // namespace larmor::starsensor

LARMOR_STAGE(larmor::starsensor::LightTime,
             "starsensor.light_time",
             "Light-time correction of the star pulse list (receiver time) to payload time");
