#pragma once
// Reading a star-camera frame: 8- or 16-bit TIFF, PNG or JPEG through OpenCV's
// imread(IMREAD_UNCHANGED), FITS through CFITSIO. A bad frame is a flag and a reason, never an
// exception: the frame list goes on.

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

#include "larmor/flight/star_camera.hpp"

namespace larmor::starcamera {

struct LoadedImage {
  cv::Mat pixels;           // CV_8UC1 or CV_16UC1 (colour frames converted to grey); empty on error
  int bits = 0;             // 8 or 16: the full scale is 2^bits - 1
  std::uint32_t flags = 0;  // camera_frame_flag::missing / unreadable
  std::string reason;       // empty when read
};

LoadedImage load_image(const std::filesystem::path& file);

// A view (no copy) of a frame held in memory.
cv::Mat image_view(const CameraImages::Image& image);

}  // namespace larmor::starcamera
