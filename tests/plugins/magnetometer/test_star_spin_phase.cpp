// magnetometer.star_spin_phase through the exact forward model: the simulated 1978 flight of
// pipelines/poker-flat-1978.yaml (its scenario, Debian's IGRF-12 and the two field-aligned
// sheets of 95-170 s and 170-220 s; simulation.flight's exact RLCD counts), reduced by the
// magnetometer stages as that pipeline does. Given the star sensor's attitude (here the
// scenario's own, i.e. a perfect star-sensor fit), the Delta phi_c from the star spin phase
// must follow the simulator's truth (TruthSpins phi_c_deg) far better than the magnetometer-
// only Delta phi_c, which loses the sheets' slow part into its spin polynomial (physics.md
// sec. 4.5). Without a star attitude the stage gives an empty table and undetermined rows.

#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "harness.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/units.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

using larmor::units::degree;

const fs::path kScenarios = fs::path(LARMOR_SOURCE_DIR) / "pipelines/scenarios";
const fs::path k1978 = kScenarios / "poker-flat-1978.yaml";
const fs::path kRho3 = kScenarios / "rice-rho3.yaml";  // rho 3 deg, omega_c 9 deg/s

// A scenario without its star sensor (a `star_sensor:` block, when the scenario has one,
// would make simulation.flight simulate the detector stream too, which this test does not
// need): every top-level block but that one.
fs::path magnetometer_only_scenario(const fs::path& scenario) {
  std::ifstream in(scenario);
  const auto out_path = fs::temp_directory_path() /
                        ("larmor-star-spin-phase-" + std::to_string(::getpid()) + ".yaml");
  std::ofstream out(out_path);
  bool skipping = false;
  for (std::string line; std::getline(in, line);) {
    const bool top_level = !line.empty() && line[0] != ' ' && line[0] != '#';
    if (top_level) skipping = line.rfind("star_sensor:", 0) == 0;
    if (!skipping) out << line << '\n';
  }
  return out_path;
}

// The scenario's attitude (its `attitude:` block: RA_C_deg, DE_C_deg, rho_deg polynomials in
// t of degree <= 1, omega_s_deg_per_s in t - t_ref_s, CRA and SRA at t_ref_s), as the model.
physics::ConingAttitude scenario_attitude(const fs::path& scenario) {
  const auto block = YAML::LoadFile(scenario.string())["attitude"];
  const auto coefficients = [&](const char* key) {
    std::vector<double> c;
    if (block[key].IsSequence())
      for (const auto& v : block[key]) c.push_back(v.as<double>());
    else
      c.push_back(block[key].as<double>());
    c.resize(std::max<std::size_t>(c.size(), 2), 0.0);
    return c;
  };
  physics::ConingAttitude a;
  a.t_ref_s = block["t_ref_s"].as<double>();
  const auto ra = coefficients("RA_C_deg"), de = coefficients("DE_C_deg");
  const auto rho = coefficients("rho_deg");
  a.coning_center_ra_ref = (ra[0] + ra[1] * a.t_ref_s) * degree;
  a.coning_center_ra_rate = ra[1] * degree;
  a.coning_center_de_ref = (de[0] + de[1] * a.t_ref_s) * degree;
  a.coning_center_de_rate = de[1] * degree;
  a.coning_angle_ref = (rho[0] + rho[1] * a.t_ref_s) * degree;
  a.coning_angle_rate = rho[1] * degree;
  a.coning_rate = block["omega_c_deg_per_s"].as<double>() * degree;
  a.coning_rotation_ref = block["CRA_ref_deg"].as<double>() * degree;
  a.spin_rotation_ref = block["SRA_ref_deg"].as<double>() * degree;
  for (double c : coefficients("omega_s_deg_per_s")) a.spin_rate_coefficients.push_back(c * degree);
  return a;
}

struct Flight {
  harness::Products products;  // by "stage.output"
  [[nodiscard]] std::shared_ptr<const Product> at(const std::string& name) const {
    return products.at(name);
  }
};

// The simulation and the magnetometer reduction of poker-flat-1978.yaml, stage by stage, for a
// scenario (once per scenario and test binary).
const Flight& flight(const fs::path& scenario_file = k1978) {
  static std::map<fs::path, Flight> flights;
  if (const auto it = flights.find(scenario_file); it != flights.end()) return it->second;
  const Flight& f = flights[scenario_file] = [&] {
    Flight flight;
    harness::RecordingContext context;
    auto run = [&](const std::string& id, const std::string& type,
                   const std::map<std::string, std::string>& params,
                   const std::map<std::string, std::string>& inputs) {
      harness::Products bound;
      for (const auto& [input, from] : inputs) bound[input] = flight.at(from);
      for (const auto& [name, product] : harness::run_stage(type, params, bound, context))
        flight.products[id + "." + name] = product;
    };
    auto run_lists = [&](const std::string& id, const std::string& type,
                         const std::map<std::string, std::string>& inputs,
                         const std::map<std::string, std::vector<std::string>>& lists) {
      harness::ProductLists bound;
      for (const auto& [input, from] : inputs) bound[input] = {flight.at(from)};
      for (const auto& [input, names] : lists)
        for (const auto& from : names) bound[input].push_back(flight.at(from));
      for (const auto& [name, product] : harness::run_stage_with_lists(type, {}, bound, context))
        flight.products[id + "." + name] = product;
    };
    const auto scenario = magnetometer_only_scenario(scenario_file).string();
    run("igrf", "fieldmodels.file", {}, {});
    run("scenario", "simulation.trajectory", {{"scenario", scenario}}, {});
    const std::map<std::string, std::string> sheet_inputs{
        {"main", "igrf.model"}, {"trajectory", "scenario.trajectory"}, {"flight", "scenario.meta"}};
    run("sheet_down", "fieldmodels.sheet_current",
        {{"t_enter_s", "95"}, {"t_exit_s", "170"}, {"J_A_per_m2", "-5e-6"}}, sheet_inputs);
    run("sheet_up", "fieldmodels.sheet_current",
        {{"t_enter_s", "170"}, {"t_exit_s", "220"}, {"J_A_per_m2", "4e-6"}}, sheet_inputs);
    run_lists("field", "fieldmodels.composite", {{"main", "igrf.model"}},
              {{"perturbations", {"sheet_down.perturbation", "sheet_up.perturbation"}}});
    run("flight", "simulation.flight", {{"scenario", scenario}},
        {{"field", "field.model"},
         {"trajectory", "scenario.trajectory"},
         {"flight", "scenario.meta"}});
    fs::remove(scenario);
    run("timing", "magnetometer.light_time", {},
        {{"spins", "flight.spins"},
         {"flight", "flight.meta"},
         {"trajectory", "flight.trajectory"}});
    run("per_spin", "magnetometer.per_spin_elliptic", {},
        {{"spins", "timing.spins"}, {"flight", "flight.meta"}});
    run("coning", "magnetometer.coning_fit", {}, {{"per_spin", "per_spin.per_spin"}});
    run("theta_c", "magnetometer.theta_c", {},
        {{"per_spin", "per_spin.per_spin"}, {"parameters", "coning.parameters"}});
    run("center", "magnetometer.coning_center", {{"t_ref_s", "90"}},
        {{"theta_c", "theta_c.theta_c"},
         {"fit", "theta_c.fit"},
         {"coning", "coning.parameters"},
         {"model", "igrf.model"},
         {"trajectory", "flight.trajectory"},
         {"flight", "flight.meta"}});
    run("spin", "magnetometer.spin_phase", {},
        {{"per_spin", "per_spin.per_spin"},
         {"coning", "coning.parameters"},
         {"center", "center.center"},
         {"model", "igrf.model"},
         {"trajectory", "flight.trajectory"},
         {"flight", "flight.meta"}});
    return flight;
  }();
  return f;
}

// The star sensor's parameters row for an attitude model (what a perfect fit reports).
std::shared_ptr<StarAttitudeParameters> parameters_of(const physics::ConingAttitude& a) {
  using P = StarAttitudeParameters;
  auto p = std::make_shared<P>();
  const double t = a.t_ref_s;
  const auto ra_de = a.coning_center_ra_de(t);
  const auto angles = a.angles(t);
  p->set(P::t_ref_s, {t})
      .set(P::RA_C_deg, {ra_de.right_ascension / degree})
      .set(P::DE_C_deg, {ra_de.declination / degree})
      .set(P::RA_C_rate_deg_per_s, {a.coning_center_ra_rate / degree})
      .set(P::DE_C_rate_deg_per_s, {a.coning_center_de_rate / degree})
      .set(P::omega_c_deg_per_s, {a.coning_rate / degree})
      .set(P::rho_deg, {(a.coning_angle_ref - a.coning_angle_rate * t) / degree})
      .set(P::rho_rate_deg_per_s, {a.coning_angle_rate / degree})
      .set(P::CRA_deg, {angles.coning_rotation / degree})
      .set(P::SRA_deg, {angles.spin_rotation / degree})
      .set(P::CRA_plus_SRA_deg, {(angles.coning_rotation + angles.spin_rotation) / degree})
      .set(P::omega_s_a0_deg_per_s, {a.spin_rate_coefficients.at(0) / degree})
      .set(P::omega_s_a1_deg_per_s2, {a.spin_rate_coefficients.at(1) / degree});
  for (const auto& [column, unit] :
       std::vector<std::pair<std::string, std::string>>{{"RA_C_deg", "deg"},
                                                        {"DE_C_deg", "deg"},
                                                        {"RA_C_rate_deg_per_s", "deg/s"},
                                                        {"DE_C_rate_deg_per_s", "deg/s"},
                                                        {"omega_c_deg_per_s", "deg/s"},
                                                        {"rho_deg", "deg"},
                                                        {"rho_rate_deg_per_s", "deg/s"},
                                                        {"CRA_deg", "deg"},
                                                        {"SRA_deg", "deg"},
                                                        {"CRA_plus_SRA_deg", "deg"},
                                                        {"omega_s_a0_deg_per_s", "deg/s"},
                                                        {"omega_s_a1_deg_per_s2", "deg/s^2"}})
    p->add_column("sigma_" + column, unit, std::vector<double>{0.0});
  p->metadata["status"] = std::string(star_status::identified);
  return p;
}

harness::Products run_star_spin_phase(std::shared_ptr<const Product> parameters,
                                      harness::RecordingContext& context,
                                      std::map<std::string, std::string> params = {},
                                      const fs::path& scenario = k1978) {
  const auto& f = flight(scenario);
  return harness::run_stage("magnetometer.star_spin_phase", params,
                            {{"per_spin", f.at("per_spin.per_spin")},
                             {"parameters", std::move(parameters)},
                             {"spin_phase", f.at("spin.spin_phase")},
                             {"model", f.at("igrf.model")},
                             {"trajectory", f.at("flight.trajectory")},
                             {"flight", f.at("flight.meta")},
                             {"truth_spins", f.at("flight.truth_spins")}},
                            context);
}

// The truth's total phi_c change since t_ref, interpolated at t (phi_c_deg at t_max_s).
class TruthPhi {
 public:
  explicit TruthPhi(const TruthSpins& truth) {
    const auto t = truth[TruthSpins::t_max_s];
    const auto phi = truth[TruthSpins::phi_c_deg];
    for (std::size_t i = 0; i < truth.rows(); ++i) {
      t_.push_back(t[i]);
      phi_.push_back(phi_.empty() ? phi[i]
                                  : phi_.back() + std::remainder(phi[i] - phi_.back(), 360.0));
    }
  }
  [[nodiscard]] double at(double t) const {
    const auto k = std::size_t(std::upper_bound(t_.begin(), t_.end(), t) - t_.begin());
    if (k == 0 || k >= t_.size()) return std::nan("");
    const double s = (t - t_[k - 1]) / (t_[k] - t_[k - 1]);
    return phi_[k - 1] + s * (phi_[k] - phi_[k - 1]);
  }
  [[nodiscard]] double delta(double t, double t_ref) const { return at(t) - at(t_ref); }

 private:
  std::vector<double> t_, phi_;
};

TEST(StarSpinPhase, FollowsTheTruthOverTheSheetsFarBetterThanTheMagnetometerAlone) {
  const auto& f = flight();
  const auto attitude = scenario_attitude(k1978);
  const auto& truth = harness::product<TruthSpins>(f.products, "flight.truth_spins");
  ASSERT_GT(truth.rows(), 1000U);
  // The premise: the simulator's attitude is the one given to the stage.
  for (std::size_t i = 0; i < truth.rows(); i += 97) {
    const double t = truth[TruthSpins::t_max_s][i];
    EXPECT_NEAR(
        std::remainder(truth[TruthSpins::SRA_deg][i] - attitude.angles(t).spin_rotation / degree,
                       360.0),
        0.0, 1e-6);
  }

  harness::RecordingContext context;
  const auto out = run_star_spin_phase(parameters_of(attitude), context);
  std::cout << "  stage log: " << context.text() << "\n";
  const auto& table = dynamic_cast<const Table&>(*out.at("star_spin_phase"));
  ASSERT_GT(table.rows(), 1000U);
  const TruthPhi truth_phi(truth);
  const auto t = table.doubles("t_s");
  const auto star = table.doubles("Delta_phi_c_deg");
  const auto magnetometer = table.doubles("magnetometer_Delta_phi_c_deg");
  const auto correction = table.doubles("timing_correction_deg");
  // Over the sheets (95-220 s, physics.md sec. 7) and over the whole flight.
  struct Errors {
    double star_rms = 0, star_max = 0, magnetometer_rms = 0;
    std::size_t n = 0;
  };
  const auto errors = [&](double from, double to) {
    Errors e;
    for (std::size_t k = 0; k < table.rows(); ++k) {
      if (t[k] < from || t[k] > to || std::isnan(magnetometer[k])) continue;
      const double true_delta = truth_phi.delta(t[k], 200.0);
      if (std::isnan(true_delta)) continue;
      const double ds = star[k] - true_delta, dm = magnetometer[k] - true_delta;
      e.star_rms += ds * ds;
      e.star_max = std::max(e.star_max, std::abs(ds));
      e.magnetometer_rms += dm * dm;
      ++e.n;
    }
    e.star_rms = std::sqrt(e.star_rms / double(e.n));
    e.magnetometer_rms = std::sqrt(e.magnetometer_rms / double(e.n));
    return e;
  };
  const auto sheets = errors(95, 220);
  const auto all = errors(0, 1e9);
  double largest_correction = 0;
  for (double c : correction) largest_correction = std::max(largest_correction, std::abs(c));
  std::cout << "  Delta phi_c error vs truth, 95-220 s (" << sheets.n
            << " spins): star spin phase RMS " << sheets.star_rms << " deg (max " << sheets.star_max
            << "), magnetometer only RMS " << sheets.magnetometer_rms << " deg; whole flight: star "
            << all.star_rms << ", magnetometer " << all.magnetometer_rms
            << " deg; largest timing correction " << largest_correction << " deg\n";
  ASSERT_GT(sheets.n, 250U);
  EXPECT_LT(sheets.star_rms, 0.05 * sheets.magnetometer_rms);
  EXPECT_LT(all.star_rms, 0.05 * all.magnetometer_rms);
  EXPECT_LT(sheets.star_max, 0.005);
  // The timing model moves lambda by a few hundredths of a degree (physics.md sec. 4.5).
  EXPECT_GT(largest_correction, 0.005);
  EXPECT_LT(largest_correction, 0.2);

  // The quantities: Delta phi_c at 95, 170 and 220 s both ways, with the truth beside them.
  const auto& q = harness::product<Quantities>(out, "quantities");
  ASSERT_EQ(q.rows(), 6U);
  for (std::size_t i = 0; i < q.rows(); ++i) {
    EXPECT_EQ(q[Quantities::quantity][i], "Delta_phi_c");
    EXPECT_EQ(q[Quantities::status][i], "measured");
    const double true_delta = truth_phi.delta(q[Quantities::t_s][i], 200.0);
    EXPECT_NEAR(q[Quantities::truth][i], true_delta, 1e-9);
    if (q[Quantities::source][i] == "starsensor.star_spin_phase")
      EXPECT_NEAR(q[Quantities::number][i], true_delta, 0.02);
    else
      EXPECT_EQ(q[Quantities::source][i], "magnetometer.spin_phase");
  }
}

TEST(StarSpinPhase, WithoutTheTimingModelTheErrorIsTheModelledOffset) {
  // t_max_model none: lambda = SRA + alpha_bias exactly at t_max_s, off by the high-half
  // timing; the default model must do better.
  const auto attitude = scenario_attitude(k1978);
  const TruthPhi truth_phi(harness::product<TruthSpins>(flight().products, "flight.truth_spins"));
  const auto rms_of = [&](const std::map<std::string, std::string>& params) {
    harness::RecordingContext context;
    const auto out = run_star_spin_phase(parameters_of(attitude), context, params);
    const auto& table = dynamic_cast<const Table&>(*out.at("star_spin_phase"));
    double sum = 0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < table.rows(); ++k) {
      const double d =
          table.doubles("Delta_phi_c_deg")[k] - truth_phi.delta(table.doubles("t_s")[k], 200.0);
      if (std::isnan(d)) continue;
      sum += d * d;
      ++n;
    }
    return std::sqrt(sum / double(n));
  };
  const double modelled = rms_of({});
  const double unmodelled = rms_of({{"t_max_model", "none"}});
  std::cout << "  star-phase Delta phi_c RMS error: timing modelled " << modelled
            << " deg, not modelled " << unmodelled << " deg\n";
  EXPECT_LT(modelled, unmodelled);
}

TEST(StarSpinPhase, ALargeSlowConingAsWell) {
  // rho 3 deg and omega_c 9 deg/s (rice-rho3.yaml, with the same sheets): the geometry of a
  // large coning angle, and the peak of f off the azimuth match, which the timing model takes
  // out (here up to 0.054 deg).
  const auto attitude = scenario_attitude(kRho3);
  const auto& truth = harness::product<TruthSpins>(flight(kRho3).products, "flight.truth_spins");
  for (std::size_t i = 0; i < truth.rows(); i += 97)
    EXPECT_NEAR(
        std::remainder(truth[TruthSpins::CRA_deg][i] -
                           attitude.angles(truth[TruthSpins::t_max_s][i]).coning_rotation / degree,
                       360.0),
        0.0, 1e-6);
  harness::RecordingContext context;
  const auto out =
      run_star_spin_phase(parameters_of(attitude), context, {{"times_s", "100, 150"}}, kRho3);
  const auto& table = dynamic_cast<const Table&>(*out.at("star_spin_phase"));
  ASSERT_GT(table.rows(), 300U);
  const TruthPhi truth_phi(truth);
  double rms = 0, largest_correction = 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < table.rows(); ++k) {
    const double d =
        table.doubles("Delta_phi_c_deg")[k] - truth_phi.delta(table.doubles("t_s")[k], 200.0);
    largest_correction =
        std::max(largest_correction, std::abs(table.doubles("timing_correction_deg")[k]));
    if (std::isnan(d)) continue;
    rms += d * d;
    ++n;
  }
  rms = std::sqrt(rms / double(n));
  std::cout << "  rho 3 deg: star-phase Delta phi_c RMS error " << rms << " deg over " << n
            << " spins; largest timing correction " << largest_correction << " deg\n";
  EXPECT_LT(rms, 0.005);
  EXPECT_GT(largest_correction, 0.02);
}

TEST(StarSpinPhase, WithoutAStarAttitudeGivesAnEmptyTableAndUndeterminedRows) {
  for (const auto status : {star_status::no_star_data, star_status::undetermined}) {
    auto parameters = std::make_shared<StarAttitudeParameters>();
    parameters->metadata["status"] = std::string(status);
    harness::RecordingContext context;
    const auto out = run_star_spin_phase(parameters, context);
    EXPECT_EQ(dynamic_cast<const Table&>(*out.at("star_spin_phase")).rows(), 0U);
    // The star rows are undetermined; the magnetometer-only ones stand.
    const auto& q = harness::product<Quantities>(out, "quantities");
    ASSERT_EQ(q.rows(), 6U);
    for (std::size_t i = 0; i < q.rows(); ++i)
      EXPECT_EQ(q[Quantities::status][i], q[Quantities::source][i] == "starsensor.star_spin_phase"
                                              ? "undetermined"
                                              : "measured");
    EXPECT_NE(context.text().find(std::string(status)), std::string::npos) << context.text();
  }
  // A bad times_s names the item.
  harness::RecordingContext context;
  try {
    run_star_spin_phase(std::make_shared<StarAttitudeParameters>(), context,
                        {{"times_s", "95, l70"}});
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(
        std::string(e.what()).find("parameter times_s = '95, l70': 'l70' is not a time in seconds"),
        std::string::npos)
        << e.what();
  }
}

}  // namespace
