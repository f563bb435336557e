// starsensor.attitude: the attitude from the identified transit times (physics.md sec. 5.1).
//
// A transit of star s at t means s_x^B(t) = 0 under the sec. 3 attitude (C with RA/DE rates,
// rho linear, CRA at omega_c, SRA with a polynomial omega_s); the residual is the cross-slit
// angle over its rate, in seconds, weighted by the pulse's sigma_t_s. The identification
// gives no attitude, so the fit bootstraps one from the transits (attitude_fit.hpp: one spin
// at a time about a fixed axis, a circle through those axes, then SRA per transit), fits all
// transits with Ceres (a Huber loss, then rejection of what lies beyond reject_sigmas robust
// sigmas, then plain least squares) and takes the covariance from the fit's Jacobian, scaled
// by the residuals and grouped by star: a star whose transits share an error (a faint
// neighbour, a catalogue position) counts as one piece of evidence, not as a thousand. The
// history is the same model fitted per window of about one coning period. Method and
// numbers: README.md, "Attitude".

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <sstream>

#include "attitude_fit.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/sdk.hpp"
#include "number_list.hpp"

namespace larmor::starsensor {

class Attitude final : public Stage {
 public:
  Input<StarIdentification> identification{
      this,
      "identification",
      "identified pulses (t_s, sigma_t_s, bsn, ra_deg, de_deg, V_mag, blend; metadata status)",
      {StarIdentification::t_s, StarIdentification::sigma_t_s, StarIdentification::bsn,
       StarIdentification::V_mag, StarIdentification::ra_deg, StarIdentification::de_deg,
       StarIdentification::blend, StarIdentification::t_rx_s.optional()}};
  Input<FlightMeta> flight{this, "flight", "flight metadata (star_sensor: eta_deg, fov_deg)"};

  Output<StarAttitudeParameters> parameters{
      this, "parameters", "the batch fit, one row (none when undetermined), each with sigma_"};
  Output<StarAttitudeHistory> history{
      this, "history",
      "windowed fits of about one coning period (omega_c from the batch fit), with sigma_"};
  Output<StarTransits> transits{this, "transits",
                                "every pulse: t_s, t_rx_s, bsn, V_mag, blend, residual_s, used"};
  Output<Quantities> quantities{this, "quantities",
                                "RA_C, DE_C, CRA, SRA, CRA_plus_SRA, omega_s, "
                                "omega_s_plus_omega_c at times_s; omega_c, rho_0, rho_rate"};

  Param<double> t_ref{this,
                      {.name = "t_ref_s",
                       .unit = "s",
                       .doc = "reference time of the parameters' *_ref values",
                       .default_value = 200.0}};
  Param<std::string> times{this,
                           {.name = "times_s",
                            .unit = "s",
                            .doc = "flight times of the timed quantities, commas or spaces",
                            .default_value = std::string("90, 200")}};
  Param<std::int64_t> spin_degree{this,
                                  {.name = "spin_degree",
                                   .doc = "degree of the omega_s(t) polynomial",
                                   .default_value = 2,
                                   .min = 0,
                                   .max = 2}};
  Param<bool> fit_eta{this,
                      {.name = "fit_eta",
                       .doc = "fit the optical-axis angle eta (the transit times fix it only "
                              "through a slit tilt: an untilted slit is the y_B-z_B plane for "
                              "every eta)",
                       .default_value = false}};
  Param<bool> fit_tilt{this,
                       {.name = "fit_tilt",
                        .doc = "fit a rotation of the slit about the optical axis",
                        .default_value = false}};
  Param<bool> use_blends{this,
                         {.name = "use_blends",
                          .doc = "fit blended pulses too (their centres are pulled by the "
                                 "neighbour; off by default)",
                          .default_value = false}};
  Param<std::string> covariance{
      this,
      {.name = "covariance",
       .doc = "star_clusters: the delete-one-star jackknife (a star's transits count once); "
              "star_offsets: the smallest matrix above both the jackknife and a model of "
              "random per-star timing offsets pooled over stars of like sigma (covers the skies "
              "where a few bright stars carry a parameter, but overstates most sigmas about "
              "twice and, on a pulse list of the rho = 3 deg flight, C's forty times); "
              "independent: every transit independent",
       .default_value = std::string("star_clusters"),
       .choices = {"star_offsets", "star_clusters", "independent"}}};
  Param<double> reject_sigmas{this,
                              {.name = "reject_sigmas",
                               .doc = "reject transits beyond this many robust sigmas",
                               .default_value = 5.0,
                               .min = 2.0,
                               .max = 1e6}};
  Param<double> history_window{this,
                               {.name = "history_window_s",
                                .unit = "s",
                                .doc = "length of the history's windows (default: one coning "
                                       "period, at least 4 spins)",
                                .optional = true,
                                .min = 0.1,
                                .max = 1e5}};
  Param<std::int64_t> threads{this,
                              {.name = "threads",
                               .doc = "threads of the Ceres solver",
                               .default_value = 1,
                               .min = 1,
                               .max = 64}};

  void run(StageContext& context) override;

 private:
  void put_undetermined(StageContext& context,
                        std::string_view status,
                        const std::string& why,
                        std::shared_ptr<StarTransits> rows);
};

namespace {

constexpr double degree = std::numbers::pi / 180.0;

// A table of the schema's required columns and no row (an undetermined attitude).
template <class T>
std::shared_ptr<T> empty_table(Output<T>& output) {
  auto table = output.make();
  for (const auto& column : table->schema().columns) {
    if (!column.required) continue;
    if (column.type == ColumnType::integer)
      table->add_column(column.name, column.unit, std::vector<std::int64_t>{});
    else if (column.type == ColumnType::text)
      table->add_column(column.name, column.unit, std::vector<std::string>{});
    else
      table->add_column(column.name, column.unit, std::vector<double>{});
  }
  return table;
}

double wrap_360(double deg) {
  const double w = std::fmod(deg, 360.0);
  return w < 0 ? w + 360.0 : w;
}

// The timed and untimed quantities this stage reports, in canonical units.
struct Timed {
  const char* name;
  const char* unit;
};
constexpr Timed timed_quantities[] = {{"RA_C", "deg"},
                                      {"DE_C", "deg"},
                                      {"CRA", "deg"},
                                      {"SRA", "deg"},
                                      {"CRA_plus_SRA", "deg"},
                                      {"omega_s", "deg/s"},
                                      {"omega_s_plus_omega_c", "deg/s"}};
constexpr Timed untimed_quantities[] = {
    {"omega_c", "deg/s"}, {"rho_0", "deg"}, {"rho_rate", "deg/s"}};

}  // namespace

void Attitude::put_undetermined(StageContext& context,
                                std::string_view status,
                                const std::string& why,
                                std::shared_ptr<StarTransits> rows) {
  context.info("{}: {}", status, why);
  auto table = empty_table(parameters);
  table->metadata["status"] = std::string(status);
  table->metadata["why"] = why;
  parameters.put(std::move(table));
  auto hist = empty_table(history);
  hist->metadata["status"] = std::string(status);
  history.put(std::move(hist));
  rows->metadata["status"] = std::string(status);
  transits.put(std::move(rows));
  QuantitiesBuilder builder("starsensor.attitude");
  for (const double t : plugins::number_list(times))
    for (const auto& q : timed_quantities) builder.undetermined(q.name, q.unit, t);
  for (const auto& q : untimed_quantities) builder.undetermined(q.name, q.unit);
  quantities.put(builder.build());
}

void Attitude::run(StageContext& context) {
  const auto& id = identification.get();
  const auto n_rows = id.rows();
  const auto t = id[StarIdentification::t_s];
  const auto sigma = id[StarIdentification::sigma_t_s];
  const auto bsn = id[StarIdentification::bsn];
  const auto V = id[StarIdentification::V_mag];
  const auto ra = id[StarIdentification::ra_deg];
  const auto de = id[StarIdentification::de_deg];
  const auto blend = id[StarIdentification::blend];
  const auto t_rx = id.find(StarIdentification::t_rx_s);
  const auto flags = id.flags();

  // The transits table: every pulse, residuals filled in below.
  auto rows = transits.make();
  rows->set(StarTransits::t_s, std::vector<double>(t.begin(), t.end()));
  rows->set(StarTransits::t_rx_s, t_rx ? std::vector<double>(t_rx->begin(), t_rx->end())
                                       : std::vector<double>(n_rows, no_value));
  rows->set(StarTransits::bsn, std::vector<std::int64_t>(bsn.begin(), bsn.end()));
  rows->set(StarTransits::V_mag, std::vector<double>(V.begin(), V.end()));
  rows->set(StarTransits::blend, std::vector<std::int64_t>(blend.begin(), blend.end()));

  const auto status_it = id.metadata.find("status");
  const std::string status =
      status_it == id.metadata.end() ? std::string(star_status::identified) : status_it->second;
  if (status == star_status::no_star_data || n_rows == 0) {
    rows->set(StarTransits::residual_s, std::vector<double>(n_rows, no_value));
    put_undetermined(context, star_status::no_star_data, "no star data", std::move(rows));
    return;
  }
  if (status != star_status::identified) {
    rows->set(StarTransits::residual_s, std::vector<double>(n_rows, no_value));
    put_undetermined(context, star_status::undetermined,
                     fmt::format("the identification is '{}'", status), std::move(rows));
    return;
  }

  // --- The transits the fit uses ---------------------------------------------------------
  const auto& meta = flight.get();
  physics::SlitSensor sensor = physics::slit_sensor_1978();
  if (meta.star_sensor) {
    sensor.optical_axis_angle = meta.star_sensor->eta_deg * degree;
    sensor.field_of_view = meta.star_sensor->fov_deg * degree;
    sensor.width = meta.star_sensor->slit_width_deg * degree;
  }
  std::vector<double> positive_sigmas;
  for (std::size_t i = 0; i < n_rows; ++i)
    if (std::isfinite(sigma[i]) && sigma[i] > 0) positive_sigmas.push_back(sigma[i]);
  std::sort(positive_sigmas.begin(), positive_sigmas.end());
  const double sigma_fill =
      positive_sigmas.empty() ? 2e-5 : positive_sigmas[positive_sigmas.size() / 2];
  std::vector<attitude::Transit> fit_transits;
  std::vector<std::size_t> row_of;
  std::size_t unmatched = 0, blended = 0, flagged = 0, bad_sigma = 0, bad_value = 0;
  for (std::size_t i = 0; i < n_rows; ++i) {
    if (flags.size() == n_rows && (flags[i] & star_id_flag::excluded)) {
      ++flagged;
      continue;
    }
    if (bsn[i] <= 0) {
      ++unmatched;
      continue;
    }
    if (blend[i] != 0 && !use_blends()) {
      ++blended;
      continue;
    }
    if (!std::isfinite(t[i]) || !std::isfinite(ra[i]) || !std::isfinite(de[i])) {
      ++bad_value;
      continue;
    }
    attitude::Transit transit;
    transit.t_s = t[i];
    transit.sigma_s = sigma[i];
    if (!(std::isfinite(sigma[i]) && sigma[i] > 0)) {
      transit.sigma_s = sigma_fill;
      ++bad_sigma;
    }
    transit.star = geo::unit_vector({ra[i] * degree, de[i] * degree});
    transit.star_id = bsn[i];
    fit_transits.push_back(transit);
    row_of.push_back(i);
  }
  // Time order (the bootstrap walks through the spins).
  std::vector<std::size_t> order(fit_transits.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return fit_transits[a].t_s < fit_transits[b].t_s;
  });
  {
    std::vector<attitude::Transit> sorted;
    std::vector<std::size_t> sorted_rows;
    for (const auto k : order) {
      sorted.push_back(fit_transits[k]);
      sorted_rows.push_back(row_of[k]);
    }
    fit_transits = std::move(sorted);
    row_of = std::move(sorted_rows);
  }
  context.info(
      "{} pulses: {} identified transits to fit, {} unmatched, {} blended (use_blends {}), "
      "{} flagged upstream, {} with a non-finite time or place",
      n_rows, fit_transits.size(), unmatched, blended, use_blends(), flagged, bad_value);
  if (bad_sigma > 0)
    context.warn("{} transits without a positive sigma_t_s take the median {:.3g} s", bad_sigma,
                 sigma_fill);

  // --- Fit -------------------------------------------------------------------------------
  attitude::FitOptions options;
  options.sensor = sensor;
  options.spin_degree = int(spin_degree());
  options.fit_eta = fit_eta();
  options.fit_tilt = fit_tilt();
  options.reject_sigmas = reject_sigmas();
  options.covariance = covariance() == "independent"     ? attitude::CovarianceModel::independent
                       : covariance() == "star_clusters" ? attitude::CovarianceModel::star_clusters
                                                         : attitude::CovarianceModel::star_offsets;
  options.threads = int(threads());
  options.context = &context;
  const auto fit = attitude::fit_attitude(fit_transits, options);
  context.throw_if_stopped();
  std::vector<double> residual(n_rows, no_value);
  std::vector<std::int64_t> used(n_rows, 0);
  if (fit.ok)
    for (std::size_t k = 0; k < fit_transits.size(); ++k) {
      residual[row_of[k]] = fit.residual_s[k];
      used[row_of[k]] = fit.used[k];
    }
  rows->set(StarTransits::residual_s, std::move(residual));
  rows->add_column("used", "", std::move(used));
  if (!fit.ok) {
    put_undetermined(context, star_status::undetermined, fit.why, std::move(rows));
    return;
  }
  context.info(
      "fit: {} transits of {} stars, {} rejected; chi2/dof {:.3f}, robust scale {:.3f}; "
      "{} spins bootstrapped (apparent period {:.5f} s), {} iterations in {} passes; "
      "bootstrap {:.3f} s, fit {:.3f} s, covariance {:.3f} s",
      fit.n_used, fit.n_stars, fit.n_rejected, fit.chi2_per_dof, fit.robust_scale,
      fit.start.windows, fit.start.spin_period_s, fit.iterations, fit.passes, fit.seconds_bootstrap,
      fit.seconds_fit, fit.seconds_covariance);

  // --- Parameters at t_ref ----------------------------------------------------------------
  const int n = int(fit.p.size());
  const double t_out = t_ref();
  const Eigen::MatrixXd M = attitude::rereference_matrix(n, fit.t_ref, t_out);
  const Eigen::VectorXd p = M * fit.p;
  const Eigen::MatrixXd C = M * fit.covariance * M.transpose();
  auto table = parameters.make();
  table->metadata["status"] = std::string(star_status::identified);
  table->metadata["covariance"] = covariance();
  table->metadata["transits_used"] = std::to_string(fit.n_used);
  table->metadata["stars"] = std::to_string(fit.n_stars);
  const auto put = [&](const RealColumn& key, double value, double sigma_value) {
    table->set(key, {value});
    table->add_column("sigma_" + std::string(key.name), std::string(key.unit),
                      std::vector{sigma_value});
  };
  const auto sd = [&](int k) { return std::sqrt(std::max(0.0, C(k, k))); };
  using I = StarAttitudeParameters;
  namespace ix = attitude::index;
  table->set(I::t_ref_s, {t_out});
  put(I::RA_C_deg, wrap_360(p[ix::ra] / degree), sd(ix::ra) / degree);
  put(I::DE_C_deg, p[ix::de] / degree, sd(ix::de) / degree);
  put(I::RA_C_rate_deg_per_s, p[ix::ra_rate] / degree, sd(ix::ra_rate) / degree);
  put(I::DE_C_rate_deg_per_s, p[ix::de_rate] / degree, sd(ix::de_rate) / degree);
  put(I::omega_c_deg_per_s, p[ix::omega_c] / degree, sd(ix::omega_c) / degree);
  const auto rho0 = attitude::linear_estimate(p, C, attitude::gradient::rho(n, t_out, 0.0));
  put(I::rho_deg, rho0.value / degree, rho0.sigma / degree);
  put(I::rho_rate_deg_per_s, p[ix::rho_rate] / degree, sd(ix::rho_rate) / degree);
  put(I::CRA_deg, wrap_360(p[ix::cra] / degree), sd(ix::cra) / degree);
  put(I::SRA_deg, wrap_360(p[ix::sra] / degree), sd(ix::sra) / degree);
  const auto total =
      attitude::linear_estimate(p, C, attitude::gradient::cra_plus_sra(n, t_out, t_out));
  put(I::CRA_plus_SRA_deg, wrap_360(total.value / degree), total.sigma / degree);
  put(I::omega_s_a0_deg_per_s, p[ix::spin] / degree, sd(ix::spin) / degree);
  if (n > ix::spin + 1)
    put(I::omega_s_a1_deg_per_s2, p[ix::spin + 1] / degree, sd(ix::spin + 1) / degree);
  if (n > ix::spin + 2)
    put(I::omega_s_a2_deg_per_s3, p[ix::spin + 2] / degree, sd(ix::spin + 2) / degree);
  if (fit_eta()) {
    table->add_column("eta_deg", "deg", std::vector{p[ix::eta] / degree});
    table->add_column("sigma_eta_deg", "deg", std::vector{sd(ix::eta) / degree});
  }
  if (fit_tilt()) {
    table->add_column("tilt_deg", "deg", std::vector{p[ix::tilt] / degree});
    table->add_column("sigma_tilt_deg", "deg", std::vector{sd(ix::tilt) / degree});
  }
  parameters.put(std::move(table));

  // --- Quantities -------------------------------------------------------------------------
  QuantitiesBuilder builder("starsensor.attitude");
  for (const double at : plugins::number_list(times)) {
    const auto value = [&](const Eigen::VectorXd& g) { return attitude::linear_estimate(p, C, g); };
    const auto ra_c = value(attitude::gradient::ra_c(n, t_out, at));
    const auto de_c = value(attitude::gradient::de_c(n, t_out, at));
    const auto cra = value(attitude::gradient::cra(n, t_out, at));
    const auto sra = value(attitude::gradient::sra(n, t_out, at));
    const auto cra_sra = value(attitude::gradient::cra_plus_sra(n, t_out, at));
    const auto omega_s = value(attitude::gradient::omega_s(n, t_out, at));
    const auto omega_sc =
        value(attitude::gradient::omega_s(n, t_out, at) + attitude::gradient::omega_c(n));
    builder.measured("RA_C", wrap_360(ra_c.value / degree), ra_c.sigma / degree, "deg", at)
        .measured("DE_C", de_c.value / degree, de_c.sigma / degree, "deg", at)
        .measured("CRA", wrap_360(cra.value / degree), cra.sigma / degree, "deg", at)
        .measured("SRA", wrap_360(sra.value / degree), sra.sigma / degree, "deg", at)
        .measured("CRA_plus_SRA", wrap_360(cra_sra.value / degree), cra_sra.sigma / degree, "deg",
                  at)
        .measured("omega_s", omega_s.value / degree, omega_s.sigma / degree, "deg/s", at)
        .measured("omega_s_plus_omega_c", omega_sc.value / degree, omega_sc.sigma / degree, "deg/s",
                  at);
  }
  builder.measured("omega_c", p[ix::omega_c] / degree, sd(ix::omega_c) / degree, "deg/s")
      .measured("rho_0", rho0.value / degree, rho0.sigma / degree, "deg")
      .measured("rho_rate", p[ix::rho_rate] / degree, sd(ix::rho_rate) / degree, "deg/s");
  quantities.put(builder.build());

  // --- History ----------------------------------------------------------------------------
  const double coning_period = 2 * std::numbers::pi / std::abs(fit.p[ix::omega_c]);
  double window = std::max(coning_period, 4 * fit.start.spin_period_s);
  if (!std::isfinite(window)) window = 10.0;
  if (history_window.get()) window = *history_window.get();
  const auto windows = attitude::fit_history(fit_transits, fit, options, window);
  std::vector<double> ht, hra, hde, hrho, hcra, hsra, hsum, hws;
  std::vector<double> sra_, sde_, srho_, scra_, ssra_, ssum_, sws_;
  std::vector<std::int64_t> hn;
  for (const auto& w : windows) {
    const auto sdw = [&](const Eigen::VectorXd& g) {
      return std::sqrt(std::max(0.0, g.dot(w.covariance * g))) / degree;
    };
    ht.push_back(w.t_s);
    hra.push_back(wrap_360(w.p[ix::ra] / degree));
    hde.push_back(w.p[ix::de] / degree);
    hrho.push_back(w.p[ix::rho] / degree);
    hcra.push_back(wrap_360(w.p[ix::cra] / degree));
    hsra.push_back(wrap_360(w.p[ix::sra] / degree));
    hsum.push_back(wrap_360((w.p[ix::cra] + w.p[ix::sra]) / degree));
    hws.push_back(w.p[ix::spin] / degree);
    sra_.push_back(sdw(attitude::gradient::ra_c(n, w.t_s, w.t_s)));
    sde_.push_back(sdw(attitude::gradient::de_c(n, w.t_s, w.t_s)));
    srho_.push_back(sdw(attitude::gradient::rho(n, w.t_s, w.t_s)));
    scra_.push_back(sdw(attitude::gradient::cra(n, w.t_s, w.t_s)));
    ssra_.push_back(sdw(attitude::gradient::sra(n, w.t_s, w.t_s)));
    ssum_.push_back(sdw(attitude::gradient::cra_plus_sra(n, w.t_s, w.t_s)));
    sws_.push_back(sdw(attitude::gradient::omega_s(n, w.t_s, w.t_s)));
    hn.push_back(std::int64_t(w.transits));
  }
  auto hist = history.make();
  hist->metadata["status"] = std::string(star_status::identified);
  hist->metadata["window_s"] = fmt::format("{:.3f}", window);
  using H = StarAttitudeHistory;
  const auto put_h = [&](const RealColumn& key, std::vector<double> v, std::vector<double> s) {
    hist->set(key, std::move(v));
    hist->add_column("sigma_" + std::string(key.name), std::string(key.unit), std::move(s));
  };
  hist->set(H::t_s, std::move(ht));
  put_h(H::RA_C_deg, std::move(hra), std::move(sra_));
  put_h(H::DE_C_deg, std::move(hde), std::move(sde_));
  put_h(H::rho_deg, std::move(hrho), std::move(srho_));
  put_h(H::CRA_deg, std::move(hcra), std::move(scra_));
  put_h(H::SRA_deg, std::move(hsra), std::move(ssra_));
  put_h(H::CRA_plus_SRA_deg, std::move(hsum), std::move(ssum_));
  put_h(H::omega_s_deg_per_s, std::move(hws), std::move(sws_));
  hist->set(H::transits, std::move(hn));
  history.put(std::move(hist));
  context.info("history: {} windows of {:.2f} s", windows.size(), window);
  transits.put(std::move(rows));
}

}  // namespace larmor::starsensor

LARMOR_STAGE(larmor::starsensor::Attitude,
             "starsensor.attitude",
             "Attitude from identified star transits: batch Ceres fit with star-grouped "
             "covariance, and a windowed history");
