#pragma once
// Star identification for a single-slit star scanner (physics.md sec. 5.1; the method is
// README.md, "Identification"). Pure functions on plain data, so the stage, its tests and its
// benchmark run the same code.
//
// Units: radians, seconds of payload time, pulse areas in detector*s.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace larmor::starsensor::identification {

// A catalogue star, as the search uses it.
struct Star {
  std::int64_t bsn = 0;
  double V_mag = 0;
  double ra_deg = 0, de_deg = 0;
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  // unit vector, J2000
};

// A pulse the search may use (a good input row).
struct Pulse {
  double t_s = 0;
  double sigma_t_s = 0;
  double amplitude = 0;
  double sigma_amplitude = std::numeric_limits<double>::quiet_NaN();  // NaN: not given
  std::size_t row = 0;                                                // its input row
};

// What identification needs of the sensor: the polar angles from z_B that the slit covers
// (eta -+ fov/2 for the untilted slit of physics.md sec. 5) and its width across.
struct SlitGeometry {
  double polar_min = 0, polar_max = 0, width = 0;
};

// The sec. 3 attitude over one window, with the coning rotation as the tilt vector so that a
// payload that hardly cones (rho -> 0) stays well posed: tilt = rho (cos CRA, sin CRA) at
// t_ref; phase = CRA + SRA at t_ref, which rho -> 0 leaves as the only spin angle the stars
// fix; rate = omega_c + omega_s (the inertial spin rate), with rate_derivative its drift.
struct LocalAttitude {
  double t_ref = 0;
  Eigen::Vector3d center = Eigen::Vector3d::UnitZ();  // C (unit, J2000)
  double tilt_x = 0, tilt_y = 0;                      // rad
  double coning_rate = 0;                             // omega_c, rad/s
  double phase = 0;                                   // CRA + SRA at t_ref, rad
  double rate = 0;                                    // omega_c + omega_s, rad/s
  double rate_derivative = 0;                         // rad/s^2

  [[nodiscard]] double coning_angle() const;                // rho
  [[nodiscard]] double coning_rotation(double t) const;     // CRA(t)
  [[nodiscard]] double spin_rotation(double t) const;       // SRA(t)
  [[nodiscard]] Eigen::Vector3d spin_axis(double t) const;  // z_B in J2000
  [[nodiscard]] Eigen::Matrix3d coning_frame() const;       // R_IK
};

// A predicted transit of a catalogue star.
struct PredictedTransit {
  double t_s = 0;
  std::size_t star = 0;  // index into the catalogue
  double width_s = 0;
  double flux = 0;        // 10^(-0.4 V)
  double blend_flux = 0;  // the same, summed over the other transits that overlap this one
};

// Every transit of the catalogue's stars (those with V_mag <= faintest) in [t_begin, t_end]
// under `attitude`, sorted by time. The crossing of the slit plane is Newton-refined on the
// same transit condition as physics::slit_transits (az of the star about z_B in the precessing
// frame minus SRA = 90 deg), to 1e-9 s. Each transit carries the flux of the others that
// overlap it (closer than half their widths summed).
std::vector<PredictedTransit> predict_transits(const LocalAttitude& attitude,
                                               const SlitGeometry& slit,
                                               const std::vector<Star>& catalogue,
                                               double faintest,
                                               double t_begin,
                                               double t_end);

// Tunable parts of the method (the stage's parameters).
struct Settings {
  double window_s = 10;             // lost-in-space window
  double spin_period_min_s = 0.05;  // search range of the spin period
  double spin_period_max_s = 3.0;
  double coarse_axis_step = 0.025;  // rad (about 1.4 deg)
  int pattern_pulses = 25;          // brightest pulses of a spin that the search uses
  double false_alarm_limit = 1e-6;  // a match is credible below this
  double timing_sigmas = 5;         // pulse-to-transit tolerance
  double track_window_s = 10;       // windowed refinement along the flight
  int max_attempts = 6;             // lost-in-space windows tried before giving up
  double blend_flux_ratio = 0.05;   // a blend: overlapping stars give this share of the flux
  std::optional<Eigen::Vector3d> prior_axis;  // magnetometer's C (J2000 unit vector)
  double prior_radius = 0.0;                  // rad: prior cap radius, including rho
};

// The result for every input pulse (same order as `pulses`).
struct PulseResult {
  std::int64_t star = -1;  // catalogue index, -1 unmatched
  bool blend = false;
  double false_alarm_probability = 1;
};

struct Result {
  bool identified = false;
  double false_alarm_probability = 1;
  double zero_point = std::numeric_limits<double>::quiet_NaN();     // A0
  double spin_period_s = std::numeric_limits<double>::quiet_NaN();  // 2 pi / |rate|
  std::vector<PulseResult> pulses;
  std::vector<LocalAttitude> attitudes;  // one per track window (diagnostics)
  std::string message;                   // what happened, for the log
};

// Spin period from the pulse train's autocorrelation (pair differences of the brightest
// pulses), with the chance probability of its peak. Pulses sorted by time. Empty when no
// significant period.
struct SpinPeriod {
  double period_s = 0;
  double significance = 0;  // peak z score
};
std::optional<SpinPeriod> estimate_spin_period(const std::vector<Pulse>& pulses,
                                               double t_begin,
                                               double t_end,
                                               const Settings& settings);

// The whole method: lost in space (or with the prior), then the track along the flight, blends
// and A0. `catalogue` sorted by V (brightest first); `pulses` sorted by time, good rows only.
Result identify(const std::vector<Pulse>& pulses,
                const std::vector<Star>& catalogue,
                const SlitGeometry& slit,
                const Settings& settings);

}  // namespace larmor::starsensor::identification
