// Fuzz target: star_camera.csv, read by telemetry's read_camera_frames (the frames' files
// relative to the scratch folder, where one frame.png is). Its promises are checked on every
// table it returns: one flag per row, only the camera's flag bits, and the rows left unflagged
// have a finite t_rx_s that increases and a positive exposure.

#include <cmath>
#include <fstream>

#include "fuzz_support.hpp"
#include "harness.hpp"
#include "larmor/flight/star_camera.hpp"
#include "readers.hpp"

using namespace larmor;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool frame_written = [] {
    std::ofstream(fuzz::scratch_folder() / "frame.png") << "not decoded by the list reader";
    return true;
  }();
  (void)frame_written;
  const auto file = fuzz::write_input(data, size, "star_camera.csv");
  harness::RecordingContext context;
  std::shared_ptr<CameraFrames> frames;
  LARMOR_FUZZ_EXPECTING_DOCUMENTED_ERRORS(
      file, frames = telemetry::read_camera_frames(file, fuzz::scratch_folder(), context));
  if (!frames) return 0;
  std::uint32_t known_bits = 0;
  for (const auto& bit : camera_frame_flags()) known_bits |= bit.mask;
  const auto flags = frames->flags();
  const auto t = (*frames)[CameraFrames::t_rx_s];
  const auto exposure = (*frames)[CameraFrames::exposure_s];
  fuzz::require(flags.size() == t.size(), "not one flag per row");
  double last_good_t = -INFINITY;
  for (std::size_t i = 0; i < flags.size(); ++i) {
    fuzz::require((flags[i] & ~known_bits) == 0, "a flag bit the schema does not declare");
    if (flags[i] != 0) continue;
    fuzz::require(std::isfinite(t[i]) && t[i] > last_good_t,
                  "an unflagged frame whose t_rx_s is not finite or does not increase");
    fuzz::require(std::isfinite(exposure[i]) && exposure[i] > 0,
                  "an unflagged frame whose exposure is not positive");
    last_good_t = t[i];
  }
  return 0;
}
