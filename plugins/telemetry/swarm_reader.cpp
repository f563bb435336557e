// telemetry.swarm_csv: a Swarm magnetic product as the VirES service writes it in CSV (e.g.
// MAGx_LR_1B): Spacecraft, Timestamp (ISO 8601 UTC), Latitude and Longitude (ITRF geocentric,
// deg), Radius (m), F (nT) and B_NEC as "{N;E;C}" (nT, local geocentric North-East-Centre).
// Other columns are passed on (numbers when every field is one, else text).
//
// The same product also comes as NASA CDF. Debian packages no C or C++ library that reads CDF
// (only the Java libjcdf-java), so Larmor reads the CSV that VirES writes from the same data.
//
// Bad rows: a row whose field count differs from the header's or whose field does not parse
// is excluded (the first few are named file:line:column in the log, then a count); a row whose
// time is not after the last good row's is flagged out_of_order, one with a value out of range
// bad_value (satellite_flag); both are kept and counted.

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "larmor/csv.hpp"
#include "larmor/flight/satellite.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/sdk.hpp"

namespace larmor::telemetry {

namespace {

namespace fs = std::filesystem;

// "{N;E;C}" (VirES) or "[N, E, C]": three numbers between optional braces or brackets,
// separated by ';', ',' or blanks.
std::optional<std::array<double, 3>> parse_vector(std::string_view text) {
  std::string inner(text);
  const auto first = inner.find_first_not_of(" \t");
  const auto last = inner.find_last_not_of(" \t");
  if (first == std::string::npos) return std::nullopt;
  inner = inner.substr(first, last - first + 1);
  if (inner.size() >= 2 && ((inner.front() == '{' && inner.back() == '}') ||
                            (inner.front() == '[' && inner.back() == ']')))
    inner = inner.substr(1, inner.size() - 2);
  for (char& c : inner)
    if (c == ';' || c == ',' || c == '\t') c = ' ';
  std::array<double, 3> values{};
  std::size_t count = 0, position = 0;
  while (position < inner.size()) {
    const auto begin = inner.find_first_not_of(' ', position);
    if (begin == std::string::npos) break;
    const auto end = std::min(inner.find(' ', begin), inner.size());
    if (count == 3) return std::nullopt;
    const auto value = parse_csv_double(inner.substr(begin, end - begin));
    if (!value) return std::nullopt;
    values[count++] = *value;
    position = end;
  }
  if (count != 3) return std::nullopt;
  return values;
}

// True for a NASA CDF file: its first four bytes are the magic number of CDF 3 (CD F3 00 01),
// of CDF 2.6 to 2.7 (CD F2 60 02) or of CDF 2.5 and earlier (00 00 FF FF).
bool is_cdf_file(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  unsigned char magic[4] = {};
  if (!in.read(reinterpret_cast<char*>(magic), 4)) return false;
  const auto is = [&](unsigned char a, unsigned char b, unsigned char c, unsigned char d) {
    return magic[0] == a && magic[1] == b && magic[2] == c && magic[3] == d;
  };
  return is(0xCD, 0xF3, 0x00, 0x01) || is(0xCD, 0xF2, 0x60, 0x02) || is(0x00, 0x00, 0xFF, 0xFF);
}

// VirES and pandas write the instant as "2016-01-01T00:28:00Z", "2016-01-01 00:28:00" or with
// "+00:00": all UTC. The ISO form parse_utc_iso8601 takes has the T and at most a Z.
std::string iso_utc(std::string text) {
  if (text.size() > 10 && text[10] == ' ') text[10] = 'T';
  for (const std::string_view utc_offset : {"+00:00", "+0000"})
    if (text.size() > utc_offset.size() && text.ends_with(utc_offset))
      text.resize(text.size() - utc_offset.size());
  return text;
}

}  // namespace

class SwarmCsv final : public Stage {
 public:
  Output<SatelliteTrack> track{this, "track",
                               "the samples: t_utc, t_s, geocentric position, F, B_N, B_E, B_C "
                               "(NEC), flag; metadata epoch_utc, spacecraft, source"};

  Param<Path> path{this,
                   {.name = "path",
                    .doc = "VirES CSV of a Swarm magnetic product (Timestamp, Latitude, "
                           "Longitude, Radius, F, B_NEC as {N;E;C})"}};
  Param<std::int64_t> named_bad_rows{this,
                                     {.name = "named_bad_rows",
                                      .doc = "excluded rows named one by one in the log; the rest "
                                             "are counted",
                                      .default_value = 5,
                                      .min = 0.0}};

  void run(StageContext& context) override {
    const fs::path file = path().value;
    if (!fs::is_regular_file(file))
      throw DataError(fmt::format(
          "{}: no such file (expected a VirES CSV: Timestamp, Latitude, Longitude, Radius, F, "
          "B_NEC)",
          file.string()));
    if (is_cdf_file(file))
      throw DataError(fmt::format(
          "{}: a NASA CDF file; Debian has no library that reads CDF, so give the CSV that VirES "
          "writes of the same product (Timestamp, Latitude, Longitude, Radius, F, B_NEC)",
          file.string()));
    context.record_input_file(file);
    const CsvDocument csv = read_csv(file);
    const std::size_t time_column = csv.require_column("Timestamp");
    const std::size_t lat_column = csv.require_column("Latitude");
    const std::size_t lon_column = csv.require_column("Longitude");
    const std::size_t radius_column = csv.require_column("Radius");
    const std::size_t F_column = csv.require_column("F");
    const std::size_t B_column = csv.require_column("B_NEC");
    const auto spacecraft_column = csv.find_column("Spacecraft");
    const std::vector<std::size_t> read_columns{time_column,   lat_column, lon_column,
                                                radius_column, F_column,   B_column};
    std::vector<std::size_t> passed_on;
    for (std::size_t i = 0; i < csv.header.size(); ++i)
      if (std::find(read_columns.begin(), read_columns.end(), i) == read_columns.end() &&
          i != spacecraft_column)
        passed_on.push_back(i);

    // Rows that parse, in file order.
    struct Sample {
      geo::JulianDate utc;
      double lat, lon, radius, F;
      std::array<double, 3> B;
      const CsvRow* row;
    };
    std::vector<Sample> samples;
    std::size_t excluded = 0;
    std::string spacecraft;
    bool several_spacecraft = false;
    auto exclude = [&](const CsvRow& row, const std::string& why) {
      if (excluded < static_cast<std::size_t>(named_bad_rows()))
        context.warn("{}:{}: {}; row excluded", file.string(), row.line, why);
      ++excluded;
    };
    for (const auto& row : csv.rows) {
      if (row.fields.size() != csv.header.size()) {
        exclude(row,
                fmt::format("{} fields, the header has {}", row.fields.size(), csv.header.size()));
        continue;
      }
      Sample sample{};
      sample.row = &row;
      try {
        sample.utc = geo::parse_utc_iso8601(iso_utc(row.fields[time_column]));
      } catch (const std::invalid_argument& error) {
        exclude(row, fmt::format("Timestamp: {}", error.what()));
        continue;
      }
      const std::pair<std::size_t, double*> numbers[] = {{lat_column, &sample.lat},
                                                         {lon_column, &sample.lon},
                                                         {radius_column, &sample.radius},
                                                         {F_column, &sample.F}};
      bool readable = true;
      for (const auto& [column, value] : numbers) {
        const auto parsed = parse_csv_double(row.fields[column]);
        if (!parsed) {
          exclude(row, fmt::format("{}: '{}' is not a finite number", csv.header[column],
                                   row.fields[column]));
          readable = false;
          break;
        }
        *value = *parsed;
      }
      if (!readable) continue;
      const auto B = parse_vector(row.fields[B_column]);
      if (!B) {
        exclude(row, fmt::format("B_NEC: '{}' is not three finite numbers {{N;E;C}}",
                                 row.fields[B_column]));
        continue;
      }
      sample.B = *B;
      if (spacecraft_column) {
        const auto& name = row.fields[*spacecraft_column];
        if (spacecraft.empty()) spacecraft = name;
        several_spacecraft = several_spacecraft || name != spacecraft;
      }
      samples.push_back(sample);
    }
    if (excluded > 0)
      context.warn("{}: {} of {} rows excluded (unreadable)", file.string(), excluded,
                   csv.rows.size());
    if (samples.empty())
      throw DataError(
          fmt::format("{}: no readable sample ({} rows)", file.string(), csv.rows.size()));
    if (several_spacecraft)
      context.warn(
          "{}: the Spacecraft column names more than one spacecraft; they are read as "
          "one track",
          file.string());

    // Times on the SI scale from the first sample, so a leap second counts.
    const geo::FlightClock clock(samples.front().utc);
    auto table = std::make_shared<SatelliteTrack>();
    const std::size_t n = samples.size();
    std::vector<std::string> t_utc(n);
    std::vector<double> t(n), lat(n), lon(n), radius(n), F(n), B_N(n), B_E(n), B_C(n);
    std::vector<std::uint32_t> flags(n, 0);
    std::size_t out_of_order = 0, bad_values = 0;
    double last_good_t = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n; ++i) {
      const auto& s = samples[i];
      t_utc[i] = geo::format_utc_iso8601(s.utc, 3);
      // To the microsecond: the two-part Julian dates leave 1e-13 s of noise in a difference.
      t[i] = std::round(clock.flight_time(s.utc) * 1e6) / 1e6;
      lat[i] = s.lat;
      lon[i] = s.lon;
      radius[i] = s.radius;
      F[i] = s.F;
      B_N[i] = s.B[0];
      B_E[i] = s.B[1];
      B_C[i] = s.B[2];
      if (std::abs(s.lat) > 90.0 || s.radius <= 0.0 || s.F <= 0.0) {
        flags[i] |= satellite_flag::bad_value;
        ++bad_values;
      }
      if (!(t[i] > last_good_t)) {
        flags[i] |= satellite_flag::out_of_order;
        ++out_of_order;
      }
      if (flags[i] == 0) last_good_t = t[i];
    }
    if (out_of_order > 0)
      context.warn("{}: {} samples flagged out_of_order (time not after the last good sample)",
                   file.string(), out_of_order);
    if (bad_values > 0)
      context.warn("{}: {} samples flagged bad_value (|latitude| > 90 deg, radius <= 0 or F <= 0)",
                   file.string(), bad_values);

    table->set(SatelliteTrack::t_utc, std::move(t_utc));
    table->set(SatelliteTrack::t_s, std::move(t));
    table->set(SatelliteTrack::lat_gc_deg, std::move(lat));
    table->set(SatelliteTrack::lon_deg, std::move(lon));
    table->set(SatelliteTrack::radius_m, std::move(radius));
    table->set(SatelliteTrack::F_nT, std::move(F));
    table->set(SatelliteTrack::B_N_nT, std::move(B_N));
    table->set(SatelliteTrack::B_E_nT, std::move(B_E));
    table->set(SatelliteTrack::B_C_nT, std::move(B_C));
    for (const std::size_t column : passed_on) {
      std::vector<double> numbers;
      std::vector<std::string> texts;
      bool all_numbers = true;
      for (const auto& s : samples) {
        const auto& field = s.row->fields[column];
        texts.push_back(field);
        const auto value = parse_csv_double(field);
        all_numbers = all_numbers && value.has_value();
        numbers.push_back(value.value_or(0.0));
      }
      if (all_numbers)
        table->add_column(csv.header[column], "", std::move(numbers));
      else
        table->add_column(csv.header[column], "", std::move(texts));
    }
    table->set_flags(std::move(flags));
    table->always_write_flags = true;
    table->metadata["epoch_utc"] = table->value(SatelliteTrack::t_utc);
    table->metadata["source"] = file.string();
    if (!spacecraft.empty()) table->metadata["spacecraft"] = spacecraft;
    context.info("{}: {} samples, {} to {}{}", file.string(), n,
                 table->value(SatelliteTrack::t_utc), table->value(SatelliteTrack::t_utc, n - 1),
                 spacecraft.empty() ? "" : fmt::format(", Swarm {}", spacecraft));
    track.put(std::move(table));
  }
};

}  // namespace larmor::telemetry

LARMOR_STAGE(larmor::telemetry::SwarmCsv,
             "telemetry.swarm_csv",
             "A Swarm magnetic product's samples from its VirES CSV (B_NEC as {N;E;C})");
