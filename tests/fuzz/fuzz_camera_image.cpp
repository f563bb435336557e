// Fuzz target: a star-camera frame, read by the star camera's load_image. The file is named
// frame.fits when it starts as a FITS header does ("SIMPLE"), so CFITSIO reads it, and
// frame.png otherwise (OpenCV decides by the content, TIFF, PNG, JPEG or another). load_image
// promises never to throw: a bad frame is a flag and a reason naming the file; a frame it
// reads is 8- or 16-bit grey.

#include <fmt/format.h>

#include <opencv2/core.hpp>
#include <string_view>

#include "fuzz_support.hpp"
#include "image_io.hpp"

using namespace larmor;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const bool fits =
      std::string_view(reinterpret_cast<const char*>(data), size).starts_with("SIMPLE");
  const auto file = fuzz::write_input(data, size, fits ? "frame.fits" : "frame.png");
  starcamera::LoadedImage image;
  try {
    image = starcamera::load_image(file);
  } catch (...) {
    fuzz::finding(fmt::format("load_image threw: {}", fuzz::expected_failure()));
  }
  if (image.pixels.empty()) {
    fuzz::require(image.flags != 0, "an image not read without a flag");
    fuzz::require(image.reason.find(file.filename().string()) != std::string::npos,
                  "the reason for an image not read does not name the file");
    return 0;
  }
  fuzz::require(image.flags == 0 && image.reason.empty(), "an image read with a flag or reason");
  fuzz::require((image.bits == 8 && image.pixels.type() == CV_8UC1) ||
                    (image.bits == 16 && image.pixels.type() == CV_16UC1),
                "an image read that is not 8- or 16-bit grey");
  return 0;
}
