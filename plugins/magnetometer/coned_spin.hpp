// Exact model of one spin of a coning payload in a steady field, shared by
// magnetometer.approximation_error and magnetometer.bias_sensitivity (physics.md sec. 4.1, 4.2,
// 4.5): the payload, the fixed RLCD reference level, one spin counted with unfloored
// (real-valued) RLCD counts at a given coning phase, and the choice of inversion branch.
//
// Coning phase: omega_c (t - t_0), with t_0 a maximum of theta (theta = theta_c + rho), as in
// physics.md sec. 4.3: phase 0 = theta maximum, pi = theta minimum. Inside: rad, rad/s, s.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "larmor/flight/coning.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/parameter.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/inversion.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/port.hpp"
#include "larmor/table.hpp"

namespace larmor::magnetometer::coned {

struct ConedPayload {
  double Bg_nT = 0;
  double theta_c = 0;  // angle(field tail, C), rad
  double rho = 0;      // coning half-angle, rad
  double omega_c = 0;  // coning rate, rad/s (> 0)
  double omega_s = 0;  // Euler spin rate, rad/s (> 0)
  physics::ScalarMagnetometer magnetometer;
  double f_R_Hz = 1e6;
  double level_Hz = 0;  // f_ref

  // The field's tail in K at phi_c = 0. With CRA(t) = 90 deg + omega_c t,
  // cos theta = cos theta_c cos rho - sin theta_c sin rho cos(omega_c t): theta is at its
  // maximum at t = 0, so the coning phase of time t is omega_c t.
  [[nodiscard]] Eigen::Vector3d tail_K() const {
    return {std::sin(theta_c), 0.0, std::cos(theta_c)};
  }
  [[nodiscard]] double coning_rotation(double t) const {
    return std::numbers::pi / 2 + omega_c * t;
  }
  [[nodiscard]] double theta_at(double t) const {
    return physics::angle_between(tail_K(),
                                  physics::spin_axis_in_coning_frame(rho, coning_rotation(t)));
  }
  // The magnetometer's apparent spin period (physics.md sec. 4.1).
  [[nodiscard]] double apparent_period_s() const {
    return 2 * std::numbers::pi / (omega_s + omega_c * std::cos(rho));
  }
};

// f_ref = lo + fraction (hi - lo), lo the largest per-spin minimum and hi the smallest per-spin
// maximum of f over the coning cycle, from the no-coning closed form at theta in
// [theta_c - rho, theta_c + rho] (the per-spin extremes of the exact model differ from it by
// far less than hi - lo). DataError when no fixed level is crossed by every spin.
double reference_level_Hz(const ConedPayload& p, double fraction);

struct ConedSpin {
  physics::SpinCounts counts;  // unfloored
  double t1_s = 0, t2_s = 0, t3_s = 0;
  double t_peak_s = 0;  // true time of the maximum of f
  double t_max_s = 0;   // the middle of the high half, t1 + R1 / (2 f_R), as a reduction measures
};

// One spin placed so that f peaks (to first order) at the given coning phase (rad): the spin
// rotation angle at that time is set so that the field head's body azimuth meets the bias
// azimuth (physics.md sec. 4.5), then the exact f(t) is counted around it. DataError when no
// complete spin contains that time.
ConedSpin coned_spin(const ConedPayload& p, double coning_phase);

// The branch nearest the expected theta (the plus branch for the 1978 geometry).
physics::FieldBranch nearest_branch(const physics::SpinInversion& inversion, double theta);

// --- The flight both analyses model ----------------------------------------------------------
//
// Each value is the parameter when given, else the flight's own: the bias, K and f_R from
// flight.yaml; Bg the median of the per-spin Bg; theta_c and rho from the coning parameters in
// the middle of the per-spin data (theta_c also at its first and last spin, the two epochs of
// the bias estimate); omega_c the coning center's inertial rate; omega_s the spin fit in the
// middle of the data. A value neither given nor in a connected product is an error naming both.

// The parameters, declared once for magnetometer.approximation_error and
// magnetometer.bias_sensitivity; all optional overrides of the flight's values.
struct PayloadParams : ParamGroup {
  using ParamGroup::ParamGroup;
  Param<double> Bg{owner(),
                   {.name = "Bg_nT",
                    .unit = "nT",
                    .doc = "steady field magnitude (default: the flight's median per-spin Bg)",
                    .optional = true,
                    .min = 1000.0,
                    .max = 1e5}};
  Param<double> theta_c{owner(),
                        {.name = "theta_c_deg",
                         .unit = "deg",
                         .doc = "angle between the field's tail and C (default: the coning "
                                "parameters' theta_c in the middle of the data)",
                         .optional = true,
                         .min = 1.0,
                         .max = 89.0}};
  Param<double> rho{owner(),
                    {.name = "rho_deg",
                     .unit = "deg",
                     .doc = "coning half-angle (default: the coning parameters' rho in the middle "
                            "of the data, or its upper limit)",
                     .optional = true,
                     .min = 0.0,
                     .max = 20.0}};
  Param<double> omega_c{owner(),
                        {.name = "omega_c_deg_per_s",
                         .unit = "deg/s",
                         .doc = "inertial coning rate (default: the coning center's omega_c)",
                         .optional = true,
                         .min = 0.1,
                         .max = 720.0}};
  Param<double> omega_s{owner(),
                        {.name = "omega_s_deg_per_s",
                         .unit = "deg/s",
                         .doc = "Euler spin rate (default: the spin fit in the middle of the data)",
                         .optional = true,
                         .min = 10.0,
                         .max = 1e4}};
  Param<double> B0{owner(),
                   {.name = "B0_nT",
                    .unit = "nT",
                    .doc = "(true) bias magnitude (default: flight.yaml magnetometer.bias)",
                    .optional = true,
                    .min = 1.0,
                    .max = 1e5}};
  Param<double> gamma{owner(),
                      {.name = "gamma_deg",
                       .unit = "deg",
                       .doc = "(true) bias elevation towards -z_B (default: flight.yaml)",
                       .optional = true,
                       .min = -89.0,
                       .max = 89.0}};
  Param<double> psi0{owner(),
                     {.name = "psi0_deg",
                      .unit = "deg",
                      .doc = "bias azimuth from +y_B (default: flight.yaml)",
                      .optional = true,
                      .min = -360.0,
                      .max = 360.0}};
  Param<double> K{owner(),
                  {.name = "K_Hz_per_nT",
                   .unit = "Hz/nT",
                   .doc = "sensor scale factor (default: flight.yaml magnetometer.K_Hz_per_nT)",
                   .optional = true,
                   .min = 0.01,
                   .max = 100.0}};
  Param<double> f_R{owner(),
                    {.name = "f_R_Hz",
                     .unit = "Hz",
                     .doc = "reference oscillator frequency (default: flight.yaml)",
                     .optional = true,
                     .min = 1e3,
                     .max = 1e9}};
  Param<double> f_ref_fraction{
      owner(),
      {.name = "f_ref_fraction",
       .doc = "f_ref = lo + fraction (hi - lo), lo the largest per-spin minimum and hi the "
              "smallest per-spin maximum of f (0.5: mid-way)",
       .default_value = 0.5,
       .min = 0.01,
       .max = 0.99}};
  Param<double> phase_step{owner(),
                           {.name = "phase_step_deg",
                            .unit = "deg",
                            .doc = "step of the coning phase over 0-360 deg (one spin each)",
                            .default_value = 15.0,
                            .min = 1.0,
                            .max = 90.0}};
};

// The products the values come from, declared once for both stages.
struct PayloadInputs {
  explicit PayloadInputs(Stage* owner)
      : flight{owner, "flight", "flight metadata: the magnetometer's bias, K and f_R"},
        per_spin{owner,
                 "per_spin",
                 "per-spin field: Bg and the span of the data",
                 {PerSpinField::t_mid_s, PerSpinField::Bg_nT}},
        coning{owner,
               "coning",
               "coning parameters: rho, theta_c",
               {ConingParameters::status, ConingParameters::rho, ConingParameters::rho_rate,
                ConingParameters::theta_c, ConingParameters::theta_c_rate}},
        center{owner, "center", "coning center: the inertial omega_c", {ConingCenter::omega_c}},
        spin_fit{owner,
                 "spin_fit",
                 "spin-rate fit: omega_s",
                 {SpinFit::rate, SpinFit::degree, SpinFit::a0, SpinFit::a1.optional(),
                  SpinFit::a2.optional()}} {}
  OptionalInput<FlightMeta> flight;
  OptionalInput<PerSpinField> per_spin;
  OptionalInput<ConingParameters> coning;
  OptionalInput<ConingCenter> center;
  OptionalInput<SpinFit> spin_fit;
};

// The flight's values, resolved (rad, rad/s, nT, Hz), each with where it came from.
struct PayloadValues {
  double Bg_nT = 0, theta_c = 0, theta_c_first = 0, theta_c_last = 0, rho = 0;
  std::optional<double> omega_c, omega_s;  // none when the flight does not determine them
  physics::BiasField bias;
  double K_Hz_per_nT = 0, f_R_Hz = 0;
  std::vector<std::string> sources;  // "name: where from", for the products' metadata
};
PayloadValues payload_values(const PayloadParams& params, const PayloadInputs& inputs);

// A result table with every declared column and no row: what a stage writes when the flight
// gives it nothing to compute (no measured coning), so its schema still holds.
inline void add_declared_columns_without_rows(Table& table) {
  for (const auto& column : table.schema().columns) {
    if (!column.required || table.has_column(column.name)) continue;
    switch (column.type) {
      case ColumnType::real:
        table.add_column(column.name, column.unit, std::vector<double>{});
        break;
      case ColumnType::integer:
        table.add_column(column.name, column.unit, std::vector<std::int64_t>{});
        break;
      case ColumnType::text:
        table.add_column(column.name, column.unit, std::vector<std::string>{});
        break;
    }
  }
}

}  // namespace larmor::magnetometer::coned
