// report.per_spin_scores: how well the magnetometer reduction did against a simulated flight's
// truth, as quantities: the per-spin Bg and theta RMS errors against the midpoint truth
// (joined on the spin counter) and the largest |omega_s fit - truth| over a span. Each row has
// truth 0, so the summary's value - truth is the score itself. Without truth: no rows.

#include <algorithm>
#include <cmath>
#include <map>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/flight/truth.hpp"
#include "larmor/physics/polynomial.hpp"
#include "larmor/sdk.hpp"

namespace larmor::report {

class PerSpinScores final : public Stage {
 public:
  Input<PerSpinField> per_spin{this, "per_spin", "the per-spin inversion (Bg_nT, theta_deg)"};
  OptionalInput<SpinFit> spin_fit{this, "spin_fit", "the spin-rate polynomial, one row"};
  Input<TruthSpins> truth_spins{this, "truth_spins",
                                "simulator truth per spin; no rows for a real flight"};
  Output<Quantities> quantities{this, "quantities",
                                "Bg_rms_vs_truth, theta_rms_vs_truth, omega_s_fit_max_error"};
  Param<double> spin_check_from{this,
                                {.name = "spin_check_from_s",
                                 .unit = "s",
                                 .doc = "start of the span where the omega_s fit is scored",
                                 .default_value = 100.0}};
  Param<double> spin_check_to{this,
                              {.name = "spin_check_to_s",
                               .unit = "s",
                               .doc = "end of the span where the omega_s fit is scored",
                               .default_value = 450.0}};

  void run(StageContext& context) override;

 private:
  static constexpr std::string_view source = "report.per_spin_scores";
};

namespace {

// A score: a measured value whose truth is 0.
QuantityRow score(std::string_view quantity, double value, std::string_view unit) {
  QuantityRow row;
  row.quantity = quantity;
  row.unit = unit;
  row.value = value;
  row.truth = 0;
  return row;
}

// The omega_s polynomial's coefficients a0, a1, a2 that the fit wrote.
std::vector<double> spin_coefficients(const Table& fit) {
  std::vector<double> c{fit.value(SpinFit::a0)};
  if (fit.has(SpinFit::a1)) c.push_back(fit.value(SpinFit::a1));
  if (fit.has(SpinFit::a1) && fit.has(SpinFit::a2)) c.push_back(fit.value(SpinFit::a2));
  return c;
}

}  // namespace

void PerSpinScores::run(StageContext& context) {
  QuantitiesBuilder rows{std::string(source)};
  const auto& truth = truth_spins.get();
  if (truth.rows() == 0) {
    context.info("no simulator truth: no scores");
    quantities.put(rows.build());
    return;
  }

  // Per-spin field against the midpoint truth, joined on the spin counter.
  std::map<std::int64_t, std::size_t> truth_row;
  const auto truth_spin = truth[TruthSpins::spin];
  for (std::size_t i = 0; i < truth_spin.size(); ++i) truth_row[truth_spin[i]] = i;
  const auto& field = per_spin.get();
  const auto spin = field[PerSpinField::spin];
  const auto Bg = field[PerSpinField::Bg_nT];
  const auto theta = field[PerSpinField::theta_deg];
  const auto Bg_truth = truth[TruthSpins::Bg_mid_nT];
  const auto theta_truth = truth[TruthSpins::theta_mid_deg];
  double sum_Bg = 0, sum_theta = 0;
  std::size_t matched = 0;
  for (std::size_t i = 0; i < spin.size(); ++i) {
    const auto it = truth_row.find(spin[i]);
    if (it == truth_row.end()) continue;
    const double dBg = Bg[i] - Bg_truth[it->second];
    const double dtheta = theta[i] - theta_truth[it->second];
    sum_Bg += dBg * dBg;
    sum_theta += dtheta * dtheta;
    ++matched;
  }
  if (matched > 0) {
    const auto n = static_cast<double>(matched);
    rows.add(score("Bg_rms_vs_truth", std::sqrt(sum_Bg / n), "nT"));
    rows.add(score("theta_rms_vs_truth", std::sqrt(sum_theta / n), "deg"));
  }
  context.info("{} spins scored against the simulator's truth", matched);

  // The omega_s fit against the true omega_s(t), every second over the span.
  // Scored only when the fit is of omega_s itself (without coning it is of omega_s + omega_c).
  if (const auto* fit = spin_fit.get();
      fit != nullptr && fit->rows() > 0 && fit->value(SpinFit::rate) == "omega_s") {
    std::vector<double> times;
    for (double t = spin_check_from(); t <= spin_check_to(); t += 1.0) times.push_back(t);
    const auto true_rows = truth_quantities(truth, times);
    const auto coefficients = spin_coefficients(*fit);
    const auto names = (*true_rows)[Quantities::quantity];
    const auto at = (*true_rows)[Quantities::t_s];
    const auto value = (*true_rows)[Quantities::number];
    double worst = 0;
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == "omega_s")
        worst =
            std::max(worst, std::abs(physics::polynomial_value(coefficients, at[i]) - value[i]));
    rows.add(score("omega_s_fit_max_error", worst, "deg/s"));
    context.info("omega_s fit scored over {:g}-{:g} s", spin_check_from(), spin_check_to());
  }
  quantities.put(rows.build());
}

}  // namespace larmor::report

LARMOR_STAGE(larmor::report::PerSpinScores,
             "report.per_spin_scores",
             "Scores of the per-spin field and the spin fit against a simulated flight's truth");
