#include "larmor/flight/satellite.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "larmor/context.hpp"

namespace larmor {

namespace {

std::vector<FlagBit> track_flags() {
  return {{satellite_flag::out_of_order, "out_of_order",
           "time not after the last good sample (out of order or duplicated)"},
          {satellite_flag::bad_value, "bad_value",
           "a value out of range: |latitude| > 90 deg, radius <= 0, F <= 0 or not finite"},
          {satellite_flag::scalar_mismatch, "scalar_mismatch",
           "|B_NEC| - F beyond the residual stage's limit"}};
}

}  // namespace

const Schema& SatelliteTrack::kind_schema() {
  static const Schema schema{
      .name = "SatelliteTrack",
      .doc =
          "a satellite's vector field along its track, geocentric positions, NEC components; "
          "other columns of the file are passed on",
      .columns = {t_utc, t_s, lat_gc_deg, lon_deg, radius_m, F_nT, B_N_nT, B_E_nT, B_C_nT},
      .flags = track_flags(),
      .pass_through = true};
  return schema;
}

geo::FlightClock SatelliteTrack::clock() const {
  const auto epoch = metadata.find("epoch_utc");
  if (epoch == metadata.end())
    throw DataError(fmt::format("{}: no metadata epoch_utc (the UTC instant of t_s = 0)", kind));
  try {
    return geo::FlightClock(epoch->second);
  } catch (const std::invalid_argument& error) {
    throw DataError(fmt::format("{}: metadata epoch_utc: {}", kind, error.what()));
  }
}

const Schema& SatelliteResidual::kind_schema() {
  static const Schema schema = SatelliteTrack::kind_schema().extended(
      "SatelliteResidual", {model_N_nT, model_E_nT, model_C_nT, dN_nT, dE_nT, dC_nT, dF_nT,
                            B_minus_F_nT, inclination_deg});
  return schema;
}

const Schema& FieldAlignedCurrents::kind_schema() {
  static const Schema schema{
      .name = "FieldAlignedCurrents",
      .doc =
          "single-satellite radial and field-aligned current densities at the midpoints of "
          "consecutive samples",
      .columns = {t_utc, t_s, dt_s, lat_gc_deg, lon_deg, radius_m, speed_mps, inclination_deg,
                  irc_uA_per_m2, fac_uA_per_m2},
      .flags = {{fac_flag::gap, "gap",
                 "the samples are further apart than the gap limit: irc and fac empty"},
                {fac_flag::no_motion, "no_motion",
                 "no horizontal motion between the samples: irc and fac empty"},
                {fac_flag::low_inclination, "low_inclination",
                 "|I| below the inclination limit: the FAC is undetermined (empty)"}},
      .pass_through = false};
  return schema;
}

}  // namespace larmor
