#pragma once
// The simulated slit star sensor (physics.md sec. 5, 5.1; formats.md): every transit of the
// catalogue's stars across the slit under the scenario's attitude (physics::slit_transits), the
// ground station's pulse list on receiver time (star_pulses.csv), the raw detector stream on
// payload time (star_detector.f32: boxcar pulses, background, white noise, spikes) and the
// truth per transit (truth_stars.csv).
//
// Deterministic for a seed and independent of the number of threads: the transits of each
// star are computed on their own and merged in (time, catalogue row) order, and every random
// number comes from a counter-based stream keyed by the seed and what it is for (the noise of
// each block of samples, the background's knots, the spikes, the pulse list).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "larmor/context.hpp"
#include "larmor/flight/stars.hpp"
#include "scenario.hpp"

namespace larmor::simulation {

struct StarSimulation {
  std::shared_ptr<StarPulses> pulses;        // t_rx_s, amplitude only (a ground station's list)
  std::shared_ptr<DetectorStream> detector;  // empty without a raw stream
  std::shared_ptr<TruthStars> truth;
  bool simulated = false;         // false: the scenario has no star sensor (empty products)
  std::string truth_params_yaml;  // the `star_sensor:` block of truth_params.yaml
  std::size_t transits = 0, listed = 0, missed = 0, false_pulses = 0, spikes = 0;
};

// Products of a flight without a star sensor: columns and no rows (TruthStars with metadata
// `truth: none`), an empty stream.
StarSimulation no_star_data();

// Simulates the scenario's star sensor with the stars of `catalogue` (those to the truth's
// magnitude limit). `light_time_s(t)` is the station-payload light time at payload time t.
// Uses `threads` threads (>= 1) for the transits and the stream.
StarSimulation simulate_stars(const Scenario& scenario,
                              const StarCatalogue& catalogue,
                              const std::function<double(double)>& light_time_s,
                              unsigned threads,
                              StageContext& context);

// The star files of a flight folder (formats.md): star_pulses.csv, truth_stars.csv and, with a
// raw stream, star_detector.f32 (little-endian float32), each written through a temporary name.
void write_star_files(const StarSimulation& stars,
                      const std::filesystem::path& folder,
                      const std::string& header);

}  // namespace larmor::simulation
