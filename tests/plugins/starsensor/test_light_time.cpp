// starsensor.light_time: a pulse list on receiver time back to payload time, by a round trip
// through the forward light time t_rx = t + R(t)/c on the same trajectory.

#include <gtest/gtest.h>

#include <cmath>

#include "harness.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/light_time.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/units.hpp"

namespace larmor {
namespace {

// A climb to 225 km and back over 600 s, 1 Hz fixes, drifting north-east of the station.
std::shared_ptr<Trajectory> climb() {
  std::vector<double> t, lat, lon, height;
  for (int k = 0; k <= 600; ++k) {
    t.push_back(k);
    lat.push_back(65.12 + 0.002 * k);
    lon.push_back(-147.48 + 0.001 * k);
    height.push_back(200 + 1500.0 * k - 2.5 * k * k);
  }
  auto track = std::make_shared<Trajectory>();
  track->set(Trajectory::t_s, t);
  track->set(Trajectory::lat_deg, lat);
  track->set(Trajectory::lon_deg, lon);
  track->set(Trajectory::height_m, height);
  return track;
}

std::shared_ptr<FlightMeta> flight() {
  auto meta = std::make_shared<FlightMeta>();
  meta->name = "light-time";
  meta->launch_utc = "1978-03-09T08:13:10Z";
  meta->station = {65.12, -147.48, 200};
  return meta;
}

// R(t)/c from the trajectory's own interpolation, independently of the solver.
double light_time(const Trajectory& track, double t) {
  const Eigen::Vector3d station =
      geo::geodetic_to_ecef({65.12 * units::degree, -147.48 * units::degree, 200});
  return (geo::geodetic_to_ecef(track.geodetic_at(t)) - station).norm() /
         units::speed_of_light_m_per_s;
}

harness::Products correct(std::shared_ptr<StarPulses> pulses,
                          harness::RecordingContext& context,
                          const std::map<std::string, std::string>& params = {}) {
  return harness::run_stage("starsensor.light_time", params,
                            {{"pulses", pulses}, {"flight", flight()}, {"trajectory", climb()}},
                            context);
}

TEST(StarLightTime, RoundTripsThePayloadTimes) {
  const auto track = climb();
  std::vector<double> payload, receiver, area;
  for (double t = 70.0123; t < 520; t += 3.7) {
    payload.push_back(t);
    receiver.push_back(t + light_time(*track, t));
    area.push_back(1e-5 * (1 + std::sin(t)));
  }
  auto pulses = std::make_shared<StarPulses>();
  pulses->set(StarPulses::t_rx_s, receiver);
  pulses->set(StarPulses::amplitude, area);
  pulses->add_column("station_note", "", std::vector<double>(receiver.size(), 7.0));
  harness::RecordingContext context;
  const auto out = correct(pulses, context);
  const auto& timed = harness::product<TimedStarPulses>(out, "pulses");
  ASSERT_EQ(timed.rows(), payload.size());
  const auto t = timed[TimedStarPulses::t_s];
  const auto delay = timed[TimedStarPulses::light_time_s];
  double largest_delay = 0;
  for (std::size_t i = 0; i < payload.size(); ++i) {
    EXPECT_NEAR(t[i], payload[i], 1e-12) << i;
    EXPECT_NEAR(delay[i], light_time(*track, payload[i]), 1e-15) << i;
    EXPECT_EQ(timed.value(TimedStarPulses::t_rx_s, i), receiver[i]);
    EXPECT_EQ(timed.value(TimedStarPulses::amplitude, i), area[i]);
    largest_delay = std::max(largest_delay, delay[i]);
  }
  EXPECT_GT(largest_delay, 5e-4);  // the payload is hundreds of km away: the correction matters
  // No sigma column in the list: the parameter, by default the 1978 station's jitter.
  EXPECT_EQ(timed.value(TimedStarPulses::sigma_t_s, 0), 2e-5);
  EXPECT_EQ(timed.doubles("station_note")[3], 7.0);
  EXPECT_TRUE(
      std::all_of(timed.flags().begin(), timed.flags().end(), [](auto f) { return f == 0; }));
}

TEST(StarLightTime, KeepsTheListsSigmaAndFlagsAndFlagsPulsesOutsideTheTrajectory) {
  auto pulses = std::make_shared<StarPulses>();
  pulses->set(StarPulses::t_rx_s, {-5.0, 100.0, 100.0, 700.0});
  pulses->set(StarPulses::amplitude, {1e-5, 1e-5, 1e-5, 1e-5});
  pulses->set(StarPulses::sigma_t_s, {1e-5, 2e-5, 3e-5, 4e-5});
  pulses->set_flags({0, 0, star_pulse_flag::duplicate, 0});
  harness::RecordingContext context;
  const auto out = correct(pulses, context, {{"sigma_t_s", "1e-3"}});
  const auto& timed = harness::product<TimedStarPulses>(out, "pulses");
  const auto flags = timed.flags();
  EXPECT_EQ(flags[0], star_pulse_flag::no_trajectory);
  EXPECT_EQ(flags[1], 0U);
  EXPECT_EQ(flags[2], star_pulse_flag::duplicate);
  EXPECT_EQ(flags[3], star_pulse_flag::no_trajectory);
  EXPECT_EQ(timed.value(TimedStarPulses::sigma_t_s, 2), 3e-5);  // the list's own sigma wins
  EXPECT_NE(context.text().find("2 of 4 star pulses flagged and excluded"), std::string::npos)
      << context.text();
  // The same solve as the magnetometer's time codes (the SDK's), to the last bit.
  const auto track = climb();
  const flight::LightTimeSolver solver(flight()->station, *track);
  EXPECT_EQ(timed.value(TimedStarPulses::t_s, 1), solver.solve(100.0).t_s);
}

TEST(StarLightTime, AnEmptyListIsNoStarData) {
  auto pulses = std::make_shared<StarPulses>();
  pulses->set(StarPulses::t_rx_s, {});
  pulses->set(StarPulses::amplitude, {});
  harness::RecordingContext context;
  const auto out = correct(pulses, context);
  const auto& timed = harness::product<TimedStarPulses>(out, "pulses");
  EXPECT_EQ(timed.rows(), 0U);
  EXPECT_TRUE(timed.has(TimedStarPulses::t_s) && timed.has(TimedStarPulses::sigma_t_s));
  EXPECT_NE(context.text().find("no star data"), std::string::npos);
}

}  // namespace
}  // namespace larmor
