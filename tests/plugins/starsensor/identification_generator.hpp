#pragma once
// Star pulses for the identification tests and benchmark, from the SDK's forward model
// (physics::slit_transits under a physics::ConingAttitude, physics::pulse_area), until the
// simulator writes them: the ground station's pulse list (every transit to a limiting
// magnitude, timing jitter, 5 % plus absolute area noise) or what a detector on the raw
// stream would give (SNR-limited, SNR-dependent timing sigma, overlapping transits merged into
// one pulse), plus false and missing pulses. Truth as truth_stars.csv holds it.

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/geo/celestial.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/star_sensor.hpp"

namespace larmor::testing_stars {

inline constexpr double deg = std::numbers::pi / 180.0;

struct GeneratorOptions {
  physics::ConingAttitude attitude = physics::star_sensor_attitude_1978();
  physics::SlitSensor sensor = physics::slit_sensor_1978();
  double t_begin = 70, t_end = 80;
  double zero_point = 1e-3;         // A0
  bool raw = false;                 // false: the pulse list; true: raw-stream detections
  double limiting_magnitude = 5.0;  // pulse list: every transit to this V
  double jitter_s = 2e-5;           // pulse list: timing sigma
  double noise_sigma = 0.05;        // raw: white noise per sample
  double sample_rate_Hz = 5e4;      // raw
  double detection_snr = 5;         // raw: detected when the measured SNR reaches this
  double false_per_s = 0;           // false pulses per second
  double missing_fraction = 0;      // pulses dropped at random
  unsigned seed = 1;
};

struct GeneratedStars {
  std::shared_ptr<TimedStarPulses> pulses;
  std::shared_ptr<TruthStars> truth;
};

// The catalogue to V 6.5 (Debian's BSC5).
inline std::shared_ptr<StarCatalogue> catalogue_to_6_5() {
  return read_star_catalogue(debian_bsc5_path, 6.5);
}

inline std::shared_ptr<FlightMeta> flight_with_star_sensor(const physics::SlitSensor& sensor) {
  auto flight = std::make_shared<FlightMeta>();
  flight->name = "generated";
  flight->launch_utc = "1978-03-09T08:13:10Z";
  FlightMeta::StarSensor s;
  s.eta_deg = sensor.optical_axis_angle / deg;
  s.fov_deg = sensor.field_of_view / deg;
  s.slit_width_deg = sensor.width / deg;
  s.sample_rate_Hz = 5e4;
  s.t0_s = 70;
  s.limiting_magnitude = 5.0;
  flight->star_sensor = s;
  return flight;
}

// Expected matched-filter SNR of a boxcar (the rule).
inline double expected_snr(double area, double width, double sigma, double rate) {
  return (area / width) * std::sqrt(width * rate) / sigma;
}

inline GeneratedStars generate_pulses(const StarCatalogue& catalogue, const GeneratorOptions& o) {
  struct Transit {
    std::int64_t bsn;
    std::string name;
    double V, ra, de, t, polar, area, width;
  };
  std::vector<Transit> transits;
  const auto bsn = catalogue[StarCatalogue::bsn];
  const auto names = catalogue[StarCatalogue::name];
  const auto mags = catalogue[StarCatalogue::V_mag];
  const auto ras = catalogue[StarCatalogue::ra_deg];
  const auto des = catalogue[StarCatalogue::de_deg];
  const double truth_limit = o.raw ? 99.0 : o.limiting_magnitude + 0.5;
  for (std::size_t i = 0; i < catalogue.rows(); ++i) {
    if (mags[i] > truth_limit) continue;
    const Eigen::Vector3d s = geo::unit_vector({ras[i] * deg, des[i] * deg});
    for (const auto& x : physics::slit_transits(o.attitude, o.sensor, s, o.t_begin, o.t_end))
      transits.push_back({bsn[i], names[i], mags[i], ras[i], des[i], x.t_s, x.polar,
                          physics::pulse_area(o.zero_point, mags[i]), x.width_s});
  }
  std::sort(transits.begin(), transits.end(),
            [](const Transit& a, const Transit& b) { return a.t < b.t; });

  std::mt19937_64 random(o.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  struct Row {
    double t, sigma_t, area, sigma_area, width, snr;
  };
  std::vector<Row> rows;
  std::vector<double> noisy_t(transits.size(), std::nan("")),
      noisy_area(transits.size(), std::nan(""));
  const double absolute_noise = physics::pulse_area(o.zero_point, 5.5);
  if (!o.raw) {
    for (std::size_t k = 0; k < transits.size(); ++k) {
      const auto& x = transits[k];
      if (x.V > o.limiting_magnitude) continue;
      const double sigma_area = std::hypot(0.05 * x.area, absolute_noise);
      Row r{x.t + o.jitter_s * normal(random),
            o.jitter_s,
            std::max(x.area + sigma_area * normal(random), 0.05 * x.area),
            sigma_area,
            x.width,
            0};
      noisy_t[k] = r.t;
      noisy_area[k] = r.area;
      if (uniform(random) < o.missing_fraction) continue;
      rows.push_back(r);
    }
  } else {
    // Overlapping transits (any magnitude) give one pulse: summed area, area-weighted centre.
    for (std::size_t k = 0; k < transits.size();) {
      std::size_t end = k + 1;
      double reach = transits[k].t + 0.5 * transits[k].width;
      while (end < transits.size() && transits[end].t - 0.5 * transits[end].width < reach) {
        reach = std::max(reach, transits[end].t + 0.5 * transits[end].width);
        ++end;
      }
      double area = 0, centre = 0, begin = 1e300, finish = -1e300;
      for (std::size_t j = k; j < end; ++j) {
        area += transits[j].area;
        centre += transits[j].area * transits[j].t;
        begin = std::min(begin, transits[j].t - 0.5 * transits[j].width);
        finish = std::max(finish, transits[j].t + 0.5 * transits[j].width);
      }
      centre /= area;
      const double width = finish - begin;
      const double snr = expected_snr(area, width, o.noise_sigma, o.sample_rate_Hz);
      const double measured = snr + normal(random);
      if (measured >= o.detection_snr && uniform(random) >= o.missing_fraction) {
        const double sigma_t = std::clamp(0.8 * width / measured, 5e-6, 6e-5);
        Row r{centre + sigma_t * normal(random),
              sigma_t,
              std::max(area * measured / snr, 0.1 * area),
              area / snr,
              width,
              measured};
        for (std::size_t j = k; j < end; ++j) {
          noisy_t[j] = r.t;
          noisy_area[j] = r.area;
        }
        rows.push_back(r);
      }
      k = end;
    }
  }
  // False pulses: near the detection limit, at random times.
  std::vector<Transit> false_truth;
  const double span = o.t_end - o.t_begin;
  std::poisson_distribution<int> count(o.false_per_s * span);
  const int n_false = o.false_per_s > 0 ? count(random) : 0;
  for (int k = 0; k < n_false; ++k) {
    const double t = o.t_begin + span * uniform(random);
    const double area = physics::pulse_area(o.zero_point, 3.5 + 1.5 * uniform(random));
    const double width = 1.6e-4;
    rows.push_back({t, 3e-5, area, 0.2 * area, width, 5});
    false_truth.push_back({0, "", 99, 0, 0, t, 0, area, width});
  }
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.t < b.t; });

  GeneratedStars out;
  out.pulses = std::make_shared<TimedStarPulses>();
  std::vector<double> t, st, a, sa, w, snr;
  for (const auto& r : rows) {
    t.push_back(r.t);
    st.push_back(r.sigma_t);
    a.push_back(r.area);
    sa.push_back(r.sigma_area);
    w.push_back(r.width);
    snr.push_back(r.snr);
  }
  out.pulses->set(TimedStarPulses::t_s, t);
  out.pulses->set(TimedStarPulses::sigma_t_s, st);
  out.pulses->set(TimedStarPulses::amplitude, a);
  out.pulses->set(TimedStarPulses::sigma_amplitude, sa);
  out.pulses->set(TimedStarPulses::width_s, w);
  out.pulses->set(TimedStarPulses::snr, snr);
  out.pulses->set_flags(std::vector<std::uint32_t>(rows.size(), 0));

  out.truth = std::make_shared<TruthStars>();
  std::vector<std::int64_t> tb;
  std::vector<std::string> tn;
  std::vector<double> tm, tra, tde, tt, ttrx, tnoisy, tpolar, tarea, tnoisy_area, twidth;
  const auto add = [&](const Transit& x, double n_t, double n_a) {
    tb.push_back(x.bsn);
    tn.push_back(x.name);
    tm.push_back(x.V);
    tra.push_back(x.ra);
    tde.push_back(x.de);
    tt.push_back(x.t);
    ttrx.push_back(x.t);
    tnoisy.push_back(n_t);
    tpolar.push_back(x.polar / deg);
    tarea.push_back(x.area);
    tnoisy_area.push_back(n_a);
    twidth.push_back(x.width);
  };
  for (std::size_t k = 0; k < transits.size(); ++k) add(transits[k], noisy_t[k], noisy_area[k]);
  for (const auto& x : false_truth) add(x, x.t, x.area);
  out.truth->set(TruthStars::bsn, tb);
  out.truth->set(TruthStars::name, tn);
  out.truth->set(TruthStars::mag, tm);
  out.truth->set(TruthStars::ra_deg, tra);
  out.truth->set(TruthStars::de_deg, tde);
  out.truth->set(TruthStars::t_s, tt);
  out.truth->set(TruthStars::t_rx_s, ttrx);
  out.truth->set(TruthStars::t_rx_noisy_s, tnoisy);
  out.truth->set(TruthStars::polar_deg, tpolar);
  out.truth->set(TruthStars::amplitude_true, tarea);
  out.truth->set(TruthStars::amplitude_noisy, tnoisy_area);
  out.truth->set(TruthStars::width_s, twidth);
  return out;
}

// The second flight of the issue: another launch sky, another spin and coning rate, rho 3 deg.
inline physics::ConingAttitude second_flight_attitude() {
  physics::ConingAttitude a;
  a.t_ref_s = 200;
  a.coning_center_ra_ref = 112.0 * deg;
  a.coning_center_de_ref = 28.0 * deg;
  a.coning_center_ra_rate = -2e-4 * deg;
  a.coning_center_de_rate = 1e-4 * deg;
  a.coning_angle_ref = 3.0 * deg;
  a.coning_angle_rate = 0;
  a.coning_rotation_ref = 40 * deg;
  a.coning_rate = 9.0 * deg;
  a.spin_rotation_ref = 10 * deg;
  a.spin_rate_coefficients = {612.0 * deg, -3e-4 * deg};
  return a;
}

}  // namespace larmor::testing_stars
