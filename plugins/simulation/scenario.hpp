#pragma once
// Scenario files of the simulation plugin: everything that defines a simulated flight except
// the field model, which is a pipeline input (so sheets and model swaps stay in the pipeline).
// Layout and meaning of every key: pipelines/scenarios/poker-flat-1978.yaml.
//
// Units in the file: degrees, seconds, metres, nT, Hz (each key carries its unit). Units in
// this struct: SI and radians, except fields in nT and frequencies in Hz (the project's rule).

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/physics/attitude.hpp"

namespace larmor::simulation {

struct Scenario {
  std::filesystem::path file;
  std::string text;  // the file as read, copied into truth_params.yaml

  std::string name;
  std::string launch_utc;  // ISO 8601 UTC
  geo::Geodetic site;      // launch site (rad, m)
  FlightMeta::Station station;

  // Height h(t) = h_site + (h_apogee - h_site) (1 - (1 - t / t_apogee)^2); the ground track
  // is the WGS84 geodesic leaving the site at `azimuth`, paced so the payload's own horizontal
  // speed (at its height) is `horizontal_speed_m_per_s`.
  double apogee_time_s = 0;
  double apogee_height_m = 0;
  double azimuth = 0;  // rad from north through east
  double horizontal_speed_m_per_s = 0;
  double margin_s = 10;       // trajectory rows extend this far beyond the data window
  double row_interval_s = 1;  // trajectory.csv row spacing (radar fixes)

  physics::ConingAttitude attitude;

  FlightMeta::Magnetometer magnetometer;  // f_ref_Hz unset means "midway"
  std::string f_ref_where;                // file:line:column of magnetometer.f_ref_Hz

  double data_begin_rx_s = 0, data_end_rx_s = 0;  // receiver time
  struct Dropout {
    double start_rx_s = 0;
    std::optional<double> duration_s;
    std::optional<double> duration_spins;  // in units of the local apparent spin period
    std::string where;                     // file:line:column
  };
  std::vector<Dropout> dropouts;

  std::uint64_t seed = 0;
  // Numerics: the field model is evaluated on a grid of this step and interpolated (cubic
  // Lagrange) in between; 0 evaluates it at every sample (slow, for checking the grid).
  double field_step_s = 0.02;
  std::int64_t search_steps_per_spin = 64;  // crossing search grid, per apparent spin period

  [[nodiscard]] double trajectory_first_s() const;
  [[nodiscard]] double trajectory_last_s() const;
};

// Reads and checks a scenario file. Every problem is a DataError with file:line:column and
// what was expected (unknown keys, missing keys, wrong types, contradictions).
Scenario read_scenario(const std::filesystem::path& file);

}  // namespace larmor::simulation
