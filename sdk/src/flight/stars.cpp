#include "larmor/flight/stars.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <ostream>

#include "larmor/context.hpp"
#include "larmor/text_file.hpp"

namespace larmor {

static_assert(std::endian::native == std::endian::little,
              "star_detector.f32 is little-endian and mapped as it is");

const Schema& StarCatalogue::kind_schema() {
  static const Schema schema{
      .name = "StarCatalogue",
      .doc = "a star catalogue in the xplanet BSC5 layout (J2000, no proper motion)",
      .columns = {bsn, name, V_mag, ra_deg, de_deg},
      .flags = {},
      .pass_through = false};
  return schema;
}

namespace {

const std::vector<FlagBit>& pulse_flags() {
  static const std::vector<FlagBit> flags{
      {star_pulse_flag::out_of_order, "out_of_order", "time not increasing"},
      {star_pulse_flag::duplicate, "duplicate", "the same time as the previous row"},
      {star_pulse_flag::not_finite, "not_finite", "time or amplitude is NaN or inf"},
      {star_pulse_flag::non_positive, "non_positive", "amplitude is not positive"},
      {star_pulse_flag::no_trajectory, "no_trajectory", "time outside the trajectory"}};
  return flags;
}

// One whitespace-separated number of a catalogue row.
double catalogue_number(std::string_view& rest,
                        const std::filesystem::path& file,
                        std::size_t line,
                        std::string_view field,
                        std::string_view expected) {
  const auto start = rest.find_first_not_of(" \t\r");
  if (start == std::string_view::npos)
    throw DataError(fmt::format("{}:{}: field {} is missing: expected {}", file.string(), line,
                                field, expected));
  rest.remove_prefix(start);
  const auto end = std::min(rest.find_first_of(" \t\r"), rest.size());
  const std::string word(rest.substr(0, end));
  double value = 0;
  const auto [ptr, error] = std::from_chars(word.data(), word.data() + word.size(), value);
  if (error != std::errc() || ptr != word.data() + word.size() || !std::isfinite(value))
    throw DataError(fmt::format("{}:{}: field {} is '{}': expected {}", file.string(), line, field,
                                word, expected));
  rest.remove_prefix(end);
  return value;
}

}  // namespace

std::shared_ptr<StarCatalogue> read_star_catalogue(const std::filesystem::path& file,
                                                   double faintest_V_mag) {
  if (!std::ifstream(file))
    throw DataError(
        fmt::format("{}: cannot open the star catalogue (expected a file in the "
                    "xplanet BSC5 layout: Dec RA Mag \"Name\" BSN HD SAO)",
                    file.string()));
  TextFileLines in(file,
                   "a star catalogue in the xplanet BSC5 layout (UTF-8 text: Dec RA Mag "
                   "\"Name\" BSN HD SAO)");
  std::vector<std::int64_t> numbers;
  std::vector<std::string> names;
  std::vector<double> magnitudes, ras, des;
  std::string text;
  std::size_t star_rows = 0;
  while (in.next(text)) {
    const std::size_t line = in.line_number();
    std::string_view rest(text);
    const auto first = rest.find_first_not_of(" \t\r");
    if (first == std::string_view::npos || rest[first] == '#') continue;
    ++star_rows;
    const double de = catalogue_number(rest, file, line, "Dec", "degrees in [-90, 90]");
    const double ra_h = catalogue_number(rest, file, line, "RA", "hours in [0, 24)");
    const double mag = catalogue_number(rest, file, line, "Mag", "a V magnitude");
    if (std::abs(de) > 90)
      throw DataError(fmt::format("{}:{}: field Dec is {}: expected degrees in [-90, 90]",
                                  file.string(), line, de));
    if (ra_h < 0 || ra_h >= 24)
      throw DataError(fmt::format("{}:{}: field RA is {}: expected hours in [0, 24)", file.string(),
                                  line, ra_h));
    const auto open = rest.find('"');
    const auto close = open == std::string_view::npos ? open : rest.find('"', open + 1);
    if (close == std::string_view::npos)
      throw DataError(
          fmt::format("{}:{}: field Name is missing or unterminated: expected a "
                      "quoted name",
                      file.string(), line));
    if (rest.substr(0, open).find_first_not_of(" \t") != std::string_view::npos)
      throw DataError(
          fmt::format("{}:{}: unexpected text before the name: expected Dec RA Mag "
                      "\"Name\" BSN",
                      file.string(), line));
    std::string name(rest.substr(open + 1, close - open - 1));
    rest.remove_prefix(close + 1);
    const double number = catalogue_number(rest, file, line, "BSN", "a positive integer");
    // Beyond 2^53 a double holds no exact integer (and the cast to int64 would overflow).
    if (number < 1 || number != std::floor(number) || number > 9007199254740992.0)
      throw DataError(fmt::format("{}:{}: field BSN is {}: expected a positive integer",
                                  file.string(), line, number));
    if (mag > faintest_V_mag) continue;
    const auto trimmed = name.find_first_not_of(' ');
    names.push_back(trimmed == std::string::npos ? std::string() : name.substr(trimmed));
    numbers.push_back(static_cast<std::int64_t>(number));
    magnitudes.push_back(mag);
    ras.push_back(ra_h * 15.0);
    des.push_back(de);
  }
  if (star_rows == 0)
    throw DataError(fmt::format(
        "{}: no star rows (only comments or blank lines); expected the xplanet BSC5 layout: "
        "Dec RA Mag \"Name\" BSN HD SAO",
        file.string()));
  auto catalogue = std::make_shared<StarCatalogue>();
  catalogue->set(StarCatalogue::bsn, std::move(numbers));
  catalogue->set(StarCatalogue::name, std::move(names));
  catalogue->set(StarCatalogue::V_mag, std::move(magnitudes));
  catalogue->set(StarCatalogue::ra_deg, std::move(ras));
  catalogue->set(StarCatalogue::de_deg, std::move(des));
  catalogue->metadata["source"] = file.string();
  if (std::isfinite(faintest_V_mag))
    catalogue->metadata["faintest_V_mag"] = fmt::format("{}", faintest_V_mag);
  return catalogue;
}

const Schema& StarPulses::kind_schema() {
  static const Schema schema{
      .name = "StarPulses",
      .doc = "star_pulses.csv (formats.md) on receiver time; other columns passed on",
      .columns = {t_rx_s, amplitude, sigma_t_s.optional(), sigma_amplitude.optional(),
                  width_s.optional(), snr.optional()},
      .flags = pulse_flags(),
      .pass_through = true};
  return schema;
}

const Schema& TimedStarPulses::kind_schema() {
  static const Schema schema{
      .name = "TimedStarPulses",
      .doc = "star pulses on payload time (detected, or a pulse list after the light time)",
      .columns = {t_s, sigma_t_s, amplitude, sigma_amplitude.optional(), width_s.optional(),
                  snr.optional(), t_rx_s.optional(), light_time_s.optional()},
      .flags = pulse_flags(),
      .pass_through = true};
  return schema;
}

const Schema& TruthStars::kind_schema() {
  static const Schema schema{
      .name = "TruthStars",
      .doc = "truth_stars.csv of a simulated flight (formats.md); no rows when there is none",
      .columns = {bsn, name, mag, ra_deg, de_deg, t_s, t_rx_s, t_rx_noisy_s, polar_deg,
                  amplitude_true, amplitude_noisy, width_s},
      .flags = {},
      .pass_through = true};
  return schema;
}

// --- DetectorStream --------------------------------------------------------------------------

DetectorStream::~DetectorStream() {
  if (mapping_ != nullptr) ::munmap(mapping_, mapping_bytes_);
}

void DetectorStream::count_non_finite() {
  // A float is NaN or inf when its exponent bits are all set: compare bit patterns, four at a
  // time, in blocks short enough for 32-bit lane counters.
  using Bits4 = std::uint32_t __attribute__((vector_size(16)));
  constexpr std::uint32_t exponent = 0x7f800000u;
  const Bits4 mask{exponent, exponent, exponent, exponent};
  const float* x = samples_.data();
  const std::size_t n = samples_.size();
  std::size_t count = 0, i = 0;
  constexpr std::size_t block = std::size_t{1} << 20;
  while (i + 4 <= n) {
    const std::size_t end = i + std::min(block, (n - i) / 4 * 4);
    Bits4 lanes{};
    for (; i < end; i += 4) {
      Bits4 v;
      std::memcpy(&v, x + i, sizeof v);
      lanes -= reinterpret_cast<Bits4>((v & mask) == mask);  // true is all ones: -1
    }
    count += std::size_t{lanes[0]} + lanes[1] + lanes[2] + lanes[3];
  }
  for (; i < n; ++i) count += std::isfinite(x[i]) ? 0 : 1;
  non_finite_samples_ = count;
}

std::shared_ptr<DetectorStream> DetectorStream::map_file(const std::filesystem::path& file,
                                                         double sample_rate_Hz,
                                                         double t0_s) {
  if (!(sample_rate_Hz > 0))
    throw DataError(fmt::format("{}: sample rate {} Hz: expected a positive rate", file.string(),
                                sample_rate_Hz));
  auto stream = std::shared_ptr<DetectorStream>(new DetectorStream());
  stream->sample_rate_Hz_ = sample_rate_Hz;
  stream->t0_s_ = t0_s;
  stream->source_ = file.string();
  const int descriptor = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (descriptor < 0)
    throw DataError(fmt::format("{}: cannot open the detector stream: {}", file.string(),
                                std::strerror(errno)));
  struct stat status {};
  if (::fstat(descriptor, &status) != 0 || !S_ISREG(status.st_mode)) {
    ::close(descriptor);
    throw DataError(fmt::format("{}: not a regular file: expected float32 samples", file.string()));
  }
  const auto bytes = static_cast<std::size_t>(status.st_size);
  stream->trailing_bytes_ = bytes % sizeof(float);
  const std::size_t samples = bytes / sizeof(float);
  if (samples > 0) {
    void* mapping = ::mmap(nullptr, bytes, PROT_READ, MAP_PRIVATE, descriptor, 0);
    if (mapping == MAP_FAILED) {
      const int error = errno;
      ::close(descriptor);
      throw DataError(fmt::format("{}: cannot map the detector stream: {}", file.string(),
                                  std::strerror(error)));
    }
    ::madvise(mapping, bytes, MADV_SEQUENTIAL);
    stream->mapping_ = mapping;
    stream->mapping_bytes_ = bytes;
    stream->samples_ = {static_cast<const float*>(mapping), samples};
  }
  ::close(descriptor);
  stream->count_non_finite();
  return stream;
}

std::shared_ptr<DetectorStream> DetectorStream::from_samples(std::vector<float> samples,
                                                             double sample_rate_Hz,
                                                             double t0_s) {
  auto stream = std::shared_ptr<DetectorStream>(new DetectorStream());
  stream->owned_ = std::move(samples);
  stream->samples_ = stream->owned_;
  stream->sample_rate_Hz_ = sample_rate_Hz;
  stream->t0_s_ = t0_s;
  stream->source_ = "memory";
  stream->count_non_finite();
  return stream;
}

void DetectorStream::write(std::ostream& out) const {
  out << "# DetectorStream: the raw star-sensor samples are not copied into the run folder\n";
  out << fmt::format("source: \"{}\"\n", source_);
  out << fmt::format("samples: {}\n", samples_.size());
  out << fmt::format("sample_rate_Hz: {}\n", sample_rate_Hz_);
  out << fmt::format("t0_s: {}\n", t0_s_);
  out << fmt::format(
      "duration_s: {}\n",
      sample_rate_Hz_ > 0 ? static_cast<double>(samples_.size()) / sample_rate_Hz_ : 0.0);
  out << fmt::format("trailing_bytes: {}\n", trailing_bytes_);
  out << fmt::format("non_finite_samples: {}\n", non_finite_samples_);
  for (const auto& [key, value] : metadata) out << fmt::format("{}: \"{}\"\n", key, value);
}

}  // namespace larmor
