// Fuzz target: star_detector.f32, the raw star-detector stream, mapped by telemetry's
// map_detector_stream with the sample rate and t0 of a flight.yaml's star_sensor block. Its
// promises are checked on every stream it returns: one sample per whole 4 bytes, the rest
// counted as trailing bytes, and the NaN and inf samples counted.

#include <cmath>

#include "fuzz_support.hpp"
#include "harness.hpp"
#include "readers.hpp"

using namespace larmor;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "star_detector.f32");
  FlightMeta flight;
  flight.star_sensor = FlightMeta::StarSensor{.eta_deg = 45,
                                              .fov_deg = 2,
                                              .slit_width_deg = 0.1,
                                              .sample_rate_Hz = 2000,
                                              .t0_s = 10,
                                              .limiting_magnitude = 6};
  harness::RecordingContext context;
  std::shared_ptr<DetectorStream> stream;
  LARMOR_FUZZ_EXPECTING_DOCUMENTED_ERRORS(
      file, stream = telemetry::map_detector_stream(
                file, flight, fuzz::scratch_folder() / "flight.yaml", context));
  if (!stream) return 0;
  fuzz::require(stream->samples().size() == size / 4 && stream->trailing_bytes() == size % 4,
                "samples and trailing bytes do not add up to the file's size");
  std::size_t non_finite = 0;
  for (const float sample : stream->samples()) non_finite += std::isfinite(sample) ? 0 : 1;
  fuzz::require(stream->non_finite_samples() == non_finite, "NaN and inf samples miscounted");
  return 0;
}
