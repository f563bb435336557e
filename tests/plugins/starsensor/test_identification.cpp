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
  EXPECT_GT(run.scores.at("star_id_scored_transits_snr_min"), 100) << run.log;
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
