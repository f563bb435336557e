// magnetometer.light_time: payload times of the telemetry time codes (physics.md sec. 1).
// t = t' - R(t)/c, with R the distance from the receiving station to the payload; solved by
// fixed-point iteration (R changes by < 1 km/s, so each step gains a factor ~3e-6).

#include <Eigen/Core>
#include <cmath>

#include "larmor/flight/flight.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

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
    const auto position = track.cursor();  // the spins come in time order
    const auto& station = flight->station;
    const Eigen::Vector3d station_ecef = geo::geodetic_to_ecef(
        {station.lat_deg * units::degree, station.lon_deg * units::degree, station.height_m});
    auto delay_at = [&](double t) {
      return (geo::geodetic_to_ecef(position.geodetic_at(t)) - station_ecef).norm() /
             units::speed_of_light_m_per_s;
    };

    const auto receiver_time = input[SpinCounts::t1_rx_s];
    std::vector<double> payload_time(receiver_time.size()), light_time(receiver_time.size());
    std::vector<std::uint32_t> flags(input.flags().begin(), input.flags().end());
    std::size_t outside = 0;
    for (std::size_t i = 0; i < receiver_time.size(); ++i) {
      double delay = 0;
      for (int iteration = 0; iteration < 4; ++iteration) {
        const double t = receiver_time[i] - delay;
        if (t < track.first_time_s() || t > track.last_time_s()) {
          flags[i] |= spin_flag::no_trajectory;
          ++outside;
          break;
        }
        delay = delay_at(t);
      }
      light_time[i] = delay;
      payload_time[i] = receiver_time[i] - delay;
    }
    if (outside > 0)
      context.warn("{} spins flagged and excluded: time code outside the trajectory ({} to {} s)",
                   outside, track.first_time_s(), track.last_time_s());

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
