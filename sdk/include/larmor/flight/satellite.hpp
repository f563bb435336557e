#pragma once
// A satellite's vector field along its track (e.g. Swarm's MAGx_LR_1B), the residual of that
// field from a field model, and the field-aligned currents a single satellite's residual gives.
//
// Frames and units: positions are geocentric spherical (latitude and longitude in degrees,
// radius in metres), as the satellite products give them (ITRF, which Larmor identifies with
// WGS84 ECEF, geo/geodesy.hpp). Vectors are in the local geocentric North-East-Centre basis
// (geo::nec_to_ecef: C points to the Earth's centre), in nT; this is not the geodetic NED basis
// of the field models (FieldModel::ned_nT), which is turned from it about East by the
// difference of geodetic and geocentric latitude (0.17 deg at 60 deg latitude).
// Times: `t_utc` is the instant as ISO 8601 UTC text; `t_s` the SI seconds since the table's
// epoch, metadata `epoch_utc` (ISO 8601 UTC), so that leap seconds are counted.

#include <cstdint>
#include <string_view>

#include "larmor/geo/time.hpp"
#include "larmor/table.hpp"

namespace larmor {

// Flag bits of a track sample (SatelliteTrack, SatelliteResidual). A flagged row is kept and
// left out of every reduction.
namespace satellite_flag {
inline constexpr std::uint32_t out_of_order = 1u << 0;     // time not after the last good row
inline constexpr std::uint32_t bad_value = 1u << 1;        // a value out of range (|lat| > 90...)
inline constexpr std::uint32_t scalar_mismatch = 1u << 2;  // |B_NEC| - F beyond the limit
}  // namespace satellite_flag

// A satellite's vector field along its track, one row per sample. Metadata: `epoch_utc` (the
// t_s origin), `spacecraft` and `source` (the file).
class SatelliteTrack : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "SatelliteTrack";
  static constexpr TextColumn t_utc{"t_utc", "", "sample time, ISO 8601 UTC"};
  static constexpr RealColumn t_s{"t_s", "s", "SI seconds since metadata epoch_utc"};
  static constexpr RealColumn lat_gc_deg{"lat_gc_deg", "deg", "geocentric latitude (ITRF)"};
  static constexpr RealColumn lon_deg{"lon_deg", "deg", "east longitude (ITRF)"};
  static constexpr RealColumn radius_m{"radius_m", "m", "geocentric radius"};
  static constexpr RealColumn F_nT{"F_nT", "nT", "scalar field intensity (Swarm: the ASM's)"};
  static constexpr RealColumn B_N_nT{"B_N_nT", "nT", "field, geocentric north"};
  static constexpr RealColumn B_E_nT{"B_E_nT", "nT", "field, east"};
  static constexpr RealColumn B_C_nT{"B_C_nT", "nT", "field, toward the Earth's centre"};
  static const Schema& kind_schema();

  SatelliteTrack() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
  // The clock whose t = 0 is metadata epoch_utc (t_s -> UTC, decimal year); DataError when the
  // metadata is missing or not an ISO 8601 UTC instant.
  [[nodiscard]] geo::FlightClock clock() const;
};

// The track with a field model along it and the residual, all in NEC. Metadata as the track's
// plus `model` (the model's name).
class SatelliteResidual : public SatelliteTrack {
 public:
  using Base = SatelliteTrack;
  static constexpr std::string_view kind = "SatelliteResidual";
  static constexpr RealColumn model_N_nT{"model_N_nT", "nT", "model field, geocentric north"};
  static constexpr RealColumn model_E_nT{"model_E_nT", "nT", "model field, east"};
  static constexpr RealColumn model_C_nT{"model_C_nT", "nT", "model field, to the centre"};
  static constexpr RealColumn dN_nT{"dN_nT", "nT", "B_N - model_N"};
  static constexpr RealColumn dE_nT{"dE_nT", "nT", "B_E - model_E"};
  static constexpr RealColumn dC_nT{"dC_nT", "nT", "B_C - model_C"};
  static constexpr RealColumn dF_nT{"dF_nT", "nT", "F - |model|"};
  static constexpr RealColumn B_minus_F_nT{"B_minus_F_nT", "nT",
                                           "|B_NEC| - F: the vector against the scalar"};
  static constexpr RealColumn inclination_deg{
      "inclination_deg", "deg", "model inclination, atan2(C, horizontal), positive down"};
  static const Schema& kind_schema();

  SatelliteResidual() : SatelliteTrack(kind_schema()) {}
  using SatelliteTrack::SatelliteTrack;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// Flag bits of a field-aligned current sample (between two track samples). A flagged row has
// the values it could compute; an undetermined value is empty (NaN in memory) and flagged:
// gap and no_motion leave irc and fac empty, low_inclination the fac.
namespace fac_flag {
inline constexpr std::uint32_t gap = 1u << 0;              // samples further apart than the limit
inline constexpr std::uint32_t no_motion = 1u << 1;        // no horizontal motion between them
inline constexpr std::uint32_t low_inclination = 1u << 2;  // |I| below the limit: FAC empty
}  // namespace fac_flag

// The single-satellite field-aligned current profile, one row per pair of consecutive unflagged
// samples, at their midpoint. `irc_uA_per_m2` is the radial current (positive outward, up),
// `fac_uA_per_m2` the current along the model field, -irc / sin(I) (positive parallel to B:
// downward in the northern hemisphere, upward in the southern), as in ESA's FACxTMS_2F and
// SwarmPAL. Metadata as the residual's plus `velocity_frame` and `inclination_limit_deg`.
class FieldAlignedCurrents : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "FieldAlignedCurrents";
  static constexpr TextColumn t_utc{"t_utc", "", "midpoint time, ISO 8601 UTC"};
  static constexpr RealColumn t_s{"t_s", "s", "midpoint, SI seconds since metadata epoch_utc"};
  static constexpr RealColumn dt_s{"dt_s", "s", "time between the two samples"};
  static constexpr RealColumn lat_gc_deg{"lat_gc_deg", "deg", "midpoint geocentric latitude"};
  static constexpr RealColumn lon_deg{"lon_deg", "deg", "midpoint east longitude"};
  static constexpr RealColumn radius_m{"radius_m", "m", "midpoint geocentric radius"};
  static constexpr RealColumn speed_mps{"speed_mps", "m/s",
                                        "horizontal speed in the velocity frame"};
  static constexpr RealColumn inclination_deg{"inclination_deg", "deg",
                                              "model inclination at the midpoint, positive down"};
  static constexpr RealColumn irc_uA_per_m2{"irc_uA_per_m2", "uA/m^2",
                                            "radial current density, positive outward"};
  static constexpr RealColumn fac_uA_per_m2{
      "fac_uA_per_m2", "uA/m^2",
      "field-aligned current density, positive along B; empty where flagged"};
  static const Schema& kind_schema();

  FieldAlignedCurrents() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

}  // namespace larmor
