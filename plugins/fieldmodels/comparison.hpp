#pragma once
// The tables of fieldmodels.compare: their columns as keys, so a reader (a report, a test)
// reads them by key rather than by name.

#include "larmor/schema.hpp"

namespace larmor::fieldmodels::comparison {

inline constexpr TextColumn model{"model", "", "where the model came from (stage.output)"};
inline constexpr TextColumn model_name{"model_name", "", "the model's own name"};
inline constexpr RealColumn t_s{"t_s", "s", "flight time"};
inline constexpr RealColumn year{"year", "yr", "decimal year (UTC) the model was evaluated at"};
inline constexpr RealColumn lat_deg{"lat_deg", "deg", "payload WGS84 geodetic latitude"};
inline constexpr RealColumn lon_deg{"lon_deg", "deg", "payload east longitude"};
inline constexpr RealColumn height_m{"height_m", "m", "payload height above the ellipsoid"};
inline constexpr RealColumn F_nT{"F_nT", "nT", "total intensity"};
inline constexpr RealColumn D_deg{"D_deg", "deg", "declination, east of geodetic north"};
inline constexpr RealColumn I_deg{"I_deg", "deg", "inclination (dip), positive down"};
inline constexpr RealColumn dI_dt_deg_per_s{"dI_dt_deg_per_s", "deg/s",
                                            "dip rate at the moving payload"};
inline constexpr RealColumn dF_nT{"dF_nT", "nT", "F minus the first model's"};
inline constexpr RealColumn dD_deg{"dD_deg", "deg", "D minus the first model's, in (-180, 180]"};
inline constexpr RealColumn dI_deg{"dI_deg", "deg", "I minus the first model's"};
inline constexpr RealColumn d_dI_dt_deg_per_s{"d_dI_dt_deg_per_s", "deg/s",
                                              "dip rate minus the first model's"};

// One row per model and flight time.
inline const Schema& values_schema() {
  static const Schema schema{.name = "fieldmodels.compare comparison",
                             .doc = "F, D, I and the dip rate of each model along the flight",
                             .columns = {model, model_name, t_s, year, lat_deg, lon_deg, height_m,
                                         F_nT, D_deg, I_deg, dI_dt_deg_per_s},
                             .flags = {},
                             .pass_through = false};
  return schema;
}

// One row per model after the first and flight time.
inline const Schema& differences_schema() {
  static const Schema schema{
      .name = "fieldmodels.compare differences",
      .doc = "each model after the first minus the first",
      .columns = {model, model_name, t_s, dF_nT, dD_deg, dI_deg, d_dI_dt_deg_per_s},
      .flags = {},
      .pass_through = false};
  return schema;
}

}  // namespace larmor::fieldmodels::comparison
