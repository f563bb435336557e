#pragma once
// The light time from the payload to the receiving station (physics.md sec. 1): a time code
// t' stamped by the receiver belongs to the payload time t = t' - R(t)/c, with R the distance
// from the station to the payload at t. Solved by fixed-point iteration from t = t': R changes
// by under 1 km/s, so each step gains a factor ~3e-6 and four steps reach double precision.
// Shared by every stage that moves receiver time codes to payload time (the magnetometer's
// spin counts, the star sensor's pulse list).

#include <Eigen/Core>

#include "larmor/flight/flight.hpp"

namespace larmor::flight {

class LightTimeSolver {
 public:
  // Refers to `trajectory`, which must outlive the solver; for one loop (one thread), best in
  // time order (the trajectory cursor remembers its interval).
  LightTimeSolver(const FlightMeta::Station& station, const Trajectory& trajectory);

  struct Solution {
    double t_s = 0;           // payload time
    double light_time_s = 0;  // R(t)/c
    bool inside = true;       // false: an iterate fell outside the trajectory (t_s is then the
                              // receiver time minus the last light time reached)
  };
  [[nodiscard]] Solution solve(double t_rx_s) const;

  // R(t)/c at payload time t_s (inside the trajectory).
  [[nodiscard]] double light_time_at(double t_s) const;

 private:
  Trajectory::Cursor position_;
  Eigen::Vector3d station_ecef_;
  double first_s_, last_s_;
};

}  // namespace larmor::flight
