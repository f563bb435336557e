// currents.sheet_scores: the sheets found by any number of reductions against a simulator's
// truth (physics.md sec. 6), and what a large-scale sheet does to the magnetometer-only spin fit
// (the thesis's main finding, sec. 4.5).
//
// Matching. For each true sheet and each source (magnetometer, star_sensor, vector), the found
// row of that source with the most overlap in time, among rows with a J (along_field rows have
// none) and preferring detections (rows not flagged not_significant); its J error in per cent of
// the true J, its entry and exit errors in seconds. The overlap-weighted mean J of all the
// source's rows inside the true window is given beside it (a sheet the source split in parts).
// A true entry or exit outside the data is matched by a bound (the row's at_data_edge flag), so
// its time error measures the data's edge, not the method: the table says which.
//
// Absorption. The magnetometer alone fits a smooth omega_s(t) to SRA that it takes from the model
// field, so a slow change of phi_c goes into omega_s: with the star sensor's spin (starsensor
// .attitude's omega_s polynomial) the absorbed rate is omega_s(star) - omega_s(magnetometer fit)
// at each of `times_s`, beside the dphi_c/dt the true sheets make there (J_true times the kernel
// of the star-sensor inversion's `series`: inside a true window, J k(t)).
//
// Quantities (so report.summary shows them): J_sheet at each true sheet's midpoint per source
// (sources magnetometer.sheet_scores, starsensor.sheet_scores, ...: the comparison pairs them) with
// the truth, J_sheet_ratio (found / true), J_sheet_error (%), sheet_entry_error and
// sheet_exit_error (s); omega_s_absorbed at the times with the sheets' dphi_c/dt as its truth.

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "larmor/flight/currents.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/sdk.hpp"
#include "number_list.hpp"
#include "sheet_inversion.hpp"

namespace larmor::currents {

namespace sheet_score {
inline constexpr TextColumn source{"source", "", "the found sheets' source"};
inline constexpr IntegerColumn truth_row{"truth_row", "", "row of the true sheet"};
inline constexpr RealColumn true_t_enter{"true_t_enter_s", "s", "true entry"};
inline constexpr RealColumn true_t_exit{"true_t_exit_s", "s", "true exit"};
inline constexpr RealColumn true_J{"true_J_A_per_m2", "A/m^2", "true current density"};
inline constexpr RealColumn t_enter{"t_enter_s", "s", "matched row's entry (empty: no match)"};
inline constexpr RealColumn t_exit{"t_exit_s", "s", "matched row's exit"};
inline constexpr RealColumn J{"J_A_per_m2", "A/m^2", "matched row's J"};
inline constexpr RealColumn sigma_J{"sigma_J_A_per_m2", "A/m^2", "its sigma"};
inline constexpr RealColumn J_error{"J_error_percent", "%", "(J - true J) / |true J|"};
inline constexpr RealColumn J_ratio{"J_ratio", "", "J / true J"};
inline constexpr RealColumn entry_error{"entry_error_s", "s", "t_enter - true t_enter"};
inline constexpr RealColumn exit_error{"exit_error_s", "s", "t_exit - true t_exit"};
inline constexpr RealColumn overlap{"overlap_fraction", "", "overlap / true window"};
inline constexpr RealColumn weighted_J{
    "weighted_J_A_per_m2", "A/m^2", "overlap-weighted mean J of the source's rows in the window"};
inline constexpr IntegerColumn matched_flag{"matched_flag", "", "the matched row's flag bits"};
inline constexpr TextColumn note{"note", "", "bounds at the data's edge, no match"};

const Schema& schema() {
  static const Schema s{.name = "SheetScores",
                        .doc = "per true sheet and source: the matched found sheet and its errors",
                        .columns = {source, truth_row, true_t_enter, true_t_exit, true_J, t_enter,
                                    t_exit, J, sigma_J, J_error, J_ratio, entry_error, exit_error,
                                    overlap, weighted_J, matched_flag, note},
                        .flags = {},
                        .pass_through = false};
  return s;
}
}  // namespace sheet_score

namespace absorption {
inline constexpr RealColumn t_s{"t_s", "s", "flight time"};
inline constexpr RealColumn omega_s_star{"omega_s_star_deg_per_s", "deg/s",
                                         "the star sensor's omega_s"};
inline constexpr RealColumn omega_s_magnetometer{"omega_s_magnetometer_deg_per_s", "deg/s",
                                                 "the magnetometer-only spin fit's omega_s"};
inline constexpr RealColumn absorbed{"omega_s_absorbed_deg_per_s", "deg/s",
                                     "star - magnetometer: the rate put into the spin fit"};
inline constexpr RealColumn sheet_rate{"sheet_dphi_c_dt_deg_per_s", "deg/s",
                                       "dphi_c/dt the true sheets make (J k)"};
const Schema& schema() {
  static const Schema s{
      .name = "SpinAbsorption",
      .doc = "the spin rate a slow current puts into the magnetometer-only spin fit",
      .columns = {t_s, omega_s_star, omega_s_magnetometer, absorbed, sheet_rate},
      .flags = {},
      .pass_through = false};
  return s;
}
}  // namespace absorption

class SheetScores final : public Stage {
 public:
  InputList<Sheets> sheets{this, "sheets", "found sheets (currents.sheet_inversion, ...)"};
  OptionalInput<TruthSheets> truth{this, "truth", "the simulator's sheets (none: no scores)"};
  OptionalInput<SpinFit> spin_fit{this, "spin_fit",
                                  "the magnetometer-only spin fit (magnetometer.spin_phase)"};
  OptionalInput<StarAttitudeParameters> attitude{
      this,
      "attitude",
      "the star sensor's attitude (its omega_s polynomial about t_ref_s)",
      {StarAttitudeParameters::t_ref_s.optional(),
       StarAttitudeParameters::omega_s_a0_deg_per_s.optional(),
       StarAttitudeParameters::omega_s_a1_deg_per_s2.optional(),
       StarAttitudeParameters::omega_s_a2_deg_per_s3.optional()}};
  OptionalInput<Table> series{this,
                              "series",
                              "a sheet inversion's per-spin kernel (currents.sheet_inversion's "
                              "series, the star sensor's)",
                              {sheet_series::t_s, sheet_series::kernel}};

  Output<Table> scores{this, "scores", "per true sheet and source: the match and its errors",
                       sheet_score::schema()};
  Output<Table> spin_absorption{this, "spin_absorption",
                                "omega_s(star) - omega_s(magnetometer fit) at times_s",
                                absorption::schema()};
  Output<Quantities> quantities{this, "quantities",
                                "J_sheet with truth, its errors, omega_s_absorbed"};

  Param<std::string> times{this,
                           {.name = "times_s",
                            .doc = "times of the omega_s comparison (comma-separated seconds)",
                            .default_value = "100, 200, 300, 400, 500"}};

  void run(StageContext& context) override;
};

namespace {

struct FoundRow {
  double t_enter, t_exit, J, sigma_J;
  std::uint32_t flags;
};

// The quantities' source of a sheets source: magnetometer.sheet_scores, starsensor.sheet_scores
// (so the summary's comparison pairs the two instruments' rows), vector.sheet_scores.
std::string score_source(const std::string& source) {
  if (source == sheet_source::star_sensor) return "starsensor.sheet_scores";
  if (source == sheet_source::magnetometer) return "magnetometer.sheet_scores";
  return source + ".sheet_scores";
}

double overlap_of(double a0, double a1, double b0, double b1) {
  return std::max(0.0, std::min(a1, b1) - std::max(a0, b0));
}

// omega_s(t) of the star attitude: a0 + a1 (t - t_ref) + a2 (t - t_ref)^2 (deg/s); NaN without.
double star_omega_s(const StarAttitudeParameters* p, double t) {
  using P = StarAttitudeParameters;
  if (!p || p->rows() == 0 || !p->has(P::t_ref_s) || !p->has(P::omega_s_a0_deg_per_s))
    return no_value;
  const double dt = t - p->value(P::t_ref_s);
  double value = p->value(P::omega_s_a0_deg_per_s), power = 1;
  for (const RealColumn& key : {P::omega_s_a1_deg_per_s2, P::omega_s_a2_deg_per_s3}) {
    power *= dt;
    if (!p->has(key)) break;
    const double c = p->value(key);
    if (std::isfinite(c)) value += c * power;
  }
  return value;
}

// The magnetometer fit's omega_s(t) = a0 + a1 t + a2 t^2 (deg/s), NaN unless it fits omega_s.
double magnetometer_omega_s(const SpinFit* fit, double t) {
  if (!fit || fit->rows() == 0) return no_value;
  if (fit->has(SpinFit::rate) && fit->value(SpinFit::rate) != spin_rate::omega_s) return no_value;
  double value = fit->value(SpinFit::a0);
  for (const auto& [key, power] : {std::pair{SpinFit::a1, t}, std::pair{SpinFit::a2, t * t}})
    if (fit->has(key) && std::isfinite(fit->value(key))) value += fit->value(key) * power;
  return value;
}

}  // namespace

void SheetScores::run(StageContext& context) {
  // The found rows by source, in input order of the sources.
  std::vector<std::string> source_order;
  std::map<std::string, std::vector<FoundRow>> found;
  for (std::size_t s = 0; s < sheets.size(); ++s) {
    const auto& table = sheets[s];
    const auto source = table[Sheets::source];
    const auto te = table[Sheets::t_enter_s], tx = table[Sheets::t_exit_s];
    const auto J = table[Sheets::J_A_per_m2], sJ = table[Sheets::sigma_J_A_per_m2];
    const auto flags = table.flags();
    for (std::size_t i = 0; i < table.rows(); ++i) {
      if (!found.contains(source[i])) source_order.push_back(source[i]);
      found[source[i]].push_back({te[i], tx[i], J[i], sJ[i], flags.empty() ? 0u : flags[i]});
    }
    if (table.rows() == 0) {
      const auto status = table.metadata.find("status");
      context.info("{}: no sheets{}", sheets.source(s),
                   status != table.metadata.end() ? " (" + status->second + ")" : "");
    }
  }

  namespace c = sheet_score;
  std::vector<std::string> col_source, col_note;
  std::vector<std::int64_t> col_truth_row, col_flag;
  std::vector<double> col_te0, col_tx0, col_J0, col_te, col_tx, col_J, col_sJ, col_err, col_ratio,
      col_entry, col_exit, col_overlap, col_weighted;
  QuantitiesBuilder rows("currents.sheet_scores");

  const TruthSheets* true_sheets = truth.get();
  const std::size_t truth_rows = true_sheets ? true_sheets->rows() : 0;
  for (std::size_t r = 0; r < truth_rows; ++r) {
    const double ta = true_sheets->value(TruthSheets::t_enter_s, r);
    const double tb = true_sheets->value(TruthSheets::t_exit_s, r);
    const double J_true = true_sheets->value(TruthSheets::J_A_per_m2, r);
    const double middle = 0.5 * (ta + tb);
    for (const auto& source : source_order) {
      const auto& candidates = found[source];
      std::optional<std::size_t> best;
      double best_key = 0;
      double weighted = 0, covered = 0;
      for (std::size_t i = 0; i < candidates.size(); ++i) {
        const auto& f = candidates[i];
        if (!std::isfinite(f.J)) continue;
        const double o = overlap_of(ta, tb, f.t_enter, f.t_exit);
        if (o <= 0) continue;
        weighted += o * f.J;
        covered += o;
        // Detections first, then the overlap.
        const double key = o + ((f.flags & sheet_flag::not_significant) ? 0.0 : 1e9);
        if (!best || key > best_key) best = i, best_key = key;
      }
      col_source.push_back(source);
      col_truth_row.push_back(std::int64_t(r));
      col_te0.push_back(ta);
      col_tx0.push_back(tb);
      col_J0.push_back(J_true);
      col_weighted.push_back(covered > 0 ? weighted / covered : no_value);
      const std::string scored = score_source(source);
      QuantityRow J_row{
          .quantity = "J_sheet", .t_s = middle, .unit = "A/m^2", .source = scored, .truth = J_true};
      if (!best) {
        for (auto* column : {&col_te, &col_tx, &col_J, &col_sJ, &col_err, &col_ratio, &col_entry,
                             &col_exit, &col_overlap})
          column->push_back(no_value);
        col_flag.push_back(0);
        col_note.push_back("no found sheet with a J overlaps the true window");
        J_row.status = quantity_status::undetermined;
        rows.add(J_row);
        context.warn("{}: no sheet found for the true sheet {}-{} s (J {:g} A/m^2)", source, ta, tb,
                     J_true);
        continue;
      }
      const auto& f = candidates[*best];
      const double error = 100 * (f.J - J_true) / std::abs(J_true);
      col_te.push_back(f.t_enter);
      col_tx.push_back(f.t_exit);
      col_J.push_back(f.J);
      col_sJ.push_back(f.sigma_J);
      col_err.push_back(error);
      col_ratio.push_back(f.J / J_true);
      col_entry.push_back(f.t_enter - ta);
      col_exit.push_back(f.t_exit - tb);
      col_overlap.push_back(overlap_of(ta, tb, f.t_enter, f.t_exit) / (tb - ta));
      col_flag.push_back(f.flags);
      std::string note;
      if (f.flags & sheet_flag::at_data_edge)
        note = "an entry or exit at the data's edge is a bound: its time error is the data's";
      if (f.flags & sheet_flag::not_significant)
        note += (note.empty() ? "" : "; ") + std::string("not significant");
      col_note.push_back(note);
      J_row.value = f.J;
      J_row.sigma = f.sigma_J;
      rows.add(J_row);
      rows.add({.quantity = "J_sheet_ratio",
                .t_s = middle,
                .unit = "",
                .value = f.J / J_true,
                .sigma = f.sigma_J / std::abs(J_true),
                .source = scored});
      rows.add({.quantity = "J_sheet_error",
                .t_s = middle,
                .unit = "%",
                .value = error,
                .sigma = 100 * f.sigma_J / std::abs(J_true),
                .source = scored});
      rows.add({.quantity = "sheet_entry_error",
                .t_s = middle,
                .unit = "s",
                .value = f.t_enter - ta,
                .source = scored});
      rows.add({.quantity = "sheet_exit_error",
                .t_s = middle,
                .unit = "s",
                .value = f.t_exit - tb,
                .source = scored});
      context.info(
          "{} vs true sheet {}-{} s (J {:.3g} A/m^2): {:.2f}-{:.2f} s, J {:.4g} +- {:.2g} A/m^2 "
          "({:+.2f} %), entry {:+.2f} s, exit {:+.2f} s; overlap-weighted J {:.4g}{}",
          source, ta, tb, J_true, f.t_enter, f.t_exit, f.J, f.sigma_J, error, f.t_enter - ta,
          f.t_exit - tb, col_weighted.back(), note.empty() ? "" : " (" + note + ")");
    }
  }
  if (truth_rows == 0) context.info("no true sheets: nothing to score");

  auto table = scores.make();
  table->set(c::source, std::move(col_source))
      .set(c::truth_row, std::move(col_truth_row))
      .set(c::true_t_enter, std::move(col_te0))
      .set(c::true_t_exit, std::move(col_tx0))
      .set(c::true_J, std::move(col_J0))
      .set(c::t_enter, std::move(col_te))
      .set(c::t_exit, std::move(col_tx))
      .set(c::J, std::move(col_J))
      .set(c::sigma_J, std::move(col_sJ))
      .set(c::J_error, std::move(col_err))
      .set(c::J_ratio, std::move(col_ratio))
      .set(c::entry_error, std::move(col_entry))
      .set(c::exit_error, std::move(col_exit))
      .set(c::overlap, std::move(col_overlap))
      .set(c::weighted_J, std::move(col_weighted))
      .set(c::matched_flag, std::move(col_flag))
      .set(c::note, std::move(col_note));
  scores.put(std::move(table));

  // --- What the magnetometer-only spin fit absorbed -------------------------------------
  std::vector<double> kernel_t, kernel_k;
  if (const auto* s = series.get(); s && s->rows() > 0) {
    const auto st = (*s)[sheet_series::t_s];
    const auto sk = (*s)[sheet_series::kernel];
    for (std::size_t i = 0; i < s->rows(); ++i)
      if (std::isfinite(st[i]) && std::isfinite(sk[i]) &&
          (kernel_t.empty() || st[i] > kernel_t.back())) {
        kernel_t.push_back(st[i]);
        kernel_k.push_back(sk[i]);
      }
  }
  const auto sheet_rate_at = [&](double t) {
    if (kernel_t.empty() || t < kernel_t.front() || t > kernel_t.back()) return no_value;
    const auto k =
        std::size_t(std::lower_bound(kernel_t.begin(), kernel_t.end(), t) - kernel_t.begin());
    const double kernel = kernel_k[std::min(k, kernel_k.size() - 1)];
    double rate = 0;
    for (std::size_t r = 0; r < truth_rows; ++r)
      if (t >= true_sheets->value(TruthSheets::t_enter_s, r) &&
          t <= true_sheets->value(TruthSheets::t_exit_s, r))
        rate += true_sheets->value(TruthSheets::J_A_per_m2, r) * kernel;
    return rate;
  };
  namespace a = absorption;
  std::vector<double> at, star_w, mag_w, absorbed_w, sheet_w;
  for (double t : plugins::number_list(times)) {
    const double star = star_omega_s(attitude.get(), t);
    const double magnetometer = magnetometer_omega_s(spin_fit.get(), t);
    const double absorbed = star - magnetometer;
    const double sheet = truth_rows > 0 ? sheet_rate_at(t) : no_value;
    at.push_back(t);
    star_w.push_back(star);
    mag_w.push_back(magnetometer);
    absorbed_w.push_back(absorbed);
    sheet_w.push_back(sheet);
    QuantityRow row{.quantity = "omega_s_absorbed",
                    .t_s = t,
                    .unit = "deg/s",
                    .value = absorbed,
                    .source = "magnetometer.spin_phase",
                    .truth = sheet};
    if (!std::isfinite(absorbed)) row.status = quantity_status::undetermined;
    rows.add(row);
    if (std::isfinite(absorbed))
      context.info(
          "t = {} s: omega_s star {:.5f}, magnetometer fit {:.5f} deg/s: absorbed "
          "{:+.5f} deg/s; the true sheets' dphi_c/dt {:+.5f} deg/s",
          t, star, magnetometer, absorbed, sheet);
  }
  auto absorption_table = spin_absorption.make();
  absorption_table->set(a::t_s, std::move(at))
      .set(a::omega_s_star, std::move(star_w))
      .set(a::omega_s_magnetometer, std::move(mag_w))
      .set(a::absorbed, std::move(absorbed_w))
      .set(a::sheet_rate, std::move(sheet_w));
  spin_absorption.put(std::move(absorption_table));
  quantities.put(rows.build());
}

}  // namespace larmor::currents

LARMOR_STAGE(larmor::currents::SheetScores,
             "currents.sheet_scores",
             "Found sheets against the simulator's truth; the spin rate the magnetometer absorbs");
