// starsensor.identify and starsensor.identification_scores: identification fractions against
// the truth of pulses made with the SDK's forward model (identification_generator.hpp), lost
// in space from 10 s, the magnetometer's prior, noise, no pulses, and bad rows.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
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
  // The scores' summary line, for the record (the numbers the report quotes).
  for (std::size_t a = 0, b; a < run.log.size(); a = b + 1) {
    b = std::min(run.log.find('\n', a), run.log.size());
    const auto line = run.log.substr(a, b - a);
    if (line.find("unblended, SNR") != std::string::npos) std::cout << line << "\n";
  }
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
  expect_targets(run, 0.01, 0.002);
}

}  // namespace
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
      // 10 s hold 150-1500 scored transits: too few to resolve 0.1 %; the 30-40 s tests check
      // the fractions' targets.
      expect_targets(run, 0.01, 0.01);
    }
}

}  // namespace
}  // namespace larmor

namespace larmor {
namespace {

std::shared_ptr<ConingCenter> center_at(double ra_deg, double de_deg) {
  auto c = std::make_shared<ConingCenter>();
  c->set(ConingCenter::method, std::vector<std::string>{"least_squares"});
  c->set(ConingCenter::t_s, std::vector<double>{200});
  c->set(ConingCenter::ra, std::vector<double>{ra_deg});
  c->set(ConingCenter::de, std::vector<double>{de_deg});
  return c;
}

testing_stars::GeneratedStars ten_seconds_1978(double t0 = 300) {
  testing_stars::GeneratorOptions o;
  o.t_begin = t0;
  o.t_end = t0 + 10;
  o.seed = 5;
  return testing_stars::generate_pulses(*catalogue(), o);
}

// The magnetometer's C a few degrees off: the search stays in its cap and finds the stars; a C
// far from the truth excludes the true axis, and then nothing credible is found.
TEST(StarIdentification, MagnetometerPrior) {
  if (!have_catalogue()) GTEST_SKIP() << "xplanet is not installed";
  const auto g = ten_seconds_1978();
  const auto near = identify(g.pulses, g.truth, {{"center", center_at(246.0, 71.5)}});
  expect_targets(near, 0.01, 0.01);
  EXPECT_NE(near.log.find("prior: spin axis within 5.00 deg"), std::string::npos) << near.log;
  const auto far = identify(g.pulses, g.truth, {{"center", center_at(60.0, -20.0)}});
  EXPECT_EQ(status_of(*far.identification), star_status::undetermined) << far.log;
  const auto bsn = (*far.identification)[StarIdentification::bsn];
  EXPECT_TRUE(std::all_of(bsn.begin(), bsn.end(), [](auto b) { return b == 0; }));
}

// Random pulses (as many per second as the 1978 list, the same areas, no stars): undetermined,
// every bsn 0, with the false-alarm probability in the metadata; the run goes on.
TEST(StarIdentification, PureNoiseIsUndetermined) {
  if (!have_catalogue()) GTEST_SKIP() << "xplanet is not installed";
  const auto g = ten_seconds_1978();
  std::mt19937_64 random(3);
  std::uniform_real_distribution<double> uniform(0, 1);
  const auto n = g.pulses->rows();
  std::vector<double> t(n), sigma(n, 2e-5),
      area((*g.pulses)[TimedStarPulses::amplitude].begin(),
           (*g.pulses)[TimedStarPulses::amplitude].end());
  for (auto& x : t) x = 300 + 10 * uniform(random);
  std::sort(t.begin(), t.end());
  std::shuffle(area.begin(), area.end(), random);
  auto noise = std::make_shared<TimedStarPulses>();
  noise->set(TimedStarPulses::t_s, t);
  noise->set(TimedStarPulses::sigma_t_s, sigma);
  noise->set(TimedStarPulses::amplitude, area);
  noise->set_flags(std::vector<std::uint32_t>(n, 0));
  const auto run = identify(noise, nullptr);
  EXPECT_EQ(status_of(*run.identification), star_status::undetermined) << run.log;
  const auto bsn = (*run.identification)[StarIdentification::bsn];
  EXPECT_TRUE(std::all_of(bsn.begin(), bsn.end(), [](auto b) { return b == 0; }));
  EXPECT_EQ(run.identification->rows(), n);
  EXPECT_TRUE(run.identification->metadata.count("false_alarm_probability"));
  EXPECT_NE(run.log.find("undetermined"), std::string::npos) << run.log;
}

// A sensor that saw nothing but a few false pulses: undetermined, not an error.
TEST(StarIdentification, ASensorThatSawNothing) {
  auto few = std::make_shared<TimedStarPulses>();
  few->set(TimedStarPulses::t_s, {100.0, 103.5, 170.25});
  few->set(TimedStarPulses::sigma_t_s, {3e-5, 3e-5, 3e-5});
  few->set(TimedStarPulses::amplitude, {2e-5, 3e-5, 2.5e-5});
  few->set_flags({0, 0, 0});
  const auto run = identify(few, nullptr);
  EXPECT_EQ(status_of(*run.identification), star_status::undetermined) << run.log;
  EXPECT_EQ(run.identification->rows(), 3u);
}

// No pulses: "no star data", empty products, quantities undetermined; no error even without
// a star_sensor block.
TEST(StarIdentification, NoPulsesIsNoStarData) {
  harness::RecordingContext context;
  auto flight = std::make_shared<FlightMeta>();
  flight->name = "magnetometer only";
  auto empty = std::make_shared<TimedStarPulses>();
  empty->set(TimedStarPulses::t_s, {});
  empty->set(TimedStarPulses::sigma_t_s, {});
  empty->set(TimedStarPulses::amplitude, {});
  const auto out = harness::run_stage(
      "starsensor.identify", {},
      {{"pulses", empty}, {"catalogue", std::make_shared<StarCatalogue>()}, {"flight", flight}},
      context);
  const auto& id = harness::product<StarIdentification>(out, "identification");
  EXPECT_EQ(id.rows(), 0u);
  EXPECT_EQ(status_of(id), star_status::no_star_data);
  const auto& q = harness::product<Quantities>(out, "quantities");
  ASSERT_GT(q.rows(), 0u);
  for (std::size_t i = 0; i < q.rows(); ++i)
    EXPECT_EQ(q.value(Quantities::status, i), quantity_status::undetermined);
  EXPECT_NE(context.text().find("no star data"), std::string::npos);
}

// Pulses given but no star_sensor block in flight.yaml: an error that says so.
TEST(StarIdentification, MissingStarSensorBlockIsAClearError) {
  harness::RecordingContext context;
  auto flight = std::make_shared<FlightMeta>();
  flight->name = "no block";
  auto one = std::make_shared<TimedStarPulses>();
  one->set(TimedStarPulses::t_s, {100.0});
  one->set(TimedStarPulses::sigma_t_s, {2e-5});
  one->set(TimedStarPulses::amplitude, {1e-5});
  one->set_flags({0});
  try {
    (void)harness::run_stage(
        "starsensor.identify", {},
        {{"pulses", one}, {"catalogue", std::make_shared<StarCatalogue>()}, {"flight", flight}},
        context);
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("star_sensor"), std::string::npos) << e.what();
  }
}

// Rows out of time order and duplicated rows: the same stars as in order; a duplicate and a
// row flagged upstream are excluded (flag), not identified, and counted in the log.
TEST(StarIdentification, ShuffledDuplicatedAndFlaggedRows) {
  if (!have_catalogue()) GTEST_SKIP() << "xplanet is not installed";
  const auto g = ten_seconds_1978();
  const auto ordered = identify(g.pulses, g.truth);
  ASSERT_EQ(status_of(*ordered.identification), star_status::identified);
  const std::size_t n = g.pulses->rows();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 random(9);
  std::shuffle(order.begin(), order.end(), random);
  order.push_back(order[10]);  // a duplicate of a row
  const auto pick = [&](const ColumnKey<double>& key) {
    std::vector<double> v;
    for (auto i : order) v.push_back((*g.pulses)[key][i]);
    return v;
  };
  auto shuffled = std::make_shared<TimedStarPulses>();
  shuffled->set(TimedStarPulses::t_s, pick(TimedStarPulses::t_s));
  shuffled->set(TimedStarPulses::sigma_t_s, pick(TimedStarPulses::sigma_t_s));
  shuffled->set(TimedStarPulses::amplitude, pick(TimedStarPulses::amplitude));
  shuffled->set(TimedStarPulses::sigma_amplitude, pick(TimedStarPulses::sigma_amplitude));
  std::vector<std::uint32_t> flags(order.size(), 0);
  flags[20] = star_pulse_flag::out_of_order;
  shuffled->set_flags(flags);
  const auto run = identify(shuffled, g.truth);
  ASSERT_EQ(status_of(*run.identification), star_status::identified) << run.log;
  const auto& id = *run.identification;
  ASSERT_EQ(id.rows(), order.size());
  const auto ordered_bsn = (*ordered.identification)[StarIdentification::bsn];
  const auto bsn = id[StarIdentification::bsn];
  std::size_t same = 0, compared = 0;
  for (std::size_t k = 0; k + 1 < order.size(); ++k) {
    if (k == 20) continue;
    ++compared;
    same += bsn[k] == ordered_bsn[order[k]] ? 1 : 0;
  }
  EXPECT_GE(static_cast<double>(same) / compared, 0.995);
  EXPECT_EQ(bsn[20], 0);
  EXPECT_TRUE(id.flags()[20] & star_id_flag::excluded);
  // The duplicate (the later row of the two) is excluded, its twin identified.
  const std::size_t last = order.size() - 1;
  EXPECT_TRUE((id.flags()[last] & star_id_flag::excluded) ||
              (id.flags()[10] & star_id_flag::excluded));
  EXPECT_NE(run.log.find("1 duplicates excluded"), std::string::npos) << run.log;
}

// The scores' rules on a hand-made case: half-width matching, the brighter star of a blend,
// the expected-SNR cut, wrong and false pulses counted apart.
TEST(StarIdentificationScores, RulesOnAHandMadeCase) {
  auto truth = std::make_shared<TruthStars>();
  // bsn: 1 bright alone; 2 and 3 a blend (2 brighter); 4 faint alone (SNR < 8); 5 bright alone.
  const std::vector<double> t{10.0, 11.0, 11.00005, 12.0, 13.0};
  const std::vector<double> V{2.0, 3.0, 4.0, 5.5, 2.5};
  std::vector<double> area, width(5, 1.6e-4);
  for (double v : V) area.push_back(physics::pulse_area(1e-3, v));
  truth->set(TruthStars::bsn, std::vector<std::int64_t>{1, 2, 3, 4, 5});
  truth->set(TruthStars::name, std::vector<std::string>(5, ""));
  truth->set(TruthStars::mag, V);
  truth->set(TruthStars::ra_deg, std::vector<double>(5, 0));
  truth->set(TruthStars::de_deg, std::vector<double>(5, 0));
  truth->set(TruthStars::t_s, t);
  truth->set(TruthStars::t_rx_s, t);
  truth->set(TruthStars::t_rx_noisy_s, t);
  truth->set(TruthStars::polar_deg, std::vector<double>(5, 45));
  truth->set(TruthStars::amplitude_true, area);
  truth->set(TruthStars::amplitude_noisy, area);
  truth->set(TruthStars::width_s, width);
  // Pulses: star 1 right; the blend as star 2 (right); star 4 as 9 (wrong, faint); star 5 at
  // 0.9 half-widths (right); a false pulse identified as 7.
  auto id = std::make_shared<StarIdentification>();
  const std::vector<double> pt{10.00001, 11.00002, 12.0, 13.0 + 0.9 * 0.8e-4, 14.0};
  id->set(StarIdentification::t_s, pt);
  id->set(StarIdentification::sigma_t_s, std::vector<double>(5, 2e-5));
  id->set(StarIdentification::amplitude, std::vector<double>(5, 1e-5));
  id->set(StarIdentification::bsn, std::vector<std::int64_t>{1, 2, 9, 5, 7});
  id->set(StarIdentification::V_mag, std::vector<double>(5, 3));
  id->set(StarIdentification::ra_deg, std::vector<double>(5, 0));
  id->set(StarIdentification::de_deg, std::vector<double>(5, 0));
  id->set(StarIdentification::blend, std::vector<std::int64_t>(5, 0));
  id->set(StarIdentification::false_alarm_probability, std::vector<double>(5, 0));
  id->set_flags(std::vector<std::uint32_t>(5, 0));
  id->metadata["status"] = std::string(star_status::identified);
  harness::RecordingContext context;
  const auto out = harness::run_stage("starsensor.identification_scores", {},
                                      {{"identification", id}, {"truth_stars", truth}}, context);
  const auto& q = harness::product<Quantities>(out, "quantities");
  std::map<std::string, double> v;
  for (std::size_t i = 0; i < q.rows(); ++i)
    v[q.value(Quantities::quantity, i)] = q.value(Quantities::number, i);
  // Expected SNR (A/w) sqrt(w fs)/sigma: V 2 -> 89, V 2.5 -> 56, V 5.5 -> 3.5.
  EXPECT_DOUBLE_EQ(v["star_id_scored_transits_snr_min"], 2);  // stars 1 and 5
  EXPECT_DOUBLE_EQ(v["star_id_correct_fraction_snr_min"], 1.0);
  EXPECT_DOUBLE_EQ(v["star_id_detected_blends"], 1);
  EXPECT_DOUBLE_EQ(v["star_id_correct_fraction_blends"], 1.0);
  EXPECT_DOUBLE_EQ(v["star_id_identified_unblended_pulses"], 3);  // 1, 4 (as 9), 5
  EXPECT_DOUBLE_EQ(v["star_id_wrong_fraction_unblended"], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(v["star_id_false_pulses_identified_fraction"], 1.0 / 5.0);
  EXPECT_DOUBLE_EQ(v["star_id_correct_fraction_all"], 3.0 / 4.0);
}

}  // namespace
}  // namespace larmor

namespace larmor {
namespace {

// The track along the flight through a 4 s gap in the pulses (a telemetry dropout): the
// windows after it are found again, and the targets hold over the whole span.
TEST(StarIdentification, TrackAcrossAGap) {
  if (!have_catalogue()) GTEST_SKIP() << "xplanet is not installed";
  testing_stars::GeneratorOptions o;
  o.t_begin = 400;
  o.t_end = 460;
  o.seed = 21;
  const auto g = testing_stars::generate_pulses(*catalogue(), o);
  const auto t = (*g.pulses)[TimedStarPulses::t_s];
  std::vector<double> tt, st, a, sa;
  for (std::size_t i = 0; i < g.pulses->rows(); ++i) {
    if (t[i] > 427 && t[i] < 431) continue;
    tt.push_back(t[i]);
    st.push_back((*g.pulses)[TimedStarPulses::sigma_t_s][i]);
    a.push_back((*g.pulses)[TimedStarPulses::amplitude][i]);
    sa.push_back((*g.pulses)[TimedStarPulses::sigma_amplitude][i]);
  }
  auto gapped = std::make_shared<TimedStarPulses>();
  gapped->set(TimedStarPulses::t_s, tt);
  gapped->set(TimedStarPulses::sigma_t_s, st);
  gapped->set(TimedStarPulses::amplitude, a);
  gapped->set(TimedStarPulses::sigma_amplitude, sa);
  gapped->set_flags(std::vector<std::uint32_t>(tt.size(), 0));
  const auto run = identify(gapped, g.truth);
  expect_targets(run, 0.005, 0.001);
  // Pulses after the gap are identified as well as before it.
  const auto bsn = (*run.identification)[StarIdentification::bsn];
  std::size_t after = 0, after_identified = 0;
  for (std::size_t i = 0; i < tt.size(); ++i)
    if (tt[i] > 431) {
      ++after;
      after_identified += bsn[i] != 0 ? 1 : 0;
    }
  EXPECT_GT(static_cast<double>(after_identified) / after, 0.95);
}

}  // namespace
}  // namespace larmor

namespace larmor {
namespace {

// Other skies: the 1978 attitude with C moved near the celestial pole, to the galactic pole
// (few bright stars), into the galactic centre (many) and far south; 10 s of raw detections.
TEST(StarIdentification, OtherSkies) {
  if (!have_catalogue()) GTEST_SKIP() << "xplanet is not installed";
  for (const auto& [ra, de] : std::vector<std::pair<double, double>>{
           {30.0, 88.5}, {192.86, 27.13}, {266.4, -29.0}, {80.0, -65.0}}) {
    testing_stars::GeneratorOptions o;
    o.attitude.coning_center_ra_ref = ra * deg;
    o.attitude.coning_center_de_ref = de * deg;
    o.raw = true;
    o.false_per_s = 0.1;
    o.t_begin = 250;
    o.t_end = 260;
    o.seed = static_cast<unsigned>(ra);
    const auto g = testing_stars::generate_pulses(*catalogue(), o);
    const auto run = identify(g.pulses, g.truth);
    SCOPED_TRACE(testing::Message() << "C at RA " << ra << " DE " << de);
    expect_targets(run, 0.01, 0.01);
  }
  // Large coning close to the pole, another spin and coning rate.
  testing_stars::GeneratorOptions o;
  o.attitude = testing_stars::second_flight_attitude();
  o.attitude.coning_center_de_ref = 86.0 * deg;
  o.attitude.coning_rate = 15.0 * deg;
  o.attitude.spin_rate_coefficients = {520.0 * deg};
  o.raw = true;
  o.noise_sigma = 0.1;
  o.false_per_s = 0.1;
  o.t_begin = 250;
  o.t_end = 270;
  const auto g = testing_stars::generate_pulses(*catalogue(), o);
  const auto run = identify(g.pulses, g.truth, {}, {}, 0.1);
  SCOPED_TRACE("rho 3 deg, C at DE 86 deg");
  expect_targets(run, 0.01, 0.01);
}

}  // namespace
}  // namespace larmor
