// magnetometer.approximation_error: the error of the no-coning inversion (physics.md sec. 4.2,
// last paragraph; thesis sec. 3.2.3, "Sandel's method").
//
// A steady field of magnitude Bg is seen by a payload that cones (half-angle rho, rate omega_c)
// and spins (omega_s). For each coning phase one spin is placed so that f peaks there, the
// exact model f(t) = K |B^B(t) + b^B| is counted by the RLCD with unfloored (real-valued)
// counts, so that counting noise does not mask the approximation error, the counts are inverted
// with the no-coning elliptic formulas, and the result is compared with the truth: Bg (steady)
// and theta at (a) the true time of the peak of f, (b) the spin midpoint (t1 + t3)/2, and also
// (c) the measured time of the maximum T_n = t1 + R1/(2 f_R) that per_spin_elliptic reports.
//
// Coning phase: omega_c (t - t_0), with t_0 a maximum of theta (theta = theta_c + rho), as in
// physics.md sec. 4.3: phase 0 deg = theta maximum, 180 deg = theta minimum, 90/270 deg = theta
// changing fastest.
//
// The flight it models is the flight's own (coned_spin.hpp PayloadParams/PayloadInputs: its
// bias, K and f_R from flight.yaml, Bg, theta_c, rho and the rates from its products), each
// overridable by a parameter; f_ref lies mid-way between the largest per-spin minimum and the
// smallest per-spin maximum of f. Without measured coning (no omega_c) there is no coning phase
// to scan: the tables are empty and a warning says why (at rho = 0 the inversion is exact).
// The exact coned-spin model is coned_spin.hpp (shared with magnetometer.bias_sensitivity).

#include <cmath>
#include <memory>
#include <utility>
#include <vector>

#include "coned_spin.hpp"
#include "larmor/physics/inversion.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::magnetometer {

using coned::coned_spin;
using coned::ConedPayload;
using coned::nearest_branch;
using coned::reference_level_Hz;
using larmor::units::degree;

namespace {

namespace column {
constexpr RealColumn coning_phase{"coning_phase_deg", "deg",
                                  "omega_c (t - t_0), 0 at a maximum of theta"};
constexpr RealColumn t_peak{"t_peak_s", "s", "true time of the peak of f"};
constexpr RealColumn dBg_peak{"dBg_peak_nT", "nT", "inverted Bg minus truth"};
constexpr RealColumn dtheta_peak{"dtheta_peak_deg", "deg", "theta minus truth at the peak of f"};
constexpr RealColumn dBg_mid{"dBg_mid_nT", "nT", "Bg minus truth (steady field: as at the peak)"};
constexpr RealColumn dtheta_mid{"dtheta_mid_deg", "deg", "theta minus truth at (t1 + t3)/2"};
constexpr RealColumn dtheta_t_max{"dtheta_t_max_deg", "deg", "theta minus truth at T_n"};
constexpr RealColumn Bg_inverted{"Bg_nT", "nT", "inverted Bg"};
constexpr RealColumn theta_inverted{"theta_deg", "deg", "inverted theta"};
constexpr RealColumn f_ref{"f_ref_Hz", "Hz", "the RLCD reference level used"};

}  // namespace column

const Schema& errors_schema() {
  static const Schema schema{
      .name = "approximation errors",
      .doc = "inversion minus truth per coning phase",
      .columns = {column::coning_phase, column::t_peak, column::dBg_peak, column::dtheta_peak,
                  column::dBg_mid, column::dtheta_mid, column::dtheta_t_max, column::Bg_inverted,
                  column::theta_inverted}};
  return schema;
}

// The largest |error| of each error column, and the coning phase where it occurs.
struct Largest {
  RealColumn value, phase;
};
constexpr Largest largest_columns[] = {
    {{"max_abs_dBg_peak_nT", "nT", "largest |dBg_peak|"},
     {"phase_of_max_dBg_peak_deg", "deg", "its coning phase"}},
    {{"max_abs_dtheta_peak_deg", "deg", "largest |dtheta_peak|"},
     {"phase_of_max_dtheta_peak_deg", "deg", "its coning phase"}},
    {{"max_abs_dBg_mid_nT", "nT", "largest |dBg_mid|"},
     {"phase_of_max_dBg_mid_deg", "deg", "its coning phase"}},
    {{"max_abs_dtheta_mid_deg", "deg", "largest |dtheta_mid|"},
     {"phase_of_max_dtheta_mid_deg", "deg", "its coning phase"}},
    {{"max_abs_dtheta_t_max_deg", "deg", "largest |dtheta_t_max|"},
     {"phase_of_max_dtheta_t_max_deg", "deg", "its coning phase"}}};

const Schema& summary_schema() {
  static const Schema schema = [] {
    Schema s{.name = "approximation summary",
             .doc = "largest |errors| and the coning phases where they occur, one row"};
    for (const auto& c : largest_columns) {
      s.columns.push_back(c.value);
      s.columns.push_back(c.phase);
    }
    s.columns.push_back(column::f_ref);
    return s;
  }();
  return schema;
}

}  // namespace

class ApproximationError final : public Stage {
 public:
  coned::PayloadInputs flight_products{this};
  Output<Table> errors{this, "errors", "inversion minus truth per coning phase", errors_schema()};
  Output<Table> summary{this, "summary", "largest |errors| and the coning phases where they occur",
                        summary_schema()};

  coned::PayloadParams payload{this};

  void run(StageContext& context) override;
};

void ApproximationError::run(StageContext& context) {
  const auto flight = coned::payload_values(payload, flight_products);
  auto table = errors.make();
  auto sum = summary.make();
  for (auto* product : {static_cast<Product*>(table.get()), static_cast<Product*>(sum.get())})
    for (const auto& source : flight.sources)
      product->metadata["from_" + source.substr(0, source.find(':'))] =
          source.substr(source.find(':') + 2);
  if (!flight.omega_c || !flight.omega_s) {
    context.warn(
        "the flight does not determine {} (no measured coning): no coning phase to scan, so no "
        "approximation error (it vanishes with rho, here at most {} deg)",
        flight.omega_c ? "omega_s" : "omega_c", flight.rho / degree);
    coned::add_declared_columns_without_rows(*table);
    coned::add_declared_columns_without_rows(*sum);
    errors.put(std::move(table));
    summary.put(std::move(sum));
    return;
  }
  ConedPayload p;
  p.Bg_nT = flight.Bg_nT;
  p.theta_c = flight.theta_c;
  p.rho = flight.rho;
  p.omega_c = *flight.omega_c;
  p.omega_s = *flight.omega_s;
  p.magnetometer.K_Hz_per_nT = flight.K_Hz_per_nT;
  p.magnetometer.bias = flight.bias;
  p.f_R_Hz = flight.f_R_Hz;
  p.level_Hz = reference_level_Hz(p, payload.f_ref_fraction());
  const physics::InversionSetup setup{p.f_R_Hz, p.magnetometer.K_Hz_per_nT, flight.bias.B0_nT,
                                      flight.bias.gamma};

  std::vector<double> phase_deg, t_peak, dBg_peak, dtheta_peak, dBg_mid, dtheta_mid, dtheta_tmax,
      Bg_out, theta_out;
  for (double phase = 0; phase < 360.0 - 1e-9; phase += payload.phase_step()) {
    const auto spin = coned_spin(p, phase * degree);
    const auto inversion = physics::invert_spin(spin.counts, setup);
    if (inversion.status != physics::InversionStatus::ok)
      throw DataError(fmt::format("coning phase {} deg: no inversion ({})", phase,
                                  physics::to_string(inversion.status)));
    const double theta_peak = p.theta_at(spin.t_peak_s);
    const double theta_mid = p.theta_at((spin.t1_s + spin.t3_s) / 2);
    const double theta_tmax = p.theta_at(spin.t_max_s);
    const auto field = nearest_branch(inversion, theta_peak);
    phase_deg.push_back(phase);
    t_peak.push_back(spin.t_peak_s);
    // The field is steady, so its magnitude is the same at the peak and the midpoint; both
    // columns are kept so the table reads the same as for theta.
    dBg_peak.push_back(field.Bg_nT - p.Bg_nT);
    dBg_mid.push_back(field.Bg_nT - p.Bg_nT);
    dtheta_peak.push_back((field.theta - theta_peak) / degree);
    dtheta_mid.push_back((field.theta - theta_mid) / degree);
    dtheta_tmax.push_back((field.theta - theta_tmax) / degree);
    Bg_out.push_back(field.Bg_nT);
    theta_out.push_back(field.theta / degree);
  }

  // Largest |error| of a column and the coning phase where it occurs.
  auto largest = [&](const std::vector<double>& v) {
    std::size_t at = 0;
    for (std::size_t i = 1; i < v.size(); ++i)
      if (std::abs(v[i]) > std::abs(v[at])) at = i;
    return std::pair{std::abs(v[at]), phase_deg[at]};
  };
  const std::vector<double>* columns[] = {&dBg_peak, &dtheta_peak, &dBg_mid, &dtheta_mid,
                                          &dtheta_tmax};
  for (std::size_t k = 0; k < std::size(largest_columns); ++k) {
    const auto [value, phase] = largest(*columns[k]);
    sum->set(largest_columns[k].value, {value}).set(largest_columns[k].phase, {phase});
  }
  sum->set(column::f_ref, {p.level_Hz});

  const auto [max_Bg, at_Bg] = largest(dBg_peak);
  const auto [max_th_peak, at_th_peak] = largest(dtheta_peak);
  const auto [max_th_mid, at_th_mid] = largest(dtheta_mid);
  context.info(
      "Bg {:.1f} nT, theta_c {:.4f} deg, rho {:.4f} deg, omega_c {:.4f} deg/s, omega_s {:.4f} "
      "deg/s, f_ref {:.3f} Hz: max |dBg| {:.4g} nT at {} deg; max |dtheta| {:.4g} deg at {} deg "
      "(truth at the peak of f), {:.4g} deg at {} deg (truth at the spin midpoint)",
      p.Bg_nT, p.theta_c / degree, p.rho / degree, p.omega_c / degree, p.omega_s / degree,
      p.level_Hz, max_Bg, at_Bg, max_th_peak, at_th_peak, max_th_mid, at_th_mid);
  context.info(
      "thesis sec. 3.2.3 (omega_s/omega_c ~ 20, rho ~ 0.2 deg): about 1 nT and 0.03 deg, largest "
      "near 90/270 deg; independent evaluation: 1.3 nT and 0.021 deg at the peak, 0.002-0.010 "
      "deg at the midpoint depending on f_ref");

  table->set(column::coning_phase, std::move(phase_deg))
      .set(column::t_peak, std::move(t_peak))
      .set(column::dBg_peak, std::move(dBg_peak))
      .set(column::dtheta_peak, std::move(dtheta_peak))
      .set(column::dBg_mid, std::move(dBg_mid))
      .set(column::dtheta_mid, std::move(dtheta_mid))
      .set(column::dtheta_t_max, std::move(dtheta_tmax))
      .set(column::Bg_inverted, std::move(Bg_out))
      .set(column::theta_inverted, std::move(theta_out));
  for (auto* product : {static_cast<Product*>(table.get()), static_cast<Product*>(sum.get())}) {
    product->metadata["coning_phase"] =
        "omega_c (t - t_0), t_0 a maximum of theta (0 deg: theta max, 180 deg: theta min)";
    product->metadata["counts"] = "unfloored (real-valued) RLCD counts of the exact model";
    product->metadata["truth"] =
        "peak: theta at the true maximum of f; mid: at (t1 + t3)/2; t_max: at t1 + R1/(2 f_R)";
    product->metadata["f_ref_Hz"] = fmt::format("{}", p.level_Hz);
    product->metadata["thesis_sec_3_2_3"] = "about 1 nT and 0.03 deg, largest near 90/270 deg";
    product->metadata["independent_evaluation"] =
        "1.3 nT and 0.021 deg at the peak; 0.002-0.010 deg at the midpoint (depends on f_ref)";
  }
  errors.put(std::move(table));
  summary.put(std::move(sum));
}

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::ApproximationError,
             "magnetometer.approximation_error",
             "Error of the no-coning per-spin inversion versus coning phase (Sandel's method)");
