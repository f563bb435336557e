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
// Defaults are the 1978 flight (physics.md sec. 4, 5): Bg = 50,000 nT (the field near 200 km
// over Poker Flat, the middle of the data), theta_c = 45.2 deg, rho = 0.22 deg, omega_c =
// 44.32 deg/s, omega_s = 847.97 deg/s, the pre-flight bias, K = 3.49854 Hz/nT, f_R = 1 MHz,
// f_ref mid-way between the largest per-spin minimum and the smallest per-spin maximum of f.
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

class ApproximationError final : public Stage {
 public:
  Output<Table> errors{this, "errors",
                       "inversion minus truth per coning phase: coning_phase_deg, t_peak_s, "
                       "dBg_peak_nT, dtheta_peak_deg, dBg_mid_nT, dtheta_mid_deg, "
                       "dtheta_t_max_deg, Bg_nT, theta_deg"};
  Output<Table> summary{this, "summary", "largest |errors| and the coning phases where they occur"};

  Param<double> Bg{this,
                   {.name = "Bg_nT",
                    .unit = "nT",
                    .doc = "steady field magnitude (1978: about 50,000 nT mid-flight)",
                    .default_value = 50000.0,
                    .min = 1000.0,
                    .max = 1e5}};
  Param<double> theta_c{this,
                        {.name = "theta_c_deg",
                         .unit = "deg",
                         .doc = "angle between the field's tail and the coning center",
                         .default_value = 45.2,
                         .min = 1.0,
                         .max = 89.0}};
  Param<double> rho{this,
                    {.name = "rho_deg",
                     .unit = "deg",
                     .doc = "coning half-angle (1978: 0.22; earlier flights about 3)",
                     .default_value = 0.22,
                     .min = 0.0,
                     .max = 20.0}};
  Param<double> omega_c{this,
                        {.name = "omega_c_deg_per_s",
                         .unit = "deg/s",
                         .doc = "coning rate (1978: 44.32; earlier flights about 9)",
                         .default_value = 44.32,
                         .min = 0.1,
                         .max = 720.0}};
  Param<double> omega_s{this,
                        {.name = "omega_s_deg_per_s",
                         .unit = "deg/s",
                         .doc = "Euler spin rate",
                         .default_value = 847.97,
                         .min = 10.0,
                         .max = 1e4}};
  Param<double> B0{this,
                   {.name = "B0_nT",
                    .unit = "nT",
                    .doc = "bias magnitude (1978 pre-flight)",
                    .default_value = 9957.0,
                    .min = 1.0,
                    .max = 1e5}};
  Param<double> gamma{this,
                      {.name = "gamma_deg",
                       .unit = "deg",
                       .doc = "bias elevation towards -z_B (1978 pre-flight)",
                       .default_value = 7.78,
                       .min = -89.0,
                       .max = 89.0}};
  Param<double> psi0{this,
                     {.name = "psi0_deg",
                      .unit = "deg",
                      .doc = "bias azimuth from +y_B (1978 pre-flight)",
                      .default_value = 22.6,
                      .min = -360.0,
                      .max = 360.0}};
  Param<double> K{this,
                  {.name = "K_Hz_per_nT",
                   .unit = "Hz/nT",
                   .doc = "sensor scale factor (cesium)",
                   .default_value = physics::kCesiumScaleFactor_Hz_per_nT,
                   .min = 0.01,
                   .max = 100.0}};
  Param<double> f_R{this,
                    {.name = "f_R_Hz",
                     .unit = "Hz",
                     .doc = "reference oscillator frequency",
                     .default_value = 1e6,
                     .min = 1e3,
                     .max = 1e9}};
  Param<double> f_ref_fraction{
      this,
      {.name = "f_ref_fraction",
       .doc = "f_ref = lo + fraction (hi - lo), lo the largest per-spin minimum and hi the "
              "smallest per-spin maximum of f (0.5: mid-way)",
       .default_value = 0.5,
       .min = 0.01,
       .max = 0.99}};
  Param<double> phase_step{this,
                           {.name = "phase_step_deg",
                            .unit = "deg",
                            .doc = "step of the coning phase over 0-360 deg (one spin each)",
                            .default_value = 15.0,
                            .min = 0.5,
                            .max = 180.0}};

  void run(StageContext& context) override;
};

void ApproximationError::run(StageContext& context) {
  ConedPayload p;
  p.Bg_nT = Bg();
  p.theta_c = theta_c() * degree;
  p.rho = rho() * degree;
  p.omega_c = omega_c() * degree;
  p.omega_s = omega_s() * degree;
  p.magnetometer.K_Hz_per_nT = K();
  p.magnetometer.bias = {B0(), gamma() * degree, psi0() * degree};
  p.f_R_Hz = f_R();
  p.level_Hz = reference_level_Hz(p, f_ref_fraction());
  const physics::InversionSetup setup{p.f_R_Hz, p.magnetometer.K_Hz_per_nT, B0(), gamma() * degree};

  std::vector<double> phase_deg, t_peak, dBg_peak, dtheta_peak, dBg_mid, dtheta_mid, dtheta_tmax,
      Bg_out, theta_out;
  for (double phase = 0; phase < 360.0 - 1e-9; phase += phase_step()) {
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
  auto sum = std::make_shared<Table>();
  auto add_largest = [&](const std::string& name, const std::string& unit,
                         const std::vector<double>& v) {
    const auto [value, phase] = largest(v);
    sum->add_column("max_abs_" + name + "_" + unit, unit, std::vector<double>{value});
    sum->add_column("phase_of_max_" + name + "_deg", "deg", std::vector<double>{phase});
  };
  add_largest("dBg_peak", "nT", dBg_peak);
  add_largest("dtheta_peak", "deg", dtheta_peak);
  add_largest("dBg_mid", "nT", dBg_mid);
  add_largest("dtheta_mid", "deg", dtheta_mid);
  add_largest("dtheta_t_max", "deg", dtheta_tmax);
  sum->add_column("f_ref_Hz", "Hz", std::vector<double>{p.level_Hz});

  const auto [max_Bg, at_Bg] = largest(dBg_peak);
  const auto [max_th_peak, at_th_peak] = largest(dtheta_peak);
  const auto [max_th_mid, at_th_mid] = largest(dtheta_mid);
  context.info(
      "rho {} deg, omega_c {} deg/s, omega_s {} deg/s, f_ref {:.3f} Hz: max |dBg| {:.4g} nT at "
      "{} deg; max |dtheta| {:.4g} deg at {} deg (truth at the peak of f), {:.4g} deg at {} deg "
      "(truth at the spin midpoint)",
      rho(), omega_c(), omega_s(), p.level_Hz, max_Bg, at_Bg, max_th_peak, at_th_peak, max_th_mid,
      at_th_mid);
  context.info(
      "thesis sec. 3.2.3 (omega_s/omega_c ~ 20, rho ~ 0.2 deg): about 1 nT and 0.03 deg, largest "
      "near 90/270 deg; independent evaluation: 1.3 nT and 0.021 deg at the peak, 0.002-0.010 "
      "deg at the midpoint depending on f_ref");

  auto table = std::make_shared<Table>();
  table->add_column("coning_phase_deg", "deg", std::move(phase_deg));
  table->add_column("t_peak_s", "s", std::move(t_peak));
  table->add_column("dBg_peak_nT", "nT", std::move(dBg_peak));
  table->add_column("dtheta_peak_deg", "deg", std::move(dtheta_peak));
  table->add_column("dBg_mid_nT", "nT", std::move(dBg_mid));
  table->add_column("dtheta_mid_deg", "deg", std::move(dtheta_mid));
  table->add_column("dtheta_t_max_deg", "deg", std::move(dtheta_tmax));
  table->add_column("Bg_nT", "nT", std::move(Bg_out));
  table->add_column("theta_deg", "deg", std::move(theta_out));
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
