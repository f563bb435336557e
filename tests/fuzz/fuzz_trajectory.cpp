// Fuzz target: trajectory.csv, read by telemetry's read_trajectory. Its promises are checked on
// every table it returns: every value finite, t_s strictly increasing, |lat_deg| <= 90.

#include <cmath>

#include "fuzz_support.hpp"
#include "harness.hpp"
#include "readers.hpp"

using namespace larmor;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "trajectory.csv");
  harness::RecordingContext context;
  std::shared_ptr<Trajectory> track;
  LARMOR_FUZZ_EXPECTING_DOCUMENTED_ERRORS(file, track = telemetry::read_trajectory(file, context));
  if (!track) return 0;
  fuzz::require(track->rows() >= 2, "a trajectory of fewer than two rows was accepted");
  for (const auto& column : track->columns())
    if (const auto* values = std::get_if<std::vector<double>>(&column.data))
      for (const double value : *values)
        fuzz::require(std::isfinite(value), "a NaN or inf in column " + column.name);
  const auto t = (*track)[Trajectory::t_s];
  const auto lat = (*track)[Trajectory::lat_deg];
  for (std::size_t i = 0; i < t.size(); ++i) {
    fuzz::require(i == 0 || t[i] > t[i - 1], "t_s does not increase");
    fuzz::require(std::abs(lat[i]) <= 90, "lat_deg outside -90..90");
  }
  return 0;
}
