// fluxgate.calibration: one joint fit per science zone of the sensor calibration (three gains,
// three offsets, the non-orthogonality angles) and the spin axis in GEI, against the model
// field along the orbit (calibration_fit.hpp: frames, the sensor model, the convention ph_1 = 0
// that fixes the one angle the data cannot tell from the spin phase).
//
// Per zone (fluxgate.zones): the good samples inside it with their model field
// (fluxgate.orbit_field), the apparent spin from the zero crossings as the start of the phase,
// then fit_zone. The mission's attitude, when connected, is read only after the fit, for
// angle_to_mission_deg (interpolated to the zone's middle): it never reaches the fit.
// B_residual_rms_nT is the RMS of |B calibrated| - |B model| over the zone; the same outside the
// auroral part (|dipole latitude| below `auroral_dipole_latitude_deg`) is reported too, since
// field-aligned currents there are real field the model does not have.
#include <fmt/format.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "calibration_fit.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"
#include "products.hpp"

namespace larmor_fluxgate {
namespace {

using larmor::Param;
using larmor::units::degree;

// The zones product (issue 12) and the calibration beside it.
inline constexpr RealColumn spin_period_s{"spin_period_s", "s", "inertial spin period (fit)"};
inline constexpr RealColumn sigma_spin_period_s{"sigma_spin_period_s", "s", "1-sigma"};
inline constexpr RealColumn period_correction_percent{"period_correction_percent", "%",
                                                      "100 (spin - apparent) / apparent period"};
inline constexpr RealColumn axis_x{"spin_axis_gei_x", "", "fitted spin axis, GEI x"};
inline constexpr RealColumn axis_y{"spin_axis_gei_y", "", "fitted spin axis, GEI y"};
inline constexpr RealColumn axis_z{"spin_axis_gei_z", "", "fitted spin axis, GEI z"};
inline constexpr RealColumn sigma_spin_axis_deg{"sigma_spin_axis_deg", "deg",
                                                "1-sigma of the axis (larger semi-axis)"};
inline constexpr RealColumn angle_to_mission_deg{
    "angle_to_mission_deg", "deg", "angle to the mission's axis at the zone's middle"};
inline constexpr RealColumn mission_uncertainty_deg{"mission_uncertainty_deg", "deg",
                                                    "the mission's stated uncertainty there"};
inline constexpr RealColumn B_residual_rms_nT{"B_residual_rms_nT", "nT",
                                              "RMS of |B cal| - |B model| over the zone"};
inline constexpr RealColumn B_residual_rms_nonauroral_nT{"B_residual_rms_nonauroral_nT", "nT",
                                                         "the same, outside the auroral part"};
inline constexpr IntegerColumn nonauroral_samples{"nonauroral_samples", "",
                                                  "samples outside the auroral part"};
inline constexpr RealColumn vector_residual_rms_nT{"vector_residual_rms_nT", "nT",
                                                   "RMS of the vector residual of the fit"};
inline constexpr RealColumn field_direction_change_deg{
    "field_direction_change_deg", "deg", "largest angle between model field directions"};
inline constexpr RealColumn axis_field_angle_min_deg{"axis_field_angle_min_deg", "deg",
                                                     "smallest angle spin axis - model field"};
inline constexpr RealColumn axis_field_angle_max_deg{"axis_field_angle_max_deg", "deg",
                                                     "largest angle spin axis - model field"};
inline constexpr RealColumn dipole_latitude_min_deg{"dipole_latitude_min_deg", "deg",
                                                    "lowest dipole latitude in the zone"};
inline constexpr RealColumn dipole_latitude_max_deg{"dipole_latitude_max_deg", "deg",
                                                    "highest dipole latitude in the zone"};
inline constexpr RealColumn second_minimum_cost_ratio{
    "second_minimum_cost_ratio", "", "cost of the best other minimum over the best's (0: none)"};
inline constexpr RealColumn second_minimum_angle_deg{"second_minimum_angle_deg", "deg",
                                                     "its spin axis from the best one"};
inline constexpr IntegerColumn iterations{"iterations", "", "solver iterations"};
inline constexpr TextColumn reason{"reason", "", "why not solved, or what is undetermined"};

// Calibration columns: G_i, O_i, th_i, ph_i and their sigmas, i = 1..3.
struct CalibrationKeys {
  RealColumn value, sigma;
};
inline constexpr CalibrationKeys gain_keys[3] = {
    {{"G1_counts_per_nT", "", "gain of axis 1, counts per nT"}, {"sigma_G1_counts_per_nT", "", ""}},
    {{"G2_counts_per_nT", "", "gain of axis 2, counts per nT"}, {"sigma_G2_counts_per_nT", "", ""}},
    {{"G3_counts_per_nT", "", "gain of axis 3, counts per nT"},
     {"sigma_G3_counts_per_nT", "", ""}}};
inline constexpr CalibrationKeys offset_keys[3] = {
    {{"O1_nT", "nT", "offset of axis 1 (O/G)"}, {"sigma_O1_nT", "nT", ""}},
    {{"O2_nT", "nT", "offset of axis 2 (O/G)"}, {"sigma_O2_nT", "nT", ""}},
    {{"O3_nT", "nT", "offset of axis 3 (O/G)"}, {"sigma_O3_nT", "nT", ""}}};
inline constexpr CalibrationKeys polar_keys[3] = {
    {{"th1_deg", "deg", "axis 1 from the spin axis"}, {"sigma_th1_deg", "deg", ""}},
    {{"th2_deg", "deg", "axis 2 from the spin axis"}, {"sigma_th2_deg", "deg", ""}},
    {{"th3_deg", "deg", "axis 3 from the spin axis"}, {"sigma_th3_deg", "deg", ""}}};
inline constexpr CalibrationKeys azimuth_keys[3] = {
    {{"ph1_deg", "deg", "axis 1 azimuth (0 by convention)"}, {"sigma_ph1_deg", "deg", ""}},
    {{"ph2_deg", "deg", "axis 2 azimuth from axis 1"}, {"sigma_ph2_deg", "deg", ""}},
    {{"ph3_deg", "deg", "axis 3 azimuth from axis 1"}, {"sigma_ph3_deg", "deg", ""}}};

inline const larmor::FlagBit fit_failed_flag{1u, "fit_failed", "no solution (see reason)"};
inline const larmor::FlagBit axis_undetermined_flag{
    2u, "axis_undetermined",
    "sigma_spin_axis_deg above max_axis_sigma_deg: the geometry does not "
    "determine the axis"};
inline const larmor::FlagBit gaps_flag{4u, "gaps", "the zone has gaps inside it"};
inline const larmor::FlagBit no_mission_flag{8u, "no_mission_attitude",
                                             "no mission attitude at the zone's middle"};
inline const larmor::FlagBit no_apparent_spin_flag{16u, "no_apparent_spin",
                                                   "too few zero crossings to start the fit"};

larmor::Schema zones_schema() {
  std::vector<larmor::ColumnSpec> columns{zone,
                                          t_start_utc,
                                          t_end_utc,
                                          t_ref_s,
                                          samples,
                                          gaps,
                                          apparent_period_s,
                                          sigma_apparent_period_s,
                                          spin_period_s,
                                          sigma_spin_period_s,
                                          period_correction_percent,
                                          axis_x,
                                          axis_y,
                                          axis_z,
                                          sigma_spin_axis_deg,
                                          angle_to_mission_deg,
                                          mission_uncertainty_deg,
                                          B_residual_rms_nT,
                                          B_residual_rms_nonauroral_nT,
                                          nonauroral_samples,
                                          vector_residual_rms_nT,
                                          field_direction_change_deg,
                                          axis_field_angle_min_deg,
                                          axis_field_angle_max_deg,
                                          dipole_latitude_min_deg,
                                          dipole_latitude_max_deg,
                                          second_minimum_cost_ratio,
                                          second_minimum_angle_deg,
                                          iterations,
                                          reason};
  for (const auto* keys : {gain_keys, offset_keys, polar_keys, azimuth_keys})
    for (int i = 0; i < 3; ++i) columns.insert(columns.end(), {keys[i].value, keys[i].sigma});
  return {.name = "fluxgate_zones",
          .doc = "one row per science zone: apparent and inertial spin, spin axis, calibration",
          .columns = std::move(columns),
          .flags = {fit_failed_flag, axis_undetermined_flag, gaps_flag, no_mission_flag,
                    no_apparent_spin_flag}};
}

inline constexpr RealColumn dF_nT{"dF_nT", "nT", "|B calibrated| - |B model|"};
inline const larmor::Schema residuals_schema{.name = "fluxgate_residuals",
                                             .doc = "one row per fitted sample",
                                             .columns = {t_s, zone, dF_nT, dipole_latitude_deg}};

class Calibration final : public larmor::Stage {
 public:
  larmor::Input<larmor::Table> counts{
      this, "counts", "raw counts (fluxgate.raw_counts)", {t_s, bx_raw, by_raw, bz_raw}};
  larmor::Input<larmor::Table> field{
      this,
      "field",
      "model field per sample (fluxgate.orbit_field)",
      {t_s, model_gei_x_nT, model_gei_y_nT, model_gei_z_nT, dipole_latitude_deg}};
  larmor::Input<larmor::Table> zone_spins{
      this,
      "zones",
      "zones and apparent spin (fluxgate.zones)",
      {zone, t_start_utc, t_end_utc, t_start_s, t_end_s, gaps, t_ref_s, apparent_period_s,
       sigma_apparent_period_s, upward_crossing_s}};
  larmor::OptionalInput<larmor::Table> mission{
      this,
      "mission_attitude",
      "the mission's attitude, for angle_to_mission_deg only (read after the fit)",
      {t_s, spin_axis_gei_x, spin_axis_gei_y, spin_axis_gei_z, att_uncertainty_deg}};
  larmor::Output<larmor::Table> zones{this, "zones", "one row per science zone", zones_schema()};
  larmor::Output<larmor::Table> residuals{this, "residuals", "|B| residual per fitted sample",
                                          residuals_schema};

  Param<double> loss_scale{this,
                           {.name = "loss_scale_nT",
                            .unit = "nT",
                            .doc = "soft-L1 scale of the residuals (auroral currents)",
                            .default_value = 100.0,
                            .min = 0.0}};
  Param<std::int64_t> phase_degree{this,
                                   {.name = "phase_degree",
                                    .doc = "1: phase linear in time; 2: with a spin acceleration",
                                    .default_value = 2,
                                    .min = 1,
                                    .max = 2}};
  Param<double> max_axis_sigma{this,
                               {.name = "max_axis_sigma_deg",
                                .unit = "deg",
                                .doc = "above this the axis is reported undetermined",
                                .default_value = 0.5,
                                .min = 0.0}};
  Param<bool> fit_non_orthogonality{this,
                                    {.name = "fit_non_orthogonality",
                                     .doc = "fit th_i and ph_2, ph_3 (else orthogonal axes)",
                                     .default_value = true}};
  Param<double> auroral_latitude{
      this,
      {.name = "auroral_dipole_latitude_deg",
       .unit = "deg",
       .doc = "samples at |dipole latitude| at or above this are the auroral part (and polar cap)",
       .default_value = 60.0,
       .min = 0.0,
       .max = 90.0}};

  void run(larmor::StageContext& context) override {
    const auto& raw = counts.get();
    const auto& model = field.get();
    const auto& spins = zone_spins.get();
    same_epoch(raw, "counts", model, "field");
    same_epoch(raw, "counts", spins, "zones");
    if (model.rows() != raw.rows())
      throw larmor::DataError(
          fmt::format("field has {} rows for {} samples: connect the "
                      "orbit_field made from these counts",
                      model.rows(), raw.rows()));
    const auto t = raw[t_s];
    const std::span<const double> c[3] = {raw[bx_raw], raw[by_raw], raw[bz_raw]};
    const std::span<const double> b[3] = {model[model_gei_x_nT], model[model_gei_y_nT],
                                          model[model_gei_z_nT]};
    const auto mlat = model[dipole_latitude_deg];
    const FitOptions options{.loss_scale_nT = loss_scale(),
                             .phase_degree = static_cast<int>(phase_degree()),
                             .max_axis_sigma_deg = max_axis_sigma(),
                             .fit_non_orthogonality = fit_non_orthogonality()};

    const auto schema = zones_schema();
    auto out = std::make_shared<larmor::Table>(schema);
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    const std::size_t n_zones = spins.rows();
    std::vector<std::vector<double>> reals(schema.columns.size());
    auto put = [&](const RealColumn& key, double value) {
      for (std::size_t k = 0; k < schema.columns.size(); ++k)
        if (schema.columns[k].name == key.name) return reals[k].push_back(value);
      throw std::logic_error("fluxgate.calibration: column " + std::string(key.name) +
                             " is not in the zones schema");
    };
    std::vector<std::int64_t> numbers, n_samples, n_gaps, n_nonauroral, n_iterations;
    std::vector<std::string> starts, ends, reasons;
    std::vector<std::uint32_t> flags;
    std::vector<double> r_t, r_dF, r_mlat;
    std::vector<std::int64_t> r_zone;

    for (std::size_t z = 0; z < n_zones; ++z) {
      std::uint32_t flag = spins[gaps][z] > 0 ? gaps_flag.mask : 0u;
      ZoneSamples samples_in_zone;
      std::vector<double> zone_mlat;
      for (std::size_t i = 0; i < raw.rows(); ++i) {
        if (t[i] < spins[t_start_s][z] || t[i] > spins[t_end_s][z]) continue;
        if (raw.flags()[i] != 0 || model.flags()[i] != 0) continue;
        samples_in_zone.t_s.push_back(t[i]);
        samples_in_zone.counts.emplace_back(c[0][i], c[1][i], c[2][i]);
        samples_in_zone.model_nT.emplace_back(b[0][i], b[1][i], b[2][i]);
        zone_mlat.push_back(mlat[i]);
      }
      const ApparentSpin apparent{.t_ref_s = spins[t_ref_s][z],
                                  .period_s = spins[apparent_period_s][z],
                                  .sigma_period_s = spins[sigma_apparent_period_s][z],
                                  .upward_crossing_s = spins[upward_crossing_s][z],
                                  .axis = 2};
      ZoneFit fit;
      if (!std::isfinite(apparent.period_s)) {
        flag |= no_apparent_spin_flag.mask;
        fit.reason = "no apparent spin (too few zero crossings)";
      } else if (samples_in_zone.t_s.size() < 100) {
        fit.reason = fmt::format("only {} samples with a model field", samples_in_zone.t_s.size());
      } else {
        fit = fit_zone(samples_in_zone, apparent, options);
      }
      if (!fit.solved) flag |= fit_failed_flag.mask;
      if (fit.solved && !fit.axis_determined) flag |= axis_undetermined_flag.mask;

      // The |B| residual, whole zone and outside the auroral part.
      double sum2 = 0, sum2_quiet = 0;
      std::int64_t quiet = 0;
      const bool have_residuals =
          fit.solved && fit.magnitude_residual_nT.size() == zone_mlat.size();
      if (have_residuals) {
        for (std::size_t k = 0; k < zone_mlat.size(); ++k) {
          const double d = fit.magnitude_residual_nT[k];
          sum2 += d * d;
          if (std::abs(zone_mlat[k]) < auroral_latitude()) sum2_quiet += d * d, ++quiet;
          r_t.push_back(samples_in_zone.t_s[k]);
          r_zone.push_back(spins[zone][z]);
          r_dF.push_back(d);
          r_mlat.push_back(zone_mlat[k]);
        }
      }
      const double rms =
          have_residuals ? std::sqrt(sum2 / static_cast<double>(zone_mlat.size())) : nan;
      const double rms_quiet =
          have_residuals && quiet > 0 ? std::sqrt(sum2_quiet / static_cast<double>(quiet)) : nan;

      // Only now the mission's axis, for the comparison.
      double to_mission = nan, mission_sigma = nan;
      if (fit.solved && mission) {
        if (const auto axis = mission_axis_at(*mission.get(), apparent.t_ref_s)) {
          to_mission =
              std::acos(std::clamp(axis->first.dot(fit.spin_axis.normalized()), -1.0, 1.0)) /
              degree;
          mission_sigma = axis->second;
        }
      }
      if (!std::isfinite(to_mission)) flag |= no_mission_flag.mask;

      numbers.push_back(spins[zone][z]);
      starts.push_back(spins[t_start_utc][z]);
      ends.push_back(spins[t_end_utc][z]);
      n_samples.push_back(static_cast<std::int64_t>(samples_in_zone.t_s.size()));
      n_gaps.push_back(spins[gaps][z]);
      n_nonauroral.push_back(quiet);
      n_iterations.push_back(fit.iterations);
      reasons.push_back(fit.reason);
      flags.push_back(flag);
      const double solved = fit.solved ? 1.0 : nan;
      put(t_ref_s, apparent.t_ref_s);
      put(apparent_period_s, apparent.period_s);
      put(sigma_apparent_period_s, apparent.sigma_period_s);
      put(spin_period_s, solved * fit.spin_period_s);
      put(sigma_spin_period_s, solved * fit.sigma_spin_period_s);
      put(period_correction_percent,
          solved * 100.0 * (fit.spin_period_s - apparent.period_s) / apparent.period_s);
      put(axis_x, solved * fit.spin_axis.x());
      put(axis_y, solved * fit.spin_axis.y());
      put(axis_z, solved * fit.spin_axis.z());
      put(sigma_spin_axis_deg, solved * fit.sigma_spin_axis_deg);
      put(angle_to_mission_deg, to_mission);
      put(mission_uncertainty_deg, mission_sigma);
      put(B_residual_rms_nT, rms);
      put(B_residual_rms_nonauroral_nT, rms_quiet);
      put(vector_residual_rms_nT, solved * fit.vector_residual_rms_nT);
      put(field_direction_change_deg, solved * fit.field_direction_change_deg);
      put(axis_field_angle_min_deg, solved * fit.axis_field_angle_min_deg);
      put(axis_field_angle_max_deg, solved * fit.axis_field_angle_max_deg);
      put(second_minimum_cost_ratio, solved * fit.second_minimum_cost_ratio);
      put(second_minimum_angle_deg, solved * fit.second_minimum_angle_deg);
      put(dipole_latitude_min_deg,
          zone_mlat.empty() ? nan : *std::min_element(zone_mlat.begin(), zone_mlat.end()));
      put(dipole_latitude_max_deg,
          zone_mlat.empty() ? nan : *std::max_element(zone_mlat.begin(), zone_mlat.end()));
      for (int i = 0; i < 3; ++i) {
        put(gain_keys[i].value, solved * fit.calibration.gain_counts_per_nT[i]);
        put(gain_keys[i].sigma, solved * fit.sigma.gain_counts_per_nT[i]);
        put(offset_keys[i].value, solved * fit.calibration.offset_nT[i]);
        put(offset_keys[i].sigma, solved * fit.sigma.offset_nT[i]);
        put(polar_keys[i].value, solved * fit.calibration.polar_deg[i]);
        put(polar_keys[i].sigma, solved * fit.sigma.polar_deg[i]);
        put(azimuth_keys[i].value, solved * fit.calibration.azimuth_deg[i]);
        put(azimuth_keys[i].sigma, solved * fit.sigma.azimuth_deg[i]);
      }
      if (fit.solved)
        context.info(
            "zone {} {}: apparent {:.5f} s, inertial {:.5f} +- {:.5f} s ({:+.3f} %), axis "
            "+- {:.3f} deg, {:.3f} deg from the mission's; |B| RMS {:.1f} nT ({:.1f} nT "
            "outside |dipole latitude| {} deg); G = {:.2f}, {:.2f}, {:.2f}; O = {:.0f}, "
            "{:.0f}, {:.0f} nT{}",
            spins[zone][z], spins[t_start_utc][z], apparent.period_s, fit.spin_period_s,
            fit.sigma_spin_period_s,
            100.0 * (fit.spin_period_s - apparent.period_s) / apparent.period_s,
            fit.sigma_spin_axis_deg, to_mission, rms, rms_quiet, auroral_latitude(),
            fit.calibration.gain_counts_per_nT[0], fit.calibration.gain_counts_per_nT[1],
            fit.calibration.gain_counts_per_nT[2], fit.calibration.offset_nT[0],
            fit.calibration.offset_nT[1], fit.calibration.offset_nT[2],
            fit.axis_determined ? "" : " (axis undetermined)");
      else
        context.warn("zone {} {}: not solved: {}", spins[zone][z], spins[t_start_utc][z],
                     fit.reason);
    }

    out->set(zone, std::move(numbers));
    out->set(t_start_utc, std::move(starts));
    out->set(t_end_utc, std::move(ends));
    out->set(samples, std::move(n_samples));
    out->set(gaps, std::move(n_gaps));
    out->set(nonauroral_samples, std::move(n_nonauroral));
    out->set(iterations, std::move(n_iterations));
    out->set(reason, std::move(reasons));
    for (std::size_t k = 0; k < schema.columns.size(); ++k)
      if (schema.columns[k].type == larmor::ColumnType::real)
        out->add_column(schema.columns[k].name, schema.columns[k].unit, std::move(reals[k]));
    out->set_flags(std::move(flags));
    out->always_write_flags = true;
    out->metadata["epoch_utc"] = epoch_of(raw, "counts");
    out->metadata["auroral_dipole_latitude_deg"] = fmt::format("{}", auroral_latitude());
    zones.put(std::move(out));

    auto res = residuals.make();
    res->set(t_s, std::move(r_t));
    res->set(zone, std::move(r_zone));
    res->set(dF_nT, std::move(r_dF));
    res->set(dipole_latitude_deg, std::move(r_mlat));
    res->metadata["epoch_utc"] = epoch_of(raw, "counts");
    residuals.put(std::move(res));
  }

 private:
  // The mission's axis at t, linearly interpolated between its two good rows around t and
  // normalised, with the larger of their stated uncertainties; nothing outside the rows.
  static std::optional<std::pair<Eigen::Vector3d, double>> mission_axis_at(
      const larmor::Table& attitude, double t) {
    const auto at = attitude[t_s];
    std::optional<std::size_t> before, after;
    for (std::size_t i = 0; i < attitude.rows(); ++i) {
      if (attitude.flags()[i] != 0) continue;
      if (at[i] <= t) before = i;
      if (at[i] >= t && !after) after = i;
    }
    if (!before || !after) return std::nullopt;
    auto axis = [&](std::size_t i) {
      return Eigen::Vector3d(attitude[spin_axis_gei_x][i], attitude[spin_axis_gei_y][i],
                             attitude[spin_axis_gei_z][i]);
    };
    const double span = at[*after] - at[*before];
    const double s = span > 0 ? (t - at[*before]) / span : 0.0;
    const Eigen::Vector3d v = ((1 - s) * axis(*before) + s * axis(*after)).normalized();
    return std::pair{
        v, std::max(attitude[att_uncertainty_deg][*before], attitude[att_uncertainty_deg][*after])};
  }
};

}  // namespace

LARMOR_STAGE(Calibration,
             "fluxgate.calibration",
             "one joint Ceres fit per science zone: gains, offsets, non-orthogonality and the spin "
             "axis in GEI against the model field; the zones product");

}  // namespace larmor_fluxgate
