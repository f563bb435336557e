#pragma once
// The forward model of a simulated flight (physics.md sec. 3, 4, 4.1, 7): trajectory,
// attitude, field along the trajectory in I, Larmor frequency, exact RLCD counts, light time,
// data window and dropouts, truth per spin; and the flight folder writer (formats.md).

#include <GeographicLib/GeodesicLine.hpp>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "camera_simulation.hpp"
#include "larmor/flight/currents.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "scenario.hpp"
#include "star_simulation.hpp"

namespace larmor::simulation {

// The built-in trajectory: a parabola in height, the WGS84 geodesic ground track at the
// scenario's azimuth, paced so the payload's horizontal speed at its own height is constant.
// With the ground point at distance s along the geodesic, the payload at height h above it
// moves horizontally by g ds, g = sqrt(((1 + h/M) cos a)^2 + ((1 + h/N) sin a)^2) (M, N the
// meridian and prime-vertical radii, a the geodesic's local azimuth): so ds/dt = V_H / g,
// integrated with RK4 at 0.25 s and interpolated by cubic Hermite (error ~1e-9 m).
class TrajectoryModel {
 public:
  explicit TrajectoryModel(const Scenario& scenario);
  [[nodiscard]] geo::Geodetic at(double t_s) const;  // rad, rad, m
  [[nodiscard]] double height_m(double t_s) const;
  [[nodiscard]] double ground_distance_m(double t_s) const;  // s(t) along the geodesic

 private:
  [[nodiscard]] double ground_rate(double s_m, double t_s) const;  // ds/dt, m/s
  const Scenario& scenario_;
  GeographicLib::GeodesicLine line_;
  double node_step_s_ = 0.25;
  std::vector<double> s_m_, rate_m_per_s_;  // at t = k * node_step_s_
};

// Everything a simulated flight produces.
struct SimulatedFlight {
  std::shared_ptr<FlightMeta> meta;
  std::shared_ptr<Trajectory> trajectory;
  std::shared_ptr<SpinCounts> spins;
  std::shared_ptr<TruthSpins> truth;
  std::shared_ptr<TruthSheets> truth_sheets;  // the field model's sheet perturbations
  std::string truth_params_yaml;
  double f_ref_Hz = 0;
  double f_ref_low_Hz = 0, f_ref_high_Hz = 0;  // the allowed range (exclusive)
  double field_interpolation_error_nT = 0;     // max at every grid interval's midpoint
  std::size_t spins_counted = 0, spins_dropped = 0;
  StarSimulation stars;     // empty products when the scenario has no star sensor
  CameraSimulation camera;  // empty products when the scenario has no star camera
};

// The flight metadata of a scenario (f_ref_Hz when known) and its trajectory rows, sampled
// from the scenario's trajectory model (built here when not given).
std::shared_ptr<FlightMeta> make_meta(const Scenario& scenario, std::optional<double> f_ref_Hz);
std::shared_ptr<Trajectory> make_trajectory(const Scenario& scenario, const TrajectoryModel& model);
std::shared_ptr<Trajectory> make_trajectory(const Scenario& scenario);

// Runs the whole forward model with `field` (nT, any FieldModel: main field plus sheets) along
// `model`, the scenario's trajectory model, whose rows are `trajectory` (make_trajectory): the
// trajectory is built once and handed on as the flight's. A scenario with a star sensor needs
// `catalogue` (else a DataError); its simulation uses `threads` threads.
SimulatedFlight simulate(const Scenario& scenario,
                         const TrajectoryModel& model,
                         std::shared_ptr<Trajectory> trajectory,
                         const FieldModel& field,
                         StageContext& context,
                         const StarCatalogue* catalogue = nullptr,
                         unsigned threads = 2);
// The same, building the scenario's trajectory model and rows.
SimulatedFlight simulate(const Scenario& scenario,
                         const FieldModel& field,
                         StageContext& context,
                         const StarCatalogue* catalogue = nullptr,
                         unsigned threads = 2);

// Writes flight.yaml, trajectory.csv, magnetometer_spins.csv, truth_spins.csv and
// truth_params.yaml, and with a star sensor star_pulses.csv, truth_stars.csv and (with a raw
// stream) star_detector.f32, into `folder`: each file through a temporary name, the whole folder
// built beside it and renamed into place, so `folder` is complete or absent (an earlier flight
// folder there is replaced; any other existing content is refused).
void write_flight_folder(const SimulatedFlight& flight, const std::filesystem::path& folder);

// A table as the flight folder holds it (formats.md): the comment lines, then Table::write's
// header and rows without the product's own metadata and, since no simulated row is flagged,
// without a flag column; written atomically.
void write_flight_csv(const std::filesystem::path& file,
                      const Table& table,
                      const std::string& comment);

}  // namespace larmor::simulation
