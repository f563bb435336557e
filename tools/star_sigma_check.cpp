// larmor-star-sigma-check: are the star sensor's attitude sigmas honest? (issue 9)
//
// Reduces N simulated flights (default 20), each with its own noise seed and launch time (so
// its own sky: an error that a star's faint neighbours put into its transits repeats in every
// spin of that sky and not in another), and tabulates per quantity the RMS of error / sigma,
// the spread of the errors against the mean sigma, and the largest error against the issue's
// target. Honest sigmas give an RMS pull near 1 (within a factor 1.5 with 20 flights).
//
//   larmor-star-sigma-check                       # forward model: transits from
//                                                 # physics::slit_transits with noise
//   larmor-star-sigma-check --scenario second --noise raw --star-offset 1e-5
//   larmor-star-sigma-check --mode pipeline --larmor build/bin/larmor
//       --pipeline pipelines/poker-flat-1978.yaml --simulation-stages scenario flight --out
//       runs/sigma
//
// The pipeline mode runs `larmor run PIPELINE --set STAGE.seed=S --set STAGE.launch_utc=T
// --out DIR/flight-K` per flight and reads the rows of source starsensor.attitude from the
// run folder's *.quantities.csv files, with the truth from the row's truth cell or from a
// row of source truth of the same quantity and time. Diagnostics of the forward mode:
// STAR_SIGMA_DEBUG=1 prints each flight's fitted, true and bootstrap parameters and some pulls;
// STAR_SIGMA_LINEAR=1 prints the linearised least-squares estimate (one Gauss-Newton step
// from the truth) against the fit, and the omega_c pull it gives for the simulated noise and
// for fresh Gaussian noise through the same Jacobian.

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "attitude_fit.hpp"
#include "attitude_test_data.hpp"
#include "larmor/flight/stars.hpp"

namespace {

namespace fs = std::filesystem;
namespace att = larmor::starsensor::attitude;
constexpr double deg = std::numbers::pi / 180;

struct Sample {
  double error = 0, sigma = 0;
};

// Per quantity: errors and sigmas over the flights, and the target |error| bound.
struct Column {
  std::string unit;
  double target = 0;
  std::vector<Sample> samples;
};
using Results = std::map<std::string, Column>;

void add(Results& results,
         const std::string& name,
         const std::string& unit,
         double target,
         double error,
         double sigma) {
  auto& c = results[name];
  c.unit = unit;
  c.target = target;
  c.samples.push_back({error, sigma});
}

double wrap_180(double d) {
  return std::remainder(d, 360.0);
}

// --- Forward-model mode ----------------------------------------------------------------------

void forward_flight(const larmor::physics::ConingAttitude& truth,
                    const larmor::StarCatalogue& catalogue,
                    const att::test_data::Noise& noise,
                    att::CovarianceModel covariance,
                    double t_begin,
                    double t_end,
                    double bound_factor,
                    Results& results,
                    double* seconds) {
  const auto sensor = larmor::physics::slit_sensor_1978();
  const auto simulated =
      att::test_data::simulate(truth, sensor, catalogue, 5.0, t_begin, t_end, noise);
  std::vector<att::Transit> transits;
  for (const auto& s : simulated) transits.push_back(s.transit);
  att::FitOptions options;
  options.sensor = sensor;
  options.covariance = covariance;
  const auto clock = std::chrono::steady_clock::now();
  const auto fit = att::fit_attitude(transits, options);
  *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - clock).count();
  double history_seconds = 0;
  std::size_t history_rows = 0;
  if (fit.ok) {
    // The stage's history: windows of one coning period.
    const auto history_clock = std::chrono::steady_clock::now();
    const double window = std::max(2 * std::numbers::pi / std::abs(fit.p[att::index::omega_c]),
                                   4 * fit.start.spin_period_s);
    history_rows = att::fit_history(transits, fit, options, window).size();
    history_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - history_clock).count();
  }
  if (!fit.ok) {
    fmt::print(stderr, "fit failed: {}\n", fit.why);
    return;
  }
  const int n = int(fit.p.size());
  const double t_ref = 200;
  const auto M = att::rereference_matrix(n, fit.t_ref, t_ref);
  const Eigen::VectorXd p = M * fit.p;
  const Eigen::MatrixXd C = M * fit.covariance * M.transpose();
  const Eigen::VectorXd q = att::to_parameters(truth, sensor, options.spin_degree);
  if (std::getenv("STAR_SIGMA_DEBUG")) {
    fmt::print("  fit   (deg): {}\n",
               fmt::join(std::vector<double>(p.data(), p.data() + p.size()), " "));
    fmt::print("  truth (deg): {}\n",
               fmt::join(std::vector<double>(q.data(), q.data() + q.size()), " "));
    fmt::print(
        "  start (deg): {}\n",
        fmt::join(std::vector<double>(fit.start.p.data(), fit.start.p.data() + fit.start.p.size()),
                  " "));
  }
  // The truth at t_ref = 200 (the scenario attitudes are referred to 200 s).
  const auto e = [&](const Eigen::VectorXd& g) { return att::linear_estimate(p, C, g); };
  const auto truth_of = [&](const Eigen::VectorXd& g) { return g.dot(q); };
  const double f = bound_factor;
  for (const double t : {90.0, 200.0}) {
    const auto ra = e(att::gradient::ra_c(n, t_ref, t));
    const auto de = e(att::gradient::de_c(n, t_ref, t));
    const double cos_de = std::cos(de.value);
    add(results, fmt::format("RA_C*cos(DE)({:.0f})", t), "deg", f * 0.01,
        wrap_180((ra.value - truth_of(att::gradient::ra_c(n, t_ref, t))) / deg) * cos_de,
        ra.sigma / deg * cos_de);
    add(results, fmt::format("DE_C({:.0f})", t), "deg", f * 0.01,
        (de.value - truth_of(att::gradient::de_c(n, t_ref, t))) / deg, de.sigma / deg);
    const auto cra = e(att::gradient::cra(n, t_ref, t));
    const auto sra = e(att::gradient::sra(n, t_ref, t));
    const auto sum = e(att::gradient::cra_plus_sra(n, t_ref, t));
    add(results, fmt::format("CRA({:.0f})", t), "deg", f * 0.05,
        wrap_180((cra.value - truth_of(att::gradient::cra(n, t_ref, t))) / deg), cra.sigma / deg);
    add(results, fmt::format("SRA({:.0f})", t), "deg", f * 0.05,
        wrap_180((sra.value - truth_of(att::gradient::sra(n, t_ref, t))) / deg), sra.sigma / deg);
    add(results, fmt::format("CRA_plus_SRA({:.0f})", t), "deg", f * 0.002,
        wrap_180((sum.value - truth_of(att::gradient::cra_plus_sra(n, t_ref, t))) / deg),
        sum.sigma / deg);
    const auto ws = e(att::gradient::omega_s(n, t_ref, t));
    add(results, fmt::format("omega_s({:.0f})", t), "deg/s", f * 0.001,
        (ws.value - truth_of(att::gradient::omega_s(n, t_ref, t))) / deg, ws.sigma / deg);
  }
  // C at t_ref as a great-circle distance (its "sigma": the RMS of the two axes' sigmas).
  {
    const auto ra = e(att::gradient::ra_c(n, t_ref, t_ref));
    const auto de = e(att::gradient::de_c(n, t_ref, t_ref));
    const Eigen::Vector3d c = larmor::geo::unit_vector({ra.value, de.value});
    const Eigen::Vector3d c_true = truth.coning_center(t_ref);
    const double distance = larmor::physics::angle_between(c, c_true) / deg;
    const double sigma = std::hypot(ra.sigma * std::cos(de.value), de.sigma) / deg;
    add(results, "C_great_circle(200)", "deg", f * 0.005, distance, sigma / std::sqrt(2.0));
  }
  const auto wc = e(att::gradient::omega_c(n));
  if (std::getenv("STAR_SIGMA_LINEAR")) {
    // One Gauss-Newton step from the truth: the linearised least-squares estimate.
    const Eigen::VectorXd q0 = att::rereference_matrix(n, 200, fit.t_ref) * q;
    std::vector<int> freei;
    for (int k = 0; k < n; ++k)
      if (fit.free[std::size_t(k)]) freei.push_back(k);
    const auto m = Eigen::Index(freei.size());
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, m);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(m), j(m), g_fresh = Eigen::VectorXd::Zero(m),
                    g_true = Eigen::VectorXd::Zero(m);
    std::mt19937_64 fresh_rng(noise.seed + 777);
    std::normal_distribution<double> fresh;
    std::vector<double> grad(static_cast<std::size_t>(n));
    for (std::size_t i = 0; i < transits.size(); ++i) {
      if (!fit.used[i]) continue;
      const auto ev = att::evaluate_cross_slit(q0.data(), n, fit.t_ref, transits[i].star,
                                               transits[i].t_s, grad.data());
      const double sc = 1.0 / (ev.rate * transits[i].sigma_s);
      for (Eigen::Index k = 0; k < m; ++k) j[k] = grad[std::size_t(freei[std::size_t(k)])] * sc;
      H += j * j.transpose();
      g += j * (ev.angle * sc);
      g_fresh += j * fresh(fresh_rng);
      g_true += j * ((simulated[i].transit.t_s - simulated[i].t_true) / transits[i].sigma_s);
    }
    const Eigen::VectorXd step = -H.ldlt().solve(g);
    const Eigen::VectorXd sd =
        H.ldlt().solve(Eigen::MatrixXd::Identity(m, m)).diagonal().cwiseSqrt();
    fmt::print("  linear - fit (sigmas):");
    for (Eigen::Index k = 0; k < m; ++k)
      fmt::print(" {:.2f}",
                 (q0[freei[std::size_t(k)]] + step[k] - fit.p[freei[std::size_t(k)]]) / sd[k]);
    const Eigen::VectorXd step_fresh = -H.ldlt().solve(g_fresh),
                          step_true = -H.ldlt().solve(g_true);
    fmt::print("\n  linear pull omega_c {:.2f} fresh {:.2f} true-noise {:.2f}\n", step[7] / sd[7],
               step_fresh[7] / sd[7], step_true[7] / sd[7]);
  }
  if (std::getenv("STAR_SIGMA_DEBUG")) {
    const auto de = e(att::gradient::de_c(n, t_ref, t_ref));
    const auto r0 = e(att::gradient::rho(n, t_ref, 0.0));
    fmt::print(
        "  pulls: omega_c {:.2f} DE_C {:.2f} rho_0 {:.2f}\n",
        (wc.value - truth.coning_rate) / wc.sigma,
        (de.value - truth.coning_center_ra_de(t_ref).declination) / de.sigma,
        (r0.value - (truth.coning_angle_ref - truth.coning_angle_rate * truth.t_ref_s)) / r0.sigma);
  }
  add(results, "omega_c", "deg/s", f * 0.0005, (wc.value - truth.coning_rate) / deg,
      wc.sigma / deg);
  const auto rho0 = e(att::gradient::rho(n, t_ref, 0.0));
  add(results, "rho_0", "deg", f * 0.002,
      (rho0.value - (truth.coning_angle_ref - truth.coning_angle_rate * truth.t_ref_s)) / deg,
      rho0.sigma / deg);
  const auto rr = e(att::gradient::rho_rate(n));
  add(results, "rho_rate", "deg/s", 0, (rr.value - truth.coning_angle_rate) / deg, rr.sigma / deg);
  // Worst over the window: omega_s and C(t), in sigmas of their own time.
  double worst_ws = 0, worst_ws_pull = 0, worst_c = 0;
  for (double t = t_begin; t <= t_end; t += 1.0) {
    const auto ws = e(att::gradient::omega_s(n, t_ref, t));
    const double err = std::abs(ws.value - truth.spin_rate(t)) / deg;
    worst_ws = std::max(worst_ws, err);
    worst_ws_pull = std::max(worst_ws_pull, err / (ws.sigma / deg));
    const auto ra = e(att::gradient::ra_c(n, t_ref, t));
    const auto de = e(att::gradient::de_c(n, t_ref, t));
    worst_c = std::max(
        worst_c, larmor::physics::angle_between(larmor::geo::unit_vector({ra.value, de.value}),
                                                truth.coning_center(t)) /
                     deg);
  }
  add(results, "max_t|omega_s err|", "deg/s", f * 0.001, worst_ws, worst_ws / worst_ws_pull);
  add(results, "max_t C(t) distance", "deg", f * 0.01, worst_c,
      std::numeric_limits<double>::quiet_NaN());
  fmt::print(
      "  {} transits of {} stars, {} rejected, chi2/dof {:.3f}; {:.2f} s (bootstrap {:.2f}, "
      "fit {:.2f} in {} iterations / {} passes, covariance {:.2f}); history {} windows {:.2f} s\n",
      fit.n_used, fit.n_stars, fit.n_rejected, fit.chi2_per_dof, *seconds, fit.seconds_bootstrap,
      fit.seconds_fit, fit.iterations, fit.passes, fit.seconds_covariance, history_rows,
      history_seconds);
}

// --- Pipeline mode ---------------------------------------------------------------------------

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  bool quoted = false;
  for (const char ch : line) {
    if (ch == '"')
      quoted = !quoted;
    else if (ch == ',' && !quoted) {
      out.push_back(cell);
      cell.clear();
    } else
      cell += ch;
  }
  out.push_back(cell);
  return out;
}

struct QuantityCsvRow {
  std::string quantity, unit, source;
  double t_s = NAN, value = NAN, sigma = NAN, truth = NAN;
};

std::vector<QuantityCsvRow> read_quantities(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::vector<std::string> header;
  std::vector<QuantityCsvRow> rows;
  const auto number = [](const std::string& s) {
    return s.empty() ? NAN : std::strtod(s.c_str(), nullptr);
  };
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto cells = split_csv_line(line);
    if (header.empty()) {
      header = cells;
      continue;
    }
    std::map<std::string, std::string> cell;
    for (std::size_t k = 0; k < header.size() && k < cells.size(); ++k) cell[header[k]] = cells[k];
    QuantityCsvRow r;
    r.quantity = cell["quantity"];
    r.unit = cell["unit"];
    r.source = cell["source"];
    r.t_s = number(cell["t_s"]);
    r.value = number(cell["value"]);
    r.sigma = number(cell["sigma"]);
    r.truth = number(cell["truth"]);
    rows.push_back(r);
  }
  return rows;
}

const std::map<std::string, double>& pipeline_targets() {
  static const std::map<std::string, double> t{
      {"RA_C", 0.01},          {"DE_C", 0.01},     {"CRA", 0.05},       {"SRA", 0.05},
      {"CRA_plus_SRA", 0.002}, {"omega_s", 0.001}, {"omega_c", 0.0005}, {"rho_0", 0.002}};
  return t;
}

bool pipeline_flight(const std::string& larmor,
                     const std::string& pipeline,
                     const std::vector<std::string>& stages,
                     std::uint64_t seed,
                     const std::string& launch,
                     const fs::path& folder,
                     const std::vector<std::string>& extra_sets,
                     double bound_factor,
                     Results& results) {
  std::string command = fmt::format("'{}' run '{}' --out '{}'", larmor, pipeline, folder.string());
  for (const auto& stage : stages)
    command +=
        fmt::format(" --set {}.seed={} --set '{}.launch_utc={}'", stage, seed, stage, launch);
  for (const auto& s : extra_sets) command += fmt::format(" --set '{}'", s);
  command += " > '" + (folder.string() + ".log") + "' 2>&1";
  fmt::print("  {}\n", command);
  if (std::system(command.c_str()) != 0) {
    fmt::print(stderr, "  the run failed; see {}.log\n", folder.string());
    return false;
  }
  std::vector<QuantityCsvRow> all;
  for (const auto& entry : fs::directory_iterator(folder))
    if (entry.path().filename().string().ends_with(".quantities.csv")) {
      auto rows = read_quantities(entry.path());
      all.insert(all.end(), rows.begin(), rows.end());
    }
  for (const auto& r : all) {
    if (r.source != "starsensor.attitude" || !std::isfinite(r.value)) continue;
    double truth = r.truth;
    if (!std::isfinite(truth))
      for (const auto& u : all)
        if (u.source == "truth" && u.quantity == r.quantity &&
            (std::isnan(r.t_s) ? std::isnan(u.t_s) : std::abs(u.t_s - r.t_s) < 1e-6))
          truth = u.value;
    if (!std::isfinite(truth)) continue;
    double error = r.value - truth;
    if (r.unit == "deg" && r.quantity != "DE_C" && r.quantity != "rho_0") error = wrap_180(error);
    const auto target = pipeline_targets().find(r.quantity);
    const std::string name =
        std::isnan(r.t_s) ? r.quantity : fmt::format("{}({:.0f})", r.quantity, r.t_s);
    add(results, name, r.unit,
        target == pipeline_targets().end() ? 0 : bound_factor * target->second, error, r.sigma);
  }
  return true;
}

// --- Table -----------------------------------------------------------------------------------

void print_table(const Results& results) {
  fmt::print("\n{:<24} {:>6} {:>4} {:>10} {:>10} {:>10} {:>8} {:>10} {:>8} {:>7} {:>10}\n",
             "quantity", "unit", "N", "RMS pull", "spread", "mean sig", "spr/sig", "max|err|",
             "target", "max pul", "mean err");
  for (const auto& [name, c] : results) {
    double pull2 = 0, err2 = 0, sigma_sum = 0, worst = 0, worst_pull = 0, mean = 0;
    std::size_t with_sigma = 0;
    for (const auto& s : c.samples) mean += s.error;
    mean /= double(c.samples.size());
    for (const auto& s : c.samples) {
      err2 += s.error * s.error;
      worst = std::max(worst, std::abs(s.error));
      if (std::isfinite(s.sigma) && s.sigma > 0) {
        pull2 += (s.error / s.sigma) * (s.error / s.sigma);
        worst_pull = std::max(worst_pull, std::abs(s.error / s.sigma));
        sigma_sum += s.sigma;
        ++with_sigma;
      }
    }
    const auto n = double(c.samples.size());
    const double spread = std::sqrt(err2 / n);  // RMS error (the truth is known: no mean removed)
    const double rms_pull = with_sigma ? std::sqrt(pull2 / double(with_sigma)) : NAN;
    const double mean_sigma = with_sigma ? sigma_sum / double(with_sigma) : NAN;
    fmt::print(
        "{:<24} {:>6} {:>4} {:>10.3f} {:>10.3g} {:>10.3g} {:>8.3f} {:>10.3g} {:>8.3g} {:>7.2f} "
        "{:>10.3g}\n",
        name, c.unit, c.samples.size(), rms_pull, spread, mean_sigma, spread / mean_sigma, worst,
        c.target, worst_pull, mean);
  }
  fmt::print(
      "\nRMS pull = sqrt(mean((error/sigma)^2)); spread = RMS error; spr/sig = spread / mean "
      "sigma.\n"
      "C_great_circle is a distance (>= 0): its sigma is the per-axis sigma, so its RMS pull is\n"
      "sqrt(2) for honest sigmas. max_t rows are the worst over the window (sigma: at that "
      "time).\n");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Are the star sensor's attitude sigmas honest? Reduces N simulated flights."};
  int flights = 20;
  std::string mode = "forward", scenario = "1978", noise_kind = "list",
              covariance = "star_clusters";
  std::string larmor = "larmor", pipeline = "pipelines/poker-flat-1978.yaml";
  // simulation.trajectory and simulation.flight take the same seed and launch, or the flight
  // refuses its trajectory.
  std::vector<std::string> stages{"scenario", "flight"};
  std::string out = "runs/star-sigma-check", catalogue_path = larmor::debian_bsc5_path.string();
  std::vector<std::string> extra_sets;
  double star_offset = 0, misidentified = 0, t_begin = 70, t_end = 520, rho_deg = -1;
  bool same_sky = false;
  double jitter = 2e-5;
  std::uint64_t seed0 = 1;
  app.add_option("--flights", flights, "number of flights")->check(CLI::Range(1, 1000));
  app.add_option("--mode", mode, "forward (SDK forward model) or pipeline (larmor run)")
      ->check(CLI::IsMember({"forward", "pipeline"}));
  app.add_option("--scenario", scenario,
                 "forward mode: 1978 or second (rho 3 deg, twice the noise)")
      ->check(CLI::IsMember({"1978", "second"}));
  app.add_option("--noise", noise_kind,
                 "forward mode: list (2e-5 s jitter) or raw (+ width / 2 SNR)")
      ->check(CLI::IsMember({"list", "raw"}));
  app.add_option("--covariance", covariance, "forward mode: star_clusters or independent")
      ->check(CLI::IsMember({"star_clusters", "independent"}));
  app.add_option("--star-offset", star_offset,
                 "forward mode: sigma of a per-star shared offset (s)");
  app.add_option("--misidentified", misidentified,
                 "forward mode: fraction of misidentified pulses");
  app.add_option("--jitter", jitter, "forward mode: the pulse list's timing jitter for 1978 (s)");
  app.add_flag("--same-sky", same_sky,
               "forward mode: one sky and phase for every flight (noise seeds only)");
  app.add_option("--rho", rho_deg, "forward mode: override the coning angle at t_ref (deg)");
  app.add_option("--t-begin", t_begin, "forward mode: window start (s)");
  app.add_option("--t-end", t_end, "forward mode: window end (s)");
  app.add_option("--catalogue", catalogue_path, "BSC5 in the xplanet layout");
  app.add_option("--seed", seed0, "seed of the first flight");
  app.add_option("--larmor", larmor, "pipeline mode: the larmor executable");
  app.add_option("--pipeline", pipeline, "pipeline mode: the pipeline");
  app.add_option("--simulation-stages", stages,
                 "pipeline mode: the ids of the simulation.trajectory and simulation.flight "
                 "stages (each gets the flight's seed and launch_utc)");
  app.add_option("--set", extra_sets, "pipeline mode: more --set STAGE.PARAM=VALUE");
  app.add_option("--out", out, "pipeline mode: folder of the run folders");
  CLI11_PARSE(app, argc, argv);

  Results results;
  const double bound_factor = scenario == "second" ? 2.0 : 1.0;
  if (mode == "forward") {
    const auto catalogue = larmor::read_star_catalogue(catalogue_path, 5.0);
    double total = 0;
    for (int k = 0; k < flights; ++k) {
      // Another launch time turns the sky under the same local attitude: C's RA moves with the
      // sidereal angle (launches spread over a sidereal day), the phases are the seed's.
      const double hours = same_sky ? 0.0 : 24.0 * k / flights;
      auto truth = scenario == "second" ? att::test_data::second_scenario_attitude()
                                        : larmor::physics::star_sensor_attitude_1978();
      truth.coning_center_ra_ref =
          std::fmod(truth.coning_center_ra_ref + 15.0411 * hours * deg, 2 * std::numbers::pi);
      std::mt19937_64 phases(same_sky ? 1000 : seed0 + std::uint64_t(k) + 1000);
      if (rho_deg >= 0) truth.coning_angle_ref = rho_deg * deg;
      std::uniform_real_distribution<double> angle(0, 2 * std::numbers::pi);
      truth.coning_rotation_ref = angle(phases);
      truth.spin_rotation_ref = angle(phases);
      att::test_data::Noise noise;
      noise.seed = seed0 + std::uint64_t(k);
      noise.list_jitter_s = jitter * bound_factor;
      noise.raw_detection = noise_kind == "raw";
      noise.snr_at_V4 = 9 / bound_factor;
      noise.star_offset_s = star_offset;
      noise.misidentified = misidentified;
      fmt::print("flight {}: seed {}, launch +{:.1f} h (RA_C {:.2f} deg)\n", k, noise.seed, hours,
                 truth.coning_center_ra_ref / deg);
      double seconds = 0;
      forward_flight(truth, *catalogue, noise,
                     covariance == "independent" ? att::CovarianceModel::independent
                                                 : att::CovarianceModel::star_clusters,
                     t_begin, t_end, bound_factor, results, &seconds);
      total += seconds;
    }
    fmt::print("\nmean fit time {:.3f} s per flight\n", total / flights);
  } else {
    fs::create_directories(out);
    for (int k = 0; k < flights; ++k) {
      // Launch times a little over a day apart at different hours: each flight its own sky.
      const int day = 9 + k % 19, hour = (8 + 7 * k) % 24, minute = (13 + 17 * k) % 60;
      const auto launch = fmt::format("1978-03-{:02d}T{:02d}:{:02d}:10Z", day, hour, minute);
      fmt::print("flight {}: seed {}, launch {}\n", k, seed0 + std::uint64_t(k), launch);
      pipeline_flight(larmor, pipeline, stages, seed0 + std::uint64_t(k), launch,
                      fs::path(out) / fmt::format("flight-{:02d}", k), extra_sets, bound_factor,
                      results);
    }
  }
  print_table(results);
  return 0;
}
