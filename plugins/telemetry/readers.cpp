#include "readers.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>

namespace larmor::telemetry {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------
// flight.yaml

namespace {

class YamlFields {
 public:
  explicit YamlFields(fs::path file) : file_(std::move(file)) {}

  [[nodiscard]] std::string where(const YAML::Node& node) const {
    const auto mark = node.Mark();
    return mark.line < 0 ? file_.string()
                         : fmt::format("{}:{}:{}", file_.string(), mark.line + 1, mark.column + 1);
  }

  YAML::Node child(const YAML::Node& map,
                   const std::string& key,
                   const std::string& path,
                   bool required) const {
    YAML::Node node = map[key];
    if (!node && required)
      throw DataError(fmt::format("{}: missing required field '{}'", where(map), path + key));
    return node;
  }

  double number(const YAML::Node& map,
                const std::string& key,
                const std::string& path,
                std::optional<double> fallback = std::nullopt) const {
    const auto node = child(map, key, path, !fallback.has_value());
    if (!node) return *fallback;
    if (node.IsScalar())
      if (auto value = parse_csv_double(node.Scalar())) return *value;
    throw DataError(fmt::format("{}: field '{}' must be a number, got '{}'", where(node),
                                path + key, node.IsScalar() ? node.Scalar() : "a map or list"));
  }

  std::string text(const YAML::Node& map, const std::string& key, const std::string& path) const {
    const auto node = child(map, key, path, true);
    if (!node.IsScalar())
      throw DataError(
          fmt::format("{}: field '{}' must be a single value", where(node), path + key));
    return node.Scalar();
  }

  YAML::Node block(const YAML::Node& map,
                   const std::string& key,
                   const std::string& path,
                   bool required) const {
    const auto node = child(map, key, path, required);
    if (node && !node.IsMap())
      throw DataError(fmt::format("{}: '{}' must be a map", where(node), path + key));
    return node;
  }

 private:
  fs::path file_;
};

}  // namespace

std::shared_ptr<FlightMeta> read_flight_yaml(const fs::path& file) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    throw DataError(fmt::format("{}: cannot open flight metadata file", file.string()));
  } catch (const YAML::ParserException& e) {
    throw DataError(fmt::format("{}:{}:{}: YAML syntax: {}", file.string(), e.mark.line + 1,
                                e.mark.column + 1, e.msg));
  }
  const YamlFields fields(file);
  if (!root.IsMap())
    throw DataError(fmt::format("{}: expected a map of flight metadata", file.string()));

  auto meta = std::make_shared<FlightMeta>();
  meta->name = fields.text(root, "name", "");
  meta->launch_utc = fields.text(root, "launch_utc", "");
  const auto station = fields.block(root, "station", "", true);
  meta->station = {fields.number(station, "lat_deg", "station."),
                   fields.number(station, "lon_deg", "station."),
                   fields.number(station, "height_m", "station.", 0.0)};
  if (std::abs(meta->station.lat_deg) > 90)
    throw DataError(fmt::format("{}: station.lat_deg must be within -90..90 deg, got {}",
                                fields.where(station["lat_deg"]), meta->station.lat_deg));

  if (const auto mag = fields.block(root, "magnetometer", "", false)) {
    FlightMeta::Magnetometer m;
    m.K_Hz_per_nT = fields.number(mag, "K_Hz_per_nT", "magnetometer.");
    m.f_R_Hz = fields.number(mag, "f_R_Hz", "magnetometer.");
    if (mag["f_ref_Hz"]) m.f_ref_Hz = fields.number(mag, "f_ref_Hz", "magnetometer.");
    const auto bias = fields.block(mag, "bias", "magnetometer.", true);
    const std::string path = "magnetometer.bias.";
    m.bias = {fields.number(bias, "B0_nT", path), fields.number(bias, "gamma_deg", path),
              fields.number(bias, "psi0_deg", path), fields.number(bias, "sigma_B0_nT", path, 0.0),
              fields.number(bias, "sigma_gamma_deg", path, 0.0)};
    if (m.K_Hz_per_nT <= 0 || m.f_R_Hz <= 0)
      throw DataError(fmt::format("{}: magnetometer.K_Hz_per_nT and f_R_Hz must be positive",
                                  fields.where(mag)));
    meta->magnetometer = m;
  }
  if (const auto star = fields.block(root, "star_sensor", "", false)) {
    const std::string path = "star_sensor.";
    meta->star_sensor =
        FlightMeta::StarSensor{fields.number(star, "eta_deg", path),
                               fields.number(star, "fov_deg", path),
                               fields.number(star, "slit_width_deg", path),
                               fields.number(star, "sample_rate_Hz", path, 0.0),
                               fields.number(star, "t0_s", path, 0.0),
                               fields.number(star, "limiting_magnitude", path, 99.0)};
  }
  return meta;
}

// ---------------------------------------------------------------------------------------
// Shared CSV row handling

namespace {

struct ColumnPlan {
  std::vector<std::size_t> required;     // indices of the required columns, in order
  std::vector<std::size_t> passthrough;  // every other column
};

ColumnPlan plan_columns(const CsvDocument& doc, const std::vector<std::string>& required) {
  ColumnPlan plan;
  for (const auto& name : required) plan.required.push_back(doc.require_column(name));
  for (std::size_t i = 0; i < doc.header.size(); ++i)
    if (std::find(plan.required.begin(), plan.required.end(), i) == plan.required.end())
      plan.passthrough.push_back(i);
  return plan;
}

// Reports each excluded row (the first few in full) and the total.
class Exclusions {
 public:
  Exclusions(StageContext& context, const fs::path& file) : context_(context), file_(file) {}
  void add(std::size_t line, const std::string& why) {
    if (++count_ <= 10) context_.warn("{}:{}: row excluded: {}", file_.string(), line, why);
  }
  void summarise(std::size_t rows) const {
    if (count_ > 0)
      context_.warn("{}: {} of {} rows excluded (unreadable)", file_.string(), count_, rows);
  }

 private:
  StageContext& context_;
  fs::path file_;
  std::size_t count_ = 0;
};

}  // namespace

// ---------------------------------------------------------------------------------------
// trajectory.csv

std::shared_ptr<Trajectory> read_trajectory(const fs::path& file, StageContext& context) {
  const auto doc = read_csv(file);
  context.record_input_file(file);
  const std::vector<std::string> names{"t_s", "lat_deg", "lon_deg", "height_m"};
  const auto plan = plan_columns(doc, names);
  std::vector<std::vector<double>> values(doc.header.size());
  Exclusions excluded(context, file);
  double last_t = -INFINITY;
  for (const auto& row : doc.rows) {
    if (row.fields.size() != doc.header.size()) {
      excluded.add(row.line, fmt::format("{} fields, the header has {}", row.fields.size(),
                                         doc.header.size()));
      continue;
    }
    std::vector<double> parsed(doc.header.size());
    std::string problem;
    for (std::size_t c = 0; c < doc.header.size() && problem.empty(); ++c) {
      if (auto v = parse_csv_double(row.fields[c]))
        parsed[c] = *v;
      else
        problem = fmt::format("field '{}' is not a number: '{}'", doc.header[c], row.fields[c]);
    }
    if (problem.empty() && parsed[plan.required[0]] <= last_t)
      problem = fmt::format("t_s = {} does not increase", parsed[plan.required[0]]);
    if (problem.empty() && std::abs(parsed[plan.required[1]]) > 90)
      problem = fmt::format("lat_deg = {} is outside -90..90", parsed[plan.required[1]]);
    if (!problem.empty()) {
      excluded.add(row.line, problem);
      continue;
    }
    last_t = parsed[plan.required[0]];
    for (std::size_t c = 0; c < parsed.size(); ++c) values[c].push_back(parsed[c]);
  }
  excluded.summarise(doc.rows.size());
  if (values[plan.required[0]].size() < 2)
    throw DataError(fmt::format("{}: fewer than two usable trajectory rows", file.string()));

  auto trajectory = std::make_shared<Trajectory>();
  const std::vector<std::string> units{"s", "deg", "deg", "m"};
  for (std::size_t i = 0; i < names.size(); ++i)
    trajectory->add_column(names[i], units[i], std::move(values[plan.required[i]]));
  for (auto c : plan.passthrough) trajectory->add_column(doc.header[c], "", std::move(values[c]));
  trajectory->metadata["source"] = file.string();
  return trajectory;
}

// ---------------------------------------------------------------------------------------
// truth_spins.csv

namespace {

// The unit a column name carries after its last underscore ("t_mid_s" -> "s").
std::string unit_of(const std::string& name) {
  const auto underscore = name.rfind('_');
  if (underscore == std::string::npos) return {};
  const auto suffix = name.substr(underscore + 1);
  for (const char* unit : {"s", "nT", "deg", "m", "Hz"})
    if (suffix == unit) return suffix;
  return {};
}

}  // namespace

std::shared_ptr<Table> read_truth_spins(const fs::path& file, StageContext& context) {
  const auto doc = read_csv(file);
  context.record_input_file(file);
  for (const auto* required : {"spin", "t_mid_s", "Bg_mid_nT", "theta_mid_deg"})
    (void)doc.require_column(required);
  const auto spin_column = *doc.find_column("spin");
  std::vector<std::vector<double>> values(doc.header.size());
  std::vector<std::int64_t> spins;
  for (const auto& row : doc.rows) {
    if (row.fields.size() != doc.header.size())
      throw DataError(fmt::format("{}:{}: {} fields, the header has {}", file.string(), row.line,
                                  row.fields.size(), doc.header.size()));
    for (std::size_t c = 0; c < doc.header.size(); ++c) {
      if (c == spin_column) {
        const auto spin = parse_csv_integer(row.fields[c]);
        if (!spin)
          throw DataError(fmt::format("{}:{}: spin must be an integer, got '{}'", file.string(),
                                      row.line, row.fields[c]));
        spins.push_back(*spin);
        continue;
      }
      const auto value = parse_csv_double(row.fields[c]);
      if (!value)
        throw DataError(fmt::format("{}:{}: field '{}' is not a number: '{}'", file.string(),
                                    row.line, doc.header[c], row.fields[c]));
      values[c].push_back(*value);
    }
  }
  auto truth = std::make_shared<Table>();
  truth->add_column("spin", "", std::move(spins));
  for (std::size_t c = 0; c < doc.header.size(); ++c)
    if (c != spin_column)
      truth->add_column(doc.header[c], unit_of(doc.header[c]), std::move(values[c]));
  truth->metadata["source"] = file.string();
  return truth;
}

// ---------------------------------------------------------------------------------------
// magnetometer_spins.csv

std::size_t flag_running_median_outliers(std::span<const double> position,
                                         std::span<const double> values,
                                         std::vector<std::uint32_t>& flags,
                                         std::uint32_t bit,
                                         const OutlierRule& rule) {
  std::vector<std::size_t> good;
  for (std::size_t i = 0; i < values.size(); ++i)
    if (flags[i] == 0) good.push_back(i);
  const auto half = static_cast<std::size_t>(std::max<std::int64_t>(1, rule.window_spins / 2));
  if (good.size() < 2 * half + 1) return 0;

  auto median = [](std::vector<double>& v) {
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    if (v.size() % 2 == 1) return *mid;
    return 0.5 * (*mid + *std::max_element(v.begin(), mid));
  };
  // Each row is compared with the running median of its neighbours taken along their own
  // trend: the median line (Theil-Sen) through the neighbours, so the slow drift of the spin
  // period and the field, and the sliding window at the ends and at dropouts, do not count
  // as departures. One bad neighbour cannot move either median.
  std::vector<double> residual(good.size());
  std::vector<double> slopes, offsets;
  std::vector<std::size_t> window;
  for (std::size_t k = 0; k < good.size(); ++k) {
    const std::size_t start = std::min(k >= half ? k - half : 0, good.size() - 2 * half - 1);
    window.clear();
    for (std::size_t j = start; j < start + 2 * half + 1; ++j)
      if (j != k) window.push_back(good[j]);
    slopes.clear();
    for (std::size_t a = 0; a < window.size(); ++a)
      for (std::size_t b = a + 1; b < window.size(); ++b)
        slopes.push_back((values[window[b]] - values[window[a]]) /
                         (position[window[b]] - position[window[a]]));
    const double slope = median(slopes);
    offsets.clear();
    for (auto j : window) offsets.push_back(values[j] - slope * (position[j] - position[good[k]]));
    residual[k] = values[good[k]] - median(offsets);
  }
  std::vector<double> absolute(residual.size());
  std::transform(residual.begin(), residual.end(), absolute.begin(),
                 [](double r) { return std::abs(r); });
  const double scale = std::max(1.4826 * median(absolute), rule.minimum_mad_counts);
  std::size_t flagged = 0;
  for (std::size_t k = 0; k < good.size(); ++k)
    if (std::abs(residual[k]) > rule.threshold_mad * scale) {
      flags[good[k]] |= bit;
      ++flagged;
    }
  return flagged;
}

std::shared_ptr<SpinCounts> read_spin_counts(const fs::path& file,
                                             double f_R_Hz,
                                             double K_Hz_per_nT,
                                             const OutlierRule& rule,
                                             StageContext& context) {
  const auto doc = read_csv(file);
  context.record_input_file(file);
  const std::vector<std::string> names{"spin", "t1_rx_s", "R1", "R2", "C1", "C2"};
  const auto plan = plan_columns(doc, names);
  const auto quality_column = doc.find_column("quality");
  Exclusions excluded(context, file);

  std::vector<std::int64_t> spin, R1, R2, C1, C2;
  std::vector<double> t1;
  std::vector<std::vector<std::string>> passthrough(plan.passthrough.size());
  std::vector<std::uint32_t> flags;
  for (const auto& row : doc.rows) {
    if (row.fields.size() != doc.header.size()) {
      excluded.add(row.line, fmt::format("{} fields, the header has {}", row.fields.size(),
                                         doc.header.size()));
      continue;
    }
    std::array<std::int64_t, 6> integer{};
    std::optional<double> time = parse_csv_double(row.fields[plan.required[1]]);
    std::string problem =
        time ? "" : fmt::format("t1_rx_s is not a number: '{}'", row.fields[plan.required[1]]);
    for (std::size_t i : {0, 2, 3, 4, 5}) {
      if (!problem.empty()) break;
      if (auto v = parse_csv_integer(row.fields[plan.required[i]]))
        integer[i] = *v;
      else
        problem = fmt::format("{} is not an integer: '{}'", names[i], row.fields[plan.required[i]]);
    }
    if (!problem.empty()) {
      excluded.add(row.line, problem);
      continue;
    }
    std::uint32_t flag = 0;
    if (quality_column) {
      const auto q = parse_csv_integer(row.fields[*quality_column]);
      if (!q || *q != 0) flag |= spin_flag::ground_quality;
    }
    spin.push_back(integer[0]);
    t1.push_back(*time);
    R1.push_back(integer[2]);
    R2.push_back(integer[3]);
    C1.push_back(integer[4]);
    C2.push_back(integer[5]);
    for (std::size_t p = 0; p < plan.passthrough.size(); ++p)
      passthrough[p].push_back(row.fields[plan.passthrough[p]]);
    flags.push_back(flag);
  }
  excluded.summarise(doc.rows.size());

  // Row rules of formats.md. Order and duplicates are judged against the last good row.
  const std::size_t n = spin.size();
  std::optional<std::size_t> last_good;
  for (std::size_t i = 0; i < n; ++i) {
    auto& flag = flags[i];
    if (R1[i] < 0 || R2[i] < 0 || C1[i] < 0 || C2[i] < 0 || spin[i] < 0 || t1[i] < 0)
      flag |= spin_flag::negative;
    const double period_s = static_cast<double>(R1[i] + R2[i]) / f_R_Hz;
    if (!(period_s >= 0.05 && period_s <= 10)) flag |= spin_flag::period_range;
    const double field_nT =
        period_s > 0 ? static_cast<double>(C1[i] + C2[i]) / period_s / K_Hz_per_nT : 0;
    if (!(field_nT >= 1e3 && field_nT <= 1e5)) flag |= spin_flag::field_range;
    if (last_good) {
      if (spin[i] == spin[*last_good])
        flag |= spin_flag::duplicate;
      else if (spin[i] < spin[*last_good] || t1[i] <= t1[*last_good])
        flag |= spin_flag::out_of_order;
    }
    if (flag == 0) last_good = i;
  }
  std::vector<double> cycles(n), oscillator(n), spin_number(n);
  for (std::size_t i = 0; i < n; ++i) {
    spin_number[i] = static_cast<double>(spin[i]);
    cycles[i] = static_cast<double>(C1[i] + C2[i]);
    oscillator[i] = static_cast<double>(R1[i] + R2[i]);
  }
  // Judge both sums against the same set of good rows.
  auto outlier_flags = flags;
  flag_running_median_outliers(spin_number, cycles, outlier_flags, spin_flag::count_outlier, rule);
  flag_running_median_outliers(spin_number, oscillator, outlier_flags, spin_flag::count_outlier,
                               rule);
  flags = outlier_flags;

  struct Reason {
    std::uint32_t bit;
    const char* text;
  };
  const Reason reasons[] = {{spin_flag::ground_quality, "ground-station quality flag"},
                            {spin_flag::out_of_order, "out of order"},
                            {spin_flag::duplicate, "duplicated spin"},
                            {spin_flag::negative, "negative value"},
                            {spin_flag::period_range, "period outside 0.05-10 s"},
                            {spin_flag::field_range, "field outside 1,000-100,000 nT"},
                            {spin_flag::count_outlier, "count off its running median"}};
  std::size_t total = 0;
  for (auto f : flags) total += f != 0;
  for (const auto& reason : reasons) {
    const auto count =
        std::count_if(flags.begin(), flags.end(), [&](auto f) { return (f & reason.bit) != 0; });
    if (count > 0)
      context.warn("{}: {} rows flagged and excluded: {} (flag bit {})", file.string(), count,
                   reason.text, reason.bit);
  }
  context.info("{}: {} spins read, {} usable, {} flagged", file.string(), n, n - total, total);

  auto counts = std::make_shared<SpinCounts>();
  counts->add_column("spin", "", std::move(spin));
  counts->add_column("t1_rx_s", "s", std::move(t1));
  counts->add_column("R1", "", std::move(R1));
  counts->add_column("R2", "", std::move(R2));
  counts->add_column("C1", "", std::move(C1));
  counts->add_column("C2", "", std::move(C2));
  for (std::size_t p = 0; p < plan.passthrough.size(); ++p)
    counts->add_column(doc.header[plan.passthrough[p]], "", std::move(passthrough[p]));
  counts->set_flags(std::move(flags));
  counts->always_write_flags = true;
  counts->metadata["source"] = file.string();
  return counts;
}

}  // namespace larmor::telemetry
