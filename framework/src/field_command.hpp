#pragma once
// `larmor field`: evaluates any field-model stage at points read from a CSV file, like
// GeographicLib's MagneticField. Rows are `year,lat_deg,lon_deg,height_m` (decimal year UTC;
// WGS84 geodetic latitude and east longitude in degrees; height above the ellipsoid in
// metres); output rows are `X_nT,Y_nT,Z_nT,H_nT,F_nT,I_deg,D_deg`, plus their rates per year
// with `rates`.

#include <iosfwd>
#include <string>
#include <vector>

#include "plugin_loader.hpp"

namespace larmor::host {

struct FieldCommandOptions {
  std::string model_type = "fieldmodels.igrf";
  std::vector<std::string> settings;  // PARAM=VALUE for the model stage
  std::string input = "-";            // a file, or "-" for standard input
  bool rates = false;
};

// Returns the process exit code: 0 on success, 2 for bad options or input (the message,
// with file:line where it applies, goes to `errors`). Nothing is written to `out` unless
// every row was read and evaluated.
int run_field_command(const FieldCommandOptions& options,
                      const StageRegistry& registry,
                      std::ostream& out,
                      std::ostream& errors);

}  // namespace larmor::host
