#pragma once
// Identified transits from the SDK's forward model, for the attitude fit's tests and the
// sigma-honesty tool until (and beside) the full simulator chain: every transit of the
// catalogue's stars to a magnitude limit under a coning attitude (physics::slit_transits),
// with timing noise of a pulse list or of raw-stream detection, offsets shared by all the
// transits of one star (a faint neighbour's pull), and misidentified pulses.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "attitude_fit.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/geo/celestial.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/star_sensor.hpp"

namespace larmor::starsensor::attitude::test_data {

struct Noise {
  double list_jitter_s = 2e-5;  // white timing noise of every transit (s)
  bool raw_detection = false;   // add a detection-like sigma: width / (2 SNR) per transit
  double snr_at_V4 = 9;         // matched-filter SNR of a V 4 star (physics.md sec. 5.1)
  double star_offset_s = 0;     // sigma of a per-star offset shared by all its transits
  double misidentified = 0;     // fraction of transits given another star's identity
  std::uint64_t seed = 1;
};

struct SimulatedTransit {
  Transit transit;  // as the identification would give it (noisy time, sigma, star)
  double t_true = 0;
  double V_mag = 0;
  bool misidentified = false;
};

// The 1978 flight's attitude (physics.md sec. 5) and a second scenario: rho 3 deg, omega_c
// 9 deg/s, another C and spin.
inline physics::ConingAttitude second_scenario_attitude() {
  constexpr double deg = std::numbers::pi / 180;
  physics::ConingAttitude a;
  a.t_ref_s = 200;
  a.coning_center_ra_ref = 35.0 * deg;
  a.coning_center_de_ref = 62.0 * deg;
  a.coning_center_ra_rate = 2.0e-4 * deg;
  a.coning_center_de_rate = -1.0e-4 * deg;
  a.coning_angle_ref = 3.0 * deg;
  a.coning_angle_rate = 1.0e-4 * deg;
  a.coning_rotation_ref = 120.0 * deg;
  a.coning_rate = 9.0 * deg;
  a.spin_rotation_ref = 40.0 * deg;
  a.spin_rate_coefficients = {650.0 * deg, -3.0e-4 * deg};
  return a;
}

// Every transit of the catalogue's stars to faintest_V in [t_begin, t_end], in time order.
inline std::vector<SimulatedTransit> simulate(const physics::ConingAttitude& attitude,
                                              const physics::SlitSensor& sensor,
                                              const StarCatalogue& catalogue,
                                              double faintest_V,
                                              double t_begin,
                                              double t_end,
                                              const Noise& noise) {
  constexpr double deg = std::numbers::pi / 180;
  std::mt19937_64 rng(noise.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const auto bsn = catalogue[StarCatalogue::bsn];
  const auto V = catalogue[StarCatalogue::V_mag];
  const auto ra = catalogue[StarCatalogue::ra_deg];
  const auto de = catalogue[StarCatalogue::de_deg];
  std::vector<SimulatedTransit> out;
  std::vector<std::size_t> seen;  // catalogue rows of the stars that transit
  for (std::size_t row = 0; row < catalogue.rows(); ++row) {
    if (!(V[row] <= faintest_V)) continue;
    const Eigen::Vector3d star = geo::unit_vector({ra[row] * deg, de[row] * deg});
    const auto found = physics::slit_transits(attitude, sensor, star, t_begin, t_end);
    if (found.empty()) continue;
    seen.push_back(row);
    const double offset = noise.star_offset_s * gauss(rng);
    const double snr = noise.snr_at_V4 * std::pow(10.0, -0.4 * (V[row] - 4.0));
    for (const auto& f : found) {
      double sigma = noise.list_jitter_s;
      if (noise.raw_detection) sigma = std::hypot(sigma, 0.5 * f.width_s / snr);
      SimulatedTransit s;
      s.t_true = f.t_s;
      s.V_mag = V[row];
      s.transit.t_s = f.t_s + sigma * gauss(rng) + offset;
      s.transit.sigma_s = sigma;
      s.transit.star = star;
      s.transit.star_id = bsn[row];
      out.push_back(s);
    }
  }
  // Misidentifications: the pulse keeps its time but is named after another seen star.
  if (noise.misidentified > 0 && seen.size() > 1)
    for (auto& s : out)
      if (uniform(rng) < noise.misidentified) {
        std::size_t k = std::size_t(uniform(rng) * double(seen.size())) % seen.size();
        if (bsn[seen[k]] == s.transit.star_id) k = (k + 1) % seen.size();
        const std::size_t other = seen[k];
        s.transit.star = geo::unit_vector({ra[other] * deg, de[other] * deg});
        s.transit.star_id = bsn[other];
        s.V_mag = V[other];
        s.misidentified = true;
      }
  std::sort(out.begin(), out.end(), [](const SimulatedTransit& a, const SimulatedTransit& b) {
    return a.transit.t_s < b.transit.t_s;
  });
  return out;
}

}  // namespace larmor::starsensor::attitude::test_data
