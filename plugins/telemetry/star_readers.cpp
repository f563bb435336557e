// Readers of the star-sensor files of a flight folder (formats.md): star_pulses.csv, the raw
// stream star_detector.f32 and the simulator's truth_stars.csv.
//
// truth_stars.csv has about 1.8 million rows for the 1978 flight (every transit to V 6.5, some
// 300 MB), so the CSV files here are read by a fast path: the file memory-mapped (no copy, no
// zero-filled buffer), fields as views into it, numbers by std::from_chars, columns reserved
// from the file size. It follows the same rules as read_csv (one header
// row, `,` separators, `#` comment lines, blank lines ignored, RFC 4180 quotes) but makes no
// string per field.

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <string_view>

#include "larmor/text_file.hpp"
#include "readers.hpp"

namespace larmor::telemetry {

namespace fs = std::filesystem;

namespace {

std::string_view trimmed(std::string_view s) {
  const auto begin = s.find_first_not_of(" \t\r");
  if (begin == std::string_view::npos) return {};
  const auto end = s.find_last_not_of(" \t\r");
  return s.substr(begin, end - begin + 1);
}

// A CSV file held in memory, walked row by row with the fields as views.
class FastCsv {
 public:
  explicit FastCsv(const fs::path& file) : file_(file) {
    const int descriptor = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
    if (descriptor < 0)
      throw DataError(fmt::format("{}: cannot open file: {}", file.string(), std::strerror(errno)));
    struct stat status {};
    if (::fstat(descriptor, &status) != 0 || !S_ISREG(status.st_mode)) {
      ::close(descriptor);
      throw DataError(fmt::format("{}: not a regular file", file.string()));
    }
    bytes_ = static_cast<std::size_t>(status.st_size);
    if (bytes_ > 0) {
      mapping_ = ::mmap(nullptr, bytes_, PROT_READ, MAP_PRIVATE, descriptor, 0);
      if (mapping_ == MAP_FAILED) {
        const int error = errno;
        ::close(descriptor);
        throw DataError(
            fmt::format("{}: cannot map the file: {}", file.string(), std::strerror(error)));
      }
      ::madvise(mapping_, bytes_, MADV_SEQUENTIAL);
      text_ = std::string_view(static_cast<const char*>(mapping_), bytes_);
    }
    ::close(descriptor);
    // The mapping is released when the file turns out not to be a CSV file (a constructor
    // that throws runs no destructor).
    try {
      read_header();
    } catch (...) {
      if (mapping_ != nullptr) ::munmap(mapping_, bytes_);
      throw;
    }
  }

  ~FastCsv() {
    if (mapping_ != nullptr && mapping_ != MAP_FAILED) ::munmap(mapping_, bytes_);
  }
  FastCsv(const FastCsv&) = delete;
  FastCsv& operator=(const FastCsv&) = delete;

  // Rows to expect: the bytes after the header over the length of the next line.
  [[nodiscard]] std::size_t estimated_rows() const {
    const auto end = text_.find('\n', position_);
    const auto line = (end == std::string_view::npos ? text_.size() : end) - position_ + 1;
    return (text_.size() - position_) / std::max<std::size_t>(line, 1) + 1;
  }

  [[nodiscard]] const std::vector<std::string>& header() const { return header_; }
  [[nodiscard]] const fs::path& file() const { return file_; }

  [[nodiscard]] std::optional<std::size_t> find_column(std::string_view name) const {
    for (std::size_t i = 0; i < header_.size(); ++i)
      if (header_[i] == name) return i;
    return std::nullopt;
  }
  [[nodiscard]] std::size_t require_column(std::string_view name) const {
    if (auto index = find_column(name)) return *index;
    throw DataError(fmt::format("{}:{}: missing required column '{}' (header has: {})",
                                file_.string(), header_line_, name, fmt::join(header_, ", ")));
  }

  // The next data row (false at the end). Quoted fields with doubled quotes inside are
  // unquoted into a scratch buffer, so their views stay valid until the next call.
  bool next_row() {
    while (position_ < text_.size()) {
      // One pass over the line: the commas of a line without quotes split it; a quote, a
      // comment or a blank line take the general path.
      const std::size_t begin = position_;
      std::size_t field_begin = begin, i = begin;
      bool plain = true;
      fields_.clear();
      for (; i < text_.size(); ++i) {
        const char c = text_[i];
        if (c == ',') {
          fields_.push_back(trimmed(text_.substr(field_begin, i - field_begin)));
          field_begin = i + 1;
        } else if (c == '\n') {
          break;
        } else if (c == '"' || (c == '#' && i == field_begin && fields_.empty())) {
          plain = false;
        }
      }
      if (plain && (i > begin) &&
          !(fields_.empty() && trimmed(text_.substr(begin, i - begin)).empty())) {
        fields_.push_back(trimmed(text_.substr(field_begin, i - field_begin)));
        position_ = i + 1;
        ++line_;
        if (fields_.size() == 1 && (fields_[0].empty() || fields_[0].front() == '#')) continue;
        return true;
      }
      // The general path for this line.
      if (!next_line()) return false;
      if (line_text_.empty() || line_text_.front() == '#') continue;
      split(line_text_);
      return true;
    }
    return false;
  }
  [[nodiscard]] std::size_t line() const { return line_; }
  [[nodiscard]] const std::vector<std::string_view>& fields() const { return fields_; }

 private:
  void read_header() {
    // Text as read_csv takes it: after a UTF-8 byte-order mark, UTF-8 without NUL bytes (the
    // first NUL of a sparse file of zeros ends the check at once).
    position_ = check_text(file_, text_,
                           "a CSV file: UTF-8 text, a header row of column names, ',' separators");
    while (next_line()) {
      if (line_text_.empty() || line_text_.front() == '#') continue;
      header_ = split_csv_fields(line_text_);
      header_line_ = line_;
      check_unique_columns(file_, header_line_, header_);
      return;
    }
    throw DataError(
        fmt::format("{}: no header row (expected column names on the first line)", file_.string()));
  }

  bool next_line() {
    if (position_ >= text_.size()) return false;
    const auto end = text_.find('\n', position_);
    const auto stop = end == std::string_view::npos ? text_.size() : end;
    line_text_ = trimmed(text_.substr(position_, stop - position_));
    position_ = stop + 1;
    ++line_;
    return true;
  }

  void split(std::string_view line) {
    fields_.clear();
    scratch_.clear();
    if (line.find('"') == std::string_view::npos) {
      std::size_t start = 0;
      while (true) {
        const auto comma = line.find(',', start);
        fields_.push_back(trimmed(line.substr(start, comma - start)));
        if (comma == std::string_view::npos) break;
        start = comma + 1;
      }
      return;
    }
    // Rare: quoted fields. The general splitter, its results kept alive in scratch_.
    scratch_ = split_csv_fields(line);
    for (const auto& field : scratch_) fields_.emplace_back(field);
  }

  fs::path file_;
  void* mapping_ = nullptr;
  std::size_t bytes_ = 0;
  std::string_view text_;
  std::size_t position_ = 0, line_ = 0, header_line_ = 0;
  std::string_view line_text_;
  std::vector<std::string> header_;
  std::vector<std::string_view> fields_;
  std::vector<std::string> scratch_;
};

// A number of a field; NaN and inf are numbers here (the caller decides what they mean).
std::optional<double> number_of(std::string_view field) {
  double value = 0;
  const char* begin = field.data();
  const char* end = begin + field.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, error] = std::from_chars(begin, end, value);
  if (error != std::errc() || ptr != end || begin == end) return std::nullopt;
  return value;
}

// The file's columns that no schema column names, kept row by row and added to the table as
// numbers when every field is one, else as text (formats.md: extra columns are passed on).
class PassedOnColumns {
 public:
  PassedOnColumns(const FastCsv& csv, const Schema& schema) {
    for (std::size_t i = 0; i < csv.header().size(); ++i)
      if (schema.find(csv.header()[i]) == nullptr) {
        columns_.push_back(i);
        names_.push_back(csv.header()[i]);
      }
    text_.resize(columns_.size());
    numbers_.resize(columns_.size());
    numeric_.assign(columns_.size(), true);
  }
  void keep(const std::vector<std::string_view>& fields) {
    for (std::size_t k = 0; k < columns_.size(); ++k) {
      const auto field = fields[columns_[k]];
      text_[k].emplace_back(field);
      if (numeric_[k]) {
        const auto value = number_of(field);
        if (value && std::isfinite(*value))
          numbers_[k].push_back(*value);
        else
          numeric_[k] = false;
      }
    }
  }
  void add_to(Table& table) {
    for (std::size_t k = 0; k < columns_.size(); ++k) {
      if (numeric_[k])
        table.add_column(names_[k], "", std::move(numbers_[k]));
      else
        table.add_column(names_[k], "", std::move(text_[k]));
    }
  }

 private:
  std::vector<std::size_t> columns_;
  std::vector<std::string> names_;
  std::vector<std::vector<std::string>> text_;
  std::vector<std::vector<double>> numbers_;
  std::vector<bool> numeric_;
};

}  // namespace

// ---------------------------------------------------------------------------------------
// star_pulses.csv

std::shared_ptr<StarPulses> read_star_pulses(const fs::path& file, StageContext& context) {
  FastCsv csv(file);
  context.record_input_file(file);
  // t_rx_s and amplitude, then the optional columns the file has.
  std::vector<std::pair<RealColumn, std::size_t>> columns{
      {StarPulses::t_rx_s, csv.require_column(StarPulses::t_rx_s.name)},
      {StarPulses::amplitude, csv.require_column(StarPulses::amplitude.name)}};
  for (const auto& key :
       {StarPulses::sigma_t_s, StarPulses::sigma_amplitude, StarPulses::width_s, StarPulses::snr})
    if (const auto column = csv.find_column(key.name)) columns.emplace_back(key, *column);
  std::vector<std::vector<double>> values(columns.size());
  PassedOnColumns passed_on(csv, StarPulses::kind_schema());

  std::size_t unreadable = 0, rows = 0;
  while (csv.next_row()) {
    ++rows;
    const auto& fields = csv.fields();
    std::string problem;
    if (fields.size() != csv.header().size())
      problem = fmt::format("{} fields, the header has {}", fields.size(), csv.header().size());
    std::vector<double> parsed(columns.size());
    for (std::size_t c = 0; c < columns.size() && problem.empty(); ++c) {
      const auto value = number_of(fields[columns[c].second]);
      if (!value)
        problem = fmt::format("field '{}' is not a number: '{}'", columns[c].first.name,
                              fields[columns[c].second]);
      else
        parsed[c] = *value;
    }
    if (!problem.empty()) {
      if (++unreadable <= 10)
        context.warn("{}:{}: row excluded: {}", file.string(), csv.line(), problem);
      continue;
    }
    for (std::size_t c = 0; c < columns.size(); ++c) values[c].push_back(parsed[c]);
    passed_on.keep(fields);
  }
  if (unreadable > 0)
    context.warn("{}: {} of {} rows excluded (unreadable)", file.string(), unreadable, rows);

  // Row rules: order and duplicates are judged against the last good row.
  const auto& t = values[0];
  const auto& amplitude = values[1];
  std::vector<std::uint32_t> flags(t.size(), 0);
  double last_good_t = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < t.size(); ++i) {
    auto& flag = flags[i];
    if (!std::isfinite(t[i]) || !std::isfinite(amplitude[i])) flag |= star_pulse_flag::not_finite;
    for (std::size_t c = 2; c < columns.size(); ++c)
      if (!std::isfinite(values[c][i])) flag |= star_pulse_flag::not_finite;
    if (std::isfinite(amplitude[i]) && amplitude[i] <= 0) flag |= star_pulse_flag::non_positive;
    if (std::isfinite(t[i])) {
      if (t[i] == last_good_t)
        flag |= star_pulse_flag::duplicate;
      else if (t[i] < last_good_t)
        flag |= star_pulse_flag::out_of_order;
    }
    if (flag == 0) last_good_t = t[i];
  }
  std::size_t flagged = 0;
  for (auto f : flags) flagged += f != 0;
  for (const auto& bit : StarPulses::kind_schema().flags) {
    const auto count =
        std::count_if(flags.begin(), flags.end(), [&](auto f) { return (f & bit.mask) != 0; });
    if (count > 0)
      context.warn("{}: {} rows flagged and excluded: {} ({}, flag bit {})", file.string(), count,
                   bit.doc, bit.name, bit.mask);
  }
  context.info("{}: {} star pulses read, {} usable, {} flagged", file.string(), t.size(),
               t.size() - flagged, flagged);

  auto pulses = std::make_shared<StarPulses>();
  for (std::size_t c = 0; c < columns.size(); ++c)
    pulses->set(columns[c].first, std::move(values[c]));
  passed_on.add_to(*pulses);
  pulses->set_flags(std::move(flags));
  pulses->always_write_flags = true;
  pulses->metadata["source"] = file.string();
  return pulses;
}

std::shared_ptr<StarPulses> no_star_pulses() {
  auto pulses = std::make_shared<StarPulses>();
  pulses->set(StarPulses::t_rx_s, {});
  pulses->set(StarPulses::amplitude, {});
  pulses->metadata["star_data"] = "none";
  return pulses;
}

// ---------------------------------------------------------------------------------------
// truth_stars.csv

std::shared_ptr<TruthStars> read_truth_stars(const fs::path& file, StageContext& context) {
  FastCsv csv(file);
  context.record_input_file(file);
  const std::size_t bsn_column = csv.require_column(TruthStars::bsn.name);
  const std::size_t name_column = csv.require_column(TruthStars::name.name);
  const std::vector<RealColumn> real_keys{
      TruthStars::mag,       TruthStars::ra_deg,         TruthStars::de_deg,
      TruthStars::t_s,       TruthStars::t_rx_s,         TruthStars::t_rx_noisy_s,
      TruthStars::polar_deg, TruthStars::amplitude_true, TruthStars::amplitude_noisy,
      TruthStars::width_s};
  std::vector<std::size_t> real_columns;
  for (const auto& key : real_keys) real_columns.push_back(csv.require_column(key.name));
  std::vector<std::int64_t> numbers;
  std::vector<std::string> names;
  std::vector<std::vector<double>> reals(real_keys.size());
  const std::size_t expected_rows = csv.estimated_rows();
  numbers.reserve(expected_rows);
  names.reserve(expected_rows);
  for (auto& column : reals) column.reserve(expected_rows);
  PassedOnColumns passed_on(csv, TruthStars::kind_schema());

  // Truth is the simulator's own output: any bad row is an error.
  while (csv.next_row()) {
    const auto& fields = csv.fields();
    if (fields.size() != csv.header().size())
      throw DataError(fmt::format("{}:{}: {} fields, the header has {}", file.string(), csv.line(),
                                  fields.size(), csv.header().size()));
    std::int64_t number = 0;
    const auto bsn_text = fields[bsn_column];
    const auto [ptr, error] =
        std::from_chars(bsn_text.data(), bsn_text.data() + bsn_text.size(), number);
    if (error != std::errc() || ptr != bsn_text.data() + bsn_text.size() || bsn_text.empty())
      throw DataError(
          fmt::format("{}:{}: bsn is not an integer: '{}'", file.string(), csv.line(), bsn_text));
    numbers.push_back(number);
    names.emplace_back(fields[name_column]);
    for (std::size_t c = 0; c < real_keys.size(); ++c) {
      // An empty field is "no value" (NaN): the simulator leaves t_rx_noisy_s and
      // amplitude_noisy empty for the transits that are not in the pulse list.
      if (fields[real_columns[c]].empty()) {
        reals[c].push_back(NAN);
        continue;
      }
      const auto value = number_of(fields[real_columns[c]]);
      if (!value || !std::isfinite(*value))
        throw DataError(fmt::format("{}:{}: field '{}' is not a finite number: '{}'", file.string(),
                                    csv.line(), real_keys[c].name, fields[real_columns[c]]));
      reals[c].push_back(*value);
    }
    passed_on.keep(fields);
  }
  auto truth = std::make_shared<TruthStars>();
  truth->set(TruthStars::bsn, std::move(numbers));
  truth->set(TruthStars::name, std::move(names));
  for (std::size_t c = 0; c < real_keys.size(); ++c) truth->set(real_keys[c], std::move(reals[c]));
  passed_on.add_to(*truth);
  truth->metadata["source"] = file.string();
  return truth;
}

std::shared_ptr<TruthStars> no_truth_stars() {
  auto truth = std::make_shared<TruthStars>();
  truth->set(TruthStars::bsn, {});
  truth->set(TruthStars::name, {});
  for (const auto& key :
       {TruthStars::mag, TruthStars::ra_deg, TruthStars::de_deg, TruthStars::t_s,
        TruthStars::t_rx_s, TruthStars::t_rx_noisy_s, TruthStars::polar_deg,
        TruthStars::amplitude_true, TruthStars::amplitude_noisy, TruthStars::width_s})
    truth->set(key, {});
  truth->metadata["truth"] = "none";
  return truth;
}

// ---------------------------------------------------------------------------------------
// star_detector.f32

std::shared_ptr<DetectorStream> map_detector_stream(const fs::path& file,
                                                    const FlightMeta& flight,
                                                    const fs::path& flight_yaml,
                                                    StageContext& context) {
  if (!flight.star_sensor)
    throw DataError(fmt::format(
        "{}: the folder has {} but flight.yaml has no star_sensor: block (the stream needs "
        "star_sensor.sample_rate_Hz and t0_s, and detection the slit geometry)",
        flight_yaml.string(), file.filename().string()));
  const auto& sensor = *flight.star_sensor;
  if (!(sensor.sample_rate_Hz > 0))
    throw DataError(
        fmt::format("{}: star_sensor.sample_rate_Hz is missing or not positive ({}): {} needs it",
                    flight_yaml.string(), sensor.sample_rate_Hz, file.filename().string()));
  auto stream = DetectorStream::map_file(file, sensor.sample_rate_Hz, sensor.t0_s);
  context.record_input_file(file);
  if (stream->trailing_bytes() > 0)
    context.warn(
        "{}: {} trailing bytes after the last whole float32 sample ignored (the file size is "
        "not a multiple of 4: a truncated transfer?)",
        file.string(), stream->trailing_bytes());
  if (stream->non_finite_samples() > 0)
    context.warn("{}: {} NaN or inf samples: gaps, no detection straddles them", file.string(),
                 stream->non_finite_samples());
  context.info("{}: {} samples at {} Hz from t0 = {} s ({} s), memory-mapped", file.string(),
               stream->samples().size(), stream->sample_rate_Hz(), stream->t0_s(),
               static_cast<double>(stream->samples().size()) / stream->sample_rate_Hz());
  return stream;
}

}  // namespace larmor::telemetry
