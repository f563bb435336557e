// starsensor.identify and starsensor.identification_scores: identification fractions against
// the truth of pulses made with the SDK's forward model (identification_generator.hpp), lost
// in space from 10 s, the magnetometer's prior, noise, no pulses, and bad rows.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <numeric>
#include <random>

#include "harness.hpp"
#include "identification_generator.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/flight/star_attitude.hpp"
namespace larmor {
void print_wrong(const StarIdentification& id, const TruthStars& truth, int most = 25);
}

namespace larmor {
namespace {

namespace fs = std::filesystem;
using testing_stars::deg;

std::shared_ptr<StarCatalogue> catalogue() {
  static const auto stars = testing_stars::catalogue_to_6_5();
  return stars;
}

struct Run {
  std::shared_ptr<const StarIdentification> identification;
  std::map<std::string, double> scores;  // quantity -> value (NaN undetermined)
  std::string log;
};

Run identify(const std::shared_ptr<const TimedStarPulses>& pulses,
             const std::shared_ptr<const TruthStars>& truth,
             harness::Products extra = {},
             std::map<std::string, std::string> params = {},
             double noise_sigma = 0.05) {
  harness::RecordingContext context;
  harness::Products inputs{
      {"pulses", pulses},
      {"catalogue", catalogue()},
      {"flight", testing_stars::flight_with_star_sensor(physics::slit_sensor_1978())}};
  for (auto& [k, v] : extra) inputs[k] = v;
  const auto out = harness::run_stage("starsensor.identify", params, inputs, context);
  Run run;
  run.identification =
      std::dynamic_pointer_cast<const StarIdentification>(out.at("identification"));
  run.log = context.text();
  if (truth) {
    harness::RecordingContext score_context;
    const auto scored = harness::run_stage(
        "starsensor.identification_scores", {{"noise_sigma", std::to_string(noise_sigma)}},
        {{"identification", run.identification}, {"truth_stars", truth}}, score_context);
    const auto& q = harness::product<Quantities>(scored, "quantities");
    for (std::size_t i = 0; i < q.rows(); ++i)
      run.scores[q.value(Quantities::quantity, i)] = q.value(Quantities::number, i);
    run.log += score_context.text();
  }
  return run;
}

std::string status_of(const StarIdentification& id) {
  return id.metadata.count("status") ? id.metadata.at("status") : "";
}

void expect_targets(const Run& run, double miss, double wrong) {
  EXPECT_EQ(status_of(*run.identification), star_status::identified) << run.log;
  const double correct = run.scores.at("star_id_correct_fraction_snr_min");
  const double wrong_fraction = run.scores.at("star_id_wrong_fraction_unblended");
  EXPECT_GE(correct, 1 - miss) << run.log;
  EXPECT_LE(wrong_fraction, wrong) << run.log;
  EXPECT_GT(run.scores.at("star_id_scored_transits_snr_min"), 50) << run.log;
}

bool have_catalogue() {
  return fs::exists(debian_bsc5_path);
}

TEST(StarIdentification, PulseList1978) {
  if (!have_catalogue()) GTEST_SKIP() << "xplanet is not installed";
  testing_stars::GeneratorOptions o;
  o.t_begin = 70;
  o.t_end = 100;
  const auto g = testing_stars::generate_pulses(*catalogue(), o);
  const auto run = identify(g.pulses, g.truth);

  expect_targets(run, 0.005, 0.001);
  const double A0 = std::stod(run.identification->metadata.at("A0"));
  EXPECT_NEAR(A0, 1e-3, 0.05e-3);
  const double period = std::stod(run.identification->metadata.at("spin_period_s"));
  EXPECT_NEAR(period, 360.0 / (847.97 + 44.32 - 4.6e-4 * (85 - 200)), 2e-4);
}

}  // namespace
}  // namespace larmor

namespace larmor {
namespace {

TEST(StarIdentification, RawDetections1978) {
  if (!have_catalogue()) GTEST_SKIP() << "xplanet is not installed";
  testing_stars::GeneratorOptions o;
  o.raw = true;
  o.t_begin = 200;
  o.t_end = 230;
  o.false_per_s = 0.5;
  o.seed = 7;
  const auto g = testing_stars::generate_pulses(*catalogue(), o);
  const auto run = identify(g.pulses, g.truth);
  std::cout << run.log << "\n";
  print_wrong(*run.identification, *g.truth);
  expect_targets(run, 0.005, 0.001);
}

TEST(StarIdentification, SecondFlightRawTwiceTheNoise) {
  if (!have_catalogue()) GTEST_SKIP() << "xplanet is not installed";
  testing_stars::GeneratorOptions o;
  o.attitude = testing_stars::second_flight_attitude();
  o.raw = true;
  o.noise_sigma = 0.1;
  o.t_begin = 100;
  o.t_end = 140;
  o.false_per_s = 0.5;
  o.seed = 11;
  const auto g = testing_stars::generate_pulses(*catalogue(), o);
  const auto run = identify(g.pulses, g.truth, {}, {}, 0.1);
  std::cout << run.log << "\n";
  print_wrong(*run.identification, *g.truth);
  expect_targets(run, 0.01, 0.002);
}

}  // namespace
}  // namespace larmor
namespace larmor {
void print_wrong(const StarIdentification& id, const TruthStars& truth, int most) {
  const auto tt = truth[TruthStars::t_s];
  const auto tb = truth[TruthStars::bsn];
  const auto tm = truth[TruthStars::mag];
  const auto tw = truth[TruthStars::width_s];
  const auto t = id[StarIdentification::t_s];
  const auto b = id[StarIdentification::bsn];
  const auto V = id[StarIdentification::V_mag];
  const auto a = id[StarIdentification::amplitude];
  const auto s = id[StarIdentification::sigma_t_s];
  int shown = 0;
  for (std::size_t i = 0; i < id.rows() && shown < most; ++i) {
    if (b[i] == 0) continue;
    long best = -1;
    for (std::size_t k = 0; k < truth.rows(); ++k)
      if (std::abs(tt[k] - t[i]) <= 0.5 * tw[k] && (best < 0 || tm[k] < tm[best])) best = (long)k;
    if (best >= 0 && tb[best] == b[i]) continue;
    bool blended = false;
    if (best >= 0)
      for (std::size_t k = 0; k < truth.rows(); ++k)
        if ((long)k != best && tb[k] != 0 && std::abs(tt[k] - tt[best]) < 0.5 * (tw[k] + tw[best]))
          blended = true;
    if (blended) continue;
    ++shown;
    std::printf("WRONG t %.6f amp %.3g (m %.2f) sig %.2g -> bsn %ld V %.2f | truth:", t[i], a[i],
                -2.5 * std::log10(a[i] / 1e-3), s[i], (long)b[i], V[i]);
    for (std::size_t k = 0; k < truth.rows(); ++k)
      if (std::abs(tt[k] - t[i]) < 4e-4)
        std::printf(" [bsn %ld V %.2f dt %.1e w %.1e]", (long)tb[k], tm[k], tt[k] - t[i], tw[k]);
    std::printf("\n");
  }
}
}  // namespace larmor

namespace larmor {
namespace {

// Lost in space from 10 s of data, at three times of the 1978 flight and of the second flight.
TEST(StarIdentification, LostInSpaceFrom10s) {
  if (!have_catalogue()) GTEST_SKIP() << "xplanet is not installed";
  for (const bool second : {false, true})
    for (const double t0 : {150.0, 480.0}) {
      testing_stars::GeneratorOptions o;
      o.t_begin = t0;
      o.t_end = t0 + 10;
      o.seed = static_cast<unsigned>(t0);
      if (second) {
        o.attitude = testing_stars::second_flight_attitude();
        o.raw = true;
        o.noise_sigma = 0.1;
        o.false_per_s = 0.1;
      }
      const auto g = testing_stars::generate_pulses(*catalogue(), o);
      const auto run = identify(g.pulses, g.truth, {}, {}, second ? 0.1 : 0.05);
      SCOPED_TRACE(testing::Message() << (second ? "second flight" : "1978") << " from " << t0);
      print_wrong(*run.identification, *g.truth);
      // 10 s hold 150-1500 scored transits: too few to resolve 0.1 %; the 30-40 s tests check
      // the fractions' targets.
      expect_targets(run, 0.01, 0.01);
    }
}

}  // namespace
}  // namespace larmor
