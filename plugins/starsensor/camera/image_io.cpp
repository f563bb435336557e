// Reading a star-camera frame (image_io.hpp). TIFF, PNG and JPEG go through OpenCV's
// imread(IMREAD_UNCHANGED); FITS through CFITSIO. Nothing here throws: every failure is the
// frame's flag and a reason naming the file.
//
// Truncated files: libpng and libtiff fail on a cut file and OpenCV then returns an empty
// image, but libjpeg fills what is missing with grey and only warns, and a TIFF may still
// decode its first strips. So before decoding, the container's own structure is checked
// against the file's length: a PNG must end with its IEND chunk, a JPEG with its EOI marker,
// and every strip or tile a TIFF's first directory points to must lie inside the file.

#include "image_io.hpp"

#include <fitsio.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <system_error>
#include <vector>

namespace larmor::starcamera {

namespace fs = std::filesystem;

namespace {

LoadedImage failed(std::uint32_t flag, std::string reason) {
  LoadedImage image;
  image.flags = flag;
  image.reason = std::move(reason);
  return image;
}

LoadedImage unreadable(const fs::path& file, const std::string& why) {
  return failed(camera_frame_flag::unreadable,
                fmt::format("{}: unreadable: {}", file.string(), why));
}

std::string lower_extension(const fs::path& file) {
  auto extension = file.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension;
}

// The whole file in one read into `bytes` (a frame is megabytes; the buffer is the caller's,
// kept between frames, so its pages are not faulted in again for every frame).
void read_bytes(const fs::path& file, std::vector<unsigned char>& bytes) {
  bytes.clear();
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) return;
  const auto size = static_cast<std::size_t>(std::max<std::streamoff>(in.tellg(), 0));
  bytes.resize(size);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size));
  bytes.resize(static_cast<std::size_t>(std::max<std::streamsize>(in.gcount(), 0)));
}

// ---- container checks against truncation (empty string: the file is whole)

std::string check_png(const std::vector<unsigned char>& bytes) {
  static constexpr std::array<unsigned char, 8> iend_tail{'I',  'E',  'N',  'D',
                                                          0xAE, 0x42, 0x60, 0x82};
  if (bytes.size() < 8 + 12 ||
      !std::equal(iend_tail.begin(), iend_tail.end(), bytes.end() - iend_tail.size()))
    return "truncated PNG (no IEND chunk at the end of the file)";
  return {};
}

std::string check_jpeg(const std::vector<unsigned char>& bytes) {
  // Trailing padding after EOI is common; allow a little.
  const std::size_t n = bytes.size();
  for (std::size_t i = n; i >= 2 && n - i < 64; --i)
    if (bytes[i - 2] == 0xFF && bytes[i - 1] == 0xD9) return {};
  return "truncated JPEG (no end-of-image marker FFD9 at the end of the file)";
}

// Classic TIFF (not BigTIFF): the strips or tiles of the first directory must be in the file.
std::string check_tiff(const std::vector<unsigned char>& bytes) {
  const std::size_t n = bytes.size();
  if (n < 8) return "truncated TIFF (shorter than its header)";
  const bool little = bytes[0] == 'I' && bytes[1] == 'I';
  const bool big = bytes[0] == 'M' && bytes[1] == 'M';
  if (!little && !big) return "not a TIFF file (no II/MM byte-order mark)";
  auto u16 = [&](std::size_t at) -> std::uint32_t {
    return little ? bytes[at] | (bytes[at + 1] << 8) : (bytes[at] << 8) | bytes[at + 1];
  };
  auto u32 = [&](std::size_t at) -> std::uint32_t {
    return little ? u16(at) | (u16(at + 2) << 16) : (u16(at) << 16) | u16(at + 2);
  };
  const auto magic = u16(2);
  if (magic == 43) return {};  // BigTIFF: left to libtiff
  if (magic != 42) return "not a TIFF file (bad magic number)";
  const std::size_t ifd = u32(4);
  if (ifd + 2 > n) return "truncated TIFF (its first directory lies beyond the end of the file)";
  const std::size_t entries = u16(ifd);
  if (ifd + 2 + 12 * entries > n) return "truncated TIFF (its first directory is cut)";
  // One tag's values: the type's size, the count, and where the values are.
  struct Tag {
    std::uint32_t type = 0, count = 0;
    std::size_t at = 0;
  };
  std::optional<Tag> offsets, counts;
  for (std::size_t e = 0; e < entries; ++e) {
    const std::size_t entry = ifd + 2 + 12 * e;
    const auto tag = u16(entry);
    Tag t{u16(entry + 2), u32(entry + 4), entry + 8};
    const std::size_t size = t.type == 3 ? 2 : 4;  // SHORT or LONG
    if (static_cast<std::size_t>(t.count) * size > 4) t.at = u32(entry + 8);
    if (tag == 273 || tag == 324) offsets = t;  // StripOffsets, TileOffsets
    if (tag == 279 || tag == 325) counts = t;   // StripByteCounts, TileByteCounts
  }
  if (!offsets || !counts || offsets->count != counts->count) return {};  // left to libtiff
  auto value = [&](const Tag& t, std::size_t i) -> std::optional<std::size_t> {
    const std::size_t size = t.type == 3 ? 2 : 4;
    const std::size_t at = t.at + i * size;
    if (at + size > n) return std::nullopt;
    return size == 2 ? u16(at) : u32(at);
  };
  for (std::size_t i = 0; i < offsets->count; ++i) {
    const auto offset = value(*offsets, i), count = value(*counts, i);
    if (!offset || !count) return "truncated TIFF (its strip table is cut)";
    if (*offset + *count > n)
      return fmt::format("truncated TIFF (strip {} of {} ends at byte {}, the file has {})", i + 1,
                         offsets->count, *offset + *count, n);
  }
  return {};
}

std::string describe_type(int type) {
  const int depth = CV_MAT_DEPTH(type);
  const int channels = CV_MAT_CN(type);
  static constexpr std::array<const char*, 8> depths{
      "8-bit unsigned", "8-bit signed", "16-bit unsigned", "16-bit signed",
      "32-bit integer", "32-bit float", "64-bit float",    "16-bit float"};
  return fmt::format("{} with {} channel{}", depths[static_cast<std::size_t>(depth) % 8], channels,
                     channels == 1 ? "" : "s");
}

// ---- OpenCV: TIFF, PNG, JPEG

LoadedImage load_with_opencv(const fs::path& file, const std::string& extension) {
  thread_local std::vector<unsigned char> bytes;
  try {
    read_bytes(file, bytes);
  } catch (const std::exception& error) {
    return unreadable(file, error.what());
  }
  if (bytes.empty()) return unreadable(file, "the file is empty");
  std::string problem;
  const bool png = bytes.size() >= 8 && bytes[0] == 0x89 && bytes[1] == 'P' && bytes[2] == 'N';
  const bool jpeg = bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF;
  const bool tiff = bytes.size() >= 4 &&
                    ((bytes[0] == 'I' && bytes[1] == 'I') || (bytes[0] == 'M' && bytes[1] == 'M'));
  if (png)
    problem = check_png(bytes);
  else if (jpeg)
    problem = check_jpeg(bytes);
  else if (tiff)
    problem = check_tiff(bytes);
  if (!problem.empty()) return unreadable(file, problem);
  // Only the formats a star camera writes reach OpenCV: its other decoders (DICOM through
  // GDCM among them) abort the process on some damaged files instead of failing (found by
  // fuzzing).
  if (!png && !jpeg && !tiff)
    return unreadable(file,
                      "not a PNG, JPEG, TIFF or FITS image (no such signature in its "
                      "first bytes)");

  cv::Mat decoded;
  try {
    decoded = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& error) {
    return unreadable(file, fmt::format("OpenCV could not decode it: {}", error.what()));
  }
  if (decoded.empty())
    return unreadable(file, fmt::format("OpenCV could not decode it as an image ({})",
                                        extension.empty() ? "no extension" : extension));

  LoadedImage image;
  const int depth = decoded.depth();
  if ((depth != CV_8U && depth != CV_16U) || decoded.dims != 2)
    return unreadable(file, fmt::format("expected an 8- or 16-bit greyscale image, got {}",
                                        describe_type(decoded.type())));
  switch (decoded.channels()) {
    case 1:
      image.pixels = decoded;
      break;
    case 2:  // grey + alpha
      cv::extractChannel(decoded, image.pixels, 0);
      break;
    case 3:
      cv::cvtColor(decoded, image.pixels, cv::COLOR_BGR2GRAY);
      break;
    case 4:
      cv::cvtColor(decoded, image.pixels, cv::COLOR_BGRA2GRAY);
      break;
    default:
      return unreadable(file, fmt::format("expected an 8- or 16-bit greyscale image, got {}",
                                          describe_type(decoded.type())));
  }
  image.bits = depth == CV_8U ? 8 : 16;
  return image;
}

// ---- CFITSIO: the primary image (or the first image extension), BITPIX 8 or 16

std::string fits_message(int status) {
  std::array<char, FLEN_STATUS> text{};
  fits_get_errstatus(status, text.data());
  return fmt::format("{} (CFITSIO status {})", text.data(), status);
}

LoadedImage load_fits(const fs::path& file) {
  fitsfile* fits = nullptr;
  int status = 0;
  // fits_open_image moves to the first HDU holding an image.
  if (fits_open_image(&fits, file.c_str(), READONLY, &status) != 0) {
    if (fits != nullptr) {
      int ignored = 0;
      fits_close_file(fits, &ignored);
    }
    return unreadable(file, fmt::format("not a FITS image: {}", fits_message(status)));
  }
  struct Closer {
    fitsfile* f;
    ~Closer() {
      int ignored = 0;
      fits_close_file(f, &ignored);
    }
  } closer{fits};

  int bitpix = 0, naxis = 0;
  std::array<long, 3> naxes{1, 1, 1};
  if (fits_get_img_param(fits, 3, &bitpix, &naxis, naxes.data(), &status) != 0)
    return unreadable(file, fits_message(status));
  if (naxis < 2 || (naxis == 3 && naxes[2] != 1) || naxis > 3)
    return unreadable(file, fmt::format("expected a 2-D FITS image, got NAXIS = {}", naxis));
  if (bitpix != BYTE_IMG && bitpix != SHORT_IMG)
    return unreadable(
        file, fmt::format("FITS BITPIX = {} refused: expected BITPIX 8, or 16 (unsigned through "
                          "BZERO = 32768); 32- and 64-bit integer and floating-point frames are "
                          "not read",
                          bitpix));
  double bscale = 1;
  if (fits_read_key(fits, TDOUBLE, "BSCALE", &bscale, nullptr, &status) != 0) {
    status = 0;
    bscale = 1;
  }
  if (bscale != 1)
    return unreadable(file, fmt::format("FITS BSCALE = {} refused: expected 1", bscale));
  const long width = naxes[0], height = naxes[1];
  if (width <= 0 || height <= 0 || width > 1 << 16 || height > 1 << 16)
    return unreadable(file, fmt::format("FITS image of {} x {} pixels", width, height));

  LoadedImage image;
  const bool bytes = bitpix == BYTE_IMG;
  image.pixels =
      cv::Mat(static_cast<int>(height), static_cast<int>(width), bytes ? CV_8UC1 : CV_16UC1);
  // Rows in the file's order: FITS row 1 (the first NAXIS1 values) is image row 0, as a
  // camera writes its sensor rows; no flip to the "origin at bottom-left" display convention.
  long first[3] = {1, 1, 1};
  int any_null = 0;
  // Reading as unsigned applies BZERO and fails with NUM_OVERFLOW on a value outside the
  // unsigned range (a signed 16-bit frame with negative pixels).
  fits_read_pix(fits, bytes ? TBYTE : TUSHORT, first, width * height, nullptr, image.pixels.data,
                &any_null, &status);
  if (status == NUM_OVERFLOW)
    return unreadable(file, fmt::format("FITS BITPIX = {} with values outside 0..{}: signed "
                                        "frames are refused (expected BZERO = {})",
                                        bitpix, bytes ? 255 : 65535, bytes ? 0 : 32768));
  if (status != 0)
    return unreadable(
        file, fmt::format("cannot read the FITS pixels (truncated?): {}", fits_message(status)));
  image.bits = bytes ? 8 : 16;
  return image;
}

}  // namespace

LoadedImage load_image(const fs::path& file) {
  std::error_code error;
  const auto status = fs::status(file, error);
  if (error || !fs::exists(status))
    return failed(camera_frame_flag::missing,
                  fmt::format("{}: missing: no such file", file.string()));
  if (!fs::is_regular_file(status)) return unreadable(file, "not a regular file");
  const auto extension = lower_extension(file);
  try {
    if (extension == ".fits" || extension == ".fit" || extension == ".fts") return load_fits(file);
    return load_with_opencv(file, extension);
  } catch (const std::exception& e) {
    return unreadable(file, e.what());
  }
}

cv::Mat image_view(const CameraImages::Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<std::size_t>(image.width) * image.height)
    return {};
  // OpenCV's header takes a non-const pointer; the view is only read.
  return cv::Mat(image.height, image.width, CV_16UC1,
                 const_cast<std::uint16_t*>(image.pixels.data()));
}

}  // namespace larmor::starcamera
