// The fluxgate family's tables: the columns each stage writes, declared once (sdk/README.md,
// "A table with its schema"), and the time axis they share.
//
// Time: every table's `t_s` is SI seconds since an epoch (a UTC instant) that the readers put
// in the table's metadata as `epoch_utc`; a stage that joins two tables checks that they have
// the same one (same_epoch). The ELFIN files are in UTC, so the readers turn each time stamp
// into seconds through the SDK's FlightClock (ERFA, leap seconds included).
// Frames: GEI is the data's geocentric equatorial inertial frame (which one: gei_frame.hpp).
#pragma once

#include <string>

#include "larmor/sdk.hpp"

namespace larmor_fluxgate {

using larmor::IntegerColumn;
using larmor::RealColumn;
using larmor::TextColumn;

inline constexpr RealColumn t_s{"t_s", "s", "SI seconds since the table's epoch_utc"};
inline constexpr TextColumn time_utc{"time_utc", "", "the file's UTC time stamp"};

// Raw counts (ela_fgs_*_raw.csv).
inline constexpr RealColumn bx_raw{"bx_raw", "", "sensor axis 1, raw counts"};
inline constexpr RealColumn by_raw{"by_raw", "", "sensor axis 2, raw counts"};
inline constexpr RealColumn bz_raw{"bz_raw", "", "sensor axis 3, raw counts"};

// Orbit (ela_state_*.csv), GEI.
inline constexpr RealColumn pos_gei_x_km{"pos_gei_x_km", "km", "position, GEI x"};
inline constexpr RealColumn pos_gei_y_km{"pos_gei_y_km", "km", "position, GEI y"};
inline constexpr RealColumn pos_gei_z_km{"pos_gei_z_km", "km", "position, GEI z"};
inline constexpr RealColumn vel_gei_x_kms{"vel_gei_x_kms", "km/s", "velocity, GEI x"};
inline constexpr RealColumn vel_gei_y_kms{"vel_gei_y_kms", "km/s", "velocity, GEI y"};
inline constexpr RealColumn vel_gei_z_kms{"vel_gei_z_kms", "km/s", "velocity, GEI z"};
inline constexpr IntegerColumn sun_flag{"sun_flag", "", "1 sunlit, 0 in eclipse (mission)"};

// Mission attitude (ela_att_*.csv): for checking only, never an input of the fit.
inline constexpr RealColumn spin_axis_gei_x{"spin_axis_gei_x", "", "spin axis, GEI x (unit)"};
inline constexpr RealColumn spin_axis_gei_y{"spin_axis_gei_y", "", "spin axis, GEI y (unit)"};
inline constexpr RealColumn spin_axis_gei_z{"spin_axis_gei_z", "", "spin axis, GEI z (unit)"};
inline constexpr RealColumn att_uncertainty_deg{"att_uncertainty_deg", "deg",
                                                "the mission's stated uncertainty"};
inline constexpr RealColumn spin_orbnorm_angle_deg{"spin_orbnorm_angle_deg", "deg",
                                                   "angle spin axis - orbit normal (mission)"};
inline constexpr RealColumn spin_sun_angle_deg{"spin_sun_angle_deg", "deg",
                                               "angle spin axis - Sun (mission)"};

inline const larmor::FlagBit bad_row_flag{1u, "bad_row",
                                          "a field is missing or not a finite number; excluded"};
inline const larmor::FlagBit time_order_flag{
    2u, "not_increasing", "time stamp not after the previous good row's; excluded"};

inline const larmor::Schema raw_counts_schema{.name = "fluxgate_raw_counts",
                                              .doc = "raw fluxgate counts, one row per sample",
                                              .columns = {t_s, time_utc, bx_raw, by_raw, bz_raw},
                                              .flags = {bad_row_flag, time_order_flag}};
inline const larmor::Schema orbit_schema{
    .name = "fluxgate_orbit",
    .doc = "the GEI orbit, one row per state vector",
    .columns = {t_s, time_utc, pos_gei_x_km, pos_gei_y_km, pos_gei_z_km, vel_gei_x_kms,
                vel_gei_y_kms, vel_gei_z_kms, sun_flag},
    .flags = {bad_row_flag, time_order_flag}};
inline const larmor::Schema attitude_schema{
    .name = "fluxgate_mission_attitude",
    .doc = "the mission's spin-axis solution (for checking only)",
    .columns = {t_s, time_utc, spin_axis_gei_x, spin_axis_gei_y, spin_axis_gei_z,
                att_uncertainty_deg, spin_orbnorm_angle_deg, spin_sun_angle_deg},
    .flags = {bad_row_flag, time_order_flag}};

// The model field along the orbit, one row per raw sample.
inline constexpr RealColumn model_gei_x_nT{"model_gei_x_nT", "nT", "model field, GEI x"};
inline constexpr RealColumn model_gei_y_nT{"model_gei_y_nT", "nT", "model field, GEI y"};
inline constexpr RealColumn model_gei_z_nT{"model_gei_z_nT", "nT", "model field, GEI z"};
inline constexpr RealColumn model_F_nT{"model_F_nT", "nT", "model |B|"};
inline constexpr RealColumn latitude_deg{"latitude_deg", "deg", "geodetic latitude"};
inline constexpr RealColumn longitude_deg{"longitude_deg", "deg", "longitude, east"};
inline constexpr RealColumn height_km{"height_km", "km", "height above WGS84"};
inline constexpr RealColumn dipole_latitude_deg{"dipole_latitude_deg", "deg",
                                                "latitude about the model's centred dipole axis"};
inline const larmor::FlagBit outside_orbit_flag{
    1u, "outside_orbit", "no orbit rows on both sides within max_orbit_gap_s; model not computed"};
inline const larmor::Schema orbit_field_schema{
    .name = "fluxgate_orbit_field",
    .doc = "the model field at each raw sample, in GEI",
    .columns = {t_s, model_gei_x_nT, model_gei_y_nT, model_gei_z_nT, model_F_nT, latitude_deg,
                longitude_deg, height_km, dipole_latitude_deg},
    .flags = {outside_orbit_flag}};

// Zones and their apparent spin.
inline constexpr IntegerColumn zone{"zone", "", "zone number, from 1"};
inline constexpr TextColumn t_start_utc{"t_start_utc", "", "first sample of the zone, UTC"};
inline constexpr TextColumn t_end_utc{"t_end_utc", "", "last sample of the zone, UTC"};
inline constexpr RealColumn t_start_s{"t_start_s", "s", "first sample of the zone"};
inline constexpr RealColumn t_end_s{"t_end_s", "s", "last sample of the zone"};
inline constexpr IntegerColumn samples{"samples", "", "good samples in the zone"};
inline constexpr IntegerColumn gaps{"gaps", "", "gaps inside the zone (longer than 1.5 samples)"};
inline constexpr IntegerColumn crossings{"crossings", "", "upward zero crossings timed"};
inline constexpr IntegerColumn spins_spanned{"spins_spanned", "",
                                             "last minus first crossing number"};
inline constexpr RealColumn t_ref_s{"t_ref_s", "s", "the zone's middle"};
inline constexpr RealColumn apparent_period_s{"apparent_period_s", "s",
                                              "spin period relative to the field"};
inline constexpr RealColumn sigma_apparent_period_s{"sigma_apparent_period_s", "s",
                                                    "1-sigma of apparent_period_s"};
inline constexpr RealColumn upward_crossing_s{
    "upward_crossing_s", "s", "the fitted upward crossing of the timed axis nearest t_ref_s"};
inline constexpr RealColumn crossing_rms_s{"crossing_rms_s", "s",
                                           "RMS of the crossing times about the line"};
inline const larmor::FlagBit too_few_crossings_flag{1u, "too_few_crossings",
                                                    "fewer than 3 crossings: no apparent spin"};
inline const larmor::Schema zone_spins_schema{
    .name = "fluxgate_zone_spins",
    .doc = "one row per science zone: its span and the apparent spin from zero crossings",
    .columns = {zone, t_start_utc, t_end_utc, t_start_s, t_end_s, samples, gaps, crossings,
                spins_spanned, t_ref_s, apparent_period_s, sigma_apparent_period_s,
                upward_crossing_s, crossing_rms_s},
    .flags = {too_few_crossings_flag}};

// Checks that two tables share the time axis; throws DataError naming both otherwise.
inline std::string epoch_of(const larmor::Product& table, std::string_view what) {
  const auto found = table.metadata.find("epoch_utc");
  if (found == table.metadata.end())
    throw larmor::DataError(std::string(what) + " carries no epoch_utc metadata");
  return found->second;
}
inline void same_epoch(const larmor::Product& a,
                       std::string_view a_name,
                       const larmor::Product& b,
                       std::string_view b_name) {
  const auto ea = epoch_of(a, a_name);
  const auto eb = epoch_of(b, b_name);
  if (ea != eb)
    throw larmor::DataError(std::string(a_name) + " has epoch_utc " + ea + " but " +
                            std::string(b_name) + " has " + eb +
                            ": give the readers the same epoch_utc");
}

}  // namespace larmor_fluxgate
