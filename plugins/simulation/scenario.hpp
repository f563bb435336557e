#pragma once
// Scenario files of the simulation plugin: everything that defines a simulated flight except
// the field model, which is a pipeline input (so sheets and model swaps stay in the pipeline).
// Layout and meaning of every key: pipelines/scenarios/poker-flat-1978.yaml.
//
// Units in the file: degrees, seconds, metres, nT, Hz (each key carries its unit). Units in
// this struct: SI and radians, except fields in nT and frequencies in Hz (the project's rule).

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/star_sensor.hpp"

namespace larmor::simulation {

// The simulated slit star sensor (physics.md sec. 5.1; every default there is a key of the
// scenario's `star_sensor:` block, documented in pipelines/scenarios/poker-flat-1978.yaml).
struct StarSensorScenario {
  physics::SlitSensor sensor;                           // eta, fov, slit width, tilt (rad)
  double eta_deg = 0, fov_deg = 0, slit_width_deg = 0;  // as written, for flight.yaml
  double window_begin_s = 0, window_end_s = 0;          // payload flight time
  double zero_point = 0;                                // A0: the area of a V = 0 star, detector*s
  std::uint64_t seed = 0;

  // The ground station's pulse list (star_pulses.csv, receiver time).
  double limiting_magnitude = 0;
  double timing_jitter_s = 0;         // sigma of the listed receiver time
  double area_noise_fraction = 0;     // relative sigma of the listed area
  double area_noise_floor_V_mag = 0;  // absolute sigma: A0 10^(-0.4 m)
  double false_pulses_per_s = 0;
  double missed_fraction = 0;

  // The raw detector stream (star_detector.f32, payload time).
  bool raw_stream = false;
  double sample_rate_Hz = 0;
  double raw_faintest_V_mag = 0;  // catalogue stars put into the stream
  double white_noise = 0;         // sigma per sample, detector units
  double background_low = 0, background_high = 0;
  double background_time_scale_min_s = 0, background_time_scale_max_s = 0;
  double spike_rate_per_s = 0;
  double spike_amplitude_min = 0, spike_amplitude_max = 0;

  // truth_stars.csv lists every transit to this magnitude (sec. 5.1): the raw stream's stars
  // when it is written (and at least the pulse list's), else limiting_magnitude + 0.5.
  [[nodiscard]] double truth_faintest_V_mag() const;
};

// The star camera of a despun phase (issue 11; keys documented in
// pipelines/scenarios/poker-flat-1978-despun.yaml). Before despin_t_s the payload flies the
// scenario's spinning, coning attitude; at despin_t_s it is despun at once and from then on
// turns at the residual body rates (despun_attitude.hpp). The camera takes frames only after
// despin, and the magnetometer's and slit sensor's windows must end by then.
struct StarCameraScenario {
  double despin_t_s = 0;                           // payload flight time
  Eigen::Vector3d rate_rad_per_s{0, 0, 0};         // body components, at despin_t_s
  Eigen::Vector3d rate_drift_rad_per_s2{0, 0, 0};  // d(rate)/dt, body components
  double frames_begin_s = 0, frames_end_s = 0;     // mid-exposure of the first and last frame
  double frame_rate_Hz = 10;
  double exposure_s = 0.05;
  std::array<double, 4> q_body_from_camera{1, 0, 0, 0};  // v_B = q v_C, (w, x, y, z)
  int width_px = 1024, height_px = 768;
  double fov_deg = 12;
  double distortion_k1 = 0;
  // What flight.yaml states of the lens: the exact field of view, or only a range.
  std::optional<std::pair<double, double>> stated_fov_range_deg;
  std::uint64_t seed = 0;
  // The frames' sensor and sky: each key given replaces frame_simulator.hpp's default.
  std::optional<double> faintest_V_mag, psf_sigma_px, electrons_per_s_at_V0, background_e_per_s,
      read_noise_e, gain_e_per_DN, bias_DN, false_star_brightest_V;
  std::optional<int> hot_pixels, false_stars;
  int bits = 16;
  bool smear = true;  // streaks from the body rate over the exposure

  // Mid-exposure payload times of the frames.
  [[nodiscard]] std::vector<double> frame_times_s() const;
};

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
  // magnetometer.preflight_offset: flight.yaml's pre-flight bias is magnetometer.bias (the
  // truth, which the simulation flies) plus these (B0_nT, gamma_deg, psi0_deg); zero if absent.
  struct BiasOffset {
    double B0_nT = 0, gamma_deg = 0, psi0_deg = 0;
  };
  BiasOffset preflight_offset;
  std::string f_ref_where;  // file:line:column of magnetometer.f_ref_Hz

  double data_begin_rx_s = 0, data_end_rx_s = 0;  // receiver time
  struct Dropout {
    double start_rx_s = 0;
    std::optional<double> duration_s;
    std::optional<double> duration_spins;  // in units of the local apparent spin period
    std::string where;                     // file:line:column
  };
  std::vector<Dropout> dropouts;

  std::uint64_t seed = 0;
  std::optional<StarSensorScenario> star_sensor;  // no `star_sensor:` block: no star data
  // star_sensor.window_s, which the trajectory rows cover too (kept when a stage leaves the
  // star sensor out, so its trajectory stays the scenario's).
  std::optional<std::pair<double, double>> star_window_s;
  std::optional<StarCameraScenario> star_camera;  // no `star_camera:` block: no camera

  // Numerics: the field model is evaluated on a grid of this step and interpolated (cubic
  // Lagrange) in between; 0 evaluates it at every sample (slow, for checking the grid).
  double field_step_s = 0.02;
  std::int64_t search_steps_per_spin = 64;  // crossing search grid, per apparent spin period

  [[nodiscard]] double trajectory_first_s() const;
  [[nodiscard]] double trajectory_last_s() const;
};

// Stage parameters that override a scenario (a Monte Carlo run of many flights of one
// scenario). `seed` replaces both `seed` and `star_sensor.seed`. `launch_utc` moves the launch:
// the attitude keeps its orientation relative to the Earth (the RA of C turns with the Earth by
// the change of the Earth's orientation at t_ref_s), so the magnetometer sees the same geometry
// (and the scenario's f_ref_Hz stays valid) while the star sensor sees another sky.
struct ScenarioOverrides {
  std::optional<std::int64_t> seed;
  std::optional<std::string> launch_utc;
  std::optional<double> preflight_offset_B0_nT;
  std::optional<double> preflight_offset_gamma_deg;
  std::optional<double> preflight_offset_psi0_deg;
};
void apply_overrides(Scenario& scenario, const ScenarioOverrides& overrides);

// Reads and checks a scenario file. Every problem is a DataError with file:line:column and
// what was expected (unknown keys, missing keys, wrong types, contradictions).
Scenario read_scenario(const std::filesystem::path& file);

}  // namespace larmor::simulation
