// fluxgate.raw_counts, fluxgate.orbit, fluxgate.mission_attitude: the three ELFIN CSV files.
//
// Why CSV and not CDF: the mission's files are CDF 3, and Debian 12 has no C or C++ CDF
// library (only the Java reader libjcdf-java); the CSVs hold the same values (README.md).
//
// Every reader turns the `time_utc` stamps into `t_s`, SI seconds since `epoch_utc` (by default
// 00:00:00 UTC of the first row's day), through the SDK's FlightClock, and puts the epoch in the
// table's metadata. A missing column or file is a DataError naming file:line:column. A row with
// a missing or non-numeric field, or a time stamp not after the previous good row's, is kept
// with its flag set (its numbers NaN), excluded by every later stage, and counted in the log
// with the first few named file:line:field.
#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "larmor/csv.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/sdk.hpp"
#include "products.hpp"

namespace larmor_fluxgate {
namespace {

using larmor::Param;
using larmor::Path;

struct ReaderParams : larmor::ParamGroup {
  using ParamGroup::ParamGroup;
  Param<Path> path{owner(), {.name = "path", .doc = "the CSV file"}};
  Param<std::string> epoch_utc{
      owner(),
      {.name = "epoch_utc",
       .doc = "origin of t_s (ISO 8601 UTC); default 00:00:00 UTC of the first row's day. "
              "Tables joined by later stages must share it",
       .optional = true}};
};

constexpr double not_a_number = std::numeric_limits<double>::quiet_NaN();
constexpr int rows_named_in_log = 5;

// The columns a reader wants from a file: real ones and at most a few integer ones.
struct FileColumns {
  std::vector<RealColumn> reals;
  std::vector<IntegerColumn> integers;
};

std::shared_ptr<larmor::Table> read_timed_csv(const ReaderParams& params,
                                              const larmor::Schema& schema,
                                              const FileColumns& wanted,
                                              larmor::StageContext& context) {
  const auto& file = params.path().value;
  const auto csv = larmor::read_csv(file);
  context.record_input_file(file);
  const std::size_t time_column = csv.require_column(std::string(time_utc.name));
  std::vector<std::size_t> real_columns, integer_columns;
  for (const auto& key : wanted.reals)
    real_columns.push_back(csv.require_column(std::string(key.name)));
  for (const auto& key : wanted.integers)
    integer_columns.push_back(csv.require_column(std::string(key.name)));
  if (csv.rows.empty())
    throw larmor::DataError(fmt::format("{}: no data rows after the header", file.string()));

  std::string epoch = params.epoch_utc.get().value_or("");
  if (epoch.empty()) {
    const auto& first = csv.rows.front().fields;
    if (first.size() <= time_column || first[time_column].size() < 10)
      throw larmor::DataError(fmt::format("{}:{}: time_utc: no date to take the epoch from",
                                          file.string(), csv.rows.front().line));
    epoch = first[time_column].substr(0, 10) + "T00:00:00";
  }
  std::optional<larmor::geo::FlightClock> clock;
  try {
    clock.emplace(epoch);
  } catch (const std::invalid_argument& error) {
    throw larmor::DataError(fmt::format("epoch_utc '{}': {}", epoch, error.what()));
  }

  const std::size_t n = csv.rows.size();
  std::vector<double> times(n, not_a_number);
  std::vector<std::string> stamps(n);
  std::vector<std::vector<double>> reals(wanted.reals.size(), std::vector<double>(n, not_a_number));
  std::vector<std::vector<std::int64_t>> integers(wanted.integers.size(),
                                                  std::vector<std::int64_t>(n, -1));
  std::vector<std::uint32_t> flags(n, 0);
  int bad_rows = 0, disordered_rows = 0;
  double last_good_time = -std::numeric_limits<double>::infinity();
  auto report = [&](int count, const std::string& what) {
    if (count <= rows_named_in_log) context.warn("{}", what);
  };
  for (std::size_t r = 0; r < n; ++r) {
    const auto& row = csv.rows[r];
    auto field = [&](std::size_t column) -> const std::string* {
      return column < row.fields.size() ? &row.fields[column] : nullptr;
    };
    std::string problem;
    if (row.fields.size() != csv.header.size())
      problem = fmt::format("{} fields, the header has {}", row.fields.size(), csv.header.size());
    double time = not_a_number;
    if (problem.empty()) {
      stamps[r] = *field(time_column);
      try {
        time = clock->flight_time(larmor::geo::parse_utc_iso8601(stamps[r]));
      } catch (const std::invalid_argument& error) {
        problem = fmt::format("time_utc: {}", error.what());
      }
    }
    for (std::size_t c = 0; problem.empty() && c < real_columns.size(); ++c) {
      const auto value = larmor::parse_csv_double(*field(real_columns[c]));
      if (!value)
        problem = fmt::format("{}: not a finite number: '{}'", wanted.reals[c].name,
                              *field(real_columns[c]));
      else
        reals[c][r] = *value;
    }
    for (std::size_t c = 0; problem.empty() && c < integer_columns.size(); ++c) {
      const auto value = larmor::parse_csv_integer(*field(integer_columns[c]));
      if (!value)
        problem = fmt::format("{}: not an integer: '{}'", wanted.integers[c].name,
                              *field(integer_columns[c]));
      else
        integers[c][r] = *value;
    }
    if (!problem.empty()) {
      flags[r] |= bad_row_flag.mask;
      for (auto& column : reals) column[r] = not_a_number;
      report(++bad_rows, fmt::format("{}:{}: {}; row flagged bad_row and excluded", file.string(),
                                     row.line, problem));
      continue;
    }
    if (!(time > last_good_time)) {
      flags[r] |= time_order_flag.mask;
      report(++disordered_rows,
             fmt::format("{}:{}: time_utc {} is not after the previous good row's; row flagged "
                         "not_increasing and excluded",
                         file.string(), row.line, stamps[r]));
      time = not_a_number;
    } else {
      last_good_time = time;
    }
    times[r] = time;
  }

  auto table = std::make_shared<larmor::Table>(schema);
  table->set(t_s, std::move(times));
  table->set(time_utc, std::move(stamps));
  for (std::size_t c = 0; c < wanted.reals.size(); ++c)
    table->set(wanted.reals[c], std::move(reals[c]));
  for (std::size_t c = 0; c < wanted.integers.size(); ++c)
    table->set(wanted.integers[c], std::move(integers[c]));
  table->set_flags(std::move(flags));
  table->metadata["epoch_utc"] = epoch;
  table->metadata["source"] = file.string();
  context.info("{}: {} rows, {} flagged bad_row, {} flagged not_increasing (excluded); t_s from {}",
               file.string(), n, bad_rows, disordered_rows, epoch);
  return table;
}

class RawCounts final : public larmor::Stage {
 public:
  ReaderParams file{this};
  larmor::Output<larmor::Table> counts{this, "counts", "raw counts of the three sensor axes",
                                       raw_counts_schema};
  void run(larmor::StageContext& context) override {
    counts.put(
        read_timed_csv(file, raw_counts_schema, {.reals = {bx_raw, by_raw, bz_raw}}, context));
  }
};

class Orbit final : public larmor::Stage {
 public:
  ReaderParams file{this};
  larmor::Output<larmor::Table> orbit{this, "orbit", "GEI position and velocity, sunlit flag",
                                      orbit_schema};
  void run(larmor::StageContext& context) override {
    orbit.put(read_timed_csv(file, orbit_schema,
                             {.reals = {pos_gei_x_km, pos_gei_y_km, pos_gei_z_km, vel_gei_x_kms,
                                        vel_gei_y_kms, vel_gei_z_kms},
                              .integers = {sun_flag}},
                             context));
  }
};

class MissionAttitude final : public larmor::Stage {
 public:
  ReaderParams file{this};
  larmor::Output<larmor::Table> attitude{
      this, "attitude", "the mission's spin axis in GEI, for checking only", attitude_schema};
  void run(larmor::StageContext& context) override {
    attitude.put(
        read_timed_csv(file, attitude_schema,
                       {.reals = {spin_axis_gei_x, spin_axis_gei_y, spin_axis_gei_z,
                                  att_uncertainty_deg, spin_orbnorm_angle_deg, spin_sun_angle_deg}},
                       context));
  }
};

}  // namespace

LARMOR_STAGE(RawCounts,
             "fluxgate.raw_counts",
             "raw fluxgate counts (time_utc, bx_raw, by_raw, bz_raw) from a CSV file");
LARMOR_STAGE(Orbit,
             "fluxgate.orbit",
             "the GEI orbit (time_utc, pos_gei_*_km, vel_gei_*_kms, sun_flag) from a CSV file");
LARMOR_STAGE(MissionAttitude,
             "fluxgate.mission_attitude",
             "the mission's spin-axis solution from a CSV file (for checking, never for the fit)");

}  // namespace larmor_fluxgate
