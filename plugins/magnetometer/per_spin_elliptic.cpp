// magnetometer.per_spin_elliptic: field magnitude Bg and angle theta (to the field's tail)
// per spin from the RLCD counts, by the elliptic inversion of physics.md sec. 4.2, tagged at
// the spin midpoint and corrected for the field's drift within the spin.
//
// Drift correction (first order). The inversion assumes a steady field; a field drifting at
// dBg/dt, dtheta/dt biases the result. For each spin the rates are estimated from the raw
// results of the adjacent good spins (central difference when both sides exist within
// `drift_max_gap_spins`, one-sided otherwise; none: flag drift_uncorrected), chosen from the
// flags before the drift pass (drift_neighbours.hpp). The bias is then
// computed with the exact no-coning forward model: RLCD counts (unfloored) are generated for
// a spin with the same period and duty cycle whose field drifts linearly at those rates through
// the raw (Bg, theta) at the midpoint; their inversion minus the raw result is the bias, which
// is subtracted. (Without drift the same counts invert back to the raw result to ~1e-10 nT.)

#include <cmath>
#include <numbers>
#include <optional>

#include "drift_neighbours.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/physics/inversion.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/physics/rlcd.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::magnetometer {

namespace {
using larmor::units::degree;
}

class PerSpinElliptic final : public Stage {
 public:
  Input<TimedSpinCounts> spins{this, "spins", "per-spin counts on payload time (light_time)"};
  Input<FlightMeta> flight{this, "flight", "flight metadata (K, f_R, bias calibration)"};
  Output<PerSpinField> per_spin{this, "per_spin",
                                "spin, t_max_s, t_mid_s, period_s, Bg_nT, theta_deg, branch, flag"};

  Param<std::string> branch{this,
                            {.name = "branch",
                             .doc = "solution branch: fixed plus or minus, or by continuity",
                             .default_value = "continuity",
                             .choices = {"continuity", "plus", "minus"}}};
  Param<std::string> initial_branch{this,
                                    {.name = "initial_branch",
                                     .doc = "branch of the first spin when choosing by continuity",
                                     .default_value = "plus",
                                     .choices = {"plus", "minus"}}};
  Param<bool> drift_correction{
      this,
      {.name = "drift_correction",
       .doc = "correct the field's drift within a spin to first order from its neighbours",
       .default_value = true}};
  Param<std::int64_t> drift_max_gap{
      this,
      {.name = "drift_max_gap_spins",
       .unit = "spins",
       .doc = "farthest neighbour (in spin counts) used to estimate the drift rates",
       .default_value = 3,
       .min = 1,
       .max = 50}};
  Param<double> B0{this,
                   {.name = "B0_nT",
                    .unit = "nT",
                    .doc = "bias magnitude (default: flight.yaml magnetometer.bias.B0_nT)",
                    .optional = true,
                    .min = 0.0,
                    .max = 1e5}};
  Param<double> gamma{this,
                      {.name = "gamma_deg",
                       .unit = "deg",
                       .doc = "bias elevation (default: flight.yaml magnetometer.bias)",
                       .optional = true,
                       .min = -89.0,
                       .max = 89.0}};

  void run(StageContext& context) override;

 private:
  struct Raw {
    std::int64_t spin;
    double t1, t_max, t_mid, period;
    physics::SpinCounts counts;
    physics::SpinInversion inversion;
    bool use_plus = true;
    double Bg = 0, theta = 0;  // chosen branch, raw
  };
  void choose_branches(std::vector<Raw>& raw, std::vector<std::uint32_t>& flags) const;
  static physics::FieldBranch pick(const Raw& r) {
    return r.use_plus ? r.inversion.plus : r.inversion.minus;
  }
};

namespace {

// Unfloored counts of one no-coning spin whose field drifts linearly about the midpoint.
std::optional<physics::SpinCounts> drifting_spin_counts(double Bg,
                                                        double theta,
                                                        double Bg_rate,
                                                        double theta_rate,
                                                        double period,
                                                        double high_fraction,
                                                        const physics::InversionSetup& setup) {
  const physics::BiasField bias{setup.B0_nT, setup.gamma, 0.0};
  const double K = setup.K_Hz_per_nT;
  // Local time tau from the spin midpoint; the peak is at the middle of the high half.
  const double tau1 = -period / 2, tau_peak = tau1 + high_fraction * period / 2;
  auto f = [=](double tau) {
    const double psi = -2 * std::numbers::pi * (tau - tau_peak) / period;
    return physics::no_coning_frequency_Hz(Bg + Bg_rate * tau, theta + theta_rate * tau, bias, K,
                                           psi);
  };
  // The level that gives this duty cycle in the steady spin: f at the ends of the high half.
  const double level_Hz =
      physics::no_coning_frequency_Hz(Bg, theta, bias, K, std::numbers::pi * high_fraction);
  physics::RlcdSettings settings;
  settings.level_Hz = level_Hz;
  settings.reference_frequency_Hz = setup.reference_frequency_Hz;
  settings.search_step_s = period / 128;
  settings.t_begin_s = tau1 - 0.25 * period;
  settings.t_end_s = -tau1 + 0.25 * period;
  const auto spins = physics::count_spins(f, settings);
  for (const auto& spin : spins)
    if (std::abs(spin.t1_s - tau1) < 0.1 * period)
      return physics::SpinCounts{spin.R1_real, spin.R2_real, spin.C1_real, spin.C2_real};
  return std::nullopt;
}

}  // namespace

void PerSpinElliptic::choose_branches(std::vector<Raw>& raw,
                                      std::vector<std::uint32_t>& flags) const {
  if (branch() != "continuity") {
    for (auto& r : raw) r.use_plus = branch() == "plus";
    return;
  }
  // Follow theta: pick the branch nearest to the linear extrapolation of the last two.
  std::optional<std::size_t> previous, before_previous;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    auto& r = raw[i];
    if (r.inversion.status != physics::InversionStatus::ok) continue;
    if (!previous) {
      r.use_plus = initial_branch() == "plus";
    } else {
      double predicted = pick(raw[*previous]).theta;
      if (before_previous) {
        const auto& a = raw[*before_previous];
        const auto& b = raw[*previous];
        predicted += (pick(b).theta - pick(a).theta) / (b.t_mid - a.t_mid) * (r.t_mid - b.t_mid);
      }
      const double to_plus = std::abs(r.inversion.plus.theta - predicted);
      const double to_minus = std::abs(r.inversion.minus.theta - predicted);
      r.use_plus = to_plus <= to_minus;
      if (std::abs(to_plus - to_minus) < 0.05 * degree) flags[i] |= per_spin_flag::branch_jump;
    }
    before_previous = previous;
    previous = i;
  }
}

void PerSpinElliptic::run(StageContext& context) {
  const auto& input = spins.get();
  const auto& magnetometer = flight->require_magnetometer();
  const double gamma_deg = gamma.get().value_or(magnetometer.bias.gamma_deg);
  const physics::InversionSetup setup{magnetometer.f_R_Hz, magnetometer.K_Hz_per_nT,
                                      B0.get().value_or(magnetometer.bias.B0_nT),
                                      gamma_deg * degree};

  using In = TimedSpinCounts;
  const auto spin = input[In::spin];
  const auto t1 = input[In::t1_s];
  const auto R1 = input[In::R1], R2 = input[In::R2];
  const auto C1 = input[In::C1], C2 = input[In::C2];
  const auto in_flags = input.flags();

  std::vector<Raw> raw;
  std::vector<std::uint32_t> flags;
  std::optional<double> warm;
  for (std::size_t i = 0; i < input.rows(); ++i) {
    if (in_flags[i] != 0) continue;
    Raw r;
    r.spin = spin[i];
    r.counts = {double(R1[i]), double(R2[i]), double(C1[i]), double(C2[i])};
    r.period = (r.counts.R1 + r.counts.R2) / setup.reference_frequency_Hz;
    r.t1 = t1[i];
    r.t_max = t1[i] + r.counts.R1 / (2 * setup.reference_frequency_Hz);
    r.t_mid = t1[i] + r.period / 2;
    r.inversion = physics::invert_spin(r.counts, setup, warm);
    if (r.inversion.status == physics::InversionStatus::ok) warm = r.inversion.k2;
    raw.push_back(r);
    flags.push_back(
        r.inversion.status == physics::InversionStatus::ok ? 0u : per_spin_flag::no_solution);
  }
  choose_branches(raw, flags);
  std::size_t failed = 0;
  for (auto& r : raw) {
    if (r.inversion.status != physics::InversionStatus::ok) {
      ++failed;
      if (failed <= 5)
        context.warn("spin {}: no solution ({}); flagged", r.spin, to_string(r.inversion.status));
      continue;
    }
    r.Bg = pick(r).Bg_nT;
    r.theta = pick(r).theta;
  }

  std::vector<double> Bg(raw.size()), theta(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) {
    Bg[i] = raw[i].Bg;
    theta[i] = raw[i].theta;
  }
  if (drift_correction()) {
    std::vector<bool> usable(raw.size());
    std::vector<std::int64_t> spin_number(raw.size());
    for (std::size_t j = 0; j < raw.size(); ++j) {
      usable[j] = (flags[j] & ~per_spin_flag::branch_jump) == 0;
      spin_number[j] = raw[j].spin;
    }
    const auto neighbours = drift_neighbours(spin_number, usable, drift_max_gap());
    std::size_t uncorrected = 0;
    for (std::size_t i = 0; i < raw.size(); ++i) {
      if (!usable[i]) continue;
      const auto [before, after] = neighbours[i];
      if (!before && !after) {
        flags[i] |= per_spin_flag::drift_uncorrected;
        ++uncorrected;
        continue;
      }
      const auto& earlier = raw[before.value_or(i)];
      const auto& later = raw[after.value_or(i)];
      const double dt = later.t_mid - earlier.t_mid;
      const double Bg_rate = (later.Bg - earlier.Bg) / dt;
      const double theta_rate = (later.theta - earlier.theta) / dt;
      const double high_fraction = raw[i].counts.R1 / (raw[i].counts.R1 + raw[i].counts.R2);
      const auto drifting = drifting_spin_counts(raw[i].Bg, raw[i].theta, Bg_rate, theta_rate,
                                                 raw[i].period, high_fraction, setup);
      const auto biased = drifting ? physics::invert_spin(*drifting, setup, raw[i].inversion.k2)
                                   : physics::SpinInversion{};
      if (biased.status != physics::InversionStatus::ok) {
        flags[i] |= per_spin_flag::drift_uncorrected;
        ++uncorrected;
        continue;
      }
      const auto& drifted = raw[i].use_plus ? biased.plus : biased.minus;
      Bg[i] -= drifted.Bg_nT - raw[i].Bg;
      theta[i] -= drifted.theta - raw[i].theta;
      if (i % 64 == 0) context.progress(double(i) / double(raw.size()));
    }
    if (uncorrected > 0)
      context.warn("{} spins without a usable neighbour: drift not corrected (flag bit {})",
                   uncorrected, per_spin_flag::drift_uncorrected);
  }

  // Spins without a solution carry no numbers: they are left out, and counted.
  std::vector<std::int64_t> out_spin;
  std::vector<double> out_t_max, out_t_mid, out_period, out_Bg, out_theta;
  std::vector<std::string> out_branch;
  std::vector<std::uint32_t> out_flags;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    if (flags[i] & per_spin_flag::no_solution) continue;
    out_spin.push_back(raw[i].spin);
    out_t_max.push_back(raw[i].t_max);
    out_t_mid.push_back(raw[i].t_mid);
    out_period.push_back(raw[i].period);
    out_Bg.push_back(Bg[i]);
    out_theta.push_back(theta[i] / degree);
    out_branch.push_back(raw[i].use_plus ? "plus" : "minus");
    out_flags.push_back(flags[i]);
  }
  context.info("{} spins inverted, {} without a solution, drift correction {}", out_spin.size(),
               failed, drift_correction() ? "on" : "off");
  using Out = PerSpinField;
  auto product = per_spin.make();
  product->set(Out::spin, std::move(out_spin));
  product->set(Out::t_max_s, std::move(out_t_max));
  product->set(Out::t_mid_s, std::move(out_t_mid));
  product->set(Out::period_s, std::move(out_period));
  product->set(Out::Bg_nT, std::move(out_Bg));
  product->set(Out::theta_deg, std::move(out_theta));
  product->set(Out::branch, std::move(out_branch));
  product->set_flags(std::move(out_flags));
  product->always_write_flags = true;
  product->metadata["B0_nT"] = fmt::format("{}", setup.B0_nT);
  product->metadata["gamma_deg"] = fmt::format("{}", gamma_deg);
  product->metadata["drift_correction"] = drift_correction() ? "true" : "false";
  per_spin.put(std::move(product));
}

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::PerSpinElliptic,
             "magnetometer.per_spin_elliptic",
             "Per-spin field magnitude and direction from RLCD counts (elliptic inversion)");
