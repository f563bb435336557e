// currents.single_satellite_fac: the field-aligned current density along one satellite's
// track from its magnetic residual (the single-satellite method of ESA's Swarm FACxTMS_2F
// product and of SwarmPAL's FAC toolbox), and the auroral crossings it shows.
//
// Ampere's law, mu0 J = curl dB, with the current taken as an infinite sheet crossed at right
// angles by the track: dB then changes only along the track, and the radial (upward) current
// density is
//     irc = -(1/mu0) (t x dB')_C = -(1/mu0) (dB_E' t_N - dB_N' t_E),   dB' = Delta dB / (v Delta t)
// (NEC basis, C down; t the horizontal direction of motion, v the horizontal speed), from the
// residuals of two consecutive samples, at their midpoint. The field-aligned current is the
// current along the model field b: with J = j b, irc = j b . up = -j sin(I), so
//     fac = -irc / sin(I),     I = atan2(B_C, B_H) of the model at the midpoint,
// positive parallel to B (downward in the northern hemisphere). Where |I| is below the
// inclination limit (30 deg, as ESA and SwarmPAL), a small sin(I) turns noise into current: the
// fac is undetermined there (flag low_inclination, empty); irc is still given.
//
// Exact arithmetic where the published codes approximate: the residuals of both samples are
// rotated into the midpoint's NEC basis through ECEF (the two bases differ by 0.7 deg for 10 s
// apart), and the velocity is the ECEF chord over Delta t, projected on the same basis.
// The velocity frame: auroral currents stand roughly still in local time, not on the rotating
// Earth, so by default (velocity_frame: local_time, as SwarmPAL) the positions are first turned
// eastward by 360 deg per 86,400 s of UT (a frame that keeps the mean Sun fixed); earth_fixed
// takes the ITRF velocity, right for structures fixed on the ground (the difference is the
// Earth's rotation speed, about 0.25 km/s at 60 deg, 3 % of the orbital speed, mostly east-west).
//
// A sheet crossed obliquely, its normal at angle a from the track, reads as cos^2(a) of its
// current (the cross-track jump is cos(a) of the full one, spread over 1/cos(a) more track);
// the method cannot see a, so the README states it as the method's limit.
//
// Samples whose row is flagged are left out (counted); a pair further apart than the gap limit
// (flag gap) or without horizontal motion (no_motion) has irc and fac empty.

#include <fmt/format.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "larmor/flight/satellite.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/sdk.hpp"
#include "larmor/stats.hpp"
#include "larmor/units.hpp"

namespace larmor::currents {

namespace {

using units::degree;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();
constexpr double mu0 = 4e-7 * std::numbers::pi;  // H/m, as ESA's and SwarmPAL's codes
constexpr double nT = 1e-9, uA_per_m2 = 1e-6;
// The mean Sun's turn about the Earth's axis relative to ITRF: one turn per 86,400 s of UT.
constexpr double local_time_rate_rad_per_s = 2.0 * std::numbers::pi / 86400.0;

// One auroral crossing: a run of midpoints with |fac| above the threshold.
inline constexpr TextColumn t_start_utc{"t_start_utc", "",
                                        "first midpoint with |fac| above the threshold"};
inline constexpr TextColumn t_end_utc{"t_end_utc", "", "last midpoint with |fac| above it"};
inline constexpr RealColumn lat_start_deg{"lat_start_deg", "deg", "geocentric latitude at start"};
inline constexpr RealColumn lat_end_deg{"lat_end_deg", "deg", "geocentric latitude at end"};
inline constexpr RealColumn lon_mean_deg{"lon_mean_deg", "deg", "mean east longitude"};
inline constexpr IntegerColumn above{"samples_above", "", "midpoints with |fac| above threshold"};
inline constexpr RealColumn fac_max{"fac_max_uA_per_m2", "uA/m^2", "largest fac (along B)"};
inline constexpr TextColumn t_fac_max_utc{"t_fac_max_utc", "", "time of fac_max"};
inline constexpr RealColumn lat_fac_max{"lat_fac_max_deg", "deg", "latitude of fac_max"};
inline constexpr RealColumn fac_min{"fac_min_uA_per_m2", "uA/m^2", "smallest fac (against B)"};
inline constexpr TextColumn t_fac_min_utc{"t_fac_min_utc", "", "time of fac_min"};
inline constexpr RealColumn lat_fac_min{"lat_fac_min_deg", "deg", "latitude of fac_min"};
inline constexpr TextColumn positive_is{"positive_is", "",
                                        "what fac > 0 means here: downward or upward"};
const Schema& crossings_schema() {
  static const Schema schema{
      .name = "fac_crossings",
      .doc = "auroral crossings: runs of |fac| above the threshold, merged across short gaps",
      .columns = {t_start_utc, t_end_utc, lat_start_deg, lat_end_deg, lon_mean_deg, above, fac_max,
                  t_fac_max_utc, lat_fac_max, fac_min, t_fac_min_utc, lat_fac_min, positive_is}};
  return schema;
}

Eigen::Matrix3d turn_about_axis(double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

}  // namespace

class SingleSatelliteFac final : public Stage {
 public:
  Input<SatelliteResidual> residuals{
      this,
      "residuals",
      "B_NEC - model along the track, with the model (fieldmodels.satellite_residual)",
      {SatelliteTrack::t_s, SatelliteTrack::lat_gc_deg, SatelliteTrack::lon_deg,
       SatelliteTrack::radius_m, SatelliteResidual::model_N_nT, SatelliteResidual::model_E_nT,
       SatelliteResidual::model_C_nT, SatelliteResidual::dN_nT, SatelliteResidual::dE_nT,
       SatelliteResidual::dC_nT}};
  Output<FieldAlignedCurrents> fac{this, "fac",
                                   "irc and fac at the midpoints of consecutive samples"};
  Output<Table> crossings{this, "crossings",
                          "auroral crossings: start, end, peak currents with times",
                          crossings_schema()};

  Param<double> inclination_limit{
      this,
      {.name = "inclination_limit_deg",
       .unit = "deg",
       .doc = "fac undetermined (flag low_inclination) where the model's |I| is below this",
       .default_value = 30.0,
       .min = 0.0,
       .max = 90.0}};
  Param<std::string> velocity_frame{
      this,
      {.name = "velocity_frame",
       .doc = "frame the currents stand still in: local_time (turning with the mean Sun, as "
              "SwarmPAL) or earth_fixed (ITRF)",
       .default_value = "local_time",
       .choices = {"local_time", "earth_fixed"}}};
  Param<double> max_gap{this,
                        {.name = "max_gap_s",
                         .unit = "s",
                         .doc = "pairs further apart are flagged gap (default: 1.5 times the "
                                "median step)",
                         .optional = true,
                         .min = 0.0}};
  Param<double> threshold{this,
                          {.name = "crossing_threshold_uA_per_m2",
                           .unit = "uA/m^2",
                           .doc = "|fac| that marks a midpoint as inside an auroral crossing",
                           .default_value = 0.3,
                           .min = 0.0}};
  Param<double> merge{this,
                      {.name = "crossing_merge_s",
                       .unit = "s",
                       .doc = "runs above the threshold closer than this are one crossing",
                       .default_value = 120.0,
                       .min = 0.0}};

  void run(StageContext& context) override {
    const auto& input = residuals.get();
    const geo::FlightClock clock = input.clock();
    const bool local_time = velocity_frame() == "local_time";

    // The unflagged samples: ECEF position, residual and model in ECEF.
    const auto t_all = input[SatelliteTrack::t_s];
    const auto lat = input[SatelliteTrack::lat_gc_deg];
    const auto lon = input[SatelliteTrack::lon_deg];
    const auto radius = input[SatelliteTrack::radius_m];
    const auto dN = input[SatelliteResidual::dN_nT];
    const auto dE = input[SatelliteResidual::dE_nT];
    const auto dC = input[SatelliteResidual::dC_nT];
    const auto mN = input[SatelliteResidual::model_N_nT];
    const auto mE = input[SatelliteResidual::model_E_nT];
    const auto mC = input[SatelliteResidual::model_C_nT];
    struct Sample {
      double t;
      Eigen::Vector3d position, residual, model;
    };
    std::vector<Sample> samples;
    std::size_t left_out = 0;
    for (std::size_t i = 0; i < input.rows(); ++i) {
      const Eigen::Vector3d residual(dN[i], dE[i], dC[i]), model(mN[i], mE[i], mC[i]);
      if (input.flags()[i] != 0 || !residual.allFinite() || !model.allFinite() ||
          !std::isfinite(t_all[i])) {
        ++left_out;
        continue;
      }
      const double lat_rad = lat[i] * degree, lon_rad = lon[i] * degree;
      const Eigen::Matrix3d nec = geo::nec_to_ecef(lat_rad, lon_rad);
      samples.push_back({t_all[i], geo::geocentric_to_ecef(lat_rad, lon_rad, radius[i]),
                         nec * residual, nec * model});
    }
    if (left_out > 0)
      context.warn("{} of {} samples left out (flagged or without a residual)", left_out,
                   input.rows());
    if (samples.size() < 2)
      context.warn("{} usable samples: no pair to difference, no current", samples.size());
    auto profile = std::make_shared<FieldAlignedCurrents>();
    const std::size_t pairs = samples.size() < 2 ? 0 : samples.size() - 1;
    std::vector<double> steps;
    for (std::size_t k = 0; k < pairs; ++k) steps.push_back(samples[k + 1].t - samples[k].t);
    const double gap_limit_s =
        max_gap.get().value_or(steps.empty() ? 0.0 : 1.5 * stats::median(steps));

    std::vector<std::string> t_utc(pairs);
    std::vector<double> t_mid(pairs), dt(pairs), lat_mid(pairs), lon_mid(pairs), r_mid(pairs),
        speed(pairs), inclination(pairs), irc(pairs, nan), j_par(pairs, nan);
    std::vector<std::uint32_t> flags(pairs, 0);
    std::size_t gaps = 0, still = 0, low = 0;
    for (std::size_t k = 0; k < pairs; ++k) {
      const auto& a = samples[k];
      const auto& b = samples[k + 1];
      dt[k] = b.t - a.t;
      t_mid[k] = 0.5 * (a.t + b.t);
      t_utc[k] = geo::format_utc_iso8601(clock.utc(t_mid[k]), 3);
      // The midpoint on the arc between the two positions.
      const Eigen::Vector3d up = (a.position.normalized() + b.position.normalized()).normalized();
      lat_mid[k] = std::asin(std::clamp(up.z(), -1.0, 1.0)) / degree;
      lon_mid[k] = std::atan2(up.y(), up.x()) / degree;
      r_mid[k] = 0.5 * (a.position.norm() + b.position.norm());
      const Eigen::Matrix3d nec_to_ecef =
          geo::nec_to_ecef(lat_mid[k] * degree, lon_mid[k] * degree);
      const Eigen::Matrix3d ecef_to_nec = nec_to_ecef.transpose();

      // The chord in the velocity frame, expressed at the midpoint's time.
      const double turn = local_time ? local_time_rate_rad_per_s : 0.0;
      const Eigen::Vector3d chord = turn_about_axis(turn * (b.t - t_mid[k])) * b.position -
                                    turn_about_axis(turn * (a.t - t_mid[k])) * a.position;
      const Eigen::Vector3d velocity_nec = ecef_to_nec * chord / dt[k];
      const Eigen::Vector2d horizontal(velocity_nec.x(), velocity_nec.y());
      speed[k] = horizontal.norm();
      const Eigen::Vector3d model = ecef_to_nec * (0.5 * (a.model + b.model));
      inclination[k] = std::atan2(model.z(), std::hypot(model.x(), model.y())) / degree;

      if (!(dt[k] <= gap_limit_s)) {
        flags[k] |= fac_flag::gap;
        ++gaps;
        continue;
      }
      if (!(speed[k] * dt[k] > 1.0)) {  // under a metre of horizontal motion: no gradient
        flags[k] |= fac_flag::no_motion;
        ++still;
        continue;
      }
      const Eigen::Vector2d along = horizontal / speed[k];
      const Eigen::Vector3d change = ecef_to_nec * (b.residual - a.residual);
      const double cross_track_change_nT = change.y() * along.x() - change.x() * along.y();
      irc[k] = -cross_track_change_nT * nT / (mu0 * speed[k] * dt[k]) / uA_per_m2;
      if (std::abs(inclination[k]) < inclination_limit()) {
        flags[k] |= fac_flag::low_inclination;
        ++low;
        continue;
      }
      j_par[k] = -irc[k] / std::sin(inclination[k] * degree);
    }
    context.info(
        "{} midpoints ({} velocity frame): {} flagged gap (> {:.1f} s), {} no_motion, {} "
        "low_inclination (|I| < {} deg, fac empty)",
        pairs, velocity_frame(), gaps, gap_limit_s, still, low, inclination_limit());

    auto found = find_crossings(t_utc, t_mid, lat_mid, lon_mid, inclination, j_par, context);

    profile->set(FieldAlignedCurrents::t_utc, std::move(t_utc));
    profile->set(FieldAlignedCurrents::t_s, std::move(t_mid));
    profile->set(FieldAlignedCurrents::dt_s, std::move(dt));
    profile->set(FieldAlignedCurrents::lat_gc_deg, std::move(lat_mid));
    profile->set(FieldAlignedCurrents::lon_deg, std::move(lon_mid));
    profile->set(FieldAlignedCurrents::radius_m, std::move(r_mid));
    profile->set(FieldAlignedCurrents::speed_mps, std::move(speed));
    profile->set(FieldAlignedCurrents::inclination_deg, std::move(inclination));
    profile->set(FieldAlignedCurrents::irc_uA_per_m2, std::move(irc));
    profile->set(FieldAlignedCurrents::fac_uA_per_m2, std::move(j_par));
    profile->set_flags(std::move(flags));
    profile->always_write_flags = true;
    profile->metadata = input.metadata;
    profile->metadata["velocity_frame"] = velocity_frame();
    profile->metadata["inclination_limit_deg"] = fmt::format("{}", inclination_limit());
    profile->metadata["fac_sign"] = "positive along the model field (downward in the north)";
    fac.put(std::move(profile));
    crossings.put(std::move(found));
  }

 private:
  // Runs of midpoints with |fac| >= threshold, merged when closer than crossing_merge_s.
  std::shared_ptr<Table> find_crossings(const std::vector<std::string>& t_utc,
                                        const std::vector<double>& t,
                                        const std::vector<double>& lat,
                                        const std::vector<double>& lon,
                                        const std::vector<double>& inclination,
                                        const std::vector<double>& j_par,
                                        StageContext& context) const {
    std::vector<std::pair<std::size_t, std::size_t>> runs;  // first and last index above
    for (std::size_t k = 0; k < j_par.size(); ++k) {
      if (!(std::abs(j_par[k]) >= threshold())) continue;
      if (!runs.empty() && t[k] - t[runs.back().second] <= merge())
        runs.back().second = k;
      else
        runs.emplace_back(k, k);
    }
    auto table = crossings.make();
    std::vector<std::string> starts, ends, t_max, t_min, positive;
    std::vector<double> lat_starts, lat_ends, lon_means, maxima, lat_maxima, minima, lat_minima;
    std::vector<std::int64_t> counts;
    for (const auto& [first, last] : runs) {
      std::size_t k_max = first, k_min = first;
      std::int64_t count = 0;
      double lon_sum = 0, sin_inclination = 0;
      for (std::size_t k = first; k <= last; ++k) {
        if (!std::isfinite(j_par[k])) continue;
        if (j_par[k] > j_par[k_max]) k_max = k;
        if (j_par[k] < j_par[k_min]) k_min = k;
        if (std::abs(j_par[k]) >= threshold()) ++count;
        lon_sum += lon[k];
        sin_inclination += std::sin(inclination[k] * degree);
      }
      starts.push_back(t_utc[first]);
      ends.push_back(t_utc[last]);
      lat_starts.push_back(lat[first]);
      lat_ends.push_back(lat[last]);
      lon_means.push_back(lon_sum / static_cast<double>(last - first + 1));
      counts.push_back(count);
      maxima.push_back(j_par[k_max]);
      t_max.push_back(t_utc[k_max]);
      lat_maxima.push_back(lat[k_max]);
      minima.push_back(j_par[k_min]);
      t_min.push_back(t_utc[k_min]);
      lat_minima.push_back(lat[k_min]);
      positive.emplace_back(sin_inclination > 0 ? "downward" : "upward");
      context.info(
          "crossing {} to {} (lat {:.1f} to {:.1f} deg): fac {:+.2f} uA/m^2 at {}, {:+.2f} "
          "uA/m^2 at {} (positive: {})",
          starts.back(), ends.back(), lat_starts.back(), lat_ends.back(), maxima.back(),
          t_max.back(), minima.back(), t_min.back(), positive.back());
    }
    table->set(t_start_utc, std::move(starts));
    table->set(t_end_utc, std::move(ends));
    table->set(lat_start_deg, std::move(lat_starts));
    table->set(lat_end_deg, std::move(lat_ends));
    table->set(lon_mean_deg, std::move(lon_means));
    table->set(above, std::move(counts));
    table->set(fac_max, std::move(maxima));
    table->set(t_fac_max_utc, std::move(t_max));
    table->set(lat_fac_max, std::move(lat_maxima));
    table->set(fac_min, std::move(minima));
    table->set(t_fac_min_utc, std::move(t_min));
    table->set(lat_fac_min, std::move(lat_minima));
    table->set(positive_is, std::move(positive));
    return table;
  }
};

}  // namespace larmor::currents

LARMOR_STAGE(larmor::currents::SingleSatelliteFac,
             "currents.single_satellite_fac",
             "Field-aligned currents along one satellite's track from its residual (Ampere, "
             "infinite sheet, inclination guard)");
