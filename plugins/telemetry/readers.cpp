#include "readers.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "yaml_file.hpp"

namespace larmor::telemetry {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------
// flight.yaml

namespace {

class YamlFields : public plugin_support::YamlFile {
 public:
  using YamlFile::YamlFile;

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
};

// flight.yaml's star_camera: block (README "Star camera: formats"). Every value is checked
// here, so a stage can trust the block: q_body_from_camera a finite non-zero quaternion
// (normalised), the focal length and pixel size both or neither and positive, a field of view
// or a search range within 0-180 deg.
FlightMeta::StarCamera read_star_camera_block(const YamlFields& fields, const YAML::Node& block) {
  const std::string path = "star_camera.";
  FlightMeta::StarCamera camera;
  const auto q = fields.child(block, "q_body_from_camera", path, true);
  if (!q.IsSequence() || q.size() != 4)
    fields.fail(q,
                "field 'star_camera.q_body_from_camera' must be a list of 4 numbers [w, x, y, z]");
  double norm = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    const auto item = q[k];
    const auto value = item.IsScalar() ? parse_csv_double(item.Scalar()) : std::nullopt;
    if (!value || !std::isfinite(*value))
      fields.fail(item, fmt::format("field 'star_camera.q_body_from_camera[{}]' must be a finite "
                                    "number, got '{}'",
                                    k, item.IsScalar() ? item.Scalar() : "a map or list"));
    camera.q_body_from_camera[k] = *value;
    norm += *value * *value;
  }
  norm = std::sqrt(norm);
  if (!(norm > 1e-9))
    fields.fail(q, "field 'star_camera.q_body_from_camera' is a zero quaternion (not a rotation)");
  for (auto& c : camera.q_body_from_camera) c /= norm;

  auto optional_positive = [&](const char* key) -> std::optional<double> {
    if (!block[key]) return std::nullopt;
    const double value = fields.number(block, key, path);
    if (!(value > 0) || !std::isfinite(value))
      fields.fail(block[key],
                  fmt::format("field '{}{}' must be a positive number, got {}", path, key, value));
    return value;
  };
  camera.pixel_size_um = optional_positive("pixel_size_um");
  camera.focal_length_mm = optional_positive("focal_length_mm");
  if (camera.pixel_size_um.has_value() != camera.focal_length_mm.has_value())
    fields.fail(block, "star_camera: give pixel_size_um and focal_length_mm together, or neither");
  camera.fov_deg = optional_positive("fov_deg");
  if (camera.fov_deg && camera.focal_length_mm)
    fields.fail(block["fov_deg"],
                "star_camera: give either pixel_size_um + focal_length_mm or fov_deg, not both");
  camera.fov_min_deg = fields.number(block, "fov_min_deg", path, camera.fov_min_deg);
  camera.fov_max_deg = fields.number(block, "fov_max_deg", path, camera.fov_max_deg);
  if (!(camera.fov_min_deg > 0 && camera.fov_min_deg < camera.fov_max_deg &&
        camera.fov_max_deg < 180))
    fields.fail(block, fmt::format("star_camera: the field-of-view range must satisfy 0 < "
                                   "fov_min_deg < fov_max_deg < 180, got {} .. {}",
                                   camera.fov_min_deg, camera.fov_max_deg));
  if (camera.fov_deg && !(*camera.fov_deg < 180))
    fields.fail(
        block["fov_deg"],
        fmt::format("field 'star_camera.fov_deg' must be below 180, got {}", *camera.fov_deg));
  if (block["distortion_k1"]) {
    const double k1 = fields.number(block, "distortion_k1", path);
    if (!std::isfinite(k1))
      fields.fail(block["distortion_k1"], "field 'star_camera.distortion_k1' must be finite");
    camera.distortion_k1 = k1;
  }
  return camera;
}

}  // namespace

namespace {
constexpr std::string_view kTruthParamsMap =
    "the simulator's map of what it flew (scenario_file, seed, bias, perturbations, ...)";
}  // namespace

std::shared_ptr<TruthSheets> read_truth_sheets(const fs::path& truth_params) {
  auto sheets = std::make_shared<TruthSheets>();
  const std::array columns{TruthSheets::t_enter_s,   TruthSheets::t_exit_s,
                           TruthSheets::J_A_per_m2,  TruthSheets::orientation_deg,
                           TruthSheets::thickness_m, TruthSheets::jump_nT};
  std::array<std::vector<double>, columns.size()> values;
  if (fs::exists(truth_params)) {
    const YamlFields fields(truth_params);
    const YAML::Node root =
        fields.load_map("cannot open the simulator's truth file", "YAML syntax", kTruthParamsMap);
    const YAML::Node list = root["perturbations"];
    if (list && !list.IsSequence())
      fields.fail(list, "'perturbations' must be a list of the field model's perturbations");
    for (std::size_t i = 0; list && i < list.size(); ++i) {
      const YAML::Node item = list[i];
      if (!item.IsMap() || !item["kind"] || item["kind"].Scalar() != "sheet_current") continue;
      const auto path = fmt::format("perturbations[{}].", i);
      for (std::size_t c = 0; c < columns.size(); ++c)
        values[c].push_back(fields.number(item, std::string(columns[c].name), path));
    }
  } else {
    sheets->metadata["truth"] = "none";
  }
  for (std::size_t c = 0; c < columns.size(); ++c) sheets->set(columns[c], std::move(values[c]));
  return sheets;
}

void add_truth_bias(const fs::path& truth_params, Table& truth) {
  if (!fs::exists(truth_params)) return;
  const YamlFields fields(truth_params);
  const YAML::Node root =
      fields.load_map("cannot open the simulator's truth file", "YAML syntax", kTruthParamsMap);
  const YAML::Node bias = root["bias"];
  if (!bias) return;  // written before the simulator recorded its bias
  if (!bias.IsMap()) fields.fail(bias, "'bias' must be a map of the bias the simulation flew");
  for (const char* key : {"B0_nT", "gamma_deg", "psi0_deg"})
    truth.metadata[fmt::format("true_{}", key)] =
        fmt::format("{}", fields.number(bias, key, "bias."));
}

std::shared_ptr<FlightMeta> read_flight_yaml(const fs::path& file) {
  const YamlFields fields(file);
  const YAML::Node root =
      fields.load_map("cannot open flight metadata file", "YAML syntax",
                      "a map of flight metadata: name, launch_utc, station, magnetometer");

  auto meta = std::make_shared<FlightMeta>();
  meta->name = fields.text(root, "name", "");
  meta->launch_utc = fields.text(root, "launch_utc", "");
  // Checked here, with its line, rather than by the first stage that needs the flight clock.
  try {
    (void)geo::FlightClock(meta->launch_utc);
  } catch (const std::invalid_argument& error) {
    std::string_view why = error.what();
    if (why.starts_with("parse_utc_iso8601: ")) why.remove_prefix(19);
    fields.fail(root["launch_utc"], fmt::format("field 'launch_utc': {}", why));
  }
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
    m.bias = {fields.number(bias, "B0_nT", path),
              fields.number(bias, "gamma_deg", path),
              fields.number(bias, "psi0_deg", path),
              fields.number(bias, "sigma_B0_nT", path, 0.0),
              fields.number(bias, "sigma_gamma_deg", path, 0.0),
              fields.number(bias, "sigma_psi0_deg", path, 0.0)};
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
  if (const auto camera = fields.block(root, "star_camera", "", false))
    meta->star_camera = read_star_camera_block(fields, camera);
  return meta;
}

// ---------------------------------------------------------------------------------------
// Shared CSV row handling

namespace {

// Where each column a reader takes stands in the file (a required one missing is a DataError
// naming the file, the header line and the column; an optional one missing is nothing).
std::size_t required_column(const CsvDocument& doc, const ColumnSpec& column) {
  return doc.require_column(column.name);
}
std::optional<std::size_t> optional_column(const CsvDocument& doc, const ColumnSpec& column) {
  return doc.find_column(column.name);
}

// The file's columns that no schema column names: they are passed on (formats.md).
std::vector<std::size_t> other_columns(const CsvDocument& doc, const Schema& schema) {
  std::vector<std::size_t> others;
  for (std::size_t i = 0; i < doc.header.size(); ++i)
    if (schema.find(doc.header[i]) == nullptr) others.push_back(i);
  return others;
}

// The fields of the passed-on columns, row by row, then added to the table: as numbers when
// every field is one, else as text.
class PassedOn {
 public:
  PassedOn(const CsvDocument& doc, const Schema& schema)
      : doc_(doc), columns_(other_columns(doc, schema)), fields_(columns_.size()) {}
  void keep(const CsvRow& row) {
    for (std::size_t k = 0; k < columns_.size(); ++k) fields_[k].push_back(row.fields[columns_[k]]);
  }
  void add_to(Table& table) {
    for (std::size_t k = 0; k < columns_.size(); ++k) {
      std::vector<double> numbers;
      for (const auto& field : fields_[k]) {
        const auto value = parse_csv_double(field);
        if (!value) break;
        numbers.push_back(*value);
      }
      if (numbers.size() == fields_[k].size())
        table.add_column(doc_.header[columns_[k]], "", std::move(numbers));
      else
        table.add_column(doc_.header[columns_[k]], "", std::move(fields_[k]));
    }
  }

 private:
  const CsvDocument& doc_;
  std::vector<std::size_t> columns_;
  std::vector<std::vector<std::string>> fields_;
};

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

// One column of a file, read through its key.
template <class T>
struct Field {
  ColumnKey<T> key;
  std::size_t column;
  std::vector<T> values;
};

// Parses one row's fields of these columns into `parsed`; the first that is not a T is the
// row's problem (empty when every field parses).
template <class T>
std::string parse_fields(const CsvRow& row,
                         const std::vector<Field<T>>& fields,
                         std::vector<T>& parsed) {
  for (std::size_t f = 0; f < fields.size(); ++f) {
    const auto& text = row.fields[fields[f].column];
    if constexpr (std::is_same_v<T, double>) {
      const auto value = parse_csv_double(text);
      if (!value) return fmt::format("field '{}' is not a number: '{}'", fields[f].key.name, text);
      parsed[f] = *value;
    } else {
      const auto value = parse_csv_integer(text);
      if (!value) return fmt::format("{} is not an integer: '{}'", fields[f].key.name, text);
      parsed[f] = *value;
    }
  }
  return {};
}

// Appends a row's parsed values to their columns.
template <class T>
void keep_fields(std::vector<Field<T>>& fields, const std::vector<T>& parsed) {
  for (std::size_t f = 0; f < fields.size(); ++f) fields[f].values.push_back(parsed[f]);
}

// Adds the columns read to a table, through their keys.
template <class T>
void set_fields(Table& table, std::vector<Field<T>>& fields) {
  for (auto& field : fields) table.set(field.key, std::move(field.values));
}

}  // namespace

// ---------------------------------------------------------------------------------------
// trajectory.csv

namespace {

// The stretches between kept fixes longer than three median steps.
std::vector<Trajectory::Gap> find_gaps(std::span<const double> t,
                                       const std::optional<geo::FlightClock>& clock) {
  if (t.size() < 3) return {};
  std::vector<double> steps(t.size() - 1);
  for (std::size_t i = 1; i < t.size(); ++i) steps[i - 1] = t[i] - t[i - 1];
  auto sorted = steps;
  const auto middle = sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2);
  std::nth_element(sorted.begin(), middle, sorted.end());
  const double median_step = *middle;
  std::vector<Trajectory::Gap> gaps;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    if (!(steps[i] > 3 * median_step)) continue;
    Trajectory::Gap gap{.start_s = t[i], .end_s = t[i + 1], .start_utc = {}, .end_utc = {}};
    if (clock) {
      gap.start_utc = geo::format_utc_iso8601(clock->utc(gap.start_s));
      gap.end_utc = geo::format_utc_iso8601(clock->utc(gap.end_s));
    }
    gaps.push_back(std::move(gap));
  }
  return gaps;
}

}  // namespace

std::shared_ptr<Trajectory> read_trajectory(const fs::path& file,
                                            StageContext& context,
                                            const std::optional<geo::FlightClock>& clock) {
  const auto doc = read_csv(file);
  context.record_input_file(file);
  std::vector<Field<double>> fields;  // t_s, lat_deg, lon_deg, height_m, then velocities
  for (const auto& key :
       {Trajectory::t_s, Trajectory::lat_deg, Trajectory::lon_deg, Trajectory::height_m})
    fields.push_back({key, required_column(doc, key), {}});
  for (const auto& key : {Trajectory::vn_mps, Trajectory::ve_mps, Trajectory::vu_mps})
    if (const auto column = optional_column(doc, key.optional()))
      fields.push_back({key, *column, {}});
  PassedOn passed_on(doc, Trajectory::kind_schema());
  Exclusions excluded(context, file);
  double last_t = -INFINITY;
  std::vector<double> parsed(fields.size());
  for (const auto& row : doc.rows) {
    if (row.fields.size() != doc.header.size()) {
      excluded.add(row.line, fmt::format("{} fields, the header has {}", row.fields.size(),
                                         doc.header.size()));
      continue;
    }
    std::string problem = parse_fields(row, fields, parsed);
    if (problem.empty() && parsed[0] <= last_t)
      problem = fmt::format("t_s = {} does not increase", parsed[0]);
    if (problem.empty() && std::abs(parsed[1]) > 90)
      problem = fmt::format("lat_deg = {} is outside -90..90", parsed[1]);
    if (!problem.empty()) {
      excluded.add(row.line, problem);
      continue;
    }
    last_t = parsed[0];
    keep_fields(fields, parsed);
    passed_on.keep(row);
  }
  excluded.summarise(doc.rows.size());
  if (fields[0].values.size() < 2)
    throw DataError(fmt::format("{}: fewer than two usable trajectory rows", file.string()));

  auto gaps = find_gaps(fields[0].values, clock);
  std::string declared;
  for (const auto& gap : gaps) {
    context.warn("{}: gap in the track {}: stages that interpolate across it say so", file.string(),
                 Trajectory::describe(gap));
    declared += fmt::format("{}{} s to {} s", declared.empty() ? "" : "; ", gap.start_s, gap.end_s);
  }

  auto trajectory = std::make_shared<Trajectory>();
  set_fields(*trajectory, fields);
  passed_on.add_to(*trajectory);
  trajectory->gaps = std::move(gaps);
  trajectory->metadata["source"] = file.string();
  if (!declared.empty()) trajectory->metadata["gaps"] = declared;
  return trajectory;
}

// ---------------------------------------------------------------------------------------
// truth_spins.csv

namespace {
// Every TruthSpins column but the spin counter, in the file's order.
constexpr std::array truth_values{
    TruthSpins::t_max_s,      TruthSpins::t_mid_s,   TruthSpins::Bg_nT,    TruthSpins::theta_deg,
    TruthSpins::theta_c_deg,  TruthSpins::phi_c_deg, TruthSpins::SRA_deg,  TruthSpins::CRA_deg,
    TruthSpins::rho_deg,      TruthSpins::RA_C_deg,  TruthSpins::DE_C_deg, TruthSpins::Bg_mid_nT,
    TruthSpins::theta_mid_deg};
}  // namespace

std::shared_ptr<TruthSpins> read_truth_spins(const fs::path& file, StageContext& context) {
  const auto doc = read_csv(file);
  context.record_input_file(file);
  std::vector<Field<std::int64_t>> spin{
      {TruthSpins::spin, required_column(doc, TruthSpins::spin), {}}};
  std::vector<Field<double>> fields;
  for (const auto& key : truth_values) fields.push_back({key, required_column(doc, key), {}});
  PassedOn passed_on(doc, TruthSpins::kind_schema());
  std::vector<std::int64_t> parsed_spin(1);
  std::vector<double> parsed(fields.size());
  for (const auto& row : doc.rows) {
    std::string problem =
        row.fields.size() != doc.header.size()
            ? fmt::format("{} fields, the header has {}", row.fields.size(), doc.header.size())
            : parse_fields(row, spin, parsed_spin);
    if (problem.empty()) problem = parse_fields(row, fields, parsed);
    if (!problem.empty())
      throw DataError(fmt::format("{}:{}: {}", file.string(), row.line, problem));
    keep_fields(spin, parsed_spin);
    keep_fields(fields, parsed);
    passed_on.keep(row);
  }
  auto truth = std::make_shared<TruthSpins>();
  set_fields(*truth, spin);
  set_fields(*truth, fields);
  passed_on.add_to(*truth);
  truth->metadata["source"] = file.string();
  return truth;
}

std::shared_ptr<TruthSpins> no_truth_spins() {
  auto truth = std::make_shared<TruthSpins>();
  truth->set(TruthSpins::spin, {});
  for (const auto& key : truth_values) truth->set(key, {});
  truth->metadata["truth"] = "none";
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
  // The integer columns, then t1_rx_s (a real number) on its own.
  std::vector<Field<std::int64_t>> counts;
  for (const auto& key :
       {SpinCounts::spin, SpinCounts::R1, SpinCounts::R2, SpinCounts::C1, SpinCounts::C2})
    counts.push_back({key, required_column(doc, key), {}});
  std::vector<Field<double>> time{
      {SpinCounts::t1_rx_s, required_column(doc, SpinCounts::t1_rx_s), {}}};
  if (const auto quality = optional_column(doc, SpinCounts::quality.optional()))
    counts.push_back({SpinCounts::quality, *quality, {}});
  const bool has_quality = counts.size() > 5;
  PassedOn passed_on(doc, SpinCounts::kind_schema());
  Exclusions excluded(context, file);

  std::vector<std::int64_t> parsed(counts.size());
  std::vector<double> parsed_time(1);
  for (const auto& row : doc.rows) {
    if (row.fields.size() != doc.header.size()) {
      excluded.add(row.line, fmt::format("{} fields, the header has {}", row.fields.size(),
                                         doc.header.size()));
      continue;
    }
    std::string problem = parse_fields(row, time, parsed_time);
    if (problem.empty()) problem = parse_fields(row, counts, parsed);
    if (!problem.empty()) {
      excluded.add(row.line, problem);
      continue;
    }
    keep_fields(time, parsed_time);
    keep_fields(counts, parsed);
    passed_on.keep(row);
  }
  excluded.summarise(doc.rows.size());

  // Row rules of formats.md. Order and duplicates are judged against the last good row.
  const auto& spin = counts[0].values;
  const auto& t1 = time[0].values;
  const auto &R1 = counts[1].values, &R2 = counts[2].values;
  const auto &C1 = counts[3].values, &C2 = counts[4].values;
  const std::size_t n = spin.size();
  std::vector<std::uint32_t> flags(n, 0);
  std::optional<std::size_t> last_good;
  for (std::size_t i = 0; i < n; ++i) {
    auto& flag = flags[i];
    if (has_quality && counts[5].values[i] != 0) flag |= spin_flag::ground_quality;
    if (R1[i] < 0 || R2[i] < 0 || C1[i] < 0 || C2[i] < 0 || spin[i] < 0 || t1[i] < 0)
      flag |= spin_flag::negative;
    // The sums in double: a damaged row's counts can be near the int64 limits, where their
    // sum would overflow.
    const double period_s = (static_cast<double>(R1[i]) + static_cast<double>(R2[i])) / f_R_Hz;
    if (!(period_s >= 0.05 && period_s <= 10)) flag |= spin_flag::period_range;
    const double field_nT =
        period_s > 0
            ? (static_cast<double>(C1[i]) + static_cast<double>(C2[i])) / period_s / K_Hz_per_nT
            : 0;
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
    cycles[i] = static_cast<double>(C1[i]) + static_cast<double>(C2[i]);
    oscillator[i] = static_cast<double>(R1[i]) + static_cast<double>(R2[i]);
  }
  // Judge both sums against the same set of good rows.
  auto outlier_flags = flags;
  flag_running_median_outliers(spin_number, cycles, outlier_flags, spin_flag::count_outlier, rule);
  flag_running_median_outliers(spin_number, oscillator, outlier_flags, spin_flag::count_outlier,
                               rule);
  flags = outlier_flags;

  // Each flag bit as the kind's schema declares it.
  std::size_t total = 0;
  for (auto f : flags) total += f != 0;
  for (const auto& bit : SpinCounts::kind_schema().flags) {
    const auto count =
        std::count_if(flags.begin(), flags.end(), [&](auto f) { return (f & bit.mask) != 0; });
    if (count > 0)
      context.warn("{}: {} rows flagged and excluded: {} ({}, flag bit {})", file.string(), count,
                   bit.doc, bit.name, bit.mask);
  }
  context.info("{}: {} spins read, {} usable, {} flagged", file.string(), n, n - total, total);

  auto table = std::make_shared<SpinCounts>();
  table->set(SpinCounts::spin, std::move(counts[0].values));
  set_fields(*table, time);
  for (std::size_t f = 1; f < counts.size(); ++f)
    table->set(counts[f].key, std::move(counts[f].values));
  passed_on.add_to(*table);
  table->set_flags(std::move(flags));
  table->always_write_flags = true;
  table->metadata["source"] = file.string();
  return table;
}

// ---------------------------------------------------------------------------------------
// star_camera.csv

std::shared_ptr<CameraFrames> read_camera_frames(const fs::path& file,
                                                 const fs::path& folder,
                                                 StageContext& context) {
  const auto doc = read_csv(file);
  context.record_input_file(file);
  const std::size_t frame_column = doc.require_column(std::string(CameraFrames::frame.name));
  const std::size_t time_column = doc.require_column(std::string(CameraFrames::t_rx_s.name));
  const std::size_t file_column = doc.require_column(std::string(CameraFrames::file.name));
  const std::size_t exposure_column =
      doc.require_column(std::string(CameraFrames::exposure_s.name));
  const auto fov_column = doc.find_column(std::string(CameraFrames::fov_deg.name));
  PassedOn passed_on(doc, CameraFrames::kind_schema());
  Exclusions excluded(context, file);

  std::vector<std::int64_t> frames;
  std::vector<double> times, exposures, fovs;
  std::vector<std::string> files;
  std::vector<std::uint32_t> flags;
  // The first few problems of each kind in full, then only the counts.
  std::size_t reported = 0;
  auto report = [&](std::size_t line, const std::string& why) {
    if (++reported <= 10) context.warn("{}:{}: frame flagged: {}", file.string(), line, why);
  };
  double last_good_t = -INFINITY;
  for (const auto& row : doc.rows) {
    if (row.fields.size() != doc.header.size()) {
      excluded.add(row.line, fmt::format("{} fields, the header has {}", row.fields.size(),
                                         doc.header.size()));
      continue;
    }
    std::uint32_t flag = 0;
    std::vector<std::string> problems;
    const auto frame = parse_csv_integer(row.fields[frame_column]);
    if (!frame) {
      flag |= camera_frame_flag::bad_row;
      problems.push_back(fmt::format("frame is not an integer: '{}'", row.fields[frame_column]));
    }
    auto positive = [&](std::size_t column, std::string_view name, bool must_be_positive) {
      const auto value = parse_csv_double(row.fields[column]);
      if (!value || !std::isfinite(*value) || (must_be_positive && !(*value > 0))) {
        flag |= camera_frame_flag::bad_row;
        problems.push_back(fmt::format("{} is not a {}number: '{}'", name,
                                       must_be_positive ? "positive " : "finite ",
                                       row.fields[column]));
        return value && std::isfinite(*value) ? *value : NAN;
      }
      return *value;
    };
    const double t = positive(time_column, CameraFrames::t_rx_s.name, false);
    const double exposure = positive(exposure_column, CameraFrames::exposure_s.name, true);
    double fov = NAN;
    if (fov_column && !row.fields[*fov_column].empty())
      fov = positive(*fov_column, CameraFrames::fov_deg.name, true);
    if (std::isfinite(t)) {
      if (t <= last_good_t) {
        flag |= camera_frame_flag::out_of_order;
        problems.push_back(fmt::format("t_rx_s = {} does not increase (the previous frame's is {})",
                                       t, last_good_t));
      }
    }
    const std::string& name = row.fields[file_column];
    const fs::path image = fs::path(name).is_absolute() ? fs::path(name) : folder / name;
    std::error_code error;
    if (name.empty() || !fs::exists(image, error)) {
      flag |= camera_frame_flag::missing;
      problems.push_back(name.empty() ? std::string("the file field is empty")
                                      : fmt::format("{} is not there", image.string()));
    }
    // Order is the clock's: judged on every finite time that was itself in order.
    if (std::isfinite(t) && (flag & camera_frame_flag::out_of_order) == 0) last_good_t = t;
    if (!problems.empty()) report(row.line, fmt::format("{}", fmt::join(problems, "; ")));
    frames.push_back(frame.value_or(-1));
    times.push_back(t);
    files.push_back(name);
    exposures.push_back(exposure);
    fovs.push_back(fov);
    flags.push_back(flag);
    passed_on.keep(row);
  }
  excluded.summarise(doc.rows.size());
  std::size_t flagged = 0;
  for (auto f : flags) flagged += f != 0;
  for (const auto& bit : CameraFrames::kind_schema().flags) {
    const auto count =
        std::count_if(flags.begin(), flags.end(), [&](auto f) { return (f & bit.mask) != 0; });
    if (count > 0)
      context.warn("{}: {} frames flagged: {} ({}, flag bit {})", file.string(), count, bit.doc,
                   bit.name, bit.mask);
  }
  context.info("{}: {} camera frames listed, {} usable, {} flagged", file.string(), flags.size(),
               flags.size() - flagged, flagged);

  auto table = std::make_shared<CameraFrames>();
  table->set(CameraFrames::frame, std::move(frames));
  table->set(CameraFrames::t_rx_s, std::move(times));
  table->set(CameraFrames::file, std::move(files));
  table->set(CameraFrames::exposure_s, std::move(exposures));
  if (fov_column) table->set(CameraFrames::fov_deg, std::move(fovs));
  passed_on.add_to(*table);
  table->set_flags(std::move(flags));
  table->always_write_flags = true;
  table->metadata["source"] = file.string();
  table->metadata["folder"] = folder.string();
  return table;
}

std::shared_ptr<CameraFrames> no_camera_frames() {
  auto table = std::make_shared<CameraFrames>();
  table->set(CameraFrames::frame, {});
  table->set(CameraFrames::t_rx_s, {});
  table->set(CameraFrames::file, {});
  table->set(CameraFrames::exposure_s, {});
  table->metadata["camera"] = "none";
  return table;
}

}  // namespace larmor::telemetry
