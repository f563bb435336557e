#pragma once
// Shared by the plugin tests: a dipole model from the stage, the 1978 flight's metadata (with
// or without its magnetometer), and a smooth 1978-like trajectory (physics.md sec. 7) sampled
// at 1 Hz.

#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "harness.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/units.hpp"

namespace larmor::test_fixtures {

inline std::shared_ptr<const FieldModel> dipole(
    const std::map<std::string, std::string>& params = {}) {
  harness::RecordingContext context;
  auto out = harness::run_stage("fieldmodels.dipole", params, {}, context);
  return std::dynamic_pointer_cast<const FieldModel>(out.at("model"));
}

// The 1978 flight: launch time and the Poker Flat station, no magnetometer.
inline std::shared_ptr<FlightMeta> flight_1978() {
  auto meta = std::make_shared<FlightMeta>();
  meta->name = "test-1978";
  meta->launch_utc = "1978-03-09T08:13:10Z";
  meta->station = {65.12, -147.48, 200};
  return meta;
}

// The 1978 flight with its magnetometer: the RLCD clock and the 1978 bias coil.
inline std::shared_ptr<FlightMeta> flight_1978_with_magnetometer() {
  auto meta = flight_1978();
  meta->magnetometer =
      FlightMeta::Magnetometer{3.49854, 1e6, std::nullopt, {9957, 7.78, 22.6, 20, 0.29}};
  return meta;
}

// The built-in 1978 flight's shape: parabolic climb to 310 km at 292 s, ground track at
// azimuth 28 deg from Poker Flat, 469 m/s.
inline geo::Geodetic smooth_1978_position(double t) {
  using units::degree;
  const double lat0 = 65.12 * degree, lon0 = -147.48 * degree;
  const double range = 469.0 * t / 6.371e6;
  return {lat0 + range * std::cos(28 * degree),
          lon0 + range * std::sin(28 * degree) / std::cos(lat0),
          200 + 310e3 / (292.0 * 292.0) * t * (2 * 292.0 - t)};
}

// 1 Hz fixes of `position` from first_s to last_s.
inline std::shared_ptr<Trajectory> trajectory_of(
    const std::function<geo::Geodetic(double)>& position, int first_s, int last_s) {
  std::vector<double> t, lat, lon, height;
  for (int k = first_s; k <= last_s; ++k) {
    const auto p = position(k);
    t.push_back(k);
    lat.push_back(p.latitude / units::degree);
    lon.push_back(p.longitude / units::degree);
    height.push_back(p.height);
  }
  auto track = std::make_shared<Trajectory>();
  track->set(Trajectory::t_s, std::move(t))
      .set(Trajectory::lat_deg, std::move(lat))
      .set(Trajectory::lon_deg, std::move(lon))
      .set(Trajectory::height_m, std::move(height));
  return track;
}

// 1 Hz fixes of smooth_1978_position from first_s to last_s.
inline std::shared_ptr<Trajectory> smooth_1978_trajectory(int first_s, int last_s) {
  return trajectory_of(smooth_1978_position, first_s, last_s);
}

}  // namespace larmor::test_fixtures
