// currents.vector_sheets: field-aligned sheets fitted directly to the magnetometer's vector data
// (currents.vector_field) with the star attitude, jointly with the in-flight bias calibration
// (physics.md sec. 4, 4.2, 4.4, 6).
//
// What is measured, per spin, independently of the assumed bias: the counts fix X and k^2 of
// the elliptic inversion (sec. 4.2), that is the largest and the smallest |B + b| over the spin,
//     F_max = sqrt(X),  F_min = sqrt(X (1 - k^2)),
// recomputed here from the per-spin Bg and theta and flight.yaml's B0 and gamma (exactly the
// values the inversion used); and the time of the maximum, where the field's transverse part
// meets the bias azimuth, which with the star's SRA gives the azimuth lambda of the field's head
// about z_B in P (magnetometer.star_spin_phase, with flight.yaml's psi0 and the timing model).
//
// What is predicted: the main field model plus the sheets (the SDK forward model
// physics::sheet_current on the trajectory, the one the simulator uses) along the trajectory,
// turned into P through the star attitude; with a candidate bias (B0, gamma) it gives F_max and
// F_min at each spin midpoint (transverse parts parallel and antiparallel), and its azimuth at
// T_n gives lambda + (psi0 - psi0 of flight.yaml).
//
// Residuals per spin, all in nT so that they share a scale: F_max and F_min (predicted -
// measured), and the azimuth difference times the transverse field. Each kind is weighted by its
// own robust scatter (1.4826 MAD, re-estimated after a first fit), spins beyond clip_sigma of it
// are left out, and the fit is repeated. Unknowns: per sheet entry and exit time, J, orientation;
// jointly (fit_bias, default on) B0, gamma and psi0 as offsets from flight.yaml. One Ceres fit
// (Levenberg-Marquardt) with central differences over fixed absolute steps (the parameters sit
// at zero, where relative steps vanish), started from the star-sensor sheets of
// currents.sheet_inversion (input `initial_sheets`) or from the `sheets_s` parameter: first J and
// the bias alone with the times and orientations held, then everything.
//
// psi0's sigma also holds the star attitude's sigma of CRA + SRA (the body's orientation about
// the spin axis, which psi0 inherits one to one), in quadrature; the attitude's other errors
// (C, rho) move theta by about 1e-4 deg in the simulated flights, 0.01 nT of B0: left out.
// Covariance: ceres::Covariance (dense SVD) of the weighted problem, scaled by chi^2/dof (at
// least 1) and by the residuals' integrated correlation time in spins (the largest of the three
// kinds): a model error or the attitude's leaves residuals that run over many spins, and those
// are fewer independent samples. Systematic errors the residuals do not show (a main-field
// model error that the bias absorbs) are not in it: see the README.
// What the data cannot fix is reported undetermined, with its limit, and the run goes on:
// - a bias parameter whose sigma exceeds its limit (undetermined_sigma_*);
// - psi0 when its correlation with a sheet parameter exceeds max_psi0_correlation, or when a
//   sheet's entry is at the data's start: the payload is then inside the sheet from the first
//   spin, and the sheet's constant offset in the azimuth (phi_c) cannot be told from psi0;
// - a sheet whose |J| is below 3 sigma gets flag not_significant.
// A sheet whose entry (exit) lies within edge_margin_s of the data's start (end) or beyond gets
// flag at_data_edge. Its face is still fitted (bounded by the trajectory): inside a sheet the
// field departs from the main field by J times the distance from the entry face, so the data see
// a face outside them through that offset, as far as the main field model is right (the
// simulated large-scale sheet's entry, 10 s before the first spin, comes back within 0.1 s);
// hold_edge_faces holds it at its starting value instead.
//
// Model selection between neighbouring sheets (after the fit; merge_adjacent, default on). The
// starting sheets may cut one sheet in pieces (the star-sensor inversion splits a long sheet
// where its Delta phi_c turns), and the fit keeps a piece that describes what the others leave.
// Two neighbours k, k+1 share a face when the entry of k+1 is at most merge_face_tolerance_s
// (2 s), or 3 sigma of the difference, after the exit of k (overlapping pieces included), and
// their J do not differ in sign by more than 3 sigma each (one sheet, one current). Such a
// pair is refitted as one sheet: entry of k, exit of k+1, J and orientation started from the
// averages of the two weighted by the time each covers; J and the bias first, then everything;
// with the same residual weights and the same spins as the fit. With chi^2 the weighted
// residuals' sum of squares, s^2 = max(1, chi^2/dof) and tau the residuals' correlation time in
// spins of the model with both sheets (the covariance's scaling), there are N/tau independent
// samples of the N residuals, and
//     BIC = chi^2 / (s^2 tau) + (free parameters) ln(N / tau);
// the merge is kept when BIC(one) < BIC(two), i.e. when the misfit the merge adds,
// (chi^2_one - chi^2_two) / (s^2 tau), is below 4 ln(N / tau) (about 32 for a flight of 1100
// spins). Of all pairs the one with the lowest BIC is merged, and the selection repeats until no
// merge is preferred. A refit that does not converge within merge_max_iterations (30) keeps the
// pair apart (opposite currents, such as the 1978 pair meeting at 170 s, do not make one sheet:
// its refit wanders at chi^2 1e4 times the pair's). Every decision is logged with its numbers.
// A fit that does not converge (or fails), or one that leaves more than max_clipped_fraction of
// the spins beyond clip_sigma (the sheets do not describe the data: one missing or far off),
// gives every sheet flag not_converged with the reason, the last iterate's values and no sigma,
// and undetermined bias rows.

#include "vector_sheets.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "larmor/flight/currents.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/flight/star_attitude_model.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/sheet_current.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"
#include "number_list.hpp"
#include "vector_field.hpp"

namespace larmor::currents {

// The star attitude's sigma of CRA + SRA (its sigma_ columns are made from the value columns).
inline constexpr RealColumn sigma_phase{"sigma_CRA_plus_SRA_deg", "deg", "one sigma of CRA + SRA"};

namespace calibration_columns {
inline constexpr TextColumn parameter{"parameter", "", "B0, gamma or psi0 (physics.md sec. 4)"};
inline constexpr TextColumn unit{"unit", "", "unit of every number in the row"};
inline constexpr RealColumn fitted{"fitted", "", "in-flight value fitted to the magnetometer data"};
inline constexpr RealColumn sigma{"sigma", "", "one sigma of fitted (covariance, scaled)"};
inline constexpr RealColumn preflight{"preflight", "", "pre-flight calibration (flight.yaml)"};
inline constexpr RealColumn preflight_sigma{"preflight_sigma", "",
                                            "its sigma in flight.yaml; empty when not given"};
inline constexpr RealColumn fitted_minus_preflight{"fitted_minus_preflight", "",
                                                   "fitted - preflight"};
inline constexpr RealColumn truth{"truth", "", "the simulator's value; empty for a real flight"};
inline constexpr RealColumn fitted_minus_truth{"fitted_minus_truth", "", "fitted - truth"};
inline constexpr TextColumn status{"status", "", "measured, undetermined, or fixed (not fitted)"};
inline constexpr RealColumn limit{"limit", "", "the sigma above which it is undetermined"};
inline constexpr TextColumn reason{"reason", "", "why undetermined or fixed; empty if measured"};
const Schema& schema() {
  static const Schema s{
      .name = "BiasCalibration",
      .doc =
          "in-flight bias calibration, one row per parameter "
          "(currents.vector_sheets)",
      .columns = {parameter, unit, fitted, sigma, preflight, preflight_sigma,
                  fitted_minus_preflight, truth, fitted_minus_truth, status, limit, reason},
      .flags = {},
      .pass_through = false};
  return s;
}
}  // namespace calibration_columns

namespace residual_columns {
inline constexpr IntegerColumn spin{"spin", "", "spin counter"};
inline constexpr RealColumn t_mid_s{"t_mid_s", "s", "spin midpoint (F_max, F_min)"};
inline constexpr RealColumn t_max_s{"t_max_s", "s", "maximum T_n (azimuth)"};
inline constexpr RealColumn largest{"F_max_residual_nT", "nT",
                                    "largest |B + b| over the spin, predicted - measured"};
inline constexpr RealColumn smallest{"F_min_residual_nT", "nT",
                                     "smallest |B + b| over the spin, predicted - measured"};
inline constexpr RealColumn azimuth{"azimuth_residual_deg", "deg",
                                    "field azimuth about z_B in P at T_n, predicted - measured"};
inline constexpr RealColumn sheets_north{"sheets_north_nT", "nT", "fitted sheets' field, north"};
inline constexpr RealColumn sheets_east{"sheets_east_nT", "nT", "fitted sheets' field, east"};
inline constexpr RealColumn sheets_down{"sheets_down_nT", "nT", "fitted sheets' field, down"};
inline constexpr IntegerColumn used{"used", "", "1 when the spin is in the fit, 0 if clipped"};
const Schema& schema() {
  static const Schema s{.name = "VectorSheetResiduals",
                        .doc = "per spin, after the vector sheet fit (currents.vector_sheets)",
                        .columns = {spin, t_mid_s, t_max_s, largest, smallest, azimuth,
                                    sheets_north, sheets_east, sheets_down, used},
                        .flags = {},
                        .pass_through = false};
  return s;
}
}  // namespace residual_columns

class VectorSheets final : public Stage {
 public:
  Input<Table> vector_field{this,
                            "vector_field",
                            "currents.vector_field's table: per spin Bg, theta (t_mid_s) and "
                            "lambda (t_max_s); empty without a star attitude",
                            {vector::spin, vector::t_max_s, vector::t_mid_s, vector::Bg_nT,
                             vector::theta_deg, vector::lambda_deg}};
  Input<StarAttitudeParameters> parameters{
      this, "parameters",
      "the star sensor's attitude (starsensor.attitude); no row when undetermined", [] {
        auto columns = star_coning_attitude_columns();
        columns.push_back(sigma_phase.optional());
        return columns;
      }()};
  Input<FieldModel> model{this, "model", "main field model of the reduction (no sheets)"};
  Input<Trajectory> trajectory{this, "trajectory", "payload track (the sheets' faces)"};
  Input<FlightMeta> flight{this, "flight", "flight metadata: launch_utc, the pre-flight bias"};
  OptionalInput<Sheets> initial_sheets{
      this, "initial_sheets",
      "where the fit starts: the sheets of currents.sheet_inversion (rows of source from_source "
      "without flags other than at_data_edge); sheets_s replaces them when given"};
  OptionalInput<TruthSheets> truth_sheets{
      this, "truth_sheets", "a simulator's sheets: the truth of the J_sheet quantities"};
  OptionalInput<TruthSpins> truth_spins{
      this,
      "truth_spins",
      "a simulator's truth: its metadata true_B0_nT, true_gamma_deg, true_psi0_deg give the "
      "calibration's truth",
      {TruthSpins::t_max_s}};

  Output<Sheets> sheets{this, "sheets", "the fitted sheets (source vector), with sigmas"};
  Output<Table> calibration{this, "calibration",
                            "B0, gamma, psi0: fitted, sigma, pre-flight (flight.yaml), truth, "
                            "status",
                            calibration_columns::schema()};
  Output<Table> residuals{this, "residuals", "per spin after the fit", residual_columns::schema()};
  Output<Quantities> quantities{
      this, "quantities",
      "J_sheet, sheet_orientation, sheet_t_enter, sheet_t_exit per sheet (at the starting "
      "sheet's middle time), bias_B0, bias_gamma, bias_psi0"};

  Param<std::string> sheets_s{
      this,
      {.name = "sheets_s",
       .doc = "starting sheets as entry:exit pairs in s, comma-separated (\"95:170, 170:220\"); "
              "empty: from initial_sheets; \"none\": no sheets (the bias alone)",
       .default_value = std::string("")}};
  Param<std::string> from_source{
      this,
      {.name = "from_source",
       .doc = "which rows of initial_sheets to start from (their `source`)",
       .default_value = std::string(sheet_source::star_sensor),
       .choices = {std::string(sheet_source::star_sensor), std::string(sheet_source::magnetometer),
                   std::string(sheet_source::vector)}}};
  Param<bool> fit_bias{this,
                       {.name = "fit_bias",
                        .doc = "fit B0, gamma, psi0 jointly with the sheets (else flight.yaml's)",
                        .default_value = true}};
  Param<bool> priors{this,
                     {.name = "priors",
                      .doc = "add flight.yaml's sigmas as priors on B0 and gamma (and "
                             "sigma_psi0_deg on psi0, when given)",
                      .default_value = false}};
  Param<double> limit_B0{this,
                         {.name = "undetermined_sigma_B0_nT",
                          .unit = "nT",
                          .doc = "B0 is undetermined when its sigma exceeds this",
                          .default_value = 5.0,
                          .min = 0.0}};
  Param<double> limit_gamma{this,
                            {.name = "undetermined_sigma_gamma_deg",
                             .unit = "deg",
                             .doc = "gamma is undetermined when its sigma exceeds this",
                             .default_value = 0.05,
                             .min = 0.0}};
  Param<double> limit_psi0{this,
                           {.name = "undetermined_sigma_psi0_deg",
                            .unit = "deg",
                            .doc = "psi0 is undetermined when its sigma exceeds this",
                            .default_value = 0.1,
                            .min = 0.0}};
  Param<double> max_psi0_correlation{
      this,
      {.name = "max_psi0_correlation",
       .doc = "psi0 is undetermined when |its correlation| with a sheet parameter exceeds this",
       .default_value = 0.95,
       .min = 0.0,
       .max = 1.0}};
  Param<double> edge_margin{this,
                            {.name = "edge_margin_s",
                             .unit = "s",
                             .doc = "an entry (exit) this close to the first (last) spin or "
                                    "beyond gets flag at_data_edge (and is held with "
                                    "hold_edge_faces)",
                             .default_value = 2.0,
                             .min = 0.0}};
  Param<bool> hold_edge_faces{
      this,
      {.name = "hold_edge_faces",
       .doc = "hold a starting entry (exit) within edge_margin_s of the data's start (end) at "
              "its starting value; else it is fitted, seen through the field offset it leaves "
              "inside the sheet (which rests on the main field model)",
       .default_value = false}};
  Param<double> clip_sigma{this,
                           {.name = "clip_sigma",
                            .doc = "spins with a residual beyond this many robust sigmas are "
                                   "left out of the final fit",
                            .default_value = 5.0,
                            .min = 1.0}};
  Param<double> max_clipped_fraction{
      this,
      {.name = "max_clipped_fraction",
       .doc = "when more spins than this fraction lie beyond clip_sigma, none is left out and "
              "the fit is reported as not describing the data (flag not_converged)",
       .default_value = 0.05,
       .min = 0.0,
       .max = 1.0}};
  Param<bool> merge_adjacent{
      this,
      {.name = "merge_adjacent",
       .doc = "after the fit, refit each pair of neighbouring sheets that share a face as one "
              "sheet and keep it when the Bayesian information criterion prefers it",
       .default_value = true}};
  Param<double> merge_face_tolerance{
      this,
      {.name = "merge_face_tolerance_s",
       .unit = "s",
       .doc = "neighbours share a face when the exit of one and the entry of the next are "
              "within this or 3 sigma of each other",
       .default_value = 2.0,
       .min = 0.0}};
  Param<std::int64_t> merge_max_iterations{
      this,
      {.name = "merge_max_iterations",
       .doc = "Levenberg-Marquardt iterations per refit of a merged pair; a refit that does not "
              "converge within them keeps the pair apart (a true single sheet started as two "
              "converges in a few)",
       .default_value = std::int64_t{30},
       .min = 1.0}};
  Param<std::int64_t> max_iterations{this,
                                     {.name = "max_iterations",
                                      .doc = "Levenberg-Marquardt iterations per fit",
                                      .default_value = std::int64_t{100},
                                      .min = 1.0}};

  void run(StageContext& context) override;
};

namespace {

using units::degree;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

}  // namespace

void VectorSheets::run(StageContext& context) {
  namespace cal = calibration_columns;
  namespace res = residual_columns;
  const auto& data = vector_field.get();
  const auto& params = parameters.get();
  const auto& track = trajectory.get();
  const auto& magnetometer_block = flight->require_magnetometer();
  const auto& preflight_bias = magnetometer_block.bias;

  // --- The truth of the bias, where a simulator knows it --------------------------------------
  std::optional<double> true_bias[3];
  if (const auto* truth = truth_spins.get()) {
    const char* keys[3] = {"true_B0_nT", "true_gamma_deg", "true_psi0_deg"};
    for (int k = 0; k < 3; ++k)
      if (const auto it = truth->metadata.find(keys[k]); it != truth->metadata.end()) {
        try {
          true_bias[k] = std::stod(it->second);
        } catch (const std::exception&) {
          context.warn("truth_spins metadata {} = '{}' is not a number: ignored", keys[k],
                       it->second);
        }
      }
  }

  // --- Starting sheets ------------------------------------------------------------------------
  std::vector<vector_fit::SheetStart> starts;
  const std::string given = sheets_s();
  if (given == "none") {
  } else if (!given.empty()) {
    starts = vector_fit::parse_sheet_windows(given, "sheets_s");
  } else if (const auto* initial = initial_sheets.get()) {
    const auto source = (*initial)[Sheets::source];
    const auto enter = (*initial)[Sheets::t_enter_s];
    const auto exit = (*initial)[Sheets::t_exit_s];
    const auto J = (*initial)[Sheets::J_A_per_m2];
    const auto orientation = initial->find(Sheets::orientation_deg);
    const auto flags = initial->flags();
    std::size_t skipped = 0;
    for (std::size_t i = 0; i < initial->rows(); ++i) {
      if (source[i] != from_source()) continue;
      if ((flags[i] & ~sheet_flag::at_data_edge) != 0 || !std::isfinite(enter[i]) ||
          !std::isfinite(exit[i]) || !(exit[i] > enter[i])) {
        ++skipped;
        continue;
      }
      vector_fit::SheetStart s{enter[i], exit[i], std::isfinite(J[i]) ? J[i] : 0.0, 0.0};
      if (orientation && std::isfinite((*orientation)[i])) s.orientation_deg = (*orientation)[i];
      starts.push_back(s);
    }
    if (skipped > 0)
      context.info("{} initial sheets of source {} left out (flagged or without times)", skipped,
                   from_source());
  }

  // --- Per-spin geometry (empty outputs without a star attitude) ------------------------------
  const auto status_it = params.metadata.find("status");
  const std::string status =
      status_it != params.metadata.end() ? status_it->second : std::string(star_status::identified);
  const auto attitude =
      status == star_status::identified ? star_coning_attitude(params) : std::nullopt;

  const auto write_outputs = [&](const vector_fit::Result& result,
                                 const vector_fit::Problem* problem) {
    // Sheets.
    auto sheet_table = sheets.make();
    std::vector<std::string> source_col, reason_col;
    std::vector<double> te, ste, tx, stx, J, sJ, o, so;
    std::vector<std::uint32_t> flags;
    for (const auto& s : result.sheets) {
      source_col.emplace_back(sheet_source::vector);
      te.push_back(s.t_enter_s);
      ste.push_back(s.sigma_t_enter_s);
      tx.push_back(s.t_exit_s);
      stx.push_back(s.sigma_t_exit_s);
      J.push_back(s.J_A_per_m2);
      sJ.push_back(s.sigma_J_A_per_m2);
      o.push_back(s.orientation_deg);
      so.push_back(s.sigma_orientation_deg);
      reason_col.push_back(s.reason);
      flags.push_back(s.flags);
    }
    sheet_table->set(Sheets::source, std::move(source_col))
        .set(Sheets::t_enter_s, std::move(te))
        .set(Sheets::sigma_t_enter_s, std::move(ste))
        .set(Sheets::t_exit_s, std::move(tx))
        .set(Sheets::sigma_t_exit_s, std::move(stx))
        .set(Sheets::J_A_per_m2, std::move(J))
        .set(Sheets::sigma_J_A_per_m2, std::move(sJ))
        .set(Sheets::orientation_deg, std::move(o))
        .set(Sheets::sigma_orientation_deg, std::move(so))
        .set(Sheets::reason, std::move(reason_col));
    sheet_table->set_flags(std::move(flags));
    sheet_table->always_write_flags = true;
    sheet_table->metadata["method"] =
        "Ceres fit of the sheet forward model to the vector magnetometer data (F_max, F_min, "
        "azimuth per spin) with the star attitude";
    sheet_table->metadata["status"] = result.status;
    sheet_table->metadata["model"] = model->info().name;
    sheets.put(std::move(sheet_table));

    // Calibration.
    auto calibration_table = calibration.make();
    const char* names[3] = {"B0", "gamma", "psi0"};
    const char* units_of[3] = {"nT", "deg", "deg"};
    const double preflight_values[3] = {preflight_bias.B0_nT, preflight_bias.gamma_deg,
                                        preflight_bias.psi0_deg};
    const double preflight_sigmas[3] = {
        preflight_bias.sigma_B0_nT > 0 ? preflight_bias.sigma_B0_nT : nan,
        preflight_bias.sigma_gamma_deg > 0 ? preflight_bias.sigma_gamma_deg : nan,
        preflight_bias.sigma_psi0_deg > 0 ? preflight_bias.sigma_psi0_deg : nan};
    const double limits[3] = {limit_B0(), limit_gamma(), limit_psi0()};
    std::vector<std::string> name_col, unit_col, status_col, why_col;
    std::vector<double> fit_col, sigma_col, pre_col, pre_sigma_col, diff_col, truth_col,
        truth_diff_col, limit_col;
    QuantitiesBuilder rows("currents.vector_sheets");
    const char* quantity_names[3] = {"bias_B0", "bias_gamma", "bias_psi0"};
    for (int k = 0; k < 3; ++k) {
      const auto& b = result.bias[std::size_t(k)];
      name_col.emplace_back(names[k]);
      unit_col.emplace_back(units_of[k]);
      fit_col.push_back(b.status == "undetermined" ? nan : b.value);
      sigma_col.push_back(b.status == "measured" ? b.sigma : nan);
      pre_col.push_back(preflight_values[k]);
      pre_sigma_col.push_back(preflight_sigmas[k]);
      diff_col.push_back(b.status == "undetermined" ? nan : b.value - preflight_values[k]);
      truth_col.push_back(true_bias[k] ? *true_bias[k] : nan);
      truth_diff_col.push_back(true_bias[k] && b.status != "undetermined" ? b.value - *true_bias[k]
                                                                          : nan);
      status_col.push_back(b.status);
      limit_col.push_back(limits[k]);
      why_col.push_back(b.reason);
      QuantityRow row;
      row.quantity = quantity_names[k];
      row.unit = units_of[k];
      row.source = "currents.vector_sheets";
      row.truth = true_bias[k] ? *true_bias[k] : nan;
      if (b.status == "measured") {
        row.value = b.value;
        row.sigma = b.sigma;
      } else {
        row.status = quantity_status::undetermined;
      }
      rows.add(row);
    }
    calibration_table->set(cal::parameter, std::move(name_col))
        .set(cal::unit, std::move(unit_col))
        .set(cal::fitted, std::move(fit_col))
        .set(cal::sigma, std::move(sigma_col))
        .set(cal::preflight, std::move(pre_col))
        .set(cal::preflight_sigma, std::move(pre_sigma_col))
        .set(cal::fitted_minus_preflight, std::move(diff_col))
        .set(cal::truth, std::move(truth_col))
        .set(cal::fitted_minus_truth, std::move(truth_diff_col))
        .set(cal::status, std::move(status_col))
        .set(cal::limit, std::move(limit_col))
        .set(cal::reason, std::move(why_col));
    calibration_table->metadata["status"] = result.status;
    calibration_table->metadata["model"] = model->info().name;
    calibration.put(std::move(calibration_table));

    // Residuals.
    auto residual_table = residuals.make();
    std::vector<std::int64_t> spin_col;
    std::vector<double> mid, max, r1, r2, r3, north, east, down;
    std::vector<std::int64_t> used_col;
    if (problem)
      for (std::size_t i = 0; i < problem->spins.size(); ++i) {
        const auto& s = problem->spins[i];
        spin_col.push_back(s.number);
        mid.push_back(s.t_mid);
        max.push_back(s.t_max);
        r1.push_back(result.residual_largest_nT[i]);
        r2.push_back(result.residual_smallest_nT[i]);
        r3.push_back(result.residual_azimuth_rad[i] / degree);
        north.push_back(result.sheets_ned_nT[i].x());
        east.push_back(result.sheets_ned_nT[i].y());
        down.push_back(result.sheets_ned_nT[i].z());
        used_col.push_back(s.used ? 1 : 0);
      }
    residual_table->set(res::spin, std::move(spin_col))
        .set(res::t_mid_s, std::move(mid))
        .set(res::t_max_s, std::move(max))
        .set(res::largest, std::move(r1))
        .set(res::smallest, std::move(r2))
        .set(res::azimuth, std::move(r3))
        .set(res::sheets_north, std::move(north))
        .set(res::sheets_east, std::move(east))
        .set(res::sheets_down, std::move(down))
        .set(res::used, std::move(used_col));
    residuals.put(std::move(residual_table));

    // Quantities per sheet, at the starting sheet's middle time; truth from the truth sheet
    // that overlaps it most.
    const auto* truth = truth_sheets.get();
    for (std::size_t k = 0; k < result.sheets.size(); ++k) {
      const auto& s = result.sheets[k];
      const double at = 0.5 * (s.start.t_enter_s + s.start.t_exit_s);
      std::optional<std::size_t> match;
      if (truth && truth->rows() > 0) {
        double best = 0;
        const auto tte = (*truth)[TruthSheets::t_enter_s];
        const auto ttx = (*truth)[TruthSheets::t_exit_s];
        for (std::size_t j = 0; j < truth->rows(); ++j) {
          const double overlap = std::min(ttx[j], s.t_exit_s) - std::max(tte[j], s.t_enter_s);
          if (overlap > best) {
            best = overlap;
            match = j;
          }
        }
      }
      const auto truth_of = [&](const RealColumn& key) {
        return match ? truth->value(key, *match) : nan;
      };
      const bool converged = (s.flags & sheet_flag::not_converged) == 0;
      const auto add = [&](const char* name, const char* unit, double value, double sigma,
                           double true_value) {
        QuantityRow row;
        row.quantity = name;
        row.unit = unit;
        row.t_s = at;
        row.source = "currents.vector_sheets";
        row.truth = true_value;
        if (converged && std::isfinite(value)) {
          row.value = value;
          row.sigma = sigma;
        } else {
          row.status = quantity_status::undetermined;
        }
        rows.add(row);
      };
      add("J_sheet", "A/m^2", s.J_A_per_m2, s.sigma_J_A_per_m2, truth_of(TruthSheets::J_A_per_m2));
      add("sheet_orientation", "deg", s.orientation_deg, s.sigma_orientation_deg,
          truth_of(TruthSheets::orientation_deg));
      add("sheet_t_enter", "s", s.t_enter_s, s.sigma_t_enter_s, truth_of(TruthSheets::t_enter_s));
      add("sheet_t_exit", "s", s.t_exit_s, s.sigma_t_exit_s, truth_of(TruthSheets::t_exit_s));
    }
    quantities.put(rows.build());
  };

  const auto undetermined_result = [&](const std::string& why) {
    vector_fit::Result result;
    result.status = why;
    for (auto& b : result.bias) {
      b.status = "undetermined";
      b.reason = why;
    }
    for (const auto& start : starts) {
      vector_fit::SheetResult s;
      s.start = start;
      s.t_enter_s = start.t_enter_s;
      s.t_exit_s = start.t_exit_s;
      s.J_A_per_m2 = start.J_A_per_m2;
      s.orientation_deg = start.orientation_deg;
      s.sigma_t_enter_s = s.sigma_t_exit_s = s.sigma_J_A_per_m2 = s.sigma_orientation_deg =
          std::numeric_limits<double>::quiet_NaN();
      s.flags = sheet_flag::not_converged;
      s.reason = "not fitted: " + why;
      result.sheets.push_back(s);
    }
    return result;
  };

  if (status != star_status::identified || !attitude) {
    const std::string why = status != star_status::identified
                                ? fmt::format("star attitude: {}", status)
                                : std::string("star attitude incomplete (no finite row)");
    context.info("{}: no vector fit", why);
    return write_outputs(undetermined_result(why), nullptr);
  }
  if (data.rows() == 0) {
    context.info("no vector field (currents.vector_field empty): no vector fit");
    return write_outputs(undetermined_result("no vector field"), nullptr);
  }

  vector_fit::Settings settings;
  settings.fit_bias = fit_bias();
  settings.priors = priors();
  settings.edge_margin_s = edge_margin();
  settings.hold_edge_faces = hold_edge_faces();
  settings.clip_sigma = clip_sigma();
  settings.max_clipped_fraction = max_clipped_fraction();
  settings.max_iterations = int(max_iterations());
  settings.limit_sigma = {limit_B0(), limit_gamma(), limit_psi0()};
  settings.max_psi0_correlation = max_psi0_correlation();
  settings.merge_adjacent = merge_adjacent();
  settings.merge_face_tolerance_s = merge_face_tolerance();
  settings.merge_max_iterations = int(merge_max_iterations());
  if (params.has(sigma_phase) && std::isfinite(params.value(sigma_phase)))
    settings.attitude_phase_sigma_deg = params.value(sigma_phase);

  auto problem =
      vector_fit::make_problem(data, *attitude, model.get(), track, flight.get(), context);
  if (problem.spins.size() < 10) {
    const auto why = fmt::format("{} usable spins (at least 10 needed)", problem.spins.size());
    context.warn("{}: no vector fit", why);
    return write_outputs(undetermined_result(why), nullptr);
  }
  const auto result = vector_fit::fit(problem, starts, settings, context);
  write_outputs(result, &problem);
}

}  // namespace larmor::currents

LARMOR_STAGE(larmor::currents::VectorSheets,
             "currents.vector_sheets",
             "Sheets and the in-flight bias calibration fitted with Ceres to the magnetometer's "
             "vector data with the star attitude");
