// simulation.flight's star sensor (physics.md sec. 5.1, formats.md): the truth transits
// against the attitude's matrices and an independent light-time computation, the pulse list
// against the truth, the raw stream's pulses, noise, background and spikes statistically, the
// flight folder's star files, determinism, the scenario's star_sensor errors and overrides,
// and the empty products of a flight without a star sensor. Most checks run on a 10 s star
// window; one test runs the 1978 scenario's whole 450 s.

#include <gtest/gtest.h>
#include <unistd.h>

#include <GeographicLib/Geocentric.hpp>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>

#include "harness.hpp"
#include "larmor/csv.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/geo/celestial.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/star_sensor.hpp"
#include "larmor/units.hpp"

using namespace larmor;
namespace fs = std::filesystem;

namespace {

using units::degree;

const fs::path kScenarios = fs::path(LARMOR_SOURCE_DIR) / "pipelines" / "scenarios";
const fs::path k1978 = kScenarios / "poker-flat-1978.yaml";

fs::path temporary(const std::string& name) {
  const auto dir =
      fs::temp_directory_path() / ("larmor-test-stars-" + std::to_string(::getpid())) / name;
  fs::create_directories(dir.parent_path());
  return dir;
}

// The test process's temporary folder goes when the process ends.
class RemoveTemporaries : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(temporary("x").parent_path(), ignored);
  }
};
const auto* const remove_temporaries = ::testing::AddGlobalTestEnvironment(new RemoveTemporaries);

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A copy of a scenario with text substitutions (each must be found).
fs::path edited(const fs::path& source,
                const std::string& name,
                const std::vector<std::pair<std::string, std::string>>& edits) {
  std::string text = read_text(source);
  for (const auto& [from, to] : edits) {
    const auto at = text.find(from);
    if (at == std::string::npos) throw std::logic_error("edit not found: " + from);
    text.replace(at, from.size(), to);
  }
  const auto file = temporary(name + ".yaml");
  std::ofstream(file) << text;
  return file;
}

// The 1978 scenario with a 15 s magnetometer window and a 10 s star window (200-210 s).
fs::path short_1978(const std::string& name,
                    std::vector<std::pair<std::string, std::string>> edits = {}) {
  edits.insert(edits.begin(), {{"data_window_rx_s: [70, 520]", "data_window_rx_s: [198, 213]"},
                               {"    - { start_rx_s: 419, duration_spins: 1.5 }\n", ""},
                               {"window_s: [70, 520]", "window_s: [200, 210]"}});
  return edited(k1978, name, edits);
}

const std::shared_ptr<const Product>& catalogue() {
  static const auto stars = [] {
    harness::RecordingContext context;
    return harness::run_stage("starsensor.catalogue", {}, {}, context).at("catalogue");
  }();
  return stars;
}

const std::shared_ptr<const Product>& igrf() {
  static const auto model = [] {
    harness::RecordingContext context;
    return harness::run_stage("fieldmodels.igrf", {}, {}, context).at("model");
  }();
  return model;
}

struct Flight {
  harness::Products out;
  std::string log;
};

Flight simulate(const fs::path& scenario,
                std::map<std::string, std::string> params = {},
                std::shared_ptr<const Product> stars = catalogue()) {
  harness::RecordingContext context;
  params["scenario"] = scenario.string();
  harness::Products inputs{{"field", igrf()}};
  if (stars) inputs["catalogue"] = stars;
  Flight f;
  f.out = harness::run_stage("simulation.flight", params, inputs, context);
  f.log = context.text();
  return f;
}

template <class T>
const T& get(const Flight& f, const std::string& name) {
  return harness::product<T>(f.out, name);
}

// The short 1978 flight, once per test process.
const Flight& short_flight() {
  static const Flight f = simulate(short_1978("short"));
  return f;
}

// The 1978 attitude of the scenario (physics.md sec. 5), by the SDK's matrices.
physics::ConingAttitude attitude_1978() {
  return physics::star_sensor_attitude_1978();
}

std::vector<std::string> column_names(const Table& table) {
  std::vector<std::string> names;
  for (const auto& c : table.columns()) names.push_back(c.name);
  return names;
}

double mean(const std::vector<double>& v) {
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}
double standard_deviation(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

// Equal columns, NaN cells equal to NaN cells (bit for bit).
bool same_values(const Column& a, const Column& b) {
  if (const auto* x = std::get_if<std::vector<double>>(&a.data)) {
    const auto* y = std::get_if<std::vector<double>>(&b.data);
    return y != nullptr && x->size() == y->size() &&
           std::memcmp(x->data(), y->data(), x->size() * sizeof(double)) == 0;
  }
  return a.data == b.data;
}

}  // namespace

// --- Truth ---------------------------------------------------------------------------------

TEST(StarSimulation, ProductsHaveTheFormatsColumnsAndFlightYamlTheSensor) {
  const auto& f = short_flight();
  const auto& pulses = get<StarPulses>(f, "star_pulses");
  EXPECT_EQ(column_names(pulses), (std::vector<std::string>{"t_rx_s", "amplitude"}))
      << "a ground station's list: nothing the reduction could lean on";
  const auto& truth = get<TruthStars>(f, "truth_stars");
  EXPECT_EQ(column_names(truth),
            (std::vector<std::string>{"bsn", "name", "mag", "ra_deg", "de_deg", "t_s", "t_rx_s",
                                      "t_rx_noisy_s", "polar_deg", "amplitude_true",
                                      "amplitude_noisy", "width_s"}));
  const auto& meta = get<FlightMeta>(f, "meta");
  ASSERT_TRUE(meta.star_sensor.has_value());
  EXPECT_EQ(meta.star_sensor->eta_deg, 45);
  EXPECT_EQ(meta.star_sensor->fov_deg, 30);
  EXPECT_EQ(meta.star_sensor->slit_width_deg, 0.1);
  EXPECT_EQ(meta.star_sensor->sample_rate_Hz, 50000);
  EXPECT_EQ(meta.star_sensor->t0_s, 200);
  EXPECT_EQ(meta.star_sensor->limiting_magnitude, 5.0);
  const auto& stream = get<DetectorStream>(f, "detector");
  EXPECT_EQ(stream.samples().size(), 500000u);
  EXPECT_EQ(stream.t0_s(), 200);
  EXPECT_EQ(stream.sample_rate_Hz(), 50000);
  // About 1.8 M transits in 450 s: some 41,000 in 10 s.
  EXPECT_GT(truth.rows(), 38000u);
  EXPECT_LT(truth.rows(), 44000u);
}

TEST(StarSimulation, TruthTransitsCrossTheSlitUnderTheAttitudeMatrices) {
  const auto& truth = get<TruthStars>(short_flight(), "truth_stars");
  const auto& cat = harness::product<StarCatalogue>({{"c", catalogue()}}, "c");
  std::map<std::int64_t, std::size_t> row_of;
  for (std::size_t i = 0; i < cat.rows(); ++i) row_of[cat[StarCatalogue::bsn][i]] = i;
  const auto a = attitude_1978();
  const auto sensor = physics::slit_sensor_1978();
  const auto t = truth[TruthStars::t_s];
  ASSERT_TRUE(std::is_sorted(t.begin(), t.end()));
  double worst_s = 0;
  for (std::size_t k = 0; k < truth.rows(); k += 37) {
    const auto row = row_of.at(truth[TruthStars::bsn][k]);
    EXPECT_EQ(truth[TruthStars::mag][k], cat[StarCatalogue::V_mag][row]);
    EXPECT_EQ(truth[TruthStars::name][k], cat[StarCatalogue::name][row]);
    const Eigen::Vector3d star = geo::unit_vector(
        {truth[TruthStars::ra_deg][k] * degree, truth[TruthStars::de_deg][k] * degree});
    const auto body_at = [&](double time) {
      return Eigen::Vector3d(a.body_to_inertial(time).transpose() * star);
    };
    const double dt = 1e-6;
    const double rate = (body_at(t[k] + dt).x() - body_at(t[k] - dt).x()) / (2 * dt);
    worst_s = std::max(worst_s, std::abs(body_at(t[k]).x() / rate));
    EXPECT_TRUE(sensor.sees(body_at(t[k])));
    EXPECT_NEAR(truth[TruthStars::polar_deg][k], std::acos(body_at(t[k]).z()) / degree, 1e-7);
    EXPECT_NEAR(truth[TruthStars::width_s][k], 0.1 * degree / std::abs(rate),
                1e-6 * truth[TruthStars::width_s][k]);
    EXPECT_NEAR(truth[TruthStars::amplitude_true][k],
                1e-3 * std::pow(10.0, -0.4 * truth[TruthStars::mag][k]), 1e-15);
  }
  EXPECT_LT(worst_s, 1e-10);
}

TEST(StarSimulation, ReceiverTimesAddTheLightTimeOfAnIndependentGeodesy) {
  // R from the trajectory rows (4-point Lagrange between the 1 Hz fixes) and GeographicLib's
  // own ECEF conversion: t_rx - t = R / c.
  const auto& f = short_flight();
  const auto& truth = get<TruthStars>(f, "truth_stars");
  const auto& track = get<Trajectory>(f, "trajectory");
  const auto& earth = GeographicLib::Geocentric::WGS84();
  double sx = 0, sy = 0, sz = 0;
  earth.Forward(65.12, -147.48, 200, sx, sy, sz);
  const auto ts = track[Trajectory::t_s];
  const auto interpolate = [&](std::span<const double> v, double t) {
    const auto k = static_cast<std::size_t>(std::floor(t - ts[0]));
    const double u = t - ts[k];
    return -u * (u - 1) * (u - 2) / 6 * v[k - 1] + (u + 1) * (u - 1) * (u - 2) / 2 * v[k] -
           (u + 1) * u * (u - 2) / 2 * v[k + 1] + (u + 1) * u * (u - 1) / 6 * v[k + 2];
  };
  double worst = 0;
  for (std::size_t k = 0; k < truth.rows(); k += 101) {
    const double t = truth[TruthStars::t_s][k];
    double x = 0, y = 0, z = 0;
    earth.Forward(interpolate(track[Trajectory::lat_deg], t),
                  interpolate(track[Trajectory::lon_deg], t),
                  interpolate(track[Trajectory::height_m], t), x, y, z);
    const double light_time = std::hypot(x - sx, y - sy, z - sz) / 299792458.0;
    worst = std::max(worst, std::abs(truth[TruthStars::t_rx_s][k] - t - light_time));
    EXPECT_GT(light_time, 5e-4);  // ~150-300 km away
  }
  EXPECT_LT(worst, 1e-10);
}

// --- The pulse list ------------------------------------------------------------------------

TEST(StarSimulation, PulseListHoldsExactlyTheTransitsToTheLimitingMagnitude) {
  const auto& f = short_flight();
  const auto& truth = get<TruthStars>(f, "truth_stars");
  const auto& pulses = get<StarPulses>(f, "star_pulses");
  std::vector<std::pair<double, double>> expected;
  std::vector<double> timing, area;
  for (std::size_t k = 0; k < truth.rows(); ++k) {
    const bool listed = truth[TruthStars::mag][k] <= 5.0;
    EXPECT_EQ(std::isnan(truth[TruthStars::t_rx_noisy_s][k]), !listed);
    EXPECT_EQ(std::isnan(truth[TruthStars::amplitude_noisy][k]), !listed);
    if (!listed) continue;
    expected.emplace_back(truth[TruthStars::t_rx_noisy_s][k],
                          truth[TruthStars::amplitude_noisy][k]);
    timing.push_back((truth[TruthStars::t_rx_noisy_s][k] - truth[TruthStars::t_rx_s][k]) / 2e-5);
    const double a = truth[TruthStars::amplitude_true][k];
    // Bright stars only: the redraw of non-positive areas does not touch them.
    if (truth[TruthStars::mag][k] < 4)
      area.push_back((truth[TruthStars::amplitude_noisy][k] - a) /
                     std::hypot(0.05 * a, 1e-3 * std::pow(10.0, -0.4 * 5.5)));
  }
  std::sort(expected.begin(), expected.end());
  ASSERT_EQ(pulses.rows(), expected.size());
  EXPECT_GT(pulses.rows(), 7000u);
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(pulses[StarPulses::t_rx_s][i], expected[i].first);
    EXPECT_EQ(pulses[StarPulses::amplitude][i], expected[i].second);
    EXPECT_GT(pulses[StarPulses::amplitude][i], 0);
  }
  // Jitter 2e-5 s and area noise of sec. 5.1: unit normal deviates (~7,500 and ~2,500).
  EXPECT_NEAR(mean(timing), 0, 0.05);
  EXPECT_NEAR(standard_deviation(timing), 1, 0.04);
  EXPECT_GT(area.size(), 1500u);
  EXPECT_NEAR(mean(area), 0, 0.08);
  EXPECT_NEAR(standard_deviation(area), 1, 0.06);
}

TEST(StarSimulation, MissedAndFalsePulsesAsTheScenarioSays) {
  const auto f =
      simulate(short_1978("missed-false", {{"false_pulses_per_s: 0", "false_pulses_per_s: 20"},
                                           {"missed_fraction: 0", "missed_fraction: 0.25"}}));
  const auto& truth = get<TruthStars>(f, "truth_stars");
  std::size_t bright = 0, listed = 0, false_pulses = 0;
  for (std::size_t k = 0; k < truth.rows(); ++k) {
    if (truth[TruthStars::bsn][k] == 0) {
      ++false_pulses;
      EXPECT_FALSE(std::isnan(truth[TruthStars::t_rx_noisy_s][k]));
      continue;
    }
    if (truth[TruthStars::mag][k] > 5.0) continue;
    ++bright;
    listed += std::isnan(truth[TruthStars::t_rx_noisy_s][k]) ? 0 : 1;
  }
  // 20 per second over 10 s: 200 +- 14; a quarter of the transits missed: binomial sigma ~38.
  EXPECT_NEAR(static_cast<double>(false_pulses), 200, 60);
  EXPECT_NEAR(static_cast<double>(listed) / static_cast<double>(bright), 0.75, 0.02);
  EXPECT_EQ(get<StarPulses>(f, "star_pulses").rows(), listed + false_pulses);
}

// --- The raw stream ------------------------------------------------------------------------

namespace {

// The stream minus the boxcar pulses of the truth's transits (recomputed with the forward
// model): what is left is background, white noise and spikes.
std::vector<double> residual_stream(const Flight& f) {
  const auto& stream = get<DetectorStream>(f, "detector");
  const auto& truth = get<TruthStars>(f, "truth_stars");
  std::vector<float> pulses(stream.samples().size(), 0.0f);
  for (std::size_t k = 0; k < truth.rows(); ++k)
    physics::add_boxcar_pulse(pulses, stream.t0_s(), stream.sample_rate_Hz(),
                              truth[TruthStars::t_s][k], truth[TruthStars::width_s][k],
                              truth[TruthStars::amplitude_true][k]);
  std::vector<double> rest(pulses.size());
  for (std::size_t i = 0; i < rest.size(); ++i) rest[i] = stream.samples()[i] - pulses[i];
  return rest;
}

}  // namespace

TEST(StarSimulation, StreamNoiseLevelAndSpikeRateAreTheScenarios) {
  // A constant background of 0.1 and 40 spikes per second, so both show plainly.
  const auto f =
      simulate(short_1978("noise", {{"background_range: [0, 0.2]", "background_range: [0.1, 0.1]"},
                                    {"spike_rate_per_s: 2", "spike_rate_per_s: 40"}}));
  const auto rest = residual_stream(f);
  std::vector<double> noise;
  std::size_t spikes = 0;
  for (double x : rest) {
    // Spikes are at least 0.3: 4 sigma of the noise away from 0.1 + 0.3 - 0.2.
    if (x > 0.3) {
      ++spikes;
      EXPECT_LT(x, 0.1 + 3 + 0.35);
    } else {
      noise.push_back(x);
    }
  }
  EXPECT_NEAR(mean(noise), 0.1, 3e-4);
  EXPECT_NEAR(standard_deviation(noise), 0.05, 5e-4);
  // Gaussian tails (below the mean, where no spike lands): P(z < -2) = 0.02275,
  // P(z < -3) = 1.35e-3, P(z < -4) = 3.17e-5 of 500,000 samples, within 4 sigma of Poisson.
  for (const auto& [z, p] : {std::pair{2.0, 0.02275}, {3.0, 1.35e-3}, {4.0, 3.17e-5}}) {
    const double expected = p * static_cast<double>(rest.size());
    const auto below = static_cast<double>(
        std::count_if(rest.begin(), rest.end(), [&](double x) { return x < 0.1 - z * 0.05; }));
    EXPECT_NEAR(below, expected, 4 * std::sqrt(expected) + 1) << "z < -" << z;
  }
  // Poisson: 400 +- 20 spikes in 10 s (a few fall below 0.3 with the noise: < 1 %).
  EXPECT_NEAR(static_cast<double>(spikes), 400, 70);
  // The spike amplitudes are uniform in 0.3-3: half of them above 1.65.
  std::size_t high = 0;
  for (double x : rest) high += x - 0.1 > 1.65 ? 1 : 0;
  EXPECT_NEAR(static_cast<double>(high) / static_cast<double>(spikes), 0.5, 0.1);
}

TEST(StarSimulation, BackgroundWandersWithinItsRangeOnItsTimeScale) {
  // 150 s of stream with no stars and no spikes (a catalogue of one star far from the band).
  const auto catalogue_file = temporary("one-star.txt");
  std::ofstream(catalogue_file) << "-89.0 1.0 3.0 \"sigma Oct\" 7228 0 0\n";
  harness::RecordingContext context;
  const auto one_star =
      harness::run_stage("starsensor.catalogue", {{"path", catalogue_file.string()}}, {}, context)
          .at("catalogue");
  const auto f = simulate(edited(k1978, "background",
                                 {{"data_window_rx_s: [70, 520]", "data_window_rx_s: [198, 213]"},
                                  {"    - { start_rx_s: 419, duration_spins: 1.5 }\n", ""},
                                  {"window_s: [70, 520]", "window_s: [100, 250]"},
                                  {"spike_rate_per_s: 2", "spike_rate_per_s: 0"},
                                  {"sample_rate_Hz: 50000", "sample_rate_Hz: 2000"}}),
                          {}, one_star);
  EXPECT_EQ(get<TruthStars>(f, "truth_stars").rows(), 0u);
  const auto samples = get<DetectorStream>(f, "detector").samples();
  ASSERT_EQ(samples.size(), 300000u);
  // Means over 1 s (2000 samples: noise 0.05 / 45): within [0, 0.2], and moving by more than
  // noise over 150 s but little within a second.
  std::vector<double> level;
  for (std::size_t i = 0; i + 2000 <= samples.size(); i += 2000)
    level.push_back(std::accumulate(samples.begin() + i, samples.begin() + i + 2000, 0.0) / 2000);
  const auto [low, high] = std::minmax_element(level.begin(), level.end());
  EXPECT_GT(*low, -0.005);
  EXPECT_LT(*high, 0.205);
  EXPECT_GT(*high - *low, 0.03);
  double largest_step = 0;
  for (std::size_t i = 1; i < level.size(); ++i)
    largest_step = std::max(largest_step, std::abs(level[i] - level[i - 1]));
  // A smooth step of at most 0.2 over at least 10 s moves at most 0.03 per second (plus noise).
  EXPECT_LT(largest_step, 0.03 + 0.01);
}

TEST(StarSimulation, SameSeedSameStreamWhateverTheThreadsOtherSeedOther) {
  const auto scenario = short_1978("threads");
  const auto one = simulate(scenario, {{"threads", "1"}});
  const auto three = simulate(scenario, {{"threads", "3"}});
  const auto& a = get<DetectorStream>(one, "detector").samples();
  const auto& b = get<DetectorStream>(three, "detector").samples();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size_bytes()), 0);
  for (const char* name : {"star_pulses", "truth_stars"}) {
    const auto& x = get<Table>(one, name);
    const auto& y = get<Table>(three, name);
    ASSERT_EQ(x.columns().size(), y.columns().size());
    for (std::size_t c = 0; c < x.columns().size(); ++c)
      EXPECT_TRUE(same_values(x.columns()[c], y.columns()[c]))
          << name << " " << x.columns()[c].name;
  }
  const auto other = simulate(scenario, {{"seed", "77"}});
  const auto& c = get<DetectorStream>(other, "detector").samples();
  EXPECT_NE(std::memcmp(a.data(), c.data(), a.size_bytes()), 0);
  EXPECT_TRUE(get<TruthStars>(other, "truth_stars")[TruthStars::t_s].size() ==
              get<TruthStars>(one, "truth_stars")[TruthStars::t_s].size())
      << "the seed moves the noise, not the transits";
  EXPECT_NE(get<StarPulses>(other, "star_pulses")[StarPulses::t_rx_s][0],
            get<StarPulses>(one, "star_pulses")[StarPulses::t_rx_s][0]);
}

// --- Without a star sensor -----------------------------------------------------------------

TEST(StarSimulation, NoStarSensorGivesEmptyProductsAndTheSameMagnetometer) {
  // The same scenario without its star_sensor block (and without a catalogue).
  std::string text = read_text(short_1978("with-stars"));
  const auto begin = text.find("\nstar_sensor:");
  const auto end = text.find("\n# field_step_s", begin);
  ASSERT_NE(begin, std::string::npos);
  ASSERT_NE(end, std::string::npos);
  text.erase(begin, end - begin);
  const auto file = temporary("no-stars.yaml");
  std::ofstream(file) << text;
  const auto none = simulate(file, {}, nullptr);
  const auto& pulses = get<StarPulses>(none, "star_pulses");
  EXPECT_EQ(pulses.rows(), 0u);
  EXPECT_EQ(column_names(pulses), (std::vector<std::string>{"t_rx_s", "amplitude"}));
  const auto& truth = get<TruthStars>(none, "truth_stars");
  EXPECT_EQ(truth.rows(), 0u);
  EXPECT_EQ(truth.columns().size(), 12u);
  EXPECT_EQ(truth.metadata.at("truth"), "none");
  EXPECT_TRUE(get<DetectorStream>(none, "detector").empty());
  EXPECT_FALSE(get<FlightMeta>(none, "meta").star_sensor.has_value());
  // The magnetometer's counts do not depend on the star sensor.
  const auto& x = get<SpinCounts>(none, "spins");
  const auto& y = get<SpinCounts>(short_flight(), "spins");
  ASSERT_EQ(x.columns().size(), y.columns().size());
  for (std::size_t c = 0; c < x.columns().size(); ++c)
    EXPECT_TRUE(x.columns()[c].data == y.columns()[c].data) << x.columns()[c].name;
}

TEST(StarSimulation, AStarSensorWithoutACatalogueIsAClearError) {
  try {
    simulate(short_1978("no-catalogue"), {}, nullptr);
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("connect a starsensor.catalogue"), std::string::npos)
        << e.what();
  }
}

// --- The flight folder ---------------------------------------------------------------------

TEST(StarSimulation, FolderHoldsTheStarFilesAsTheProducts) {
  const auto folder = temporary("folder");
  const auto f = simulate(short_1978("folder-scenario"), {{"output_folder", folder.string()}});
  for (const char* file : {"star_pulses.csv", "truth_stars.csv", "star_detector.f32"})
    EXPECT_TRUE(fs::exists(folder / file)) << file;
  // star_detector.f32: the samples, byte for byte (little-endian float32).
  const auto& stream = get<DetectorStream>(f, "detector");
  ASSERT_EQ(fs::file_size(folder / "star_detector.f32"), stream.samples().size_bytes());
  std::ifstream raw(folder / "star_detector.f32", std::ios::binary);
  std::vector<float> back(stream.samples().size());
  raw.read(reinterpret_cast<char*>(back.data()),
           static_cast<std::streamsize>(stream.samples().size_bytes()));
  EXPECT_EQ(std::memcmp(back.data(), stream.samples().data(), stream.samples().size_bytes()), 0);
  // The CSV files read back to exactly the products' numbers.
  for (const auto& [file, name] :
       {std::pair{"star_pulses.csv", "star_pulses"}, std::pair{"truth_stars.csv", "truth_stars"}}) {
    const auto csv = read_csv(folder / file);
    const auto& table = get<Table>(f, name);
    ASSERT_EQ(csv.header, column_names(table)) << file;
    ASSERT_EQ(csv.rows.size(), table.rows()) << file;
    for (std::size_t r = 0; r < table.rows(); r += 97)
      for (std::size_t c = 0; c < table.columns().size(); ++c) {
        const auto& column = table.columns()[c];
        const auto& field = csv.rows[r].fields[c];
        if (const auto* reals = std::get_if<std::vector<double>>(&column.data)) {
          if (std::isnan((*reals)[r]))
            EXPECT_EQ(field, "");
          else
            EXPECT_EQ(parse_csv_double(field).value(), (*reals)[r]) << file << " " << column.name;
        } else if (const auto* integers = std::get_if<std::vector<std::int64_t>>(&column.data)) {
          EXPECT_EQ(parse_csv_integer(field).value(), (*integers)[r]);
        } else {
          EXPECT_EQ(field, std::get<std::vector<std::string>>(column.data)[r]);
        }
      }
  }
  const auto flight_yaml = read_text(folder / "flight.yaml");
  EXPECT_NE(flight_yaml.find("star_sensor:\n  eta_deg: 45\n  fov_deg: 30\n  slit_width_deg: 0.1\n"
                             "  sample_rate_Hz: 50000\n  t0_s: 200\n  limiting_magnitude: 5\n"),
            std::string::npos)
      << flight_yaml;
  EXPECT_NE(read_text(folder / "truth_params.yaml").find("star_sensor:\n  seed: 19780309\n"),
            std::string::npos);
}

TEST(StarSimulation, ListOnlyScenarioWritesNoStreamAndTruthToLimitPlusHalf) {
  const auto folder = temporary("list-only");
  const auto f = simulate(short_1978("list-only-scenario", {{"write: true", "write: false"}}),
                          {{"output_folder", folder.string()}});
  EXPECT_TRUE(get<DetectorStream>(f, "detector").empty());
  EXPECT_FALSE(fs::exists(folder / "star_detector.f32"));
  const auto& truth = get<TruthStars>(f, "truth_stars");
  const auto mags = truth[TruthStars::mag];
  EXPECT_LE(*std::max_element(mags.begin(), mags.end()), 5.5);
  EXPECT_GT(*std::max_element(mags.begin(), mags.end()), 5.4);
  EXPECT_EQ(get<StarPulses>(f, "star_pulses").rows(),
            get<StarPulses>(short_flight(), "star_pulses").rows());
}

// --- The scenario ---------------------------------------------------------------------------

TEST(StarScenario, MissingUnknownAndBadKeysNameFileLineAndTheKey) {
  struct Case {
    std::string from, to, needle, expect;
  };
  const std::vector<Case> cases{
      // A missing key: the error is at its map (yaml-cpp marks a map at its first key).
      {"    white_noise: 0.05\n", "", "    write: true",
       "missing required number 'star_sensor.raw_stream.white_noise'"},
      {"  seed: 19780309", "  seed: 19780309\n  colour: red", "colour",
       "unknown key 'star_sensor.colour'"},
      {"    timing_jitter_s: 2.0e-5", "    timing_jitter_s: -1", "timing_jitter_s",
       "'star_sensor.pulse_list.timing_jitter_s' = -1 is out of range"},
      {"window_s: [70, 520]", "window_s: [520, 70]", "window_s", "expected 0 <= low <= high"},
      {"    write: true", "    write: maybe",
       "write:", "'star_sensor.raw_stream.write' must be true or false"},
      {"    spike_amplitude_range: [0.3, 3]", "    spike_amplitude_range: 3",
       "spike_amplitude_range", "must be a list [low, high]"},
      {"  pulse_list:\n", "  pulse_listing:\n", "pulse_listing",
       "unknown key 'star_sensor.pulse_listing'"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto& c = cases[i];
    const auto file = edited(k1978, "bad-star-key-" + std::to_string(i), {{c.from, c.to}});
    int line = 0;
    {
      std::istringstream lines(read_text(file));
      int n = 0;
      for (std::string text; std::getline(lines, text);) {
        ++n;
        const auto first = text.find_first_not_of(' ');
        if (text.find(c.needle) != std::string::npos && first != std::string::npos &&
            text[first] != '#') {
          line = n;
          break;
        }
      }
    }
    harness::RecordingContext context;
    try {
      harness::run_stage("simulation.trajectory", {{"scenario", file.string()}}, {}, context);
      ADD_FAILURE() << "expected an error for " << c.to;
    } catch (const DataError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(fmt::format("{}:{}:", file.string(), line)), std::string::npos)
          << message;
      EXPECT_NE(message.find(c.expect), std::string::npos) << message;
    }
  }
}

TEST(StarScenario, LaunchOverrideTurnsCWithTheEarthAndMustMatchTheTrajectoryStage) {
  const auto scenario = short_1978("launch");
  harness::RecordingContext context;
  const std::map<std::string, std::string> later{{"scenario", scenario.string()},
                                                 {"launch_utc", "1978-03-09T14:13:10Z"}};
  const auto track = harness::run_stage("simulation.trajectory", later, {}, context);
  EXPECT_EQ(harness::product<FlightMeta>(track, "meta").launch_utc, "1978-03-09T14:13:10Z");
  const auto f = harness::run_stage("simulation.flight", later,
                                    {{"field", igrf()},
                                     {"catalogue", catalogue()},
                                     {"flight", track.at("meta")},
                                     {"trajectory", track.at("trajectory")}},
                                    context);
  // Six hours later the Earth has turned by 6 h of sidereal time, 90.246 deg: so has C.
  const auto& quantities = harness::product<Table>(f, "quantities");
  const auto& base = harness::product<Table>(short_flight().out, "quantities");
  const auto ra_of = [](const Table& q) {
    const auto names = q.strings("quantity");
    for (std::size_t i = 0; i < q.rows(); ++i)
      if (names[i] == "RA_C") return q.doubles("value")[i];
    return std::nan("");
  };
  EXPECT_NEAR(std::remainder(ra_of(quantities) - ra_of(base), 360.0), 90.2464, 0.01);
  // Another sky: other stars cross the slit.
  EXPECT_NE(harness::product<TruthStars>(f, "truth_stars")[TruthStars::bsn][0],
            get<TruthStars>(short_flight(), "truth_stars")[TruthStars::bsn][0]);
  // A flight stage without the same override refuses the trajectory stage's meta.
  EXPECT_THROW(
      harness::run_stage(
          "simulation.flight", {{"scenario", scenario.string()}},
          {{"field", igrf()}, {"catalogue", catalogue()}, {"flight", track.at("meta")}}, context),
      DataError);
  // The same for the seed.
  const auto seeded = harness::run_stage(
      "simulation.trajectory", {{"scenario", scenario.string()}, {"seed", "5"}}, {}, context);
  EXPECT_THROW(
      harness::run_stage(
          "simulation.flight", {{"scenario", scenario.string()}},
          {{"field", igrf()}, {"catalogue", catalogue()}, {"flight", seeded.at("meta")}}, context),
      DataError);
}

TEST(StarScenario, FortChurchillScenarioHasItsOwnSkyAttitudeAndNoise) {
  const auto file = edited(kScenarios / "fort-churchill-rho3.yaml", "churchill-short",
                           {{"data_window_rx_s: [80, 420]", "data_window_rx_s: [150, 160]"},
                            {"    - { start_rx_s: 300, duration_spins: 1.0 }\n", ""},
                            {"window_s: [90, 400]", "window_s: [150, 155]"}});
  const auto f = simulate(file);
  const auto& truth = get<TruthStars>(f, "truth_stars");
  EXPECT_GT(truth.rows(), 8000u);
  // rho 3 deg: the polar angle of one star wanders by about +-3 deg over a coning period.
  std::map<std::int64_t, std::pair<double, double>> polar;  // min, max per star
  for (std::size_t k = 0; k < truth.rows(); ++k) {
    auto [it, fresh] = polar.try_emplace(truth[TruthStars::bsn][k], 1e9, -1e9);
    it->second.first = std::min(it->second.first, truth[TruthStars::polar_deg][k]);
    it->second.second = std::max(it->second.second, truth[TruthStars::polar_deg][k]);
  }
  double widest = 0;
  for (const auto& [bsn, range] : polar) widest = std::max(widest, range.second - range.first);
  EXPECT_GT(widest, 4.0);
  EXPECT_LT(widest, 6.5);
  // Twice the 1978 timing jitter.
  std::vector<double> jitter;
  for (std::size_t k = 0; k < truth.rows(); ++k)
    if (!std::isnan(truth[TruthStars::t_rx_noisy_s][k]))
      jitter.push_back(truth[TruthStars::t_rx_noisy_s][k] - truth[TruthStars::t_rx_s][k]);
  EXPECT_NEAR(standard_deviation(jitter), 4e-5, 4e-6);
  EXPECT_GT(get<SpinCounts>(f, "spins").rows(), 15u);
}

// --- The whole 1978 flight (the one test over the full window) --------------------------------

TEST(StarSimulation, The1978FlightHasAbout1_8MillionTransitsAndListsTheVBrighterThan5) {
  const auto f = simulate(k1978);
  const auto& truth = get<TruthStars>(f, "truth_stars");
  EXPECT_GT(truth.rows(), 1.75e6);
  EXPECT_LT(truth.rows(), 1.95e6);
  const auto t = truth[TruthStars::t_s];
  EXPECT_GE(*std::min_element(t.begin(), t.end()), 70);
  EXPECT_LE(*std::max_element(t.begin(), t.end()), 520);
  const auto mags = truth[TruthStars::mag];
  EXPECT_LE(*std::max_element(mags.begin(), mags.end()), 6.5);
  const auto listed = static_cast<std::size_t>(
      std::count_if(mags.begin(), mags.end(), [](double m) { return m <= 5.0; }));
  EXPECT_EQ(get<StarPulses>(f, "star_pulses").rows(), listed);
  EXPECT_EQ(get<DetectorStream>(f, "detector").samples().size(), 22500000u);
  EXPECT_EQ(get<DetectorStream>(f, "detector").non_finite_samples(), 0u);
}
