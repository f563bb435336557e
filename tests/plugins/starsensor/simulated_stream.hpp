#pragma once
// A small raw star-sensor stream made from the SDK's forward model (physics.md sec. 5.1), for
// the detection tests and benchmark until the simulator writes one: every transit of the BSC
// stars to V 6.5 under the 1978 attitude (physics::slit_transits), boxcar pulses of area
// A0 10^(-0.4 V) (physics::add_boxcar_pulse), white noise, a wandering background and
// single-sample spikes, with the truth of every transit as TruthStars.

#include <Eigen/Core>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/geo/celestial.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/star_sensor.hpp"

namespace larmor::testing_stream {

struct StreamScenario {
  double t_begin_s = 70, t_end_s = 85;
  double sample_rate_Hz = 50000;
  double noise = 0.05;       // white, per sample
  double zero_point = 1e-3;  // A0
  bool stars = true;
  double faintest_V = 6.5;
  bool background_wander = true;  // 0-0.2 on 10-60 s
  double spikes_per_s = 2;        // Poisson
  double spike_min = 0.3, spike_max = 3;
  unsigned seed = 1;
};

struct SimulatedStream {
  std::vector<float> samples;
  std::shared_ptr<TruthStars> truth;
  std::vector<std::size_t> spike_samples;  // indices of the spikes added
};

// The flight.yaml star_sensor block of the 1978-like sensor.
inline FlightMeta::StarSensor sensor_block_1978(double t0_s, double fs = 50000) {
  return {.eta_deg = 45,
          .fov_deg = 30,
          .slit_width_deg = 0.1,
          .sample_rate_Hz = fs,
          .t0_s = t0_s,
          .limiting_magnitude = 5.0};
}

inline SimulatedStream make_stream(const StreamScenario& scenario, const StarCatalogue* catalogue) {
  const double fs = scenario.sample_rate_Hz;
  const auto n =
      static_cast<std::size_t>(std::llround((scenario.t_end_s - scenario.t_begin_s) * fs));
  SimulatedStream out;
  out.samples.assign(n, 0.0f);
  std::vector<std::int64_t> bsn;
  std::vector<std::string> name;
  std::vector<double> mag, ra, de, t, polar, area, width;
  if (scenario.stars && catalogue != nullptr) {
    const auto attitude = physics::star_sensor_attitude_1978();
    const auto sensor = physics::slit_sensor_1978();
    const auto numbers = (*catalogue)[StarCatalogue::bsn];
    const auto names = (*catalogue)[StarCatalogue::name];
    const auto V = (*catalogue)[StarCatalogue::V_mag];
    const auto ras = (*catalogue)[StarCatalogue::ra_deg];
    const auto des = (*catalogue)[StarCatalogue::de_deg];
    constexpr double deg = M_PI / 180;
    for (std::size_t s = 0; s < catalogue->rows(); ++s) {
      if (V[s] > scenario.faintest_V) continue;
      const Eigen::Vector3d star = geo::unit_vector({ras[s] * deg, des[s] * deg});
      for (const auto& transit :
           physics::slit_transits(attitude, sensor, star, scenario.t_begin_s, scenario.t_end_s)) {
        const double a = physics::pulse_area(scenario.zero_point, V[s]);
        physics::add_boxcar_pulse(out.samples, scenario.t_begin_s, fs, transit.t_s, transit.width_s,
                                  a);
        bsn.push_back(numbers[s]);
        name.push_back(names[s]);
        mag.push_back(V[s]);
        ra.push_back(ras[s]);
        de.push_back(des[s]);
        t.push_back(transit.t_s);
        polar.push_back(transit.polar / deg);
        area.push_back(a);
        width.push_back(transit.width_s);
      }
    }
  }
  std::mt19937_64 random(scenario.seed);
  std::normal_distribution<float> gauss(0.0f, static_cast<float>(scenario.noise));
  std::uniform_real_distribution<double> phase(0, 2 * M_PI);
  const double p1 = phase(random), p2 = phase(random), p3 = phase(random);
  for (std::size_t i = 0; i < n; ++i) {
    double level = 0;
    if (scenario.background_wander) {
      const double time = scenario.t_begin_s + (static_cast<double>(i) + 0.5) / fs;
      // Within 0-0.2, periods 13, 29 and 53 s.
      level = 0.1 + 0.05 * std::sin(2 * M_PI * time / 13 + p1) +
              0.03 * std::sin(2 * M_PI * time / 29 + p2) +
              0.02 * std::sin(2 * M_PI * time / 53 + p3);
    }
    out.samples[i] += static_cast<float>(level) + gauss(random);
  }
  if (scenario.spikes_per_s > 0) {
    std::exponential_distribution<double> gap(scenario.spikes_per_s);
    std::uniform_real_distribution<double> height(scenario.spike_min, scenario.spike_max);
    for (double time = gap(random); time < (scenario.t_end_s - scenario.t_begin_s);
         time += gap(random)) {
      const auto i = static_cast<std::size_t>(time * fs);
      if (i >= n) break;
      out.samples[i] += static_cast<float>(height(random));
      out.spike_samples.push_back(i);
    }
  }
  // Truth in time order.
  std::vector<std::size_t> order(t.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return t[a] < t[b]; });
  auto sorted = [&](const auto& v) {
    std::remove_cvref_t<decltype(v)> r(v.size());
    for (std::size_t k = 0; k < order.size(); ++k) r[k] = v[order[k]];
    return r;
  };
  out.truth = std::make_shared<TruthStars>();
  out.truth->set(TruthStars::bsn, sorted(bsn));
  out.truth->set(TruthStars::name, sorted(name));
  out.truth->set(TruthStars::mag, sorted(mag));
  out.truth->set(TruthStars::ra_deg, sorted(ra));
  out.truth->set(TruthStars::de_deg, sorted(de));
  out.truth->set(TruthStars::t_s, sorted(t));
  out.truth->set(TruthStars::t_rx_s, sorted(t));
  out.truth->set(TruthStars::t_rx_noisy_s, sorted(t));
  out.truth->set(TruthStars::polar_deg, sorted(polar));
  out.truth->set(TruthStars::amplitude_true, sorted(area));
  out.truth->set(TruthStars::amplitude_noisy, sorted(area));
  out.truth->set(TruthStars::width_s, sorted(width));
  out.truth->metadata["noise_per_sample"] = std::to_string(scenario.noise);
  out.truth->metadata["sample_rate_Hz"] = std::to_string(fs);
  return out;
}

// flight.yaml metadata with the 1978 sensor block (the detection stage needs only the block).
inline std::shared_ptr<FlightMeta> flight_1978(double t0_s, double fs = 50000) {
  auto flight = std::make_shared<FlightMeta>();
  flight->name = "simulated-stream";
  flight->launch_utc = "1978-03-09T08:13:10Z";
  flight->station = {65.12, -147.48, 200};
  flight->star_sensor = sensor_block_1978(t0_s, fs);
  return flight;
}

}  // namespace larmor::testing_stream
