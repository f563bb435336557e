#include "star_simulation.hpp"

#include <fmt/format.h>
#include <sys/mman.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <ostream>
#include <thread>

#include "larmor/atomic_file.hpp"
#include "larmor/geo/celestial.hpp"
#include "larmor/physics/star_sensor.hpp"
#include "larmor/units.hpp"

namespace larmor::simulation {

namespace fs = std::filesystem;
using units::degree;

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// --- Random numbers ------------------------------------------------------------------------

// splitmix64's output function: a bijective mix of 64 bits.
std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// What a random stream is for: each purpose (and each block of samples) has its own stream, so
// no draw depends on how many were made elsewhere or on which thread made them.
enum class Purpose : std::uint64_t {
  white_noise = 1,
  background = 2,
  spikes = 3,
  pulse_list = 4,
  false_pulses = 5
};

// splitmix64 from a state keyed by (seed, purpose, index): the same numbers on every platform
// and library (std:: distributions are implementation-defined).
class Random {
 public:
  Random(std::uint64_t seed, Purpose purpose, std::uint64_t index = 0)
      : state_(mix64(seed ^ mix64(static_cast<std::uint64_t>(purpose) * 0x9e3779b97f4a7c15ull +
                                  mix64(index + 0x632be59bd9b4e019ull)))) {}

  std::uint64_t bits() {
    state_ += 0x9e3779b97f4a7c15ull;
    return mix64(state_);
  }
  // Uniform in [0, 1).
  double uniform() { return static_cast<double>(bits() >> 11) * 0x1.0p-53; }
  double uniform(double low, double high) { return low + (high - low) * uniform(); }
  // Standard normal by the ziggurat method (Marsaglia and Tsang 2000, 256 layers): exact,
  // and about four times faster than the polar method, which matters for 22.5 M samples.
  double gaussian();
  // Waiting time of a Poisson process of `rate` per unit time.
  double exponential(double rate) { return -std::log1p(-uniform()) / rate; }

 private:
  std::uint64_t state_;
};

// The ziggurat's layers: x[0] = v / f(r) (the base layer with the tail), x[1] = r, then
// x[i+1] = f^-1(f(x[i]) + v / x[i]) down to x[256] = 0, for f(x) = exp(-x^2 / 2); every
// layer has the area v.
struct Ziggurat {
  static constexpr int layers = 256;
  static constexpr double r = 3.6541528853610088, v = 4.92867323399e-3;
  double x[layers + 1], f[layers + 1];
  Ziggurat() {
    x[0] = v / std::exp(-0.5 * r * r);
    x[1] = r;
    for (int i = 1; i < layers - 1; ++i)
      x[i + 1] = std::sqrt(-2 * std::log(v / x[i] + std::exp(-0.5 * x[i] * x[i])));
    x[layers] = 0;
    for (int i = 0; i <= layers; ++i) f[i] = std::exp(-0.5 * x[i] * x[i]);
  }
};
const Ziggurat ziggurat;

double Random::gaussian() {
  for (;;) {
    const std::uint64_t b = bits();
    const auto i = static_cast<int>(b & 0xff);
    const double u = static_cast<double>(b >> 11) * 0x1.0p-53;  // [0, 1)
    const double sign = (b & 0x100) ? -1.0 : 1.0;
    const double x = u * ziggurat.x[i];
    if (x < ziggurat.x[i + 1]) return sign * x;  // inside the layer's part under the curve
    if (i == 0) {
      // The tail beyond r (Marsaglia 1964).
      double a = 0, c = 0;
      do {
        a = -std::log1p(-uniform()) / Ziggurat::r;
        c = -std::log1p(-uniform());
      } while (2 * c < a * a);
      return sign * (Ziggurat::r + a);
    }
    // The wedge between the curve and the layer's rectangle.
    if (ziggurat.f[i] + uniform() * (ziggurat.f[i + 1] - ziggurat.f[i]) < std::exp(-0.5 * x * x))
      return sign * x;
  }
}

// --- Helpers -------------------------------------------------------------------------------

// Large buffers on transparent huge pages where the kernel offers them (madvise mode): the
// first touch of fresh memory costs a page fault per 4 KiB page, which in a virtual machine
// can take tens of microseconds, i.e. about a second for the ~400 MB a 1978 flight's stars
// need; with 2 MiB pages it is a few hundredths. The vector's storage is reserved (mapped,
// untouched), advised, then filled.
template <class T>
void reserve_big(std::vector<T>& v, std::size_t n) {
  v.reserve(n);
  constexpr std::uintptr_t huge = std::uintptr_t{1} << 21;
  const auto begin = reinterpret_cast<std::uintptr_t>(v.data());
  const std::uintptr_t first = (begin + huge - 1) & ~(huge - 1);
  const std::uintptr_t last = (begin + n * sizeof(T)) & ~(huge - 1);
  if (last > first)
    (void)::madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);  // a hint
}
template <class T>
std::vector<T> big_vector(std::size_t n, const T& value = T()) {
  std::vector<T> v;
  reserve_big(v, n);
  v.assign(n, value);
  return v;
}

// Runs body(worker) on `threads` threads (the calling one among them) and waits for all.
template <class Body>
void in_parallel(unsigned threads, const Body& body) {
  std::vector<std::thread> pool;
  for (unsigned w = 1; w < threads; ++w) pool.emplace_back([&body, w] { body(w); });
  body(0u);
  for (auto& thread : pool) thread.join();
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The light time on a grid of exact values with 4-point Lagrange interpolation: it changes on
// the trajectory's time scales (a parabola in height), so a 0.5 s grid leaves errors far below
// 1e-12 s, at a hundred-thousandth of the cost of a geodesic position per transit.
class LightTimeGrid {
 public:
  LightTimeGrid(const std::function<double(double)>& exact, double t_begin, double t_end)
      : t0_(t_begin - 2 * step_) {
    const auto n = static_cast<std::size_t>(std::ceil((t_end - t_begin) / step_)) + 5;
    for (std::size_t k = 0; k < n; ++k)
      nodes_.push_back(exact(t0_ + static_cast<double>(k) * step_));
  }
  [[nodiscard]] double operator()(double t) const {
    const double x = (t - t0_) / step_;
    const auto k = std::clamp<std::ptrdiff_t>(static_cast<std::ptrdiff_t>(std::floor(x)), 1,
                                              static_cast<std::ptrdiff_t>(nodes_.size()) - 3);
    const double u = x - static_cast<double>(k);
    const auto i = static_cast<std::size_t>(k);
    const double wm = -u * (u - 1) * (u - 2) / 6, w0 = (u + 1) * (u - 1) * (u - 2) / 2,
                 w1 = -(u + 1) * u * (u - 2) / 2, w2 = (u + 1) * u * (u - 1) / 6;
    return wm * nodes_[i - 1] + w0 * nodes_[i] + w1 * nodes_[i + 1] + w2 * nodes_[i + 2];
  }

 private:
  double step_ = 0.5;
  double t0_;
  std::vector<double> nodes_;
};

// One simulated transit (or false pulse: star == no_star), in the merged, time-ordered list.
struct Transit {
  double t_s;
  double polar;
  double width_s;
  std::uint32_t star;  // index into the simulated stars
};
constexpr std::uint32_t no_star = std::numeric_limits<std::uint32_t>::max();

bool earlier(const Transit& a, const Transit& b) {
  return a.t_s < b.t_s || (a.t_s == b.t_s && a.star < b.star);
}

struct Star {
  std::size_t row;  // catalogue row
  double V_mag;
  Eigen::Vector3d direction;
  double area;  // A0 10^(-0.4 V)
};

// Every transit of every star, in (time, star) order. Stars are handed to the threads in
// chunks, each thread collects its transits in one buffer (reserved for the most a star can
// have in the window, so it never moves), and the merge is a counting sort into time bins and
// a sort of each bin: the result does not depend on which thread did which star.
std::vector<Transit> all_transits(const std::vector<Star>& stars,
                                  const physics::ConingAttitude& attitude,
                                  const physics::SlitSensor& sensor,
                                  double t_begin,
                                  double t_end,
                                  unsigned threads,
                                  const StageContext& context) {
  double fastest = 0;  // rad/s: |omega_s| + |omega_c| bounds the rate of a star's phase
  for (double t = t_begin; t <= t_end + 1; t += 1)
    fastest = std::max(fastest, std::abs(attitude.spin_rate(t)) + std::abs(attitude.coning_rate));
  const auto most_per_star =
      static_cast<std::size_t>(1.5 * (t_end - t_begin) * fastest / (2 * std::numbers::pi) + 8);
  std::vector<std::vector<Transit>> found(threads);
  std::atomic<std::size_t> next{0};
  constexpr std::size_t chunk = 32;
  in_parallel(threads, [&](unsigned w) {
    auto& mine = found[w];
    // Reserved, not touched: only the pages the transits fill cost anything. Capped (1 GiB)
    // for long windows and fast spins, beyond which the buffer grows by doubling.
    reserve_big(mine, std::min<std::size_t>(
                          most_per_star * ((stars.size() + threads - 1) / threads + chunk),
                          std::size_t{1} << 25));
    for (std::size_t first;
         (first = next.fetch_add(chunk)) < stars.size() && !context.stop_requested();)
      for (std::size_t i = first; i < std::min(stars.size(), first + chunk); ++i) {
        const auto transits =
            physics::slit_transits(attitude, sensor, stars[i].direction, t_begin, t_end);
        if (mine.size() + transits.size() > mine.capacity())
          reserve_big(mine, 2 * (mine.size() + transits.size()));
        for (const auto& transit : transits)
          mine.push_back(
              {transit.t_s, transit.polar, transit.width_s, static_cast<std::uint32_t>(i)});
      }
  });

  constexpr double bin_s = 0.005;  // ~20 transits a bin in 1978
  const auto bins = static_cast<std::size_t>(std::ceil((t_end - t_begin) / bin_s)) + 1;
  const auto bin_of = [&](double t) {
    return std::min(bins - 1, static_cast<std::size_t>(std::max(0.0, (t - t_begin) / bin_s)));
  };
  std::vector<std::size_t> start(bins + 1, 0);
  for (const auto& transits : found)
    for (const auto& transit : transits) ++start[bin_of(transit.t_s) + 1];
  for (std::size_t b = 0; b < bins; ++b) start[b + 1] += start[b];
  auto merged = big_vector<Transit>(start[bins], Transit{});
  std::vector<std::size_t> fill(start.begin(), start.end() - 1);
  for (auto& transits : found) {
    for (const auto& transit : transits) merged[fill[bin_of(transit.t_s)]++] = transit;
    transits = {};
  }
  std::atomic<std::size_t> next_bin{0};
  in_parallel(threads, [&](unsigned) {
    for (std::size_t b; (b = next_bin.fetch_add(64)) < bins;)
      for (std::size_t k = b; k < std::min(bins, b + 64); ++k)
        std::sort(merged.begin() + static_cast<std::ptrdiff_t>(start[k]),
                  merged.begin() + static_cast<std::ptrdiff_t>(start[k + 1]), earlier);
  });
  return merged;
}

// The background level: knots at intervals drawn uniformly from the time-scale range, with
// levels drawn uniformly from the level range, joined by smoothstep curves (C1, and never
// outside the range).
class Background {
 public:
  Background(const StarSensorScenario& star, double t_begin, double t_end) {
    Random random(star.seed, Purpose::background);
    double t = t_begin;
    times_.push_back(t);
    levels_.push_back(random.uniform(star.background_low, star.background_high));
    while (t < t_end) {
      t += random.uniform(star.background_time_scale_min_s, star.background_time_scale_max_s);
      times_.push_back(t);
      levels_.push_back(random.uniform(star.background_low, star.background_high));
    }
  }
  [[nodiscard]] double at(double t) const {
    const auto k = static_cast<std::size_t>(std::clamp<std::ptrdiff_t>(
        std::upper_bound(times_.begin(), times_.end(), t) - times_.begin() - 1, 0,
        static_cast<std::ptrdiff_t>(times_.size()) - 2));
    const double u = std::clamp((t - times_[k]) / (times_[k + 1] - times_[k]), 0.0, 1.0);
    return levels_[k] + (levels_[k + 1] - levels_[k]) * u * u * (3 - 2 * u);
  }
  // Writes the level at t0 + i dt into levels[i] (the knots looked up once per block).
  void fill(double t0, double dt, std::span<float> levels) const {
    std::size_t k = static_cast<std::size_t>(std::clamp<std::ptrdiff_t>(
        std::upper_bound(times_.begin(), times_.end(), t0) - times_.begin() - 1, 0,
        static_cast<std::ptrdiff_t>(times_.size()) - 2));
    for (std::size_t i = 0; i < levels.size(); ++i) {
      const double t = t0 + static_cast<double>(i) * dt;
      while (k + 2 < times_.size() && t >= times_[k + 1]) ++k;
      const double u = std::clamp((t - times_[k]) / (times_[k + 1] - times_[k]), 0.0, 1.0);
      levels[i] =
          static_cast<float>(levels_[k] + (levels_[k + 1] - levels_[k]) * u * u * (3 - 2 * u));
    }
  }
  [[nodiscard]] std::size_t knots() const { return times_.size(); }

 private:
  std::vector<double> times_, levels_;
};

// --- Writers -------------------------------------------------------------------------------

// A real cell as Table::write writes it: shortest round-trip text, NaN as an empty field.
void append_real(std::string& line, double value) {
  if (!std::isnan(value)) fmt::format_to(std::back_inserter(line), "{}", value);
}

void append_text(std::string& line, const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) {
    line += text;
    return;
  }
  line += '"';
  for (char c : text) line += c == '"' ? std::string("\"\"") : std::string(1, c);
  line += '"';
}

// A table's columns in CSV (formats.md), rows formatted on `threads` threads in chunks and
// written in order: truth_stars.csv has about 1.8 million rows.
void write_table_fast(std::ostream& out, const Table& table, unsigned threads) {
  const auto& columns = table.columns();
  for (std::size_t c = 0; c < columns.size(); ++c) out << (c ? "," : "") << columns[c].name;
  out << '\n';
  const std::size_t rows = table.rows();
  constexpr std::size_t chunk_rows = 65536;
  std::vector<std::string> chunks(threads);
  for (std::size_t round = 0; round < rows; round += chunk_rows * threads) {
    in_parallel(threads, [&](unsigned w) {
      auto& text = chunks[w];
      text.clear();
      const std::size_t first = round + w * chunk_rows;
      const std::size_t last = std::min(rows, first + chunk_rows);
      for (std::size_t r = first; r < last; ++r) {
        for (std::size_t c = 0; c < columns.size(); ++c) {
          if (c) text += ',';
          std::visit(
              [&](const auto& values) {
                using V = std::decay_t<decltype(values[0])>;
                if constexpr (std::is_same_v<V, std::string>)
                  append_text(text, values[r]);
                else if constexpr (std::is_same_v<V, double>)
                  append_real(text, values[r]);
                else
                  fmt::format_to(std::back_inserter(text), "{}", values[r]);
              },
              columns[c].data);
        }
        text += '\n';
      }
    });
    for (const auto& text : chunks)
      out.write(text.data(), static_cast<std::streamsize>(text.size()));
  }
}

}  // namespace

StarSimulation no_star_data() {
  StarSimulation out;
  out.pulses = std::make_shared<StarPulses>();
  out.pulses->set(StarPulses::t_rx_s, {});
  out.pulses->set(StarPulses::amplitude, {});
  out.pulses->metadata["star_data"] = "none";
  out.detector = std::make_shared<DetectorStream>();
  auto truth = std::make_shared<TruthStars>();
  truth->set(TruthStars::bsn, {});
  truth->set(TruthStars::name, {});
  for (const auto& key :
       {TruthStars::mag, TruthStars::ra_deg, TruthStars::de_deg, TruthStars::t_s,
        TruthStars::t_rx_s, TruthStars::t_rx_noisy_s, TruthStars::polar_deg,
        TruthStars::amplitude_true, TruthStars::amplitude_noisy, TruthStars::width_s})
    truth->set(key, {});
  truth->metadata["truth"] = "none";
  out.truth = truth;
  return out;
}

StarSimulation simulate_stars(const Scenario& scenario,
                              const StarCatalogue& catalogue,
                              const std::function<double(double)>& light_time_s,
                              unsigned threads,
                              StageContext& context) {
  const auto start = std::chrono::steady_clock::now();
  const StarSensorScenario& sensor = scenario.star_sensor.value();
  threads = std::max(1u, threads);
  const double t_begin = sensor.window_begin_s, t_end = sensor.window_end_s;
  const double truth_limit = sensor.truth_faintest_V_mag();

  // The stars to simulate: the catalogue's to the truth's limit.
  const auto V = catalogue[StarCatalogue::V_mag];
  const auto ra = catalogue[StarCatalogue::ra_deg];
  const auto de = catalogue[StarCatalogue::de_deg];
  std::vector<Star> stars;
  for (std::size_t i = 0; i < catalogue.rows(); ++i) {
    if (V[i] <= truth_limit)
      stars.push_back({i, V[i], geo::unit_vector({ra[i] * degree, de[i] * degree}),
                       physics::pulse_area(sensor.zero_point, V[i])});
  }
  if (const auto limit = catalogue.metadata.find("faintest_V_mag");
      limit != catalogue.metadata.end() && std::stod(limit->second) < truth_limit)
    context.warn(
        "the catalogue holds stars to V {} only (faintest_V_mag of the catalogue stage), but "
        "the truth and the raw stream of scenario {} go to V {}: fainter stars are missing",
        limit->second, scenario.file.string(), truth_limit);

  // Transits, in (time, star) order, then false pulses merged in.
  auto transits =
      all_transits(stars, scenario.attitude, sensor.sensor, t_begin, t_end, threads, context);
  context.throw_if_stopped();
  const double transit_seconds = seconds_since(start);
  std::vector<Transit> false_pulses;
  if (sensor.false_pulses_per_s > 0) {
    Random random(sensor.seed, Purpose::false_pulses);
    for (double t = t_begin + random.exponential(sensor.false_pulses_per_s); t < t_end;
         t += random.exponential(sensor.false_pulses_per_s))
      false_pulses.push_back({t, nan, nan, no_star});
    std::vector<Transit> merged(transits.size() + false_pulses.size());
    std::merge(transits.begin(), transits.end(), false_pulses.begin(), false_pulses.end(),
               merged.begin(), earlier);
    transits = std::move(merged);
  }
  const std::size_t n = transits.size();

  // Truth columns, and the pulse list drawn in time order from its own stream.
  const LightTimeGrid light_time(light_time_s, t_begin, t_end);
  const auto names = catalogue[StarCatalogue::name];
  const auto numbers = catalogue[StarCatalogue::bsn];
  auto bsn = big_vector<std::int64_t>(n);
  auto name = big_vector<std::string>(n);
  auto mag = big_vector<double>(n), ra_deg = big_vector<double>(n), de_deg = big_vector<double>(n),
       t_s = big_vector<double>(n), t_rx = big_vector<double>(n),
       t_rx_noisy = big_vector<double>(n, nan), polar_deg = big_vector<double>(n),
       amplitude_true = big_vector<double>(n), amplitude_noisy = big_vector<double>(n, nan),
       width_s = big_vector<double>(n);
  in_parallel(threads, [&](unsigned w) {
    for (std::size_t k = n * w / threads; k < n * (w + 1) / threads; ++k) {
      const auto& transit = transits[k];
      t_s[k] = transit.t_s;
      t_rx[k] = transit.t_s + light_time(transit.t_s);
      polar_deg[k] = transit.polar / degree;
      width_s[k] = transit.width_s;
      if (transit.star == no_star) {
        bsn[k] = 0;
        mag[k] = ra_deg[k] = de_deg[k] = amplitude_true[k] = nan;
        name[k] = "false pulse";
        continue;
      }
      const auto row = stars[transit.star].row;
      name[k] = names[row];
      bsn[k] = numbers[row];
      mag[k] = V[row];
      ra_deg[k] = ra[row];
      de_deg[k] = de[row];
      amplitude_true[k] = stars[transit.star].area;
    }
  });

  StarSimulation out;
  out.simulated = true;
  out.transits = n - false_pulses.size();
  out.false_pulses = false_pulses.size();
  {
    Random random(sensor.seed, Purpose::pulse_list);
    const double floor_sigma =
        physics::pulse_area(sensor.zero_point, sensor.area_noise_floor_V_mag);
    const double false_area = physics::pulse_area(sensor.zero_point, sensor.limiting_magnitude);
    // The ground station lists positive areas: a draw at or below zero is drawn again.
    const auto noisy_area = [&](double area) {
      for (int attempt = 0; attempt < 1000; ++attempt) {
        const double value = area * (1 + sensor.area_noise_fraction * random.gaussian()) +
                             floor_sigma * random.gaussian();
        if (value > 0) return value;
      }
      return area;
    };
    std::vector<std::pair<double, double>> listed;  // t_rx_s, amplitude
    for (std::size_t k = 0; k < n; ++k) {
      const bool is_false = transits[k].star == no_star;
      if (!is_false && !(mag[k] <= sensor.limiting_magnitude)) continue;
      if (!is_false && sensor.missed_fraction > 0 && random.uniform() < sensor.missed_fraction) {
        ++out.missed;
        continue;
      }
      t_rx_noisy[k] = t_rx[k] + sensor.timing_jitter_s * random.gaussian();
      amplitude_noisy[k] = noisy_area(is_false ? false_area : amplitude_true[k]);
      listed.emplace_back(t_rx_noisy[k], amplitude_noisy[k]);
    }
    // A ground station's list is in time order (the jitter may swap two close transits).
    std::sort(listed.begin(), listed.end());
    std::vector<double> list_t(listed.size()), list_amplitude(listed.size());
    for (std::size_t i = 0; i < listed.size(); ++i)
      std::tie(list_t[i], list_amplitude[i]) = listed[i];
    out.listed = listed.size();
    out.pulses = std::make_shared<StarPulses>();
    out.pulses->set(StarPulses::t_rx_s, std::move(list_t));
    out.pulses->set(StarPulses::amplitude, std::move(list_amplitude));
    out.pulses->metadata["source"] = scenario.file.string();
  }

  // The raw stream: background and white noise block by block (each block its own random
  // stream), the boxcar pulses of the stars to the raw limit in time order, then the spikes.
  const auto stream_start = std::chrono::steady_clock::now();
  std::size_t background_knots = 0;
  if (sensor.raw_stream) {
    const double fs = sensor.sample_rate_Hz;
    const auto samples_total = static_cast<std::size_t>(std::llround((t_end - t_begin) * fs));
    auto samples = big_vector<float>(samples_total);
    const Background background(sensor, t_begin, t_end);
    background_knots = background.knots();
    double widest = 0;
    for (std::size_t k = 0; k < n; ++k)
      if (transits[k].star != no_star) widest = std::max(widest, width_s[k]);
    constexpr std::size_t block = 1 << 16;
    const std::size_t blocks = (samples_total + block - 1) / block;
    std::atomic<std::size_t> next{0};
    in_parallel(threads, [&](unsigned) {
      for (std::size_t b; (b = next.fetch_add(1)) < blocks && !context.stop_requested();) {
        const std::size_t first = b * block, count = std::min(block, samples_total - first);
        const std::span<float> part(samples.data() + first, count);
        Random random(sensor.seed, Purpose::white_noise, b);
        const double block_t0 = t_begin + static_cast<double>(first) / fs;
        background.fill(block_t0 + 0.5 / fs, 1 / fs, part);
        for (auto& sample : part)
          sample = static_cast<float>(sample + sensor.white_noise * random.gaussian());
        const double block_t1 = block_t0 + static_cast<double>(count) / fs;
        auto k = static_cast<std::size_t>(
            std::lower_bound(t_s.begin(), t_s.end(), block_t0 - widest) - t_s.begin());
        for (; k < n && t_s[k] < block_t1 + widest; ++k) {
          if (transits[k].star == no_star || !(mag[k] <= sensor.raw_faintest_V_mag)) continue;
          physics::add_boxcar_pulse(part, block_t0, fs, t_s[k], width_s[k], amplitude_true[k]);
        }
      }
    });
    context.throw_if_stopped();
    Random random(sensor.seed, Purpose::spikes);
    if (sensor.spike_rate_per_s > 0)
      for (double t = t_begin + random.exponential(sensor.spike_rate_per_s); t < t_end;
           t += random.exponential(sensor.spike_rate_per_s)) {
        const auto i = static_cast<std::size_t>((t - t_begin) * fs);
        if (i >= samples_total) break;
        samples[i] += static_cast<float>(
            random.uniform(sensor.spike_amplitude_min, sensor.spike_amplitude_max));
        ++out.spikes;
      }
    out.detector = DetectorStream::from_samples(std::move(samples), fs, t_begin);
  } else {
    out.detector = std::make_shared<DetectorStream>();
  }
  const double stream_seconds = seconds_since(stream_start);

  auto truth = std::make_shared<TruthStars>();
  truth->set(TruthStars::bsn, std::move(bsn));
  truth->set(TruthStars::name, std::move(name));
  truth->set(TruthStars::mag, std::move(mag));
  truth->set(TruthStars::ra_deg, std::move(ra_deg));
  truth->set(TruthStars::de_deg, std::move(de_deg));
  truth->set(TruthStars::t_s, std::move(t_s));
  truth->set(TruthStars::t_rx_s, std::move(t_rx));
  truth->set(TruthStars::t_rx_noisy_s, std::move(t_rx_noisy));
  truth->set(TruthStars::polar_deg, std::move(polar_deg));
  truth->set(TruthStars::amplitude_true, std::move(amplitude_true));
  truth->set(TruthStars::amplitude_noisy, std::move(amplitude_noisy));
  truth->set(TruthStars::width_s, std::move(width_s));
  truth->metadata["scenario"] = scenario.file.string();
  truth->metadata["faintest_V_mag"] = fmt::format("{}", truth_limit);
  out.truth = truth;

  out.truth_params_yaml = fmt::format(
      "star_sensor:\n  seed: {}\n  stars_simulated: {}\n  truth_faintest_V_mag: {}\n"
      "  transits: {}\n  listed_pulses: {}\n  missed_pulses: {}\n  false_pulses: {}\n"
      "  raw_samples: {}\n  spikes: {}\n  background_knots: {}\n",
      sensor.seed, stars.size(), truth_limit, out.transits, out.listed, out.missed,
      out.false_pulses, out.detector->samples().size(), out.spikes, background_knots);
  context.info(
      "star sensor: {} stars to V {}, {} transits in {:.0f}-{:.0f} s ({:.3f} s on {} threads), "
      "{} listed to V {} ({} missed, {} false), raw stream {} samples with {} spikes ({:.3f} s); "
      "{:.3f} s in all",
      stars.size(), truth_limit, out.transits, t_begin, t_end, transit_seconds, threads, out.listed,
      sensor.limiting_magnitude, out.missed, out.false_pulses, out.detector->samples().size(),
      out.spikes, stream_seconds, seconds_since(start));
  return out;
}

void write_star_files(const StarSimulation& stars,
                      const fs::path& folder,
                      const std::string& header) {
  const unsigned threads = 2;
  write_file_atomically(folder / "star_pulses.csv", [&](std::ostream& out) {
    out << header;
    write_table_fast(out, *stars.pulses, threads);
  });
  write_file_atomically(folder / "truth_stars.csv", [&](std::ostream& out) {
    out << header;
    write_table_fast(out, *stars.truth, threads);
  });
  if (!stars.detector->empty()) {
    const auto samples = stars.detector->samples();
    write_file_atomically(folder / "star_detector.f32", [&](std::ostream& out) {
      out.write(reinterpret_cast<const char*>(samples.data()),
                static_cast<std::streamsize>(samples.size_bytes()));
    });
  }
}

}  // namespace larmor::simulation
