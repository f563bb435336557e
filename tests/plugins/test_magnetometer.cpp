// Magnetometer stages: light time against hand-derived geometry, the per-spin inversion
// against simulator truth (the example flight) and against exact RLCD counts in a field
// drifting at 40 nT/s, with and without the drift correction.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "drift_neighbours.hpp"
#include "flight_fixtures.hpp"
#include "harness.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/physics/rlcd.hpp"
#include "larmor/units.hpp"

using namespace larmor;

namespace {

using larmor::units::degree;

struct Errors {
  double rms_Bg = 0, max_Bg = 0, rms_theta = 0, max_theta = 0;
  std::size_t n = 0;
  void add(double dBg, double dtheta) {
    rms_Bg += dBg * dBg;
    rms_theta += dtheta * dtheta;
    max_Bg = std::max(max_Bg, std::abs(dBg));
    max_theta = std::max(max_theta, std::abs(dtheta));
    ++n;
  }
  Errors finished() const {
    return {std::sqrt(rms_Bg / n), max_Bg, std::sqrt(rms_theta / n), max_theta, n};
  }
};

std::ostream& operator<<(std::ostream& out, const Errors& e) {
  return out << e.n << " spins: Bg RMS " << e.rms_Bg << " nT, max " << e.max_Bg << " nT; theta RMS "
             << e.rms_theta << " deg, max " << e.max_theta << " deg";
}

// The per-spin accuracy the foundation issue asks for: RMS <= 0.6 nT and 0.02 deg, max <= 2 nT
// and 0.07 deg.
void expect_within_issue_bounds(const Errors& e) {
  EXPECT_LE(e.rms_Bg, 0.6);
  EXPECT_LE(e.rms_theta, 0.02);
  EXPECT_LE(e.max_Bg, 2.0);
  EXPECT_LE(e.max_theta, 0.07);
}

// --- Light time -------------------------------------------------------------------------

TEST(LightTime, DelayIsTheStationDistanceOverC) {
  // The payload stands 300 km straight above the station: R = 300 km - 200 m... along the
  // station's ellipsoid normal, so the distance is exactly the height difference.
  auto trajectory = std::make_shared<Trajectory>();
  trajectory->add_column("t_s", "s", std::vector<double>{0, 1000});
  trajectory->add_column("lat_deg", "deg", std::vector<double>{65.12, 65.12});
  trajectory->add_column("lon_deg", "deg", std::vector<double>{-147.48, -147.48});
  trajectory->add_column("height_m", "m", std::vector<double>{300e3, 300e3});
  auto spins = std::make_shared<SpinCounts>();
  spins->add_column("spin", "", std::vector<std::int64_t>{0, 1, 2});
  spins->add_column("t1_rx_s", "s", std::vector<double>{100, 100.4, 2000});
  for (const auto* name : {"R1", "R2", "C1", "C2"})
    spins->add_column(name, "", std::vector<std::int64_t>{1, 1, 1});
  harness::RecordingContext context;
  const auto out = harness::run_stage("magnetometer.light_time", {},
                                      {{"spins", spins},
                                       {"flight", test_fixtures::flight_1978_with_magnetometer()},
                                       {"trajectory", trajectory}},
                                      context);
  const auto& corrected = harness::product<SpinCounts>(out, "spins");
  const double expected_delay = (300e3 - 200) / 299'792'458.0;
  EXPECT_NEAR(corrected.doubles("light_time_s")[0], expected_delay, 1e-12);
  EXPECT_NEAR(corrected.doubles("t1_s")[1], 100.4 - expected_delay, 1e-12);
  // Outside the trajectory: flagged, counted.
  EXPECT_EQ(corrected.flags()[2], spin_flag::no_trajectory);
  EXPECT_NE(context.text().find("1 spins flagged"), std::string::npos) << context.text();
}

// A gap the trajectory declares: light time says that it interpolates the track across it,
// with the gap's times and how many spin times fall inside; times beside it say nothing.
TEST(LightTime, SaysWhenItInterpolatesTheTrackAcrossAGap) {
  auto trajectory = test_fixtures::smooth_1978_trajectory(90, 200);
  trajectory->gaps.push_back({.start_s = 120, .end_s = 132, .start_utc = {}, .end_utc = {}});
  auto spins = std::make_shared<SpinCounts>();
  spins->add_column("spin", "", std::vector<std::int64_t>{0, 1, 2, 3});
  spins->add_column("t1_rx_s", "s", std::vector<double>{110, 125, 126, 140});
  for (const auto* name : {"R1", "R2", "C1", "C2"})
    spins->add_column(name, "", std::vector<std::int64_t>{1, 1, 1, 1});
  harness::RecordingContext context;
  (void)harness::run_stage("magnetometer.light_time", {},
                           {{"spins", spins},
                            {"flight", test_fixtures::flight_1978_with_magnetometer()},
                            {"trajectory", trajectory}},
                           context);
  const auto text = context.text();
  EXPECT_NE(text.find("the track is interpolated across its gap from 120 s to 132 s, 12 s "
                      "without a fix: 2 spin times from 124.99"),
            std::string::npos)
      << text;

  harness::RecordingContext beside;
  auto clear = std::make_shared<SpinCounts>();
  clear->add_column("spin", "", std::vector<std::int64_t>{0, 1});
  clear->add_column("t1_rx_s", "s", std::vector<double>{110, 140});
  for (const auto* name : {"R1", "R2", "C1", "C2"})
    clear->add_column(name, "", std::vector<std::int64_t>{1, 1});
  (void)harness::run_stage("magnetometer.light_time", {},
                           {{"spins", clear},
                            {"flight", test_fixtures::flight_1978_with_magnetometer()},
                            {"trajectory", trajectory}},
                           beside);
  EXPECT_EQ(beside.text().find("interpolated across"), std::string::npos) << beside.text();
}

// --- Per-spin inversion on the example flight --------------------------------------------

// The example flight read and light-time corrected once for every test that needs it.
const harness::Products& example_flight_inputs() {
  static const harness::Products inputs = [] {
    harness::RecordingContext context;
    const auto flight = harness::run_stage("telemetry.flight_folder",
                                           {{"path", LARMOR_EXAMPLE_FLIGHT_DIR}}, {}, context);
    const auto timed = harness::run_stage("magnetometer.light_time", {},
                                          {{"spins", flight.at("spins")},
                                           {"flight", flight.at("meta")},
                                           {"trajectory", flight.at("trajectory")}},
                                          context);
    return harness::Products{{"spins", timed.at("spins")}, {"flight", flight.at("meta")}};
  }();
  return inputs;
}

Errors example_flight_errors(bool drift_correction) {
  harness::RecordingContext context;
  const auto field = harness::run_stage("magnetometer.per_spin_elliptic",
                                        {{"drift_correction", drift_correction ? "true" : "false"}},
                                        example_flight_inputs(), context);
  const auto& per_spin = harness::product<PerSpinField>(field, "per_spin");

  const auto truth = read_csv(std::string(LARMOR_EXAMPLE_FLIGHT_DIR) + "/truth_spins.csv");
  std::map<std::int64_t, std::pair<double, double>> truth_mid;
  std::map<std::int64_t, double> truth_t_mid;
  for (const auto& row : truth.rows) {
    const auto spin = *parse_csv_integer(row.fields[0]);
    truth_mid[spin] = {*parse_csv_double(row.fields[truth.require_column("Bg_mid_nT")]),
                       *parse_csv_double(row.fields[truth.require_column("theta_mid_deg")])};
    truth_t_mid[spin] = *parse_csv_double(row.fields[truth.require_column("t_mid_s")]);
  }
  Errors errors;
  for (std::size_t i = 0; i < per_spin.rows(); ++i) {
    const auto spin = per_spin.integers("spin")[i];
    EXPECT_EQ(per_spin.strings("branch")[i], "plus");
    EXPECT_NEAR(per_spin.doubles("t_mid_s")[i], truth_t_mid.at(spin), 2e-6);  // count resolution
    errors.add(per_spin.doubles("Bg_nT")[i] - truth_mid.at(spin).first,
               per_spin.doubles("theta_deg")[i] - truth_mid.at(spin).second);
  }
  return errors.finished();
}

TEST(PerSpinElliptic, ExampleFlightAgainstMidpointTruth) {
  const auto corrected = example_flight_errors(true);
  const auto uncorrected = example_flight_errors(false);
  std::cout << "example flight, drift correction on:  " << corrected << "\n"
            << "example flight, drift correction off: " << uncorrected << "\n";
  EXPECT_EQ(corrected.n, 144u);
  expect_within_issue_bounds(corrected);
  EXPECT_LT(corrected.rms_Bg, uncorrected.rms_Bg);
}

// --- A field drifting at 40 nT/s, exact integer counts -----------------------------------

struct DriftCase {
  std::shared_ptr<TimedSpinCounts> spins;
  std::vector<double> Bg_mid, theta_mid;
};

// No coning: the field's tail stays at `theta` from the spin axis while its magnitude changes
// at `rate` nT/s; the payload spins at 2.48 rev/s. Counts by the exact RLCD model.
DriftCase drifting_sequence(
    double Bg0, double theta, double rate, int spins, std::mt19937_64& random) {
  const physics::BiasField bias{9957, 7.78 * degree, 22.6 * degree};
  const double K = 3.49854, period = 1 / 2.48;
  auto Bg = [&](double t) { return Bg0 + rate * t; };
  auto f = [&](double t) {
    return physics::no_coning_frequency_Hz(Bg(t), theta, bias, K,
                                           -2 * std::numbers::pi * t / period);
  };
  // The level mid-way between the lowest maximum (at either end, psi = 0) and the highest
  // minimum (half a spin after either end) of the sequence.
  const double T = spins * period;
  const double max_low = std::min(f(0), f(T));
  const double min_high = std::max(f(period / 2), f(T + period / 2));
  std::uniform_real_distribution<double> unit(0, 1);
  physics::RlcdSettings settings;
  settings.level_Hz = 0.5 * (max_low + min_high);
  settings.reference_frequency_Hz = 1e6;
  settings.larmor_phase_cycles = unit(random);
  settings.reference_phase_cycles = unit(random);
  settings.search_step_s = period / 64;
  settings.t_begin_s = 0;
  settings.t_end_s = T;
  const auto records = physics::count_spins(f, settings);
  DriftCase c;
  std::vector<std::int64_t> number, R1, R2, C1, C2;
  std::vector<double> t1;
  for (std::size_t n = 0; n < records.size(); ++n) {
    const auto& r = records[n];
    number.push_back(std::int64_t(n));
    t1.push_back(r.t1_s);
    R1.push_back(r.R1);
    R2.push_back(r.R2);
    C1.push_back(r.C1);
    C2.push_back(r.C2);
    c.Bg_mid.push_back(Bg(0.5 * (r.t1_s + r.t3_s)));
    c.theta_mid.push_back(theta / degree);
  }
  c.spins = std::make_shared<TimedSpinCounts>();
  c.spins->add_column("spin", "", std::move(number));
  c.spins->add_column("t1_rx_s", "s", t1);
  c.spins->add_column("light_time_s", "s", std::vector<double>(t1.size(), 0.0));
  c.spins->add_column("t1_s", "s", std::move(t1));
  c.spins->add_column("R1", "", std::move(R1));
  c.spins->add_column("R2", "", std::move(R2));
  c.spins->add_column("C1", "", std::move(C1));
  c.spins->add_column("C2", "", std::move(C2));
  return c;
}

Errors drifting_errors(bool drift_correction) {
  std::mt19937_64 random(40);
  Errors errors;
  const auto meta = test_fixtures::flight_1978_with_magnetometer();
  // 81 sequences of 40 spins: fields 20,000-60,000 nT, angles 10-80 deg, rising and falling.
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) {
      const double Bg0 = 20000 + 5000 * i, theta = (10 + 70.0 * j / 8) * degree;
      const double rate = (i + j) % 2 == 0 ? 40 : -40;
      const auto c = drifting_sequence(Bg0, theta, rate, 40, random);
      harness::RecordingContext context;
      const auto out =
          harness::run_stage("magnetometer.per_spin_elliptic",
                             {{"drift_correction", drift_correction ? "true" : "false"}},
                             {{"spins", c.spins}, {"flight", meta}}, context);
      const auto& per_spin = harness::product<PerSpinField>(out, "per_spin");
      EXPECT_EQ(per_spin.rows(), c.Bg_mid.size());
      for (std::size_t n = 0; n < per_spin.rows(); ++n)
        errors.add(per_spin.doubles("Bg_nT")[n] - c.Bg_mid[n],
                   per_spin.doubles("theta_deg")[n] - c.theta_mid[n]);
    }
  return errors.finished();
}

TEST(PerSpinElliptic, FieldDriftingAt40nTPerSecond) {
  const auto corrected = drifting_errors(true);
  const auto uncorrected = drifting_errors(false);
  std::cout << "40 nT/s, drift correction on:  " << corrected << "\n"
            << "40 nT/s, drift correction off: " << uncorrected << "\n";
  EXPECT_GE(corrected.n, 3000u);
  expect_within_issue_bounds(corrected);
}

TEST(PerSpinElliptic, FixedBranchesAndMissingPayloadTime) {
  std::mt19937_64 random(7);
  const auto c = drifting_sequence(50000, 45 * degree, 0, 10, random);
  harness::RecordingContext context;
  const auto minus = harness::run_stage(
      "magnetometer.per_spin_elliptic", {{"branch", "minus"}},
      {{"spins", c.spins}, {"flight", test_fixtures::flight_1978_with_magnetometer()}}, context);
  const auto& per_spin = harness::product<PerSpinField>(minus, "per_spin");
  EXPECT_EQ(per_spin.strings("branch")[3], "minus");
  EXPECT_GT(std::abs(per_spin.doubles("theta_deg")[3] - 45), 20);  // the far branch

  // Counts without payload times are another kind: the stage refuses them (a pipeline that
  // skips magnetometer.light_time already fails validation on the kind).
  auto no_payload_time = std::make_shared<SpinCounts>();
  no_payload_time->add_column("spin", "", std::vector<std::int64_t>{0});
  EXPECT_THROW(harness::run_stage("magnetometer.per_spin_elliptic", {},
                                  {{"spins", no_payload_time},
                                   {"flight", test_fixtures::flight_1978_with_magnetometer()}},
                                  context),
               std::logic_error);
}

// The drift neighbours come from the flags before the pass only: a row that is usable serves
// its neighbours whatever happens to its own correction, and the choice is the same visited
// forwards or backwards. Rows 0-7 with spin numbers 0 1 2 3 4 5 9 10; row 3 unusable (before
// the pass), rows 5-6 four spins apart (beyond a gap of 3).
TEST(PerSpinElliptic, DriftNeighboursDependOnlyOnTheFlagsBeforeThePass) {
  const std::vector<std::int64_t> spin{0, 1, 2, 3, 4, 5, 9, 10};
  const std::vector<bool> usable{true, true, true, false, true, true, true, true};
  const auto n = magnetometer::drift_neighbours(spin, usable, 3);
  auto is = [](const std::optional<std::size_t>& got, std::optional<std::size_t> want) {
    return got == want;
  };
  EXPECT_TRUE(is(n[0].before, std::nullopt) && is(n[0].after, 1u));
  EXPECT_TRUE(is(n[1].before, 0u) && is(n[1].after, 2u));
  EXPECT_TRUE(is(n[2].before, 1u) && is(n[2].after, std::nullopt));  // row 3 unusable
  EXPECT_TRUE(is(n[3].before, std::nullopt) && is(n[3].after, std::nullopt));
  EXPECT_TRUE(is(n[4].before, std::nullopt) && is(n[4].after, 5u));
  EXPECT_TRUE(is(n[5].before, 4u) && is(n[5].after, std::nullopt));  // 4 spins to row 6
  EXPECT_TRUE(is(n[6].before, std::nullopt) && is(n[6].after, 7u));
  EXPECT_TRUE(is(n[7].before, 6u) && is(n[7].after, std::nullopt));
  // Reversed order (spin numbers negated so they increase): the mirror image.
  std::vector<std::int64_t> reversed_spin(spin.rbegin(), spin.rend());
  for (auto& v : reversed_spin) v = -v;
  const std::vector<bool> reversed_usable(usable.rbegin(), usable.rend());
  const auto r = magnetometer::drift_neighbours(reversed_spin, reversed_usable, 3);
  const std::size_t last = spin.size() - 1;
  auto mirrored = [&](const std::optional<std::size_t>& k) {
    return k ? std::optional<std::size_t>(last - *k) : std::nullopt;
  };
  for (std::size_t i = 0; i < spin.size(); ++i) {
    EXPECT_EQ(mirrored(r[last - i].after), n[i].before) << "row " << i;
    EXPECT_EQ(mirrored(r[last - i].before), n[i].after) << "row " << i;
  }
}

// A spin whose counts are spoiled (both halves scaled, so it still inverts, 30 % off) gives its
// neighbours drift rates so large that their own drift correction fails and flags them. The
// next spin must still take a flagged neighbour's raw value for its rates: its result is then
// what it is in the unspoiled sequence (to the inversion's rounding). Before the fix the flag
// set one iteration earlier made it fall back to a one-sided difference: 0.061 nT and
// 0.00089 deg off here.
TEST(PerSpinElliptic, ANeighbourWhoseCorrectionFailedStillGivesItsRawValueForTheRates) {
  std::mt19937_64 random(7);
  const auto clean = drifting_sequence(50000, 45 * degree, 40, 14, random);
  auto spoiled = std::make_shared<TimedSpinCounts>(*clean.spins);
  const std::size_t bad = 6;
  auto scaled = [&](const char* name, double factor) {
    std::vector<std::int64_t> v(spoiled->integers(name).begin(), spoiled->integers(name).end());
    v[bad] = std::llround(double(v[bad]) * factor);
    return v;
  };
  auto replace = [&](const char* name, std::vector<std::int64_t> values) {
    TimedSpinCounts rebuilt;
    for (const auto& column : spoiled->columns())
      rebuilt.add_column(column.name == name ? Column{column.name, column.unit, values} : column);
    spoiled = std::make_shared<TimedSpinCounts>(rebuilt);
  };
  replace("C1", scaled("C1", 1.3));
  replace("C2", scaled("C2", 1.3));

  harness::RecordingContext context;
  const auto meta = test_fixtures::flight_1978_with_magnetometer();
  const auto run = [&](std::shared_ptr<const Product> spins) {
    return harness::run_stage("magnetometer.per_spin_elliptic", {},
                              {{"spins", spins}, {"flight", meta}}, context);
  };
  const auto clean_out = run(clean.spins);
  const auto spoiled_out = run(spoiled);
  const auto& a = harness::product<PerSpinField>(clean_out, "per_spin");
  const auto& b = harness::product<PerSpinField>(spoiled_out, "per_spin");
  // The spoiled spin's neighbours could not be corrected...
  ASSERT_NE(b.flags()[bad + 1] & per_spin_flag::drift_uncorrected, 0u);
  // ...and the spin after them is corrected exactly as in the clean sequence.
  EXPECT_EQ(b.flags()[bad + 2], 0u);
  EXPECT_NEAR(b[PerSpinField::Bg_nT][bad + 2], a[PerSpinField::Bg_nT][bad + 2], 1e-6);
  EXPECT_NEAR(b[PerSpinField::theta_deg][bad + 2], a[PerSpinField::theta_deg][bad + 2], 1e-9);
}

}  // namespace
