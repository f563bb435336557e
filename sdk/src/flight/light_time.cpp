#include "larmor/flight/light_time.hpp"

#include "larmor/geo/geodesy.hpp"
#include "larmor/units.hpp"

namespace larmor::flight {

LightTimeSolver::LightTimeSolver(const FlightMeta::Station& station, const Trajectory& trajectory)
    : position_(trajectory.cursor()),
      station_ecef_(geo::geodetic_to_ecef(
          {station.lat_deg * units::degree, station.lon_deg * units::degree, station.height_m})),
      first_s_(trajectory.first_time_s()),
      last_s_(trajectory.last_time_s()) {}

double LightTimeSolver::light_time_at(double t_s) const {
  return (geo::geodetic_to_ecef(position_.geodetic_at(t_s)) - station_ecef_).norm() /
         units::speed_of_light_m_per_s;
}

LightTimeSolver::Solution LightTimeSolver::solve(double t_rx_s) const {
  Solution solution;
  double delay = 0;
  for (int iteration = 0; iteration < 4; ++iteration) {
    const double t = t_rx_s - delay;
    if (!(t >= first_s_ && t <= last_s_)) {
      solution.inside = false;
      break;
    }
    delay = light_time_at(t);
  }
  solution.light_time_s = delay;
  solution.t_s = t_rx_s - delay;
  return solution;
}

}  // namespace larmor::flight
