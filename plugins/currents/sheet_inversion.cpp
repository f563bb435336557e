// currents.sheet_inversion: field-aligned sheet currents from Delta phi_c (physics.md sec. 4.5,
// 6; thesis sec. 3.3.3), from either instrument's Delta phi_c. plugins/currents/README.md is the
// method's page; in short:
//
// Input. Exactly one of `spin_phase` (magnetometer.spin_phase: the magnetometer-only Delta phi_c)
// and `star_spin_phase` (magnetometer.star_spin_phase: with the star sensor's spin phase) is
// connected; it sets the `source` column. Both producers' *corrected* columns
// (delta_phi_c_corrected_deg, Delta_phi_c_corrected_deg) already remove the model field's normal,
// trajectory-driven change of phi_c (thesis eq. 3-24), so this stage reads those and nothing is
// removed twice. The coning center C the Delta phi_c was measured about comes from
// `center` (magnetometer.coning_center) or `attitude` (starsensor.attitude's parameters).
//
// Kernel. A sheet of current density J (positive upward), static in the Earth frame, adds
// dB(r) = mu0 J w s(r) (u x n) (physics/sheet_current.hpp: u the upward field direction, e the
// elongation at azimuth D + 90 deg + orientation, n = unit(b x e), s the depth across the sheet).
// While the payload is inside, dB changes at mu0 J (n . v) (u x n), v the Earth-fixed velocity
// from the trajectory at that spin (the product (n . v)(u x n) does not depend on the sign of n).
// dB is perpendicular to B, so it turns the field's tail t = -B/|B| by -dB/|B|, and its azimuth
// about C (a positive rotation about C moves t along C x t) by
//     dphi_c/dt = J k(t),   k = -mu0 (n . v) (u x n) . (C x t) / (|B| |C x t|^2),
// everything in the inertial frame at that spin (B and positions from the model and the
// trajectory). For a meridian flight this is the sec. 6 relation,
// |k| = mu0 V_H sin(beta + I) / (B cos(beta) cos(I - alpha_c)); the sign comes from Ampere's law
// through the forward model, and a test proves it by a round trip through that forward model.
// A constant J with beta varying along the segment makes Delta phi_c linear not in t but in
// G(t) = integral of k dt. More exactly, since the jump is fixed in the Earth frame, Delta phi_c
// is c + P(t) A(t), with A the accumulated jump (mu0 J times the depth crossed, D) and
// P = k / (mu0 n . v) its projection on phi_c at each spin (it changes by a few per cent along
// a sheet as B falls with height): that is the model fitted.
//
// Along the field. Where the velocity is within `along_field_deg` of the sheet plane (the plane
// of b and e: beta near -I for a meridian flight), n . v and k vanish and no J follows from
// Delta phi_c: those spins form their own rows, flag along_field, J empty (NaN), with the reason.
//
// Segmentation (rule). On each run of usable spins, optimal partitioning (exact dynamic
// programming over every spin as a possible breakpoint, segments of at least `min_segment_s`)
// into straight lines, minimising SSR / (s^2 tau) + 3 ln(n / tau) per segment (BIC for a line
// and a breakpoint with n / tau effective spins) times `penalty_scale`: pass 0 in G, passes 1
// and 2 in (D, (Delta phi_c - c) / P), exactly piecewise linear for the model. After each pass
// Ceres refines the continuous model (c, J per segment, the inner knot times; analytic
// Jacobian, bounds that keep the knots ordered). Neighbours both undetected, or whose J differ
// by less than `merge_fraction` of the larger, are then merged (closest first, refitting).
//
// Noise and sigmas. The residuals are correlated (the coning-rate ripple, slow attitude
// errors), so s^2 tau (tau: correlation time in spins) is what matters. It comes from above:
// pass 0 from the data alone (block means against their neighbours' line in G, robust), later
// passes from the previous fit's residuals by batch means over `correlation_block_s`, never
// below half the data's estimate (a fit that follows part of a red noise understates it). The
// covariance is the pseudo-inverse of J^T J at the solution times s^2 tau.
//
// Orientation. Delta phi_c cannot fit it: `orientation_deg` is assumed, except for segments that
// a sheet of the optional `orientations` input (the vector fit's) covers by more than half,
// which take its orientation (per segment P and D in the model).
//
// Flags. |J| < `significance` sigma or below `min_J_A_per_m2`: not_significant (kept: it says
// there is no detectable current there); the first and last segment of a run: at_data_edge (a
// bound, not a crossing); a segment across a gap longer than `max_gap_s`: gap; Ceres stopped
// early: not_converged, with its message.
//
// Outputs. `sheets` (one row per segment), `series` (per spin: the kernel, G, beta, the fit and
// its residual), `quantities` (J_sheet at each detected sheet's midpoint).

#include "sheet_inversion.hpp"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "larmor/flight/coning.hpp"
#include "larmor/flight/currents.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/physics/cone.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::currents {

namespace star_phase {
// The columns of magnetometer.star_spin_phase's table this stage reads (its own schema).
inline constexpr RealColumn t_s{"t_s", "s", "payload time of the maximum T_n"};
inline constexpr RealColumn delta_phi_c_corrected{
    "Delta_phi_c_corrected_deg", "deg",
    "Delta phi_c with the star spin phase beyond the model's normal change (eq. 3-24)"};
}  // namespace star_phase

class SheetInversion final : public Stage {
 public:
  OptionalInput<SpinPhase> spin_phase{
      this,
      "spin_phase",
      "magnetometer-only Delta phi_c (magnetometer.spin_phase's spin_phase): source magnetometer",
      {SpinPhase::t_max_s, SpinPhase::delta_phi_c_corrected}};
  OptionalInput<Table> star_spin_phase{
      this,
      "star_spin_phase",
      "Delta phi_c with the star sensor's spin phase (magnetometer.star_spin_phase's "
      "star_spin_phase): source star_sensor",
      {star_phase::t_s, star_phase::delta_phi_c_corrected}};
  OptionalInput<ConingCenter> center{
      this,
      "center",
      "the magnetometer's coning center (magnetometer.coning_center): C of the magnetometer-only "
      "Delta phi_c",
      {ConingCenter::t_s, ConingCenter::ra, ConingCenter::de, ConingCenter::ra_rate,
       ConingCenter::de_rate}};
  OptionalInput<StarAttitudeParameters> attitude{
      this,
      "attitude",
      "the star sensor's attitude (starsensor.attitude's parameters): C of the star-sensor Delta "
      "phi_c",
      {StarAttitudeParameters::t_ref_s.optional(), StarAttitudeParameters::RA_C_deg.optional(),
       StarAttitudeParameters::DE_C_deg.optional(),
       StarAttitudeParameters::RA_C_rate_deg_per_s.optional(),
       StarAttitudeParameters::DE_C_rate_deg_per_s.optional()}};
  OptionalInput<Sheets> orientations{
      this,
      "orientations",
      "sheets with a fitted orientation (the vector fit's): a segment one of them covers by more "
      "than half takes its orientation instead of orientation_deg",
      {Sheets::t_enter_s, Sheets::t_exit_s, Sheets::orientation_deg}};
  Input<FieldModel> model{this, "model", "main field model (B, I, D along the trajectory)"};
  Input<Trajectory> trajectory{this, "trajectory", "payload track (position and velocity)"};
  Input<FlightMeta> flight{this, "flight", "flight metadata (launch_utc)"};

  Output<Sheets> sheets{this, "sheets", "one row per segment of Delta phi_c, with sigmas"};
  Output<Table> series{this, "series",
                       "per spin: Delta phi_c, the kernel, G, beta, the fit and its residual",
                       sheet_series::schema()};
  Output<Quantities> quantities{this, "quantities",
                                "J_sheet at the midpoint of each significant sheet"};

  Param<double> along_field{
      this,
      {.name = "along_field_deg",
       .unit = "deg",
       .doc = "velocity closer than this to the sheet plane (beta near -I): J undetermined",
       .default_value = 5.0,
       .min = 0.0,
       .max = 45.0}};
  Param<double> orientation{this,
                            {.name = "orientation_deg",
                             .unit = "deg",
                             .doc = "the sheets' assumed elongation from magnetic east-west, "
                                    "clockwise from above (Delta phi_c cannot fit it)",
                             .default_value = 0.0,
                             .min = -80.0,
                             .max = 80.0}};
  Param<double> min_segment{this,
                            {.name = "min_segment_s",
                             .unit = "s",
                             .doc = "shortest segment",
                             .default_value = 10.0,
                             .min = 1.0}};
  Param<double> penalty_scale{
      this,
      {.name = "penalty_scale",
       .doc = "factor on the BIC penalty per segment (larger: fewer segments)",
       .default_value = 1.0,
       .min = 0.01}};
  Param<double> significance{this,
                             {.name = "significance",
                              .doc = "|J| / sigma below this: flag not_significant",
                              .default_value = 3.0,
                              .min = 0.0}};
  Param<double> min_J{this,
                      {.name = "min_J_A_per_m2",
                       .unit = "A/m^2",
                       .doc = "|J| below this is not a detection, whatever its sigma",
                       .default_value = 5e-8,
                       .min = 0.0}};
  Param<double> merge_fraction{
      this,
      {.name = "merge_fraction",
       .doc = "neighbouring segments whose J differ by less than this fraction of the larger "
              "are merged into one sheet",
       .default_value = 0.1,
       .min = 0.0,
       .max = 1.0}};
  Param<double> correlation_block{
      this,
      {.name = "correlation_block_s",
       .unit = "s",
       .doc = "block length of the residuals' batch means (the correlation time tau); a few "
              "coning periods",
       .default_value = 25.0,
       .min = 0.5}};
  Param<double> max_gap{this,
                        {.name = "max_gap_s",
                         .unit = "s",
                         .doc = "a segment spanning a gap between spins longer than this: flag "
                                "gap",
                         .default_value = 3.0,
                         .min = 0.0}};
  Param<double> noise_floor{
      this,
      {.name = "noise_floor_deg",
       .unit = "deg",
       .doc = "least per-spin noise of Delta phi_c the segmentation assumes (systematic errors of "
              "the instrument's Delta phi_c)",
       .default_value = 0.0,
       .min = 0.0}};
  Param<std::int64_t> max_iterations{this,
                                     {.name = "max_iterations",
                                      .doc = "Ceres iterations of the refined fit",
                                      .default_value = 100,
                                      .min = 1}};

  void run(StageContext& context) override;

 private:
  struct Series {
    std::vector<double> t, phi;  // s, rad
    std::string source;
  };
  Series read_series(StageContext& context) const;
  // C(t), nullopt when the connected input has no finite row (C undetermined).
  std::optional<physics::CenterTrack> coning_center(const std::string& source,
                                                    StageContext& context) const;
};

namespace {

using units::degree;
constexpr double pi = std::numbers::pi;
constexpr double micro = 1e-6;  // J inside the fit is in uA/m^2

// Linear interpolation of y over increasing x, clamped to the ends.
double interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  if (at <= x.front()) return y.front();
  if (at >= x.back()) return y.back();
  const auto k = std::size_t(std::upper_bound(x.begin(), x.end(), at) - x.begin());
  const double s = (at - x[k - 1]) / (x[k] - x[k - 1]);
  return y[k - 1] + s * (y[k] - y[k - 1]);
}

}  // namespace

SheetInversion::Series SheetInversion::read_series(StageContext& context) const {
  const bool magnetometer = spin_phase.get() != nullptr;
  const bool star = star_spin_phase.get() != nullptr;
  if (magnetometer == star)
    throw DataError(fmt::format(
        "{}: expected exactly one Delta phi_c input, spin_phase (magnetometer-only, "
        "magnetometer.spin_phase) or star_spin_phase (star sensor, magnetometer.star_spin_phase)",
        magnetometer ? "both spin_phase and star_spin_phase are connected"
                     : "neither spin_phase nor star_spin_phase is connected"));
  Series series;
  series.source =
      std::string(magnetometer ? sheet_source::magnetometer : sheet_source::star_sensor);
  const Table& table =
      magnetometer ? static_cast<const Table&>(*spin_phase.get()) : *star_spin_phase.get();
  const auto t = magnetometer ? table[SpinPhase::t_max_s] : table[star_phase::t_s];
  const auto y = magnetometer ? table[SpinPhase::delta_phi_c_corrected]
                              : table[star_phase::delta_phi_c_corrected];
  std::size_t not_finite = 0, out_of_order = 0;
  for (std::size_t i = 0; i < table.rows(); ++i) {
    if (!std::isfinite(t[i]) || !std::isfinite(y[i])) {
      ++not_finite;
      continue;
    }
    if (!series.t.empty() && t[i] <= series.t.back()) {
      ++out_of_order;
      continue;
    }
    series.t.push_back(t[i]);
    series.phi.push_back(y[i] * degree);
  }
  if (not_finite > 0 || out_of_order > 0)
    context.warn("{} Delta phi_c: {} of {} rows excluded ({} NaN or infinite, {} out of order)",
                 series.source, not_finite + out_of_order, table.rows(), not_finite, out_of_order);
  return series;
}

std::optional<physics::CenterTrack> SheetInversion::coning_center(const std::string& source,
                                                                  StageContext& context) const {
  const auto from_center = [&]() -> std::optional<physics::CenterTrack> {
    const auto* c = center.get();
    if (!c || c->rows() == 0) return std::nullopt;
    physics::CenterTrack track{c->value(ConingCenter::t_s), c->value(ConingCenter::ra) * degree,
                               c->value(ConingCenter::de) * degree,
                               c->value(ConingCenter::ra_rate) * degree,
                               c->value(ConingCenter::de_rate) * degree};
    if (!std::isfinite(track.ra) || !std::isfinite(track.de)) return std::nullopt;
    if (!std::isfinite(track.ra_rate)) track.ra_rate = 0;
    if (!std::isfinite(track.de_rate)) track.de_rate = 0;
    if (!std::isfinite(track.epoch_s)) track.epoch_s = 0;
    return track;
  };
  const auto from_attitude = [&]() -> std::optional<physics::CenterTrack> {
    using P = StarAttitudeParameters;
    const auto* p = attitude.get();
    if (!p || p->rows() == 0) return std::nullopt;
    const auto cell = [&](const RealColumn& key) {
      return p->has(key) ? p->value(key) : std::numeric_limits<double>::quiet_NaN();
    };
    physics::CenterTrack track{cell(P::t_ref_s), cell(P::RA_C_deg) * degree,
                               cell(P::DE_C_deg) * degree, cell(P::RA_C_rate_deg_per_s) * degree,
                               cell(P::DE_C_rate_deg_per_s) * degree};
    if (!std::isfinite(track.ra) || !std::isfinite(track.de) || !std::isfinite(track.epoch_s))
      return std::nullopt;
    if (!std::isfinite(track.ra_rate)) track.ra_rate = 0;
    if (!std::isfinite(track.de_rate)) track.de_rate = 0;
    return track;
  };
  const bool star = source == sheet_source::star_sensor;
  auto preferred = star ? from_attitude() : from_center();
  if (preferred) return *preferred;
  auto other = star ? from_center() : from_attitude();
  if (other) {
    context.warn("{} Delta phi_c: no {} C, using the {}'s (the kernel depends on C only weakly)",
                 source, star ? "star-sensor" : "magnetometer",
                 star ? "magnetometer" : "star sensor");
    return *other;
  }
  if (!center.get() && !attitude.get())
    throw DataError(fmt::format(
        "{} Delta phi_c needs the coning center it was measured about: connect {}", source,
        star ? "attitude (starsensor.attitude's parameters)"
             : "center (magnetometer.coning_center's center)"));
  return std::nullopt;  // connected, but C is undetermined
}

void SheetInversion::run(StageContext& context) {
  const auto series_in = read_series(context);
  const std::string& source = series_in.source;
  const auto& track = trajectory.get();

  SheetSettings settings;
  settings.along_field = along_field() * degree;
  settings.min_segment_s = min_segment();
  settings.penalty_scale = penalty_scale();
  settings.significance = significance();
  settings.correlation_block_s = correlation_block();
  settings.max_gap_s = max_gap();
  settings.noise_floor = noise_floor() * degree;
  settings.min_J = min_J();
  settings.merge_fraction = merge_fraction();
  settings.max_iterations = int(max_iterations());

  // No Delta phi_c (e.g. the star attitude is undetermined): nothing to invert, the run goes on.
  const auto put_empty = [&](const std::string& why) {
    context.info("{} Delta phi_c: {}; no sheets", source, why);
    SheetResult empty;
    auto table = to_sheets(empty, sheets, source);
    table->metadata["status"] = "undetermined: " + why;
    sheets.put(std::move(table));
    auto per_spin = to_series(empty, series);
    per_spin->metadata["status"] = "undetermined: " + why;
    series.put(std::move(per_spin));
    QuantitiesBuilder rows(quantity_source(source));
    rows.undetermined("J_sheet", "A/m^2");
    quantities.put(rows.build());
  };
  if (series_in.t.size() < 3)
    return put_empty(fmt::format("{} usable rows of Delta phi_c", series_in.t.size()));

  // --- The spins inside the trajectory (with room for the velocity's central difference) ------
  const double velocity_step_s = 0.5;
  const double first = track.first_time_s() + velocity_step_s;
  const double last = track.last_time_s() - velocity_step_s;
  std::vector<double> t, phi;
  for (std::size_t i = 0; i < series_in.t.size(); ++i)
    if (series_in.t[i] >= first && series_in.t[i] <= last) {
      t.push_back(series_in.t[i]);
      phi.push_back(series_in.phi[i]);
    }
  if (t.size() < series_in.t.size())
    context.warn(
        "{} of {} Delta phi_c spins ({:.1f}-{:.1f} s) lie outside the trajectory "
        "({:.1f}-{:.1f} s, less {} s for the velocity): excluded",
        series_in.t.size() - t.size(), series_in.t.size(), series_in.t.front(), series_in.t.back(),
        track.first_time_s(), track.last_time_s(), velocity_step_s);
  if (t.size() < 3 || t.back() - t.front() < settings.min_segment_s)
    throw DataError(fmt::format(
        "trajectory: it spans {:.1f}-{:.1f} s, which covers {} of the {} Delta phi_c spins "
        "({:.1f}-{:.1f} s), {:.1f} s of data: expected a trajectory covering at least one "
        "segment (min_segment_s = {} s)",
        track.first_time_s(), track.last_time_s(), t.size(), series_in.t.size(),
        series_in.t.front(), series_in.t.back(), t.empty() ? 0.0 : t.back() - t.front(),
        settings.min_segment_s));

  // --- The kernel at each spin ------------------------------------------------------------
  const auto center_track = coning_center(source, context);
  if (!center_track) return put_empty("the coning center is undetermined (no finite row)");
  const auto& C = *center_track;
  const FlightField field(model.get(), flight->clock(), t.front() - velocity_step_s,
                          t.back() + velocity_step_s, context);
  const auto position = track.cursor();
  track.warn_interpolation_across_gaps(context, t, "kernel samples");
  // The orientations other fits found (the vector fit's sheets), for the segments they cover.
  std::vector<OrientedSheet> oriented;
  if (const auto* fitted = orientations.get()) {
    const auto te = (*fitted)[Sheets::t_enter_s], tx = (*fitted)[Sheets::t_exit_s];
    const auto angle = (*fitted)[Sheets::orientation_deg];
    const auto flags = fitted->flags();
    const std::uint32_t unusable =
        sheet_flag::along_field | sheet_flag::not_converged | sheet_flag::not_significant;
    for (std::size_t r = 0; r < fitted->rows(); ++r)
      if (std::isfinite(te[r]) && std::isfinite(tx[r]) && tx[r] > te[r] &&
          std::isfinite(angle[r]) && std::abs(angle[r]) <= 80 &&
          (flags.empty() || (flags[r] & unusable) == 0))
        oriented.push_back({te[r], tx[r], angle[r] * degree, {}, {}});
    context.info("{} of {} fitted sheets give an orientation to the segments they cover",
                 oriented.size(), fitted->rows());
  }
  std::vector<KernelSample> samples;
  samples.reserve(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    const auto here = position.geodetic_at(t[i]);
    const Eigen::Vector3d velocity_ecef =
        (geo::geodetic_to_ecef(position.geodetic_at(t[i] + velocity_step_s)) -
         geo::geodetic_to_ecef(position.geodetic_at(t[i] - velocity_step_s))) /
        (2 * velocity_step_s);
    const auto sample = field.at(t[i], here);
    const Eigen::Matrix3d ecef_to_inertial = field.rotation().ecef_to_inertial(t[i]);
    auto k = sheet_kernel(here, velocity_ecef, sample.field.ned_nT, ecef_to_inertial, C.at(t[i]),
                          orientation() * degree);
    k.t = t[i];
    k.phi = phi[i];
    samples.push_back(k);
    for (auto& sheet : oriented) {
      const auto other = sheet_kernel(here, velocity_ecef, sample.field.ned_nT, ecef_to_inertial,
                                      C.at(t[i]), sheet.orientation);
      sheet.projection.push_back(other.projection);
      sheet.speed_across.push_back(other.speed_across);
    }
  }

  const auto result = invert_sheets(samples, settings, context, oriented);

  auto table = to_sheets(result, sheets, source);
  table->metadata["rule"] = result.rule;
  table->metadata["method"] =
      "Delta phi_c = c + P(t) A(t), A the accumulated jump mu0 sum J (depth crossed), P its "
      "projection on phi_c; dphi_c/dt = J k inside a sheet, k the exact kernel (physics.md sec. "
      "6); segments by optimal partitioning, refined with Ceres; see plugins/currents/README.md";
  table->metadata["orientation_deg"] = fmt::format("{}", orientation());
  table->metadata["orientations_from_input"] = fmt::format("{}", oriented.size());
  sheets.put(std::move(table));
  series.put(to_series(result, series));

  QuantitiesBuilder rows(quantity_source(source));
  std::size_t reported = 0;
  for (const auto& s : result.sheets) {
    if (s.flags & (sheet_flag::not_significant | sheet_flag::along_field)) continue;
    rows.measured("J_sheet", s.J, s.sigma_J, "A/m^2", 0.5 * (s.t_enter + s.t_exit));
    ++reported;
  }
  if (reported == 0) rows.undetermined("J_sheet", "A/m^2");
  quantities.put(rows.build());

  for (const auto& s : result.sheets)
    context.info(
        "{} sheet {:.1f} (+-{:.1f}) to {:.1f} (+-{:.1f}) s: J = {:.3g} +- {:.2g} A/m^2 at "
        "orientation {:g} deg{}{}{}",
        source, s.t_enter, s.sigma_t_enter, s.t_exit, s.sigma_t_exit, s.J, s.sigma_J,
        std::isfinite(s.orientation) ? s.orientation / degree : orientation(),
        std::isfinite(s.orientation) ? " (from the orientations input)" : "",
        s.flags ? "; flagged: " : "", s.reason);
}

// --- The algorithm ----------------------------------------------------------------------

const Schema& sheet_series::schema() {
  static const Schema s{
      .name = "SheetSeries",
      .doc = "per spin: the Delta phi_c a sheet inversion used, its kernel, G and the fit",
      .columns = {t_s, delta_phi_c, kernel, kernel_sec6, G, beta, V_H, dip, alpha_c, crossing_angle,
                  fit, residual, J, segment},
      .flags = {},
      .pass_through = false};
  return s;
}

std::string quantity_source(const std::string& source) {
  if (source == sheet_source::star_sensor) return "starsensor.sheet_inversion";
  if (source == sheet_source::vector) return "vector.sheet_inversion";
  return "magnetometer.sheet_inversion";
}

KernelSample sheet_kernel(const geo::Geodetic& position,
                          const Eigen::Vector3d& velocity_ecef_mps,
                          const Eigen::Vector3d& field_ned_nT,
                          const Eigen::Matrix3d& ecef_to_inertial,
                          const Eigen::Vector3d& center_inertial,
                          double orientation_rad) {
  KernelSample s;
  const auto elements = field_elements(field_ned_nT);
  const Eigen::Matrix3d ned_to_ecef = geo::ned_to_ecef(position);
  // The sheet's geometry as physics/sheet_current.hpp builds it, at this spin.
  const Eigen::Vector3d b = ned_to_ecef * field_ned_nT.normalized();
  const Eigen::Vector3d down = ned_to_ecef.col(2);
  const Eigen::Vector3d upward = b.dot(down) > 0 ? Eigen::Vector3d(-b) : b;
  const double elongation_azimuth = elements.D_rad + pi / 2 + orientation_rad;
  const Eigen::Vector3d elongation =
      ned_to_ecef * Eigen::Vector3d(std::cos(elongation_azimuth), std::sin(elongation_azimuth), 0);
  const Eigen::Vector3d normal = b.cross(elongation).normalized();
  const double speed_across = normal.dot(velocity_ecef_mps);
  // The direction of the jump in I; the field's tail and the azimuthal direction about C.
  const Eigen::Vector3d jump_inertial = ecef_to_inertial * upward.cross(normal);
  const Eigen::Vector3d field_inertial_T =
      ecef_to_inertial * (ned_to_ecef * field_ned_nT) / units::nT_per_T;
  const Eigen::Vector3d tail = -field_inertial_T.normalized();
  const Eigen::Vector3d azimuthal = center_inertial.cross(tail);
  s.speed_across = speed_across;
  s.projection =
      -jump_inertial.dot(azimuthal) / (field_inertial_T.norm() * azimuthal.squaredNorm());
  s.k = units::mu0_T_m_per_A * speed_across * s.projection;

  const Eigen::Vector3d velocity_ned = ned_to_ecef.transpose() * velocity_ecef_mps;
  s.V_H = std::hypot(velocity_ned.x(), velocity_ned.y());
  s.beta = std::atan2(-velocity_ned.z(), s.V_H);
  s.dip = elements.I_rad;
  const double speed = velocity_ecef_mps.norm();
  s.crossing_angle = speed > 0 ? std::asin(std::min(1.0, std::abs(speed_across) / speed)) : 0.0;
  const Eigen::Vector3d up_inertial = -(ecef_to_inertial * down);
  s.alpha_c = std::acos(std::clamp(center_inertial.normalized().dot(up_inertial), -1.0, 1.0));
  s.k_sec6 = units::mu0_T_m_per_A * s.V_H * std::sin(s.beta + s.dip) /
             (elements.F_nT / units::nT_per_T * std::cos(s.beta) * std::cos(s.dip - s.alpha_c));
  return s;
}

namespace {

// Least-squares lines y = a + b x over [i, j) in O(1) from prefix sums (centred values, long
// double: the sums of squares would otherwise cancel).
class LineCosts {
 public:
  LineCosts(const std::vector<double>& x, const std::vector<double>& y) {
    const std::size_t n = x.size();
    long double mx = 0, my = 0;
    for (std::size_t i = 0; i < n; ++i) mx += x[i], my += y[i];
    mx /= n, my /= n;
    s1_.assign(n + 1, 0), sx_ = sy_ = sxx_ = sxy_ = syy_ = s1_;
    for (std::size_t i = 0; i < n; ++i) {
      const long double u = x[i] - mx, v = y[i] - my;
      s1_[i + 1] = s1_[i] + 1;
      sx_[i + 1] = sx_[i] + u;
      sy_[i + 1] = sy_[i] + v;
      sxx_[i + 1] = sxx_[i] + u * u;
      sxy_[i + 1] = sxy_[i] + u * v;
      syy_[i + 1] = syy_[i] + v * v;
    }
  }
  [[nodiscard]] double ssr(std::size_t i, std::size_t j) const {
    const long double n = s1_[j] - s1_[i], sx = sx_[j] - sx_[i], sy = sy_[j] - sy_[i];
    const long double sxx = sxx_[j] - sxx_[i] - sx * sx / n;
    const long double sxy = sxy_[j] - sxy_[i] - sx * sy / n;
    const long double syy = syy_[j] - syy_[i] - sy * sy / n;
    const long double r = sxx > 0 ? syy - sxy * sxy / sxx : syy;
    return double(std::max<long double>(r, 0));
  }

 private:
  std::vector<long double> s1_, sx_, sy_, sxx_, sxy_, syy_;
};

// Optimal partitioning: the starts of the segments (first is 0) that minimise the sum of the
// segments' line SSR plus `penalty` per segment, each segment spanning at least
// `min_span_s` and 3 spins (a run shorter than that is one segment).
std::vector<std::size_t> optimal_partition(const std::vector<double>& t,
                                           const std::vector<double>& x,
                                           const std::vector<double>& y,
                                           double penalty,
                                           double min_span_s) {
  const std::size_t n = t.size();
  const LineCosts costs(x, y);
  const auto long_enough = [&](std::size_t i, std::size_t j) {
    return j - i >= 3 && t[j - 1] - t[i] >= min_span_s;
  };
  std::vector<double> best(n + 1, std::numeric_limits<double>::infinity());
  std::vector<std::size_t> start(n + 1, 0);
  best[0] = 0;
  for (std::size_t j = 1; j <= n; ++j)
    for (std::size_t i = 0; i + 3 <= j; ++i) {
      if (!std::isfinite(best[i]) || !long_enough(i, j)) continue;
      const double cost = best[i] + costs.ssr(i, j) + penalty;
      if (cost < best[j]) best[j] = cost, start[j] = i;
    }
  if (!std::isfinite(best[n])) return {0};
  std::vector<std::size_t> starts;
  for (std::size_t j = n; j > 0; j = start[j]) starts.push_back(start[j]);
  std::reverse(starts.begin(), starts.end());
  return starts;
}

// The correlation time of residuals in spins, by batch means over blocks of `block` spins.
double correlation_time(const std::vector<double>& r, std::size_t block) {
  const std::size_t blocks = block > 0 ? r.size() / block : 0;
  if (block <= 1 || blocks < 2) return 1.0;
  double variance = 0;
  for (double v : r) variance += v * v;
  variance /= double(r.size());
  if (!(variance > 0)) return 1.0;
  double block_variance = 0;
  for (std::size_t b = 0; b < blocks; ++b) {
    double mean = 0;
    for (std::size_t i = b * block; i < (b + 1) * block; ++i) mean += r[i];
    mean /= double(block);
    block_variance += mean * mean;
  }
  block_variance /= double(blocks);
  return std::max(1.0, double(block) * block_variance / variance);
}

// sigma^2 tau of the noise from the data alone: sliding block means of `block` spins (of y and
// of G), each block's mean against the line in G through the means of the blocks on either
// side (which removes any signal linear in G), normalised to the variance of one block mean;
// from the lower quartile of |r| for robustness (breakpoints are outliers), times the block
// length. Nothing with
// fewer than 3 blocks.
std::optional<double> long_run_variance(const std::vector<double>& G,
                                        const std::vector<double>& y,
                                        std::size_t block) {
  const std::size_t n = y.size();
  if (block < 1 || n < 3 * block + 1) return std::nullopt;
  std::vector<double> cy(n + 1, 0.0), cg(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) cy[i + 1] = cy[i] + y[i], cg[i + 1] = cg[i] + G[i];
  const auto mean = [&](const std::vector<double>& c, std::size_t from) {
    return (c[from + block] - c[from]) / double(block);
  };
  std::vector<double> normalised;
  for (std::size_t i = block; i + 2 * block <= n; ++i) {
    const double gl = mean(cg, i - block), gc = mean(cg, i), gr = mean(cg, i + block);
    if (!(std::abs(gr - gl) > 0)) continue;
    const double wl = (gr - gc) / (gr - gl), wr = 1 - wl;
    const double r = mean(cy, i) - wl * mean(cy, i - block) - wr * mean(cy, i + block);
    normalised.push_back(std::abs(r) / std::sqrt(1 + wl * wl + wr * wr));
  }
  if (normalised.size() < 3) return std::nullopt;
  // The lower quartile of |r| (0.3186 sigma for a normal): the blocks within 1.5 blocks of a
  // breakpoint carry signal, and may be half of them.
  const auto quartile = normalised.begin() + std::ptrdiff_t(normalised.size() / 4);
  std::nth_element(normalised.begin(), quartile, normalised.end());
  const double sigma_mean = *quartile / 0.3186;
  return sigma_mean * sigma_mean * double(block);
}

// The sheet orientations a run's segments may take: index 0 the assumed one (orientation_deg),
// then one per sheet of the `orientations` input, each with its time window; per spin of the
// run, P and D for each.
struct Orientations {
  std::vector<double> t_enter, t_exit;    // windows of 1, 2, ... (index 0 has none)
  std::vector<std::vector<double>> P, D;  // per orientation, per spin of the run

  // The orientation of the sheet that covers more than half of [from, to], else 0.
  [[nodiscard]] std::size_t of(double from, double to) const {
    std::size_t best = 0;
    double most = 0.5 * (to - from);
    for (std::size_t k = 1; k < P.size(); ++k) {
      const double o = std::min(to, t_exit[k]) - std::max(from, t_enter[k]);
      if (o > most) most = o, best = k;
    }
    return best;
  }
};

// The sheets' model along one run. A sheet's field is fixed in the Earth frame, so what
// Delta phi_c shows at a spin is the accumulated jump A(t) projected at that spin:
//   f(t) = c + P(t) A(t),   A(t) = sum_j J_j (D(clamp(t, T_j, T_j+1)) - D(T_j)),
// with D(t) = integral of mu0 (n . v) dt (the depth crossed, times mu0), P(t) = k / (mu0 n . v)
// the projection of a unit jump on phi_c (it grows about 4 % as B falls from 170 to 260 km:
// that is why Delta phi_c is not quite linear in G, and why it drifts after the sheets), knots
// T_0 < ... < T_m with the run's ends fixed and A = 0 before the first spin (the model field is
// right there). Linear in c and J for given knots; D and P are interpolated between spins.
struct RunModel {
  const std::vector<double>& t;
  // Per segment, P (rad per T) and D (T per uA/m^2) for the segment's sheet orientation.
  std::vector<const std::vector<double>*> P, D;
  std::size_t segments;

  // The segment of each spin and the model at it; with `jacobian` (row-major, n x (2m)), the
  // derivatives of f by c, J_0..J_m-1 and the inner knots T_1..T_m-1.
  void evaluate(const double* offset,
                const double* J,
                const double* breaks,
                std::vector<double>& f,
                double* jacobian = nullptr) const {
    const std::size_t n = t.size(), m = segments, columns = 2 * m;
    std::vector<double> knots(m + 1);
    knots.front() = t.front();
    knots.back() = t.back();
    for (std::size_t j = 1; j < m; ++j) knots[j] = breaks[j - 1];
    // D of each segment's sheet at its two knots, and dD/dT there (the slope of the
    // interpolant's interval that holds the knot).
    const auto slope = [&](const std::vector<double>& d, double at) {
      const auto k = std::clamp<std::size_t>(
          std::size_t(std::upper_bound(t.begin(), t.end(), at) - t.begin()), 1, n - 1);
      return (d[k] - d[k - 1]) / (t[k] - t[k - 1]);
    };
    std::vector<double> D_low(m), D_high(m), slope_low(m), slope_high(m);
    for (std::size_t j = 0; j < m; ++j) {
      D_low[j] = interpolate(t, *D[j], knots[j]);
      D_high[j] = interpolate(t, *D[j], knots[j + 1]);
      slope_low[j] = slope(*D[j], knots[j]);
      slope_high[j] = slope(*D[j], knots[j + 1]);
    }
    f.assign(n, 0.0);
    std::size_t segment = 0;
    for (std::size_t i = 0; i < n; ++i) {
      while (segment + 1 < m && t[i] >= knots[segment + 1]) ++segment;
      // Each sheet crossed so far adds its full jump, the current one the part crossed; D is
      // monotonic within a run.
      double value = *offset;
      for (std::size_t j = 0; j < segment; ++j) value += J[j] * (*P[j])[i] * (D_high[j] - D_low[j]);
      const double within = (*D[segment])[i] - D_low[segment];
      value += J[segment] * (*P[segment])[i] * within;
      f[i] = value;
      if (!jacobian) continue;
      double* row = jacobian + i * columns;
      std::fill(row, row + columns, 0.0);
      row[0] = 1.0;
      for (std::size_t j = 0; j < segment; ++j) row[1 + j] = (*P[j])[i] * (D_high[j] - D_low[j]);
      row[1 + segment] = (*P[segment])[i] * within;
      // Knot T_q (q = 1..segment) ends sheet q-1 and starts sheet q.
      for (std::size_t q = 1; q <= segment; ++q)
        row[m + q] =
            J[q - 1] * (*P[q - 1])[i] * slope_high[q - 1] - J[q] * (*P[q])[i] * slope_low[q];
    }
  }
};

// The residuals y - f with the analytic Jacobian (parameter blocks: c, J, inner knots).
class RunCost final : public ceres::CostFunction {
 public:
  RunCost(const RunModel& model, const std::vector<double>& y) : model_(model), y_(y) {
    set_num_residuals(int(y.size()));
    mutable_parameter_block_sizes()->push_back(1);
    mutable_parameter_block_sizes()->push_back(int(model.segments));
    if (model.segments > 1) mutable_parameter_block_sizes()->push_back(int(model.segments - 1));
  }
  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const std::size_t n = y_.size(), m = model_.segments, columns = 2 * m;
    std::vector<double> f, full;
    if (jacobians) full.resize(n * columns);
    model_.evaluate(p[0], p[1], m > 1 ? p[2] : nullptr, f, jacobians ? full.data() : nullptr);
    for (std::size_t i = 0; i < n; ++i) residuals[i] = y_[i] - f[i];
    if (!jacobians) return true;
    const std::size_t widths[3] = {1, m, m - 1};
    std::size_t first_column = 0;
    for (std::size_t b = 0; b < (m > 1 ? 3u : 2u); ++b) {
      if (jacobians[b])
        for (std::size_t i = 0; i < n; ++i)
          for (std::size_t q = 0; q < widths[b]; ++q)
            jacobians[b][i * widths[b] + q] = -full[i * columns + first_column + q];
      first_column += widths[b];
    }
    return true;
  }

 private:
  const RunModel& model_;
  const std::vector<double>& y_;
};

struct RunFit {
  std::vector<double> J, sigma_J;          // uA/m^2
  std::vector<double> knots, sigma_knots;  // s (ends: sigma NaN)
  std::vector<double> fit;                 // rad
  double offset = 0;                       // rad
  double noise = 0, tau = 1;               // rad, spins
  double scale = 0;                        // s^2 tau, rad^2 (at least noise_floor^2)
  std::vector<std::size_t> orientation;    // per segment, index into Orientations
  bool converged = true;
  std::string why_not;
};

// Refines the partition `starts` of the run with Ceres; covariance scaled by s^2 tau.
RunFit refine(const std::vector<double>& t,
              const Orientations& orientations,
              const std::vector<double>& y,
              const std::vector<std::size_t>& starts,
              const SheetSettings& settings,
              double least_scale) {
  const std::size_t n = t.size(), m = starts.size();
  // Start: the breaks between spins, c and J by linear least squares for those knots; each
  // segment with the orientation of the sheet that covers most of it.
  std::vector<double> breaks;
  for (std::size_t j = 1; j < m; ++j) breaks.push_back(0.5 * (t[starts[j] - 1] + t[starts[j]]));
  RunModel model{t, {}, {}, m};
  std::vector<std::size_t> used(m);
  for (std::size_t j = 0; j < m; ++j) {
    used[j] = orientations.of(j == 0 ? t.front() : breaks[j - 1], j + 1 < m ? breaks[j] : t.back());
    model.P.push_back(&orientations.P[used[j]]);
    model.D.push_back(&orientations.D[used[j]]);
  }
  double offset = 0;
  std::vector<double> J(m, 0.0);
  {
    Eigen::MatrixXd design(n, m + 1);
    std::vector<double> f;
    for (std::size_t q = 0; q <= m; ++q) {
      double unit_offset = q == 0 ? 1.0 : 0.0;
      std::vector<double> unit_J(m, 0.0);
      if (q > 0) unit_J[q - 1] = 1.0;
      model.evaluate(&unit_offset, unit_J.data(), breaks.data(), f);
      for (std::size_t i = 0; i < n; ++i) design(Eigen::Index(i), Eigen::Index(q)) = f[i];
    }
    const Eigen::VectorXd solution = design.colPivHouseholderQr().solve(
        Eigen::Map<const Eigen::VectorXd>(y.data(), Eigen::Index(n)));
    offset = solution(0);
    for (std::size_t j = 0; j < m; ++j) J[j] = solution(Eigen::Index(j + 1));
  }
  std::vector<double> lower, upper;
  for (std::size_t j = 0; j + 1 < m; ++j) {
    const double left = j == 0 ? t.front() : breaks[j - 1];
    const double right = j + 2 < m ? breaks[j + 1] : t.back();
    lower.push_back(breaks[j] - 0.45 * (breaks[j] - left));
    upper.push_back(breaks[j] + 0.45 * (right - breaks[j]));
  }

  ceres::Problem problem;
  auto* cost = new RunCost(model, y);
  std::vector<double*> blocks{&offset, J.data()};
  if (m > 1) blocks.push_back(breaks.data());
  problem.AddResidualBlock(cost, nullptr, blocks);
  for (std::size_t j = 0; j + 1 < m; ++j) {
    problem.SetParameterLowerBound(breaks.data(), int(j), lower[j]);
    problem.SetParameterUpperBound(breaks.data(), int(j), upper[j]);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = settings.max_iterations;
  options.function_tolerance = 1e-12;
  options.parameter_tolerance = 1e-10;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  RunFit fit;
  fit.J = J;
  fit.offset = offset;
  fit.orientation = used;
  fit.knots.push_back(t.front());
  fit.knots.insert(fit.knots.end(), breaks.begin(), breaks.end());
  fit.knots.push_back(t.back());
  model.evaluate(&offset, J.data(), breaks.data(), fit.fit);
  if (summary.termination_type != ceres::CONVERGENCE &&
      summary.termination_type != ceres::USER_SUCCESS) {
    fit.converged = false;
    fit.why_not = fmt::format("the refined fit did not converge ({} iterations): {}",
                              summary.iterations.size(), summary.message);
  }
  std::vector<double> r(n);
  double ssr = 0;
  for (std::size_t i = 0; i < n; ++i) r[i] = y[i] - fit.fit[i], ssr += r[i] * r[i];
  const std::size_t p = 2 * m;  // offset, m slopes, m - 1 breaks
  fit.noise = n > p ? std::sqrt(ssr / double(n - p)) : 0.0;
  const double median_step = (t.back() - t.front()) / double(n - 1);
  fit.tau = correlation_time(
      r, std::size_t(std::max(1.0, std::round(settings.correlation_block_s / median_step))));

  // Covariance: (J^T J)^-1 of the Jacobian at the solution (pseudo-inverse: a break between two
  // equal slopes is undetermined), scaled by s^2 tau.
  ceres::CRSMatrix jacobian;
  problem.Evaluate(ceres::Problem::EvaluateOptions(), nullptr, nullptr, nullptr, &jacobian);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(jacobian.num_rows, jacobian.num_cols);
  for (int row = 0; row < jacobian.num_rows; ++row)
    for (int k = jacobian.rows[row]; k < jacobian.rows[row + 1]; ++k)
      dense(row, jacobian.cols[k]) = jacobian.values[k];
  const Eigen::MatrixXd information = dense.transpose() * dense;
  fit.scale = std::max(
      {fit.noise * fit.noise * fit.tau, settings.noise_floor * settings.noise_floor, least_scale});
  const Eigen::MatrixXd covariance =
      information.completeOrthogonalDecomposition().pseudoInverse() * fit.scale;
  fit.sigma_J.resize(m);
  for (std::size_t j = 0; j < m; ++j) fit.sigma_J[j] = std::sqrt(covariance(1 + j, 1 + j));
  fit.sigma_knots.assign(m + 1, no_value);
  for (std::size_t j = 0; j + 1 < m; ++j)
    fit.sigma_knots[j + 1] = std::sqrt(covariance(1 + m + j, 1 + m + j));
  return fit;
}

std::string join(const std::vector<std::string>& parts) {
  std::string out;
  for (const auto& p : parts) out += (out.empty() ? "" : "; ") + p;
  return out;
}

}  // namespace

SheetResult invert_sheets(std::vector<KernelSample> samples,
                          const SheetSettings& settings,
                          StageContext& context,
                          const std::vector<OrientedSheet>& oriented) {
  SheetResult result;
  const std::size_t n = samples.size();
  result.G.assign(n, 0.0);
  for (std::size_t i = 1; i < n; ++i)
    result.G[i] = result.G[i - 1] +
                  0.5 * (samples[i - 1].k + samples[i].k) * (samples[i].t - samples[i - 1].t);
  std::vector<double> depth(n, 0.0);  // integral of mu0 (n . v) dt, T per A/m^2
  for (std::size_t i = 1; i < n; ++i)
    depth[i] = depth[i - 1] + 0.5 * units::mu0_T_m_per_A *
                                  (samples[i - 1].speed_across + samples[i].speed_across) *
                                  (samples[i].t - samples[i - 1].t);
  result.fit.assign(n, no_value);
  result.row.assign(n, -1);
  result.rule = fmt::format(
      "optimal partitioning of Delta phi_c into lines in G (segments >= {} s), penalty "
      "{} x 3 ln(n / tau) s^2 tau per segment, then lines of the accumulated jump against the "
      "depth; neighbours merged when both undetected or their J differ by < {}; along the field "
      "below {} deg; not significant below {} sigma or {:g} A/m^2",
      settings.min_segment_s, settings.penalty_scale, settings.merge_fraction,
      settings.along_field / degree, settings.significance, settings.min_J);

  // Runs of spins crossing sheets (or moving along them).
  struct Run {
    std::size_t begin, end;
    bool along;
  };
  std::vector<Run> runs;
  for (std::size_t i = 0; i < n; ++i) {
    const bool along = samples[i].crossing_angle < settings.along_field;
    if (runs.empty() || runs.back().along != along) runs.push_back({i, i, along});
    runs.back().end = i + 1;
  }
  // A crossing run too short for a segment cannot give J either.
  for (auto& run : runs)
    if (!run.along && (run.end - run.begin < 3 ||
                       samples[run.end - 1].t - samples[run.begin].t < settings.min_segment_s))
      run.along = true;

  const auto gaps_within = [&](double from, double to) {
    double longest = 0;
    for (std::size_t i = 1; i < n; ++i)
      if (samples[i - 1].t >= from - 1e-9 && samples[i].t <= to + 1e-9)
        longest = std::max(longest, samples[i].t - samples[i - 1].t);
    return longest;
  };

  for (const auto& run : runs) {
    const double t_first = samples[run.begin].t, t_last = samples[run.end - 1].t;
    if (run.along) {
      double smallest = std::numeric_limits<double>::infinity();
      for (std::size_t i = run.begin; i < run.end; ++i)
        smallest = std::min(smallest, samples[i].crossing_angle);
      FoundSheet row{
          t_first, no_value, t_last, no_value, no_value, no_value, sheet_flag::along_field, ""};
      row.reason = fmt::format(
          "velocity within {:.2f} deg of the sheet plane (beta near -I; threshold {} deg{}): J "
          "undetermined",
          smallest / degree, settings.along_field / degree,
          samples[run.end - 1].t - samples[run.begin].t < settings.min_segment_s
              ? ", or a crossing run shorter than min_segment_s"
              : "");
      for (std::size_t i = run.begin; i < run.end; ++i)
        result.row[i] = std::int64_t(result.sheets.size());
      result.sheets.push_back(row);
      continue;
    }
    std::vector<double> t, G, P, D, y;
    for (std::size_t i = run.begin; i < run.end; ++i) {
      t.push_back(samples[i].t);
      G.push_back(result.G[i] * micro);  // rad per uA/m^2
      P.push_back(samples[i].projection);
      D.push_back((depth[i] - depth[run.begin]) * micro);  // T per uA/m^2
      y.push_back(samples[i].phi);
    }
    Orientations orientations{{no_value}, {no_value}, {P}, {D}};
    for (const auto& sheet : oriented) {
      orientations.t_enter.push_back(sheet.t_enter);
      orientations.t_exit.push_back(sheet.t_exit);
      std::vector<double> sheet_P, sheet_D{0.0};
      for (std::size_t i = run.begin; i < run.end; ++i) {
        sheet_P.push_back(sheet.projection[i]);
        if (i > run.begin)
          sheet_D.push_back(sheet_D.back() +
                            0.5 * units::mu0_T_m_per_A * micro *
                                (sheet.speed_across[i - 1] + sheet.speed_across[i]) *
                                (samples[i].t - samples[i - 1].t));
      }
      orientations.P.push_back(std::move(sheet_P));
      orientations.D.push_back(std::move(sheet_D));
    }
    // The noise, from above: pass 0 takes sigma^2 tau (what the slopes feel when the noise is
    // correlated) from the data alone, block means of half a correlation block each against the
    // line in G through its two neighbours (robust: breakpoints are outliers; it errs high,
    // which keeps pass 0 from fitting the noise), and lines in G; passes 1 and 2 take s^2 tau
    // from the previous pass's residuals (batch means over correlation_block_s) and fit lines
    // of the accumulated jump z = (y - c) / P against D (exactly piecewise linear for the model
    // above), c from the previous pass. A segmentation that fits part of a red noise leaves
    // residuals that understate it (by 2-4 times in variance for an AR(1) of 0.8 per spin), so
    // s^2 tau never goes below half the data's estimate (which is about 1.5 times the truth for
    // white noise). The short-term level (first differences) gives tau for the BIC's n / tau.
    std::vector<double> differences;
    for (std::size_t i = 1; i < y.size(); ++i) differences.push_back(std::abs(y[i] - y[i - 1]));
    std::nth_element(differences.begin(), differences.begin() + differences.size() / 2,
                     differences.end());
    const double white = std::max({1.4826 * differences[differences.size() / 2] / std::sqrt(2.0),
                                   settings.noise_floor, 1e-12});
    const double spins_per_s = double(t.size() - 1) / (t.back() - t.front());
    const auto half_block =
        std::size_t(std::max(1.0, std::round(0.5 * settings.correlation_block_s * spins_per_s)));
    const double data_scale =
        std::max(long_run_variance(G, y, half_block).value_or(white * white), white * white);
    double scale = data_scale;  // sigma^2 tau, rad^2
    double P_mean = 0;
    for (double v : P) P_mean += v / double(P.size());
    std::vector<std::size_t> starts;
    RunFit fit;
    for (int pass = 0; pass < 3; ++pass) {
      const double tau = std::max(1.0, scale / (white * white));
      double penalty =
          settings.penalty_scale * 3 * std::log(std::max(2.0, double(t.size()) / tau)) * scale;
      if (pass == 0) {
        starts = optimal_partition(t, G, y, penalty, settings.min_segment_s);
      } else {
        std::vector<double> z(t.size());
        for (std::size_t i = 0; i < t.size(); ++i) z[i] = (y[i] - fit.offset) / P[i];
        penalty /= P_mean * P_mean;
        starts = optimal_partition(t, D, z, penalty, settings.min_segment_s);
      }
      fit = refine(t, orientations, y, starts, settings, 0.5 * data_scale);
      scale = fit.scale;
    }
    // Merging: two neighbours that are both below detection, or whose J differ by less than
    // merge_fraction of the larger, are one sheet (the kernel is good to a few per cent, so finer
    // structure is not credible); the closest pair first, refitting after each merge.
    const double min_J = settings.min_J / micro;  // uA/m^2
    const auto detected = [&](const RunFit& f, std::size_t j) {
      return std::abs(f.J[j]) >= std::max(settings.significance * f.sigma_J[j], min_J);
    };
    for (;;) {
      std::optional<std::size_t> merge;
      double closest = std::numeric_limits<double>::infinity();
      for (std::size_t j = 0; j + 1 < fit.J.size(); ++j) {
        const double larger = std::max(std::abs(fit.J[j]), std::abs(fit.J[j + 1]));
        const double difference = std::abs(fit.J[j] - fit.J[j + 1]) / std::max(larger, 1e-300);
        const bool both_undetected = !detected(fit, j) && !detected(fit, j + 1);
        if ((both_undetected || difference < settings.merge_fraction) && difference < closest)
          closest = difference, merge = j;
      }
      if (!merge) break;
      std::vector<std::size_t> merged{0};
      for (std::size_t j = 1; j < fit.J.size(); ++j) {
        if (j == *merge + 1) continue;
        const auto first_after =
            std::size_t(std::lower_bound(t.begin(), t.end(), fit.knots[j]) - t.begin());
        if (first_after > merged.back() && first_after < t.size()) merged.push_back(first_after);
      }
      starts = merged;
      fit = refine(t, orientations, y, starts, settings, 0.5 * data_scale);
    }
    context.info(
        "run {:.1f}-{:.1f} s: {} spins, {} segments, residual {:.4f} deg, noise sigma^2 tau {:.1f} "
        "times the short-term (n / tau {:.1f})",
        t_first, t_last, t.size(), starts.size(), fit.noise / degree, fit.scale / (white * white),
        double(t.size()) * white * white / fit.scale);
    const std::size_t m = starts.size();
    for (std::size_t j = 0; j < m; ++j) {
      FoundSheet row;
      row.t_enter = fit.knots[j];
      row.t_exit = fit.knots[j + 1];
      row.sigma_t_enter = fit.sigma_knots[j];
      row.sigma_t_exit = fit.sigma_knots[j + 1];
      row.J = fit.J[j] * micro;
      row.sigma_J = fit.sigma_J[j] * micro;
      if (fit.orientation[j] > 0) row.orientation = oriented[fit.orientation[j] - 1].orientation;
      std::vector<std::string> why;
      if (!fit.converged) {
        row.flags |= sheet_flag::not_converged;
        why.push_back(fit.why_not);
      }
      if (!std::isfinite(row.J) || !std::isfinite(row.sigma_J)) {
        row.flags |= sheet_flag::not_converged;
        why.push_back("J or its sigma not finite");
      } else if (!detected(fit, j)) {
        row.flags |= sheet_flag::not_significant;
        why.push_back(fmt::format("|J| = {:.1f} sigma, {:.2g} A/m^2: below {} sigma or {:g} A/m^2",
                                  std::abs(row.J) / row.sigma_J, std::abs(row.J),
                                  settings.significance, settings.min_J));
      }
      if (j == 0 || j + 1 == m) {  // the run's ends: the data's, or the along-field spans'
        row.flags |= sheet_flag::at_data_edge;
        why.push_back(j == 0 && j + 1 == m ? "entry and exit at the edges of the crossing data"
                      : j == 0             ? "entry at the edge of the crossing data"
                                           : "exit at the edge of the crossing data");
      }
      if (const double gap = gaps_within(row.t_enter, row.t_exit); gap > settings.max_gap_s) {
        row.flags |= sheet_flag::gap;
        why.push_back(fmt::format("spans a {:.1f} s gap in Delta phi_c (max_gap_s {} s)", gap,
                                  settings.max_gap_s));
      }
      row.reason = join(why);
      result.sheets.push_back(row);
    }
    for (std::size_t i = run.begin; i < run.end; ++i) {
      const std::size_t local = i - run.begin;
      result.fit[i] = fit.fit[local];
      const auto segment =
          std::size_t(std::upper_bound(fit.knots.begin() + 1, fit.knots.end() - 1, t[local]) -
                      (fit.knots.begin() + 1));
      result.row[i] = std::int64_t(result.sheets.size() - m + segment);
    }
  }
  result.samples = std::move(samples);
  return result;
}

std::shared_ptr<Sheets> to_sheets(const SheetResult& result,
                                  const Output<Sheets>& output,
                                  const std::string& source) {
  auto table = output.make();
  std::vector<std::string> sources, reasons;
  std::vector<double> t_enter, sigma_enter, t_exit, sigma_exit, J, sigma_J, orientation,
      sigma_orientation;
  std::vector<std::uint32_t> flags;
  for (const auto& s : result.sheets) {
    sources.push_back(source);
    t_enter.push_back(s.t_enter);
    sigma_enter.push_back(s.sigma_t_enter);
    t_exit.push_back(s.t_exit);
    sigma_exit.push_back(s.sigma_t_exit);
    J.push_back(s.J);
    sigma_J.push_back(s.sigma_J);
    orientation.push_back(no_value);
    sigma_orientation.push_back(no_value);
    reasons.push_back(s.reason);
    flags.push_back(s.flags);
  }
  table->set(Sheets::source, std::move(sources))
      .set(Sheets::t_enter_s, std::move(t_enter))
      .set(Sheets::sigma_t_enter_s, std::move(sigma_enter))
      .set(Sheets::t_exit_s, std::move(t_exit))
      .set(Sheets::sigma_t_exit_s, std::move(sigma_exit))
      .set(Sheets::J_A_per_m2, std::move(J))
      .set(Sheets::sigma_J_A_per_m2, std::move(sigma_J))
      .set(Sheets::orientation_deg, std::move(orientation))
      .set(Sheets::sigma_orientation_deg, std::move(sigma_orientation))
      .set(Sheets::reason, std::move(reasons));
  table->set_flags(std::move(flags));
  return table;
}

std::shared_ptr<Table> to_series(const SheetResult& result, const Output<Table>& output) {
  namespace c = sheet_series;
  auto table = output.make();
  const std::size_t n = result.samples.size();
  std::vector<double> t(n), phi(n), k(n), k6(n), G(n), beta(n), V_H(n), dip(n), alpha_c(n),
      crossing(n), fit(n), residual(n), J(n);
  std::vector<std::int64_t> segment(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& s = result.samples[i];
    t[i] = s.t;
    phi[i] = s.phi / degree;
    k[i] = s.k / degree;
    k6[i] = s.k_sec6 / degree;
    G[i] = result.G[i] / degree;
    beta[i] = s.beta / degree;
    V_H[i] = s.V_H;
    dip[i] = s.dip / degree;
    alpha_c[i] = s.alpha_c / degree;
    crossing[i] = s.crossing_angle / degree;
    fit[i] = result.fit[i] / degree;
    residual[i] = (s.phi - result.fit[i]) / degree;
    segment[i] = result.row[i];
    J[i] = result.row[i] >= 0 ? result.sheets[std::size_t(result.row[i])].J : no_value;
  }
  table->set(c::t_s, std::move(t))
      .set(c::delta_phi_c, std::move(phi))
      .set(c::kernel, std::move(k))
      .set(c::kernel_sec6, std::move(k6))
      .set(c::G, std::move(G))
      .set(c::beta, std::move(beta))
      .set(c::V_H, std::move(V_H))
      .set(c::dip, std::move(dip))
      .set(c::alpha_c, std::move(alpha_c))
      .set(c::crossing_angle, std::move(crossing))
      .set(c::fit, std::move(fit))
      .set(c::residual, std::move(residual))
      .set(c::J, std::move(J))
      .set(c::segment, std::move(segment));
  return table;
}

}  // namespace larmor::currents

LARMOR_STAGE(larmor::currents::SheetInversion,
             "currents.sheet_inversion",
             "Field-aligned sheet currents from Delta phi_c (either instrument), with sigmas");
