// starsensor.detect_pulses and starsensor.detection_scores on streams made by the SDK's
// forward model (simulated_stream.hpp): the 1978 sky through the slit with noise, a wandering
// background and spikes; pure noise; holes and truncation.

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "harness.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/stars.hpp"
#include "simulated_stream.hpp"

namespace larmor {
namespace {

namespace fs = std::filesystem;
using testing_stream::flight_1978;
using testing_stream::make_stream;
using testing_stream::StreamScenario;

double quantity(const Quantities& table, const std::string& name) {
  const auto names = table[Quantities::quantity];
  for (std::size_t i = 0; i < table.rows(); ++i)
    if (names[i] == name) return table.value(Quantities::number, i);
  ADD_FAILURE() << "no quantity " << name;
  return NAN;
}

struct Detected {
  harness::Products products;
  const TimedStarPulses& pulses() const {
    return harness::product<TimedStarPulses>(products, "pulses");
  }
  const Quantities& quantities() const {
    return harness::product<Quantities>(products, "quantities");
  }
};

Detected detect(std::shared_ptr<const DetectorStream> stream,
                harness::RecordingContext& context,
                const std::map<std::string, std::string>& params = {}) {
  return {harness::run_stage("starsensor.detect_pulses", params,
                             {{"detector", stream}, {"flight", flight_1978(stream->t0_s())}},
                             context)};
}

const StarCatalogue& catalogue() {
  static const auto stars = read_star_catalogue(debian_bsc5_path, 6.5);
  return *stars;
}

TEST(Detection, FindsTheBrightTransitsOfThe1978SkyWithHonestTiming) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const StreamScenario scenario{.t_begin_s = 70, .t_end_s = 85, .seed = 11};
  auto simulated = make_stream(scenario, &catalogue());
  const auto truth = simulated.truth;
  auto stream = DetectorStream::from_samples(std::move(simulated.samples), 50000, 70);
  harness::RecordingContext context;
  const auto detected = detect(stream, context);
  harness::RecordingContext scoring;
  const auto scores = harness::run_stage(
      "starsensor.detection_scores", {{"noise_per_sample", "0.05"}},
      {{"pulses", detected.products.at("pulses")}, {"truth_stars", truth}}, scoring);
  std::cout << context.text() << "\n" << scoring.text() << "\n";
  const auto& q = harness::product<Quantities>(scores, "quantities");
  // The target: 99 % of the unblended transits of expected SNR >= 8.
  EXPECT_GT(quantity(q, "transits_snr8_unblended"), 1000);
  EXPECT_GE(quantity(q, "detection_completeness_snr8"), 0.99);
  // The timing sigmas are honest: the pulls of those transits have unit width (the core, by
  // 1.4826 MAD), with few outliers (a faint neighbour below the blend rule pulls an edge).
  EXPECT_NEAR(quantity(q, "timing_pull_mad_width_snr8"), 1.0, 0.2);
  EXPECT_LT(quantity(q, "timing_pull_beyond_4_fraction_snr8"), 0.05);
  // Few false pulses (the setting is 0.1/s on white noise; the sky adds some from the sea of
  // faint stars, which the scoring rule counts as matched when one lies within half a width).
  EXPECT_LT(quantity(q, "false_pulses_per_s"), 1.0);
}

// Pure noise with the background wander and the spikes: detections come at the rate the
// threshold was set for. Three settings, so the derivation (Rice's up-crossing rate of the
// bank) is checked over a range of thresholds, not fitted to one.
TEST(Detection, FalseAlarmRateOnPureNoiseIsTheSetting) {
  const StreamScenario scenario{.t_begin_s = 70, .t_end_s = 130, .stars = false, .seed = 5};
  auto simulated = make_stream(scenario, nullptr);
  const auto spikes = simulated.spike_samples;
  auto stream = std::shared_ptr<const DetectorStream>(
      DetectorStream::from_samples(std::move(simulated.samples), 50000, 70));
  for (const double setting : {10.0, 1.0, 0.1}) {
    harness::RecordingContext context;
    // No clear pulses to narrow the bank on: the whole 1-5 rev/s bank is searched.
    const auto detected =
        detect(stream, context, {{"false_alarm_rate_per_s", std::to_string(setting)}});
    const double expected = setting * 60;
    const double count = quantity(detected.quantities(), "pulses_detected");
    std::cout << "setting " << setting << "/s: " << count << " detections in 60 s (expected "
              << expected << ")\n";
    // The formula counts widths continuously and the bank has them 20 % apart: the measured
    // rate is 0.6-0.8 of the setting (detect_pulses.cpp). Between 0.4 and 1.1 of it, within
    // three Poisson sigmas.
    EXPECT_LT(count, 1.1 * expected + 3 * std::sqrt(expected)) << setting;
    EXPECT_GT(count, 0.4 * expected - 3 * std::sqrt(expected)) << setting;
    if (setting == 10.0) {
      // No detection sits on a spike: they were all removed as spikes.
      const auto t = detected.pulses()[TimedStarPulses::t_s];
      std::size_t on_spikes = 0;
      for (const auto i : spikes) {
        const double t_spike = stream->time_of(static_cast<double>(i));
        for (const double td : t) on_spikes += std::abs(td - t_spike) < 2e-4 ? 1 : 0;
      }
      EXPECT_LE(on_spikes, 1u) << "of " << spikes.size() << " spikes";
      EXPECT_GE(quantity(detected.quantities(), "spikes_rejected"), 0.95 * spikes.size());
    }
  }
}

// Spikes of up to 60 sigma on a quiet stream: none becomes a pulse.
TEST(Detection, SingleSampleSpikesAreRejected) {
  StreamScenario scenario{.t_begin_s = 70, .t_end_s = 100, .stars = false, .seed = 9};
  scenario.spikes_per_s = 20;
  auto simulated = make_stream(scenario, nullptr);
  const auto spikes = simulated.spike_samples.size();
  auto stream = DetectorStream::from_samples(std::move(simulated.samples), 50000, 70);
  harness::RecordingContext context;
  const auto detected = detect(stream, context);
  EXPECT_GT(spikes, 500u);
  EXPECT_GE(quantity(detected.quantities(), "spikes_rejected"), 0.97 * spikes);
  // 0.1/s of noise over 30 s: a few at most, no spike among them.
  EXPECT_LE(quantity(detected.quantities(), "pulses_detected"), 10);
}

// NaN and inf holes are gaps: counted, never crossed by a detection, not fatal.
TEST(Detection, NanHolesAreCountedAndNoDetectionStraddlesThem) {
  if (!fs::exists(debian_bsc5_path)) GTEST_SKIP() << "xplanet is not installed";
  const StreamScenario scenario{.t_begin_s = 100, .t_end_s = 110, .seed = 3};
  auto simulated = make_stream(scenario, &catalogue());
  // Holes of 1 to 50 samples every 0.01 s, placed on the truth transits so they cut pulses.
  const auto t_true = (*simulated.truth)[TruthStars::t_s];
  std::size_t holes = 0;
  std::vector<bool> hole(simulated.samples.size(), false);
  for (std::size_t k = 0; k < t_true.size(); k += 40) {
    const auto centre = static_cast<std::size_t>((t_true[k] - 100) * 50000);
    const std::size_t length = 1 + k % 50;
    for (std::size_t i = centre; i < std::min(hole.size(), centre + length); ++i)
      if (!hole[i]) {
        simulated.samples[i] = (i % 3 == 0) ? INFINITY : NAN;
        hole[i] = true;
        ++holes;
      }
  }
  auto stream = DetectorStream::from_samples(std::move(simulated.samples), 50000, 100);
  EXPECT_EQ(stream->non_finite_samples(), holes);
  harness::RecordingContext context;
  const auto detected = detect(stream, context);
  EXPECT_EQ(quantity(detected.quantities(), "gap_samples"), static_cast<double>(holes));
  EXPECT_NE(context.text().find(fmt::format("{} NaN/inf samples", holes)), std::string::npos)
      << context.text();
  const auto& pulses = detected.pulses();
  EXPECT_GT(pulses.rows(), 1000u);
  const auto t = pulses[TimedStarPulses::t_s];
  const auto w = pulses[TimedStarPulses::width_s];
  for (std::size_t d = 0; d < pulses.rows(); ++d) {
    // The samples the pulse [t - w/2, t + w/2) touches.
    const auto first = static_cast<std::size_t>(std::floor((t[d] - w[d] / 2 - 100) * 50000 + 1e-6));
    const auto last =
        static_cast<std::size_t>(std::ceil((t[d] + w[d] / 2 - 100) * 50000 - 1e-6)) - 1;
    for (std::size_t i = first; i <= std::min(last, hole.size() - 1); ++i)
      ASSERT_FALSE(hole[i]) << "pulse at " << t[d] << " s straddles a gap";
  }
}

// A file whose size is not a multiple of 4: the whole samples are used, the rest counted.
TEST(Detection, TruncatedFileIsCountedNotFatal) {
  StreamScenario scenario{.t_begin_s = 70, .t_end_s = 72, .stars = false, .seed = 4};
  auto simulated = make_stream(scenario, nullptr);
  // One pulse of SNR ~50 so the truncated stream still has something to find.
  physics::add_boxcar_pulse(simulated.samples, 70, 50000, 71.0, 2e-4, 2e-4 * 0.8);
  const auto file = fs::path(testing::TempDir()) / "truncated_star_detector.f32";
  {
    std::ofstream out(file, std::ios::binary);
    out.write(reinterpret_cast<const char*>(simulated.samples.data()),
              static_cast<std::streamsize>(simulated.samples.size() * sizeof(float)));
    out.write("\x01\x02\x03", 3);
  }
  auto stream = DetectorStream::map_file(file, 50000, 70);
  EXPECT_EQ(stream->trailing_bytes(), 3u);
  EXPECT_EQ(stream->samples().size(), simulated.samples.size());
  harness::RecordingContext context;
  const auto detected = detect(stream, context);
  EXPECT_NE(context.text().find("3 trailing bytes"), std::string::npos) << context.text();
  const auto t = detected.pulses()[TimedStarPulses::t_s];
  ASSERT_GE(t.size(), 1u);
  EXPECT_EQ(std::count_if(t.begin(), t.end(), [](double v) { return std::abs(v - 71.0) < 1e-5; }),
            1);
}

TEST(Detection, AnEmptyStreamIsNoStarData) {
  harness::RecordingContext context;
  const auto detected = detect(std::make_shared<DetectorStream>(), context);
  EXPECT_EQ(detected.pulses().rows(), 0u);
  EXPECT_TRUE(detected.pulses().has(TimedStarPulses::t_s));
  EXPECT_NE(context.text().find("no star data"), std::string::npos);
  const auto& q = detected.quantities();
  EXPECT_EQ(q.value(Quantities::status, 0), "undetermined");
  // And the scores of no pulses against no truth are undetermined too.
  harness::RecordingContext scoring;
  const auto scores = harness::run_stage(
      "starsensor.detection_scores", {},
      {{"pulses", detected.products.at("pulses")}, {"truth_stars", std::make_shared<TruthStars>()}},
      scoring);
  EXPECT_NE(scoring.text().find("no star data"), std::string::npos);
  EXPECT_EQ(harness::product<Table>(scores, "bins").rows(), 0u);
}

TEST(Detection, AStreamWithoutTheStarSensorBlockIsAClearError) {
  auto stream = DetectorStream::from_samples(std::vector<float>(1000, 0.0f), 50000, 70);
  auto flight = flight_1978(70);
  flight->star_sensor.reset();
  harness::RecordingContext context;
  try {
    harness::run_stage("starsensor.detect_pulses", {}, {{"detector", stream}, {"flight", flight}},
                       context);
    FAIL() << "no error";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("star_sensor"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace larmor
