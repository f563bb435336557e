#pragma once
// Star-sensor products (physics.md sec. 5, 5.1; formats.md): the star catalogue, the raw
// detector stream, pulse lists on receiver and on payload time, and the simulator's truth per
// transit. Each table kind declares its columns and flag bits as data (schema.hpp).

#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "larmor/table.hpp"

namespace larmor {

// The Yale Bright Star Catalogue (BSC5) as Debian's xplanet package ships it, or any file in
// its layout: `Dec RA Mag "Name" BSN HD SAO` (Dec in degrees, RA in HOURS, V magnitude).
// Positions are J2000 as given: no proper motion, no aberration (physics.md sec. 5.1).
class StarCatalogue : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "StarCatalogue";
  static constexpr IntegerColumn bsn{"bsn", "", "Bright Star Catalogue (HR) number"};
  static constexpr TextColumn name{"name", "",
                                   "catalogue name (Bayer/Flamsteed and constellation)"};
  static constexpr RealColumn V_mag{"V_mag", "mag", "visual magnitude"};
  static constexpr RealColumn ra_deg{"ra_deg", "deg", "J2000 right ascension"};
  static constexpr RealColumn de_deg{"de_deg", "deg", "J2000 declination"};
  static const Schema& kind_schema();

  StarCatalogue() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// Debian's copy of BSC5 (package xplanet).
inline const std::filesystem::path debian_bsc5_path{"/usr/share/xplanet/stars/BSC"};

// Reads a catalogue in the xplanet layout, keeping the stars with V_mag <= faintest_V_mag.
// `#` lines and blank lines are comments. A malformed row (too few fields, a number that is
// not one, Dec outside [-90, 90], RA outside [0, 24) h, an unterminated name) is a DataError
// naming file:line, the field and what was expected. A missing file is a DataError too.
std::shared_ptr<StarCatalogue> read_star_catalogue(
    const std::filesystem::path& file,
    double faintest_V_mag = std::numeric_limits<double>::infinity());

// Flag bits of pulse rows (StarPulses, TimedStarPulses). Any bit set excludes the row.
namespace star_pulse_flag {
inline constexpr std::uint32_t out_of_order = 1u << 0;   // time not increasing
inline constexpr std::uint32_t duplicate = 1u << 1;      // same time as the previous row
inline constexpr std::uint32_t not_finite = 1u << 2;     // time or amplitude NaN/inf
inline constexpr std::uint32_t non_positive = 1u << 3;   // amplitude <= 0
inline constexpr std::uint32_t no_trajectory = 1u << 4;  // time outside the trajectory
}  // namespace star_pulse_flag

// star_pulses.csv as received (formats.md): t_rx_s, amplitude, and optionally sigma_t_s,
// sigma_amplitude, width_s, snr; other columns of the file are passed on. Receiver time.
class StarPulses : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "StarPulses";
  static constexpr RealColumn t_rx_s{"t_rx_s", "s", "receiver time of the pulse centre"};
  static constexpr RealColumn amplitude{"amplitude", "detector*s", "pulse area"};
  static constexpr RealColumn sigma_t_s{"sigma_t_s", "s", "one-sigma timing uncertainty"};
  static constexpr RealColumn sigma_amplitude{"sigma_amplitude", "detector*s",
                                              "one-sigma area uncertainty"};
  static constexpr RealColumn width_s{"width_s", "s", "pulse width"};
  static constexpr RealColumn snr{"snr", "", "matched-filter signal-to-noise ratio"};
  static const Schema& kind_schema();

  StarPulses() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// Pulses on payload time: from a detection stage on the raw stream, or a pulse list after the
// light-time correction (then t_rx_s and light_time_s are kept). Identification takes this.
class TimedStarPulses : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "TimedStarPulses";
  static constexpr RealColumn t_s{"t_s", "s", "payload time of the pulse centre"};
  static constexpr RealColumn sigma_t_s{"sigma_t_s", "s", "one-sigma timing uncertainty"};
  static constexpr RealColumn amplitude{"amplitude", "detector*s", "pulse area"};
  static constexpr RealColumn sigma_amplitude{"sigma_amplitude", "detector*s",
                                              "one-sigma area uncertainty"};
  static constexpr RealColumn width_s{"width_s", "s", "pulse width"};
  static constexpr RealColumn snr{"snr", "", "matched-filter signal-to-noise ratio"};
  static constexpr RealColumn t_rx_s{"t_rx_s", "s", "receiver time (pulse lists only)"};
  static constexpr RealColumn light_time_s{"light_time_s", "s",
                                           "light time station-payload (pulse lists only)"};
  static const Schema& kind_schema();

  TimedStarPulses() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// star_detector.f32 (formats.md): little-endian float32 samples at sample_rate_Hz; sample i is
// the detector output averaged over [t0_s + i/fs, t0_s + (i+1)/fs) in payload time. A file is
// memory-mapped, never copied; the simulator hands its samples over in memory. In a run folder
// the product is a short YAML description, never the samples.
class DetectorStream : public Product {
 public:
  using Base = Product;
  static constexpr std::string_view kind = "DetectorStream";

  // No samples (a flight without a raw stream).
  DetectorStream() = default;
  // Maps `file` read-only. Bytes past the last whole sample are counted (trailing_bytes), not
  // fatal. Throws DataError naming the file when it cannot be opened or mapped.
  static std::shared_ptr<DetectorStream> map_file(const std::filesystem::path& file,
                                                  double sample_rate_Hz,
                                                  double t0_s);
  // Takes samples made in memory.
  static std::shared_ptr<DetectorStream> from_samples(std::vector<float> samples,
                                                      double sample_rate_Hz,
                                                      double t0_s);
  ~DetectorStream() override;
  DetectorStream(const DetectorStream&) = delete;
  DetectorStream& operator=(const DetectorStream&) = delete;

  [[nodiscard]] std::span<const float> samples() const { return samples_; }
  [[nodiscard]] bool empty() const { return samples_.empty(); }
  [[nodiscard]] double sample_rate_Hz() const { return sample_rate_Hz_; }
  [[nodiscard]] double t0_s() const { return t0_s_; }
  // Payload time of the centre of sample i.
  [[nodiscard]] double time_of(double sample_index) const {
    return t0_s_ + (sample_index + 0.5) / sample_rate_Hz_;
  }
  [[nodiscard]] std::size_t trailing_bytes() const { return trailing_bytes_; }
  // NaN or inf samples, counted once when the stream is made (detection treats them as gaps).
  [[nodiscard]] std::size_t non_finite_samples() const { return non_finite_samples_; }
  [[nodiscard]] const std::string& source() const { return source_; }

  [[nodiscard]] std::string_view product_kind() const override { return kind; }
  void write(std::ostream& out) const override;  // YAML: source, samples, rate, t0, flags
  [[nodiscard]] std::string_view file_extension() const override { return "yaml"; }

 private:
  void count_non_finite();
  std::span<const float> samples_;
  std::vector<float> owned_;
  void* mapping_ = nullptr;
  std::size_t mapping_bytes_ = 0;
  double sample_rate_Hz_ = 0, t0_s_ = 0;
  std::size_t trailing_bytes_ = 0, non_finite_samples_ = 0;
  std::string source_;
};

// truth_stars.csv of a simulated flight (formats.md): one row per simulated transit. A flight
// without truth gives the columns with no row (metadata `truth: none`).
class TruthStars : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "TruthStars";
  static constexpr IntegerColumn bsn{"bsn", "", "BSC number (0: a false pulse)"};
  static constexpr TextColumn name{"name", "", "catalogue name"};
  static constexpr RealColumn mag{"mag", "mag", "V magnitude"};
  static constexpr RealColumn ra_deg{"ra_deg", "deg", "J2000 right ascension"};
  static constexpr RealColumn de_deg{"de_deg", "deg", "J2000 declination"};
  static constexpr RealColumn t_s{"t_s", "s", "payload time of the crossing of x^B = 0"};
  static constexpr RealColumn t_rx_s{"t_rx_s", "s", "receiver time of the crossing"};
  static constexpr RealColumn t_rx_noisy_s{"t_rx_noisy_s", "s",
                                           "receiver time as written to star_pulses.csv"};
  static constexpr RealColumn polar_deg{"polar_deg", "deg", "polar angle from z_B"};
  static constexpr RealColumn amplitude_true{"amplitude_true", "detector*s", "pulse area"};
  static constexpr RealColumn amplitude_noisy{"amplitude_noisy", "detector*s",
                                              "pulse area as written to star_pulses.csv"};
  static constexpr RealColumn width_s{"width_s", "s", "pulse width"};
  static const Schema& kind_schema();

  TruthStars() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

}  // namespace larmor
