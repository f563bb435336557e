// Fuzz target: star_pulses.csv, read by telemetry's read_star_pulses. Its promises are checked
// on every table it returns: one flag per row, and the rows left unflagged have finite values,
// a positive amplitude and times that increase.

#include <cmath>

#include "fuzz_support.hpp"
#include "harness.hpp"
#include "readers.hpp"

using namespace larmor;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "star_pulses.csv");
  harness::RecordingContext context;
  std::shared_ptr<StarPulses> pulses;
  LARMOR_FUZZ_EXPECTING_DOCUMENTED_ERRORS(file,
                                          pulses = telemetry::read_star_pulses(file, context));
  if (!pulses) return 0;
  const auto flags = pulses->flags();
  const auto t = (*pulses)[StarPulses::t_rx_s];
  const auto amplitude = (*pulses)[StarPulses::amplitude];
  fuzz::require(flags.size() == t.size(), "not one flag per row");
  double last_good_t = -INFINITY;
  for (std::size_t i = 0; i < flags.size(); ++i) {
    if (flags[i] != 0) continue;
    for (const auto& key :
         {StarPulses::sigma_t_s, StarPulses::sigma_amplitude, StarPulses::width_s, StarPulses::snr})
      if (const auto values = pulses->find(key))
        fuzz::require(std::isfinite((*values)[i]), "an unflagged row with a NaN or inf");
    fuzz::require(std::isfinite(t[i]) && std::isfinite(amplitude[i]) && amplitude[i] > 0,
                  "an unflagged row with a time or amplitude not finite, or an amplitude <= 0");
    fuzz::require(t[i] > last_good_t, "unflagged rows whose times do not increase");
    last_good_t = t[i];
  }
  return 0;
}
