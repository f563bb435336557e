// Fuzz target: magnetometer_spins.csv, read by telemetry's read_spin_counts with the example
// flight's calibration. Its promises are checked on every table it returns: one flag per row,
// and the rows left unflagged (the ones the reduction uses) have non-negative counts, a finite
// non-negative time code, and spin numbers and time codes that increase.

#include <cmath>

#include "fuzz_support.hpp"
#include "harness.hpp"
#include "readers.hpp"

using namespace larmor;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "magnetometer_spins.csv");
  harness::RecordingContext context;
  std::shared_ptr<SpinCounts> spins;
  // tests/data/example-flight/flight.yaml: f_R_Hz 1e6, K_Hz_per_nT 3.49854.
  LARMOR_FUZZ_EXPECTING_DOCUMENTED_ERRORS(
      file, spins = telemetry::read_spin_counts(file, 1e6, 3.49854, {}, context));
  if (!spins) return 0;
  const auto flags = spins->flags();
  const auto spin = (*spins)[SpinCounts::spin];
  const auto t1 = (*spins)[SpinCounts::t1_rx_s];
  const auto R1 = (*spins)[SpinCounts::R1], R2 = (*spins)[SpinCounts::R2];
  const auto C1 = (*spins)[SpinCounts::C1], C2 = (*spins)[SpinCounts::C2];
  fuzz::require(flags.size() == spin.size(), "not one flag per row");
  std::optional<std::size_t> last_good;
  for (std::size_t i = 0; i < flags.size(); ++i) {
    fuzz::require(std::isfinite(t1[i]), "a NaN or inf time code");
    if (flags[i] != 0) continue;
    fuzz::require(
        R1[i] >= 0 && R2[i] >= 0 && C1[i] >= 0 && C2[i] >= 0 && spin[i] >= 0 && t1[i] >= 0,
        "an unflagged row with a negative value");
    if (last_good)
      fuzz::require(spin[i] > spin[*last_good] && t1[i] > t1[*last_good],
                    "unflagged rows whose spin number or time code does not increase");
    last_good = i;
  }
  return 0;
}
