// report.summary: each attitude quantity of physics.md sec. 5 as the simulator's truth, as
// reduced from the magnetometer, and as the 1978 thesis reported it (its magnetometer-only
// values), with the differences. Truth comes from the simulator's per-spin truth table; a
// real flight has none, and its rows then carry only the reduced and thesis values.

#include <cmath>
#include <map>
#include <optional>
#include <span>

#include "larmor/flight/flight.hpp"
#include "larmor/physics/polynomial.hpp"
#include "larmor/sdk.hpp"

namespace larmor::report {

namespace {

// The thesis's magnetometer-only results (physics.md sec. 4.6 and 5); omega_s as eq. 3-8.
struct ThesisValues {
  double omega_c_deg_per_s = 44.25;
  double rho0_deg = 0.22, rho_rate_deg_per_s = 0.000076;
  double theta_c0_deg = 45.206, theta_c_rate_deg_per_s = -0.00801;
  double CRA_200_deg = 345.32, SRA_200_deg = 137.5;
  double omega_s_a0 = 848.079, omega_s_a1 = -0.5999e-3, omega_s_a2 = 0.24e-6;
  double RA_C_deg = 251.84, DE_C_deg = 75.11, zenith_deg = 31.85, azimuth_deg = 28.09;
};

}  // namespace

class Summary final : public Stage {
 public:
  Input<PerSpinField> per_spin{this, "per_spin", "the per-spin inversion (Bg_nT, theta_deg)"};
  OptionalInput<Table> truth_spins{
      this, "truth_spins", "simulator truth per spin (formats.md); empty for a real flight"};
  OptionalInput<Table> coning{this, "coning", "coning parameters, one row"};
  OptionalInput<Table> theta_c_fit{this, "theta_c_fit", "the linear fit of theta_c(t), one row"};
  OptionalInput<Table> spin_fit{this, "spin_fit", "omega_s polynomial, one row"};
  OptionalInput<Table> rotation_angles{this, "rotation_angles", "CRA and SRA at t_ref, one row"};
  OptionalInput<Table> center{this, "center", "coning center, the first row is used"};
  Output<Table> summary{this, "summary",
                        "quantity, unit, truth, reduced, thesis, reduced_minus_truth, "
                        "thesis_minus_truth"};

  Param<double> t_ref{this,
                      {.name = "t_ref_s",
                       .unit = "s",
                       .doc = "reference time of CRA, SRA, omega_s and the coning center",
                       .default_value = 200.0}};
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
  Param<bool> thesis{this,
                     {.name = "thesis_values",
                      .doc = "add the 1978 thesis's magnetometer-only values (the 1978 flight)",
                      .default_value = true}};

  void run(StageContext& context) override;

 private:
  struct Row {
    std::string quantity, unit;
    std::optional<double> truth, reduced, thesis;
  };
  std::vector<Row> rows_;
  void add(std::string quantity,
           std::string unit,
           std::optional<double> truth,
           std::optional<double> reduced,
           std::optional<double> thesis_value) {
    rows_.push_back({std::move(quantity), std::move(unit), truth, reduced,
                     thesis() ? thesis_value : std::nullopt});
  }
};

namespace {

constexpr double full_turn_deg = 360.0;

// Least-squares polynomial coefficients of a truth series; too few rows is a data error.
std::vector<double> polyfit(std::span<const double> t, std::span<const double> y, int degree) {
  if (t.size() < static_cast<std::size_t>(degree + 2))
    throw DataError(fmt::format("report.summary: {} truth rows cannot fix a degree-{} polynomial",
                                t.size(), degree));
  return physics::fit_polynomial(t, y, degree).coefficients;
}

std::vector<double> unwrapped_deg(std::span<const double> angles) {
  std::vector<double> out(angles.begin(), angles.end());
  for (std::size_t i = 1; i < out.size(); ++i)
    out[i] = out[i - 1] + std::remainder(out[i] - out[i - 1], full_turn_deg);
  return out;
}

double wrapped_deg(double angle) {
  const double a = std::fmod(angle, full_turn_deg);
  return a < 0 ? a + full_turn_deg : a;
}

std::optional<double> cell(const OptionalInput<Table>& table, const std::string& column) {
  if (!table.connected() || table.get()->rows() == 0 || !table.get()->has_column(column))
    return std::nullopt;
  return table.get()->doubles(column)[0];
}

std::string text_of(const std::optional<double>& value) {
  return value ? fmt::format("{:.10g}", *value) : std::string();
}

}  // namespace

void Summary::run(StageContext& context) {
  const ThesisValues paper;
  const double t0 = t_ref();
  const bool has_truth = truth_spins.connected() && truth_spins.get()->rows() > 2;

  // Truth, from the simulator's per-spin table (payload time of each spin's peak of f).
  std::optional<double> true_omega_c, true_rho0, true_rho_rate, true_theta_c0, true_theta_c_rate,
      true_CRA, true_SRA, true_omega_s, true_RA, true_DE;
  std::vector<double> true_spin_rate;
  if (has_truth) {
    const auto& truth = *truth_spins.get();
    const auto t = truth.doubles("t_max_s");
    const auto cra = unwrapped_deg(truth.doubles("CRA_deg"));
    // SRA advances by almost a full turn between peaks (the magnetometer's apparent spin is
    // omega_s + omega_c cos rho), so it is unwrapped about 360 deg per spin minus the coning
    // rotation, which advances by only ~18 deg per spin and unwraps by itself.
    const auto spin = truth.integers("spin");
    const auto sra_raw = truth.doubles("SRA_deg");
    std::vector<double> sra(sra_raw.begin(), sra_raw.end());
    for (std::size_t i = 1; i < sra.size(); ++i) {
      const double expected =
          full_turn_deg * static_cast<double>(spin[i] - spin[i - 1]) - (cra[i] - cra[i - 1]);
      sra[i] = sra[i - 1] + expected +
               std::remainder(sra_raw[i] - sra_raw[i - 1] - expected, full_turn_deg);
    }
    const auto cra_fit = polyfit(t, cra, 2);
    true_omega_c = physics::polynomial_derivative(cra_fit)[0] + 2 * cra_fit[2] * t0;
    true_CRA = wrapped_deg(physics::polynomial_value(cra_fit, t0));
    const auto rho_fit = polyfit(t, truth.doubles("rho_deg"), 1);
    true_rho0 = rho_fit[0];
    true_rho_rate = rho_fit[1];
    const auto theta_c_fit_truth = polyfit(t, truth.doubles("theta_c_deg"), 1);
    true_theta_c0 = theta_c_fit_truth[0];
    true_theta_c_rate = theta_c_fit_truth[1];
    // omega_s of the simulated flight is a low-order polynomial: a cubic in SRA is exact.
    const auto sra_fit = polyfit(t, sra, 3);
    true_SRA = wrapped_deg(physics::polynomial_value(sra_fit, t0));
    true_spin_rate = physics::polynomial_derivative(sra_fit);
    true_omega_s = physics::polynomial_value(true_spin_rate, t0);
    true_RA = physics::polynomial_value(polyfit(t, truth.doubles("RA_C_deg"), 1), t0);
    true_DE = physics::polynomial_value(polyfit(t, truth.doubles("DE_C_deg"), 1), t0);
  }

  // BRIDGE (a2): the inertial omega_c comes from the coning center.
  add("omega_c", "deg/s", true_omega_c, cell(center, "omega_c_deg_per_s"), paper.omega_c_deg_per_s);
  add("rho(0 s)", "deg", true_rho0, cell(coning, "rho_deg"), paper.rho0_deg);
  add("rho rate", "deg/s", true_rho_rate, cell(coning, "rho_rate_deg_per_s"),
      paper.rho_rate_deg_per_s);
  add("theta_c(0 s)", "deg", true_theta_c0, cell(theta_c_fit, "theta_c0_deg"), paper.theta_c0_deg);
  add("theta_c rate", "deg/s", true_theta_c_rate, cell(theta_c_fit, "theta_c_rate_deg_per_s"),
      paper.theta_c_rate_deg_per_s);

  std::optional<double> reduced_omega_s;
  std::optional<double> worst_spin_rate_error;
  if (spin_fit.connected() && spin_fit.get()->rows() > 0) {
    // Every coefficient the fit wrote: omega_s_a0_deg_per_s, omega_s_a1_deg_per_s2, ...
    std::vector<double> c;
    for (int k = 0;; ++k) {
      const auto coefficient =
          cell(spin_fit, k == 0 ? std::string("omega_s_a0_deg_per_s")
                                : fmt::format("omega_s_a{}_deg_per_s{}", k, k + 1));
      if (!coefficient) break;
      c.push_back(*coefficient);
    }
    if (c.empty()) throw DataError("input 'spin_fit' has no column omega_s_a0_deg_per_s");
    reduced_omega_s = physics::polynomial_value(c, t0);
    if (has_truth) {
      double worst = 0;
      for (double t = spin_check_from(); t <= spin_check_to(); t += 1.0)
        worst = std::max(worst, std::abs(physics::polynomial_value(c, t) -
                                         physics::polynomial_value(true_spin_rate, t)));
      worst_spin_rate_error = worst;
    }
  }
  const std::vector<double> paper_spin{paper.omega_s_a0, paper.omega_s_a1, paper.omega_s_a2};
  add(fmt::format("omega_s({:g} s)", t0), "deg/s", true_omega_s, reduced_omega_s,
      physics::polynomial_value(paper_spin, t0));
  if (worst_spin_rate_error)
    add(fmt::format("max |omega_s fit - truth| over {:g}-{:g} s", spin_check_from(),
                    spin_check_to()),
        "deg/s", 0.0, worst_spin_rate_error, std::nullopt);
  add(fmt::format("CRA({:g} s)", t0), "deg", true_CRA, cell(rotation_angles, "CRA_deg"),
      paper.CRA_200_deg);
  add(fmt::format("SRA({:g} s)", t0), "deg", true_SRA, cell(rotation_angles, "SRA_deg"),
      paper.SRA_200_deg);
  add(fmt::format("RA of C ({:g} s)", t0), "deg", true_RA, cell(center, "RA_deg"), paper.RA_C_deg);
  add(fmt::format("DE of C ({:g} s)", t0), "deg", true_DE, cell(center, "DE_deg"), paper.DE_C_deg);
  add("zenith angle of C", "deg", std::nullopt, cell(center, "zenith_angle_deg"), paper.zenith_deg);
  add("azimuth of C", "deg", std::nullopt, cell(center, "azimuth_deg"), paper.azimuth_deg);

  // Per-spin field against the simulator's midpoint truth, joined on the spin counter.
  if (has_truth) {
    const auto& truth = *truth_spins.get();
    std::map<std::int64_t, std::size_t> truth_row;
    const auto truth_spin = truth.integers("spin");
    for (std::size_t i = 0; i < truth_spin.size(); ++i) truth_row[truth_spin[i]] = i;
    const auto& field = per_spin.get();
    const auto spin = field.integers("spin");
    double sum_Bg = 0, sum_theta = 0;
    std::size_t matched = 0;
    for (std::size_t i = 0; i < spin.size(); ++i) {
      const auto it = truth_row.find(spin[i]);
      if (it == truth_row.end()) continue;
      const double dBg = field.doubles("Bg_nT")[i] - truth.doubles("Bg_mid_nT")[it->second];
      const double dtheta =
          field.doubles("theta_deg")[i] - truth.doubles("theta_mid_deg")[it->second];
      sum_Bg += dBg * dBg;
      sum_theta += dtheta * dtheta;
      ++matched;
    }
    if (matched > 0) {
      add("per-spin Bg RMS error vs midpoint truth", "nT", 0.0, std::sqrt(sum_Bg / matched),
          std::nullopt);
      add("per-spin theta RMS error vs midpoint truth", "deg", 0.0, std::sqrt(sum_theta / matched),
          std::nullopt);
      context.info("{} spins scored against the simulator's truth", matched);
    }
  } else {
    context.info("no simulator truth: the summary has the reduced and thesis values only");
  }

  std::vector<std::string> quantity, unit, truth_text, reduced_text, thesis_text, minus_truth,
      thesis_minus_truth;
  for (const auto& row : rows_) {
    quantity.push_back(row.quantity);
    unit.push_back(row.unit);
    truth_text.push_back(text_of(row.truth));
    reduced_text.push_back(text_of(row.reduced));
    thesis_text.push_back(text_of(row.thesis));
    const bool angle = row.unit == "deg" && row.quantity.find("RMS") == std::string::npos;
    const auto difference = [angle](std::optional<double> a, std::optional<double> b) {
      if (!a || !b) return std::optional<double>();
      return std::optional<double>(angle ? std::remainder(*a - *b, full_turn_deg) : *a - *b);
    };
    minus_truth.push_back(text_of(difference(row.reduced, row.truth)));
    thesis_minus_truth.push_back(text_of(difference(row.thesis, row.truth)));
  }
  auto table = std::make_shared<Table>();
  table->add_column("quantity", "", std::move(quantity))
      .add_column("unit", "", std::move(unit))
      .add_column("truth", "", std::move(truth_text))
      .add_column("reduced", "", std::move(reduced_text))
      .add_column("thesis", "", std::move(thesis_text))
      .add_column("reduced_minus_truth", "", std::move(minus_truth))
      .add_column("thesis_minus_truth", "", std::move(thesis_minus_truth));
  table->metadata["t_ref_s"] = fmt::format("{:g}", t0);
  table->metadata["truth"] = has_truth ? "simulator truth_spins" : "none";
  summary.put(std::move(table));
}

}  // namespace larmor::report

LARMOR_STAGE(larmor::report::Summary,
             "report.summary",
             "Attitude results as truth, as reduced and as the thesis reported them");
