#include "scenario.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "larmor/context.hpp"
#include "larmor/geo/earth_rotation.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/units.hpp"
#include "yaml_file.hpp"

namespace larmor::simulation {

namespace {

using units::degree;

// Reads one scenario file; keeps the file name so every message points at file:line:column.
class Reader : public plugin_support::YamlFile {
 public:
  using YamlFile::YamlFile;

  // A map whose keys must all be in `allowed`: a misspelt key is an error, not ignored.
  YAML::Node map(const YAML::Node& parent,
                 const std::string& key,
                 const std::string& path,
                 const std::vector<std::string>& allowed,
                 bool required = true) const {
    const YAML::Node node = parent[key];
    if (!node) {
      if (required) fail(parent, fmt::format("missing required map '{}{}'", path, key));
      return node;
    }
    if (!node.IsMap()) fail(node, fmt::format("'{}{}' must be a map", path, key));
    check_keys(node, path + key + ".", allowed);
    return node;
  }

  void check_keys(const YAML::Node& node,
                  const std::string& path,
                  const std::vector<std::string>& allowed) const {
    for (const auto& entry : node) {
      const auto key = entry.first.as<std::string>();
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end())
        fail(entry.first, fmt::format("unknown key '{}{}': expected one of {}", path, key,
                                      fmt::join(allowed, ", ")));
    }
  }

  double number(const YAML::Node& parent,
                const std::string& key,
                const std::string& path,
                std::optional<double> fallback = std::nullopt) const {
    const YAML::Node node = parent[key];
    if (!node) {
      if (fallback) return *fallback;
      fail(parent, fmt::format("missing required number '{}{}'", path, key));
    }
    return scalar_number(node, path + key);
  }

  double scalar_number(const YAML::Node& node, const std::string& name) const {
    if (!node.IsScalar()) fail(node, fmt::format("'{}' must be a number", name));
    double value = 0;
    try {
      value = node.as<double>();
    } catch (const YAML::BadConversion&) {
      fail(node, fmt::format("'{}' must be a number, got '{}'", name, node.Scalar()));
    }
    if (!std::isfinite(value))
      fail(node, fmt::format("'{}' must be a finite number, got '{}'", name, node.Scalar()));
    return value;
  }

  // A number with bounds (inclusive unless open), for the message "expected ...".
  double bounded(const YAML::Node& parent,
                 const std::string& key,
                 const std::string& path,
                 double low,
                 double high,
                 bool open_low = false,
                 std::optional<double> fallback = std::nullopt) const {
    const double value = number(parent, key, path, fallback);
    const bool ok = (open_low ? value > low : value >= low) && value <= high;
    if (!ok)
      fail(parent[key] ? parent[key] : parent,
           fmt::format("'{}{}' = {} is out of range: expected {}{}, {}]", path, key, value,
                       open_low ? "(" : "[", low, high));
    return value;
  }

  std::string text(const YAML::Node& parent, const std::string& key) const {
    const YAML::Node node = parent[key];
    if (!node) fail(parent, fmt::format("missing required text '{}'", key));
    if (!node.IsScalar()) fail(node, fmt::format("'{}' must be a single value", key));
    return node.Scalar();
  }

  // A polynomial written as a list of coefficients (or one number for a constant).
  std::vector<double> polynomial(const YAML::Node& parent,
                                 const std::string& key,
                                 const std::string& path,
                                 std::size_t max_terms) const {
    const YAML::Node node = parent[key];
    if (!node) fail(parent, fmt::format("missing required '{}{}'", path, key));
    std::vector<double> terms;
    if (node.IsScalar()) {
      terms.push_back(scalar_number(node, path + key));
    } else if (node.IsSequence() && node.size() > 0) {
      for (std::size_t i = 0; i < node.size(); ++i)
        terms.push_back(scalar_number(node[i], fmt::format("{}{}[{}]", path, key, i)));
    } else {
      fail(node, fmt::format("'{}{}' must be a number or a non-empty list of coefficients "
                             "[c0, c1, ...]",
                             path, key));
    }
    if (terms.size() > max_terms)
      fail(node, fmt::format("'{}{}' has {} coefficients: expected at most {} (the attitude "
                             "model is {} in time)",
                             path, key, terms.size(), max_terms,
                             max_terms == 2 ? "linear" : "polynomial"));
    return terms;
  }

  // A list [low, high] of two numbers with low <= high, each within [min, max].
  std::pair<double, double> range(const YAML::Node& parent,
                                  const std::string& key,
                                  const std::string& path,
                                  double min,
                                  double max) const {
    const YAML::Node node = parent[key];
    if (!node)
      fail(parent, fmt::format("missing required '{}{}': expected [low, high]", path, key));
    if (!node.IsSequence() || node.size() != 2)
      fail(node, fmt::format("'{}{}' must be a list [low, high] of two numbers", path, key));
    const double low = scalar_number(node[0], fmt::format("{}{}[0]", path, key));
    const double high = scalar_number(node[1], fmt::format("{}{}[1]", path, key));
    if (!(low >= min && high <= max && low <= high))
      fail(node, fmt::format("'{}{}' = [{}, {}]: expected {} <= low <= high <= {}", path, key, low,
                             high, min, max));
    return {low, high};
  }

  bool boolean(const YAML::Node& parent, const std::string& key, const std::string& path) const {
    const YAML::Node node = parent[key];
    if (!node) fail(parent, fmt::format("missing required '{}{}' (true or false)", path, key));
    bool value = false;
    if (!node.IsScalar() || !YAML::convert<bool>::decode(node, value))
      fail(node, fmt::format("'{}{}' must be true or false", path, key));
    return value;
  }

  std::uint64_t seed(const YAML::Node& parent,
                     const std::string& key,
                     const std::string& path) const {
    const YAML::Node node = parent[key];
    if (!node)
      fail(parent, fmt::format("missing required '{}{}' (a non-negative integer)", path, key));
    try {
      return node.as<std::uint64_t>();
    } catch (const YAML::BadConversion&) {
      fail(node, fmt::format("'{}{}' must be a non-negative integer, got '{}'", path, key,
                             node.IsScalar() ? node.Scalar() : "a map or list"));
    }
  }

  FlightMeta::Station position(const YAML::Node& parent, const std::string& key) const {
    const auto node = map(parent, key, "", {"lat_deg", "lon_deg", "height_m"});
    return {bounded(node, "lat_deg", key + ".", -90, 90),
            bounded(node, "lon_deg", key + ".", -360, 360),
            bounded(node, "height_m", key + ".", -1e4, 1e5)};
  }
};

// The star sensor's block (physics.md sec. 5.1). Every key is required, so a scenario states
// each of the simulated sensor's settings; unknown keys are errors as everywhere.
StarSensorScenario read_star_sensor(const Reader& r, const YAML::Node& root, const Scenario& s) {
  const std::string p = "star_sensor.";
  const auto node = r.map(root, "star_sensor", "",
                          {"eta_deg", "fov_deg", "slit_width_deg", "slit_tilt_deg", "window_s",
                           "zero_point_A0", "seed", "pulse_list", "raw_stream"});
  StarSensorScenario star;
  star.eta_deg = r.bounded(node, "eta_deg", p, 0, 180, true);
  star.fov_deg = r.bounded(node, "fov_deg", p, 0, 180, true);
  star.slit_width_deg = r.bounded(node, "slit_width_deg", p, 0, 10, true);
  star.sensor.optical_axis_angle = star.eta_deg * degree;
  star.sensor.field_of_view = star.fov_deg * degree;
  star.sensor.width = star.slit_width_deg * degree;
  star.sensor.tilt = r.bounded(node, "slit_tilt_deg", p, -45, 45) * degree;
  const auto [begin, end] = r.range(node, "window_s", p, 0, 1e5);
  if (!(end > begin))
    r.fail(node["window_s"], fmt::format("'star_sensor.window_s' = [{}, {}]: expected begin < end "
                                         "(payload flight times in s)",
                                         begin, end));
  if (end + s.margin_s >= 2 * s.apogee_time_s)
    r.fail(node["window_s"],
           fmt::format("'star_sensor.window_s' ends at {} s: the trajectory (with margin_s {} s) "
                       "must end before the payload falls back to the site height at {} s",
                       end, s.margin_s, 2 * s.apogee_time_s));
  star.window_begin_s = begin;
  star.window_end_s = end;
  star.zero_point = r.bounded(node, "zero_point_A0", p, 0, 1e12, true);
  star.seed = r.seed(node, "seed", p);

  const std::string lp = p + "pulse_list.";
  const auto list = r.map(node, "pulse_list", p,
                          {"limiting_magnitude", "timing_jitter_s", "area_noise_fraction",
                           "area_noise_floor_V_mag", "false_pulses_per_s", "missed_fraction"});
  star.limiting_magnitude = r.bounded(list, "limiting_magnitude", lp, -2, 20);
  star.timing_jitter_s = r.bounded(list, "timing_jitter_s", lp, 0, 1);
  star.area_noise_fraction = r.bounded(list, "area_noise_fraction", lp, 0, 10);
  star.area_noise_floor_V_mag = r.bounded(list, "area_noise_floor_V_mag", lp, -2, 40);
  star.false_pulses_per_s = r.bounded(list, "false_pulses_per_s", lp, 0, 1e4);
  star.missed_fraction = r.bounded(list, "missed_fraction", lp, 0, 1);

  const std::string rp = p + "raw_stream.";
  const auto raw =
      r.map(node, "raw_stream", p,
            {"write", "sample_rate_Hz", "faintest_V_mag", "white_noise", "background_range",
             "background_time_scale_s", "spike_rate_per_s", "spike_amplitude_range"});
  star.raw_stream = r.boolean(raw, "write", rp);
  star.sample_rate_Hz = r.bounded(raw, "sample_rate_Hz", rp, 0, 1e8, true);
  star.raw_faintest_V_mag = r.bounded(raw, "faintest_V_mag", rp, -2, 20);
  star.white_noise = r.bounded(raw, "white_noise", rp, 0, 1e6);
  std::tie(star.background_low, star.background_high) =
      r.range(raw, "background_range", rp, -1e6, 1e6);
  std::tie(star.background_time_scale_min_s, star.background_time_scale_max_s) =
      r.range(raw, "background_time_scale_s", rp, 1e-3, 1e5);
  star.spike_rate_per_s = r.bounded(raw, "spike_rate_per_s", rp, 0, 1e6);
  std::tie(star.spike_amplitude_min, star.spike_amplitude_max) =
      r.range(raw, "spike_amplitude_range", rp, -1e6, 1e6);
  if (star.raw_stream && (end - begin) * star.sample_rate_Hz > 4e9)
    r.fail(raw["sample_rate_Hz"],
           fmt::format("'{}sample_rate_Hz' = {} Hz over the {} s window is more than 4e9 samples",
                       rp, star.sample_rate_Hz, end - begin));
  return star;
}

// A list of exactly `size` numbers, each within [min, max].
std::vector<double> fixed_list(const Reader& r,
                               const YAML::Node& parent,
                               const std::string& key,
                               const std::string& path,
                               std::size_t size,
                               double min,
                               double max) {
  const YAML::Node node = parent[key];
  if (!node)
    r.fail(parent,
           fmt::format("missing required '{}{}': expected a list of {} numbers", path, key, size));
  if (!node.IsSequence() || node.size() != size)
    r.fail(node, fmt::format("'{}{}' must be a list of {} numbers", path, key, size));
  std::vector<double> values;
  for (std::size_t i = 0; i < size; ++i) {
    const double v = r.scalar_number(node[i], fmt::format("{}{}[{}]", path, key, i));
    if (!(v >= min && v <= max))
      r.fail(node[i], fmt::format("'{}{}[{}]' = {} is out of range: expected [{}, {}]", path, key,
                                  i, v, min, max));
    values.push_back(v);
  }
  return values;
}

// The star camera's block (issue 11): the despin, the residual rates, the frames, the lens
// and the image model. Optional keys have the defaults of StarCameraScenario.
StarCameraScenario read_star_camera(const Reader& r, const YAML::Node& root, const Scenario& s) {
  const std::string p = "star_camera.";
  const auto node =
      r.map(root, "star_camera", "",
            {"despin_t_s", "residual_rate_deg_per_s", "rate_drift_deg_per_s2", "frames_s",
             "frame_rate_Hz", "exposure_s", "q_body_from_camera", "width_px", "height_px",
             "fov_deg", "distortion_k1", "stated_fov_range_deg", "seed", "image"});
  StarCameraScenario camera;
  camera.despin_t_s = r.bounded(node, "despin_t_s", p, 0, 1e5, true);
  const auto rate = fixed_list(r, node, "residual_rate_deg_per_s", p, 3, -360, 360);
  camera.rate_rad_per_s = Eigen::Vector3d(rate[0], rate[1], rate[2]) * degree;
  if (node["rate_drift_deg_per_s2"]) {
    const auto drift = fixed_list(r, node, "rate_drift_deg_per_s2", p, 3, -10, 10);
    camera.rate_drift_rad_per_s2 = Eigen::Vector3d(drift[0], drift[1], drift[2]) * degree;
  }
  const auto [begin, end] = r.range(node, "frames_s", p, 0, 1e5);
  if (!(begin >= camera.despin_t_s))
    r.fail(node["frames_s"],
           fmt::format("'star_camera.frames_s' begins at {} s, before the despin at {} s: the "
                       "camera takes frames of the despun payload only",
                       begin, camera.despin_t_s));
  if (end + s.margin_s >= 2 * s.apogee_time_s)
    r.fail(node["frames_s"],
           fmt::format("'star_camera.frames_s' ends at {} s: the trajectory (with margin_s {} s) "
                       "must end before the payload falls back to the site height at {} s",
                       end, s.margin_s, 2 * s.apogee_time_s));
  camera.frames_begin_s = begin;
  camera.frames_end_s = end;
  camera.frame_rate_Hz = r.bounded(node, "frame_rate_Hz", p, 0, 1000, true);
  camera.exposure_s = r.bounded(node, "exposure_s", p, 0, 10, true);
  if (camera.exposure_s * camera.frame_rate_Hz > 1)
    r.fail(node["exposure_s"],
           fmt::format("'star_camera.exposure_s' = {} s is longer than the frame interval {} s",
                       camera.exposure_s, 1 / camera.frame_rate_Hz));
  if ((end - begin) * camera.frame_rate_Hz > 1e5)
    r.fail(node["frames_s"], fmt::format("'star_camera.frames_s' = [{}, {}] at {} Hz is more "
                                         "than 100,000 frames",
                                         begin, end, camera.frame_rate_Hz));
  const auto q = fixed_list(r, node, "q_body_from_camera", p, 4, -1, 1);
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(norm - 1) > 1e-6)
    r.fail(node["q_body_from_camera"],
           fmt::format("'star_camera.q_body_from_camera' has norm {}: expected a unit "
                       "quaternion [w, x, y, z]",
                       norm));
  for (std::size_t i = 0; i < 4; ++i) camera.q_body_from_camera[i] = q[i] / norm;
  camera.width_px = static_cast<int>(r.bounded(node, "width_px", p, 16, 16384, false, 1024.0));
  camera.height_px = static_cast<int>(r.bounded(node, "height_px", p, 16, 16384, false, 768.0));
  camera.fov_deg = r.bounded(node, "fov_deg", p, 0, 120, true);
  camera.distortion_k1 = r.bounded(node, "distortion_k1", p, -1, 1, false, 0.0);
  if (node["stated_fov_range_deg"]) {
    camera.stated_fov_range_deg = r.range(node, "stated_fov_range_deg", p, 0.1, 120);
    const auto [low, high] = *camera.stated_fov_range_deg;
    if (!(camera.fov_deg >= low && camera.fov_deg <= high))
      r.fail(node["stated_fov_range_deg"],
             fmt::format("'star_camera.stated_fov_range_deg' = [{}, {}] does not hold the "
                         "camera's fov_deg {}",
                         low, high, camera.fov_deg));
  }
  camera.seed = r.seed(node, "seed", p);
  const std::string ip = p + "image.";
  if (const auto image = r.map(node, "image", p,
                               {"faintest_V_mag", "psf_sigma_px", "electrons_per_s_at_V0",
                                "background_e_per_s", "read_noise_e", "gain_e_per_DN", "bits",
                                "hot_pixels", "false_stars", "false_star_brightest_V", "smear"},
                               false)) {
    const auto optional = [&](const std::string& key, double low, double high, bool open_low,
                              std::optional<double>& value) {
      if (image[key]) value = r.bounded(image, key, ip, low, high, open_low);
    };
    optional("faintest_V_mag", -2, 20, false, camera.faintest_V_mag);
    optional("psf_sigma_px", 0.1, 50, false, camera.psf_sigma_px);
    optional("electrons_per_s_at_V0", 0, 1e15, true, camera.electrons_per_s_at_V0);
    optional("background_e_per_s", 0, 1e12, false, camera.background_e_per_s);
    optional("read_noise_e", 0, 1e6, false, camera.read_noise_e);
    optional("gain_e_per_DN", 0, 1e6, true, camera.gain_e_per_DN);
    optional("bias_DN", 0, 65535, false, camera.bias_DN);
    optional("false_star_brightest_V", -5, 20, false, camera.false_star_brightest_V);
    std::optional<double> count;
    optional("hot_pixels", 0, 1e6, false, count);
    if (count) camera.hot_pixels = static_cast<int>(*count);
    count.reset();
    optional("false_stars", 0, 1e4, false, count);
    if (count) camera.false_stars = static_cast<int>(*count);
    if (image["bits"]) {
      camera.bits = static_cast<int>(r.bounded(image, "bits", ip, 8, 16));
      if (camera.bits != 8 && camera.bits != 16)
        r.fail(image["bits"], "'star_camera.image.bits' must be 8 or 16");
    }
    if (image["smear"]) camera.smear = r.boolean(image, "smear", ip);
  }
  return camera;
}
}  // namespace

double StarSensorScenario::truth_faintest_V_mag() const {
  return raw_stream ? std::max(raw_faintest_V_mag, limiting_magnitude) : limiting_magnitude + 0.5;
}

std::vector<double> StarCameraScenario::frame_times_s() const {
  std::vector<double> times;
  const auto frames =
      static_cast<std::size_t>(std::floor((frames_end_s - frames_begin_s) * frame_rate_Hz + 1e-9));
  for (std::size_t k = 0; k <= frames; ++k)
    times.push_back(frames_begin_s + static_cast<double>(k) / frame_rate_Hz);
  return times;
}

double Scenario::trajectory_first_s() const {
  double first = data_begin_rx_s;
  if (star_window_s) first = std::min(first, star_window_s->first);
  return std::max(0.0, std::floor(first - margin_s));
}
double Scenario::trajectory_last_s() const {
  double last = data_end_rx_s;
  if (star_window_s) last = std::max(last, star_window_s->second);
  if (star_camera) last = std::max(last, star_camera->frames_end_s);
  return std::ceil(last + margin_s);
}

void apply_overrides(Scenario& s, const ScenarioOverrides& overrides) {
  if (overrides.preflight_offset_B0_nT) {
    const double B0 = s.magnetometer.bias.B0_nT + *overrides.preflight_offset_B0_nT;
    if (B0 <= 0)
      throw DataError(fmt::format(
          "parameter preflight_offset_B0_nT = {} nT makes the pre-flight B0 {} nT: expected "
          "a positive bias field",
          *overrides.preflight_offset_B0_nT, B0));
    s.preflight_offset.B0_nT = *overrides.preflight_offset_B0_nT;
  }
  if (overrides.preflight_offset_gamma_deg)
    s.preflight_offset.gamma_deg = *overrides.preflight_offset_gamma_deg;
  if (overrides.preflight_offset_psi0_deg)
    s.preflight_offset.psi0_deg = *overrides.preflight_offset_psi0_deg;
  if (overrides.seed) {
    if (*overrides.seed < 0)
      throw DataError(
          fmt::format("parameter seed = {}: expected a non-negative integer", *overrides.seed));
    s.seed = static_cast<std::uint64_t>(*overrides.seed);
    if (s.star_sensor) s.star_sensor->seed = s.seed;
    if (s.star_camera) s.star_camera->seed = s.seed;
  }
  if (overrides.launch_utc && *overrides.launch_utc != s.launch_utc) {
    const geo::FlightClock old_clock(s.launch_utc);
    std::optional<geo::FlightClock> new_clock;
    try {
      new_clock.emplace(*overrides.launch_utc);
    } catch (const std::invalid_argument& error) {
      throw DataError(
          fmt::format("parameter launch_utc = '{}': {}", *overrides.launch_utc, error.what()));
    }
    // The Earth-fixed x axis in I at t_ref under each clock: C turns by the difference of its
    // right ascensions.
    const double t = s.attitude.t_ref_s;
    const auto ra_of_greenwich = [&](const geo::FlightClock& clock) {
      const geo::EarthRotation earth(clock, t, t + 1);
      const Eigen::Vector3d x = earth.ecef_to_inertial(t) * Eigen::Vector3d::UnitX();
      return std::atan2(x.y(), x.x());
    };
    const double turn = ra_of_greenwich(*new_clock) - ra_of_greenwich(old_clock);
    s.attitude.coning_center_ra_ref =
        std::remainder(s.attitude.coning_center_ra_ref + turn, 2 * std::numbers::pi);
    s.launch_utc = *overrides.launch_utc;
  }
}

Scenario read_scenario(const std::filesystem::path& file) {
  Scenario s;
  s.file = file;
  {
    std::error_code error;
    if (!std::filesystem::is_regular_file(file, error))
      throw DataError(fmt::format("{}: cannot open scenario file{}", file.string(),
                                  error ? fmt::format(" ({})", error.message()) : ""));
    s.text = read_text_file(file, "a scenario: UTF-8 text holding a YAML map");
  }
  YAML::Node root;
  try {
    root = YAML::Load(s.text);
  } catch (const YAML::ParserException& e) {
    throw DataError(fmt::format("{}:{}:{}: YAML syntax: {}", file.string(), e.mark.line + 1,
                                e.mark.column + 1, e.msg));
  }
  const Reader r(file);
  if (!root.IsMap())
    throw DataError(fmt::format("{}: expected a map of scenario keys", file.string()));
  if (root["sheets"])
    r.fail(root["sheets"],
           "'sheets' is not a scenario key: current sheets belong to the field model, so add "
           "fieldmodels.sheet_current stages on simulation.trajectory's outputs and a "
           "fieldmodels.composite, and feed its model to simulation.flight's 'field' input "
           "(pipelines/simulate-1978.yaml)");
  r.check_keys(root, "",
               {"name", "launch_utc", "site", "station", "trajectory", "attitude", "magnetometer",
                "telemetry", "seed", "star_sensor", "star_camera", "numerics"});

  s.name = r.text(root, "name");
  s.launch_utc = r.text(root, "launch_utc");
  try {
    (void)geo::FlightClock(s.launch_utc);
  } catch (const std::invalid_argument& error) {
    r.fail(root["launch_utc"], fmt::format("launch_utc: {}", error.what()));
  }
  const auto site = r.position(root, "site");
  s.site = {site.lat_deg * degree, site.lon_deg * degree, site.height_m};
  s.station = r.position(root, "station");

  // Trajectory (physics.md sec. 7).
  const auto tr = r.map(root, "trajectory", "",
                        {"apogee_time_s", "apogee_height_m", "azimuth_deg",
                         "horizontal_speed_m_per_s", "margin_s", "row_interval_s"});
  s.apogee_time_s = r.bounded(tr, "apogee_time_s", "trajectory.", 0, 1e5, true);
  s.apogee_height_m = r.bounded(tr, "apogee_height_m", "trajectory.", site.height_m, 1e8, true);
  s.azimuth = r.bounded(tr, "azimuth_deg", "trajectory.", -360, 360) * degree;
  s.horizontal_speed_m_per_s = r.bounded(tr, "horizontal_speed_m_per_s", "trajectory.", 0, 1e4);
  s.margin_s = r.bounded(tr, "margin_s", "trajectory.", 0, 1e4, false, 10.0);
  s.row_interval_s = r.bounded(tr, "row_interval_s", "trajectory.", 0, 60, true, 1.0);

  // Attitude (physics.md sec. 3): RA/DE of C and rho linear in t, omega_c constant,
  // omega_s a polynomial in (t - t_ref), CRA and SRA at t_ref.
  const auto at = r.map(root, "attitude", "",
                        {"t_ref_s", "RA_C_deg", "DE_C_deg", "rho_deg", "omega_c_deg_per_s",
                         "omega_s_deg_per_s", "CRA_ref_deg", "SRA_ref_deg"});
  auto& a = s.attitude;
  a.t_ref_s = r.number(at, "t_ref_s", "attitude.");
  auto linear = [&](const std::string& key, double& value_ref, double& rate) {
    auto c = r.polynomial(at, key, "attitude.", 2);
    c.resize(2, 0.0);
    value_ref = (c[0] + c[1] * a.t_ref_s) * degree;
    rate = c[1] * degree;
  };
  linear("RA_C_deg", a.coning_center_ra_ref, a.coning_center_ra_rate);
  linear("DE_C_deg", a.coning_center_de_ref, a.coning_center_de_rate);
  linear("rho_deg", a.coning_angle_ref, a.coning_angle_rate);
  a.coning_rate = r.number(at, "omega_c_deg_per_s", "attitude.") * degree;
  for (double c : r.polynomial(at, "omega_s_deg_per_s", "attitude.", 8))
    a.spin_rate_coefficients.push_back(c * degree);
  a.coning_rotation_ref = r.number(at, "CRA_ref_deg", "attitude.") * degree;
  a.spin_rotation_ref = r.number(at, "SRA_ref_deg", "attitude.") * degree;

  // Magnetometer (sec. 4, 4.1).
  const auto mag = r.map(root, "magnetometer", "",
                         {"K_Hz_per_nT", "f_R_Hz", "f_ref_Hz", "bias", "preflight_offset"});
  auto& m = s.magnetometer;
  m.K_Hz_per_nT = r.bounded(mag, "K_Hz_per_nT", "magnetometer.", 0, 1e3, true);
  m.f_R_Hz = r.bounded(mag, "f_R_Hz", "magnetometer.", 0, 1e12, true);
  const auto f_ref = mag["f_ref_Hz"];
  if (!f_ref)
    r.fail(mag, "missing required 'magnetometer.f_ref_Hz': expected a level in Hz or 'midway'");
  s.f_ref_where = r.where(f_ref);
  if (!(f_ref.IsScalar() && f_ref.Scalar() == "midway"))
    m.f_ref_Hz = r.bounded(mag, "f_ref_Hz", "magnetometer.", 0, 1e9, true);
  const auto bias =
      r.map(mag, "bias", "magnetometer.",
            {"B0_nT", "gamma_deg", "psi0_deg", "sigma_B0_nT", "sigma_gamma_deg", "sigma_psi0_deg"});
  const std::string bp = "magnetometer.bias.";
  m.bias = {r.bounded(bias, "B0_nT", bp, 0, 1e6),
            r.bounded(bias, "gamma_deg", bp, -90, 90),
            r.bounded(bias, "psi0_deg", bp, -360, 360),
            r.bounded(bias, "sigma_B0_nT", bp, 0, 1e6, false, 0.0),
            r.bounded(bias, "sigma_gamma_deg", bp, 0, 90, false, 0.0),
            r.bounded(bias, "sigma_psi0_deg", bp, 0, 90, false, 0.0)};
  // The pre-flight calibration flight.yaml states: the true bias above plus this offset (a
  // calibration that was off; the truth stays in truth_params.yaml). Absent: no offset.
  if (const auto offset = r.map(mag, "preflight_offset", "magnetometer.",
                                {"B0_nT", "gamma_deg", "psi0_deg"}, false)) {
    const std::string op = "magnetometer.preflight_offset.";
    s.preflight_offset = {r.bounded(offset, "B0_nT", op, -1e4, 1e4, false, 0.0),
                          r.bounded(offset, "gamma_deg", op, -10, 10, false, 0.0),
                          r.bounded(offset, "psi0_deg", op, -30, 30, false, 0.0)};
    if (m.bias.B0_nT + s.preflight_offset.B0_nT <= 0)
      r.fail(offset,
             fmt::format("'magnetometer.preflight_offset.B0_nT' = {} nT makes the "
                         "pre-flight B0 {} nT: expected a positive B0",
                         s.preflight_offset.B0_nT, m.bias.B0_nT + s.preflight_offset.B0_nT));
  }

  // Telemetry: data window and dropouts, in receiver time.
  const auto tel = r.map(root, "telemetry", "", {"data_window_rx_s", "dropouts"});
  const auto window = tel["data_window_rx_s"];
  if (!window || !window.IsSequence() || window.size() != 2)
    r.fail(window ? window : tel,
           "'telemetry.data_window_rx_s' must be a list [begin, end] of receiver times in s");
  s.data_begin_rx_s = r.scalar_number(window[0], "telemetry.data_window_rx_s[0]");
  s.data_end_rx_s = r.scalar_number(window[1], "telemetry.data_window_rx_s[1]");
  if (!(s.data_begin_rx_s > 0 && s.data_end_rx_s > s.data_begin_rx_s))
    r.fail(window, fmt::format("'telemetry.data_window_rx_s' = [{}, {}]: expected 0 < begin < end",
                               s.data_begin_rx_s, s.data_end_rx_s));
  if (s.data_end_rx_s + s.margin_s >= 2 * s.apogee_time_s)
    r.fail(window, fmt::format("'telemetry.data_window_rx_s' ends at {} s: the trajectory (with "
                               "margin_s {} s) must end before the payload falls back to the "
                               "site height at {} s",
                               s.data_end_rx_s, s.margin_s, 2 * s.apogee_time_s));
  // `dropouts:` left empty means none.
  if (const auto drops = tel["dropouts"]; drops && !drops.IsNull()) {
    if (!drops.IsSequence()) r.fail(drops, "'telemetry.dropouts' must be a list of maps");
    for (std::size_t i = 0; i < drops.size(); ++i) {
      const auto d = drops[i];
      const std::string path = fmt::format("telemetry.dropouts[{}].", i);
      if (!d.IsMap()) r.fail(d, fmt::format("'{}' must be a map", path));
      r.check_keys(d, path, {"start_rx_s", "duration_s", "duration_spins"});
      Scenario::Dropout drop;
      drop.where = r.where(d);
      drop.start_rx_s = r.bounded(d, "start_rx_s", path, s.data_begin_rx_s, s.data_end_rx_s);
      if (d["duration_s"].IsDefined() == d["duration_spins"].IsDefined())
        r.fail(d, fmt::format("'{}' needs exactly one of duration_s and duration_spins", path));
      if (d["duration_s"]) drop.duration_s = r.bounded(d, "duration_s", path, 0, 1e4, true);
      if (d["duration_spins"])
        drop.duration_spins = r.bounded(d, "duration_spins", path, 0, 1e5, true);
      s.dropouts.push_back(drop);
    }
  }

  s.seed = r.seed(root, "seed", "");
  if (root["star_sensor"]) {
    s.star_sensor = read_star_sensor(r, root, s);
    s.star_window_s = {s.star_sensor->window_begin_s, s.star_sensor->window_end_s};
  }

  if (root["star_camera"]) {
    s.star_camera = read_star_camera(r, root, s);
    // The spin counts and the slit sensor's transits belong to the spinning phase: their
    // windows end at the despin (the light time is milliseconds; receiver time is later).
    const double despin = s.star_camera->despin_t_s;
    if (s.data_end_rx_s > despin)
      r.fail(root["telemetry"]["data_window_rx_s"],
             fmt::format("'telemetry.data_window_rx_s' ends at {} s, after the despin at "
                         "star_camera.despin_t_s = {} s: the magnetometer's spin counts belong "
                         "to the spinning phase, so end the data window by then",
                         s.data_end_rx_s, despin));
    if (s.star_sensor && s.star_sensor->window_end_s > despin)
      r.fail(root["star_sensor"]["window_s"],
             fmt::format("'star_sensor.window_s' ends at {} s, after the despin at "
                         "star_camera.despin_t_s = {} s: the slit sensor needs the spin",
                         s.star_sensor->window_end_s, despin));
  }

  if (const auto num =
          r.map(root, "numerics", "", {"field_step_s", "search_steps_per_spin"}, false)) {
    s.field_step_s = r.bounded(num, "field_step_s", "numerics.", 0, 1, false, s.field_step_s);
    s.search_steps_per_spin = static_cast<std::int64_t>(
        r.bounded(num, "search_steps_per_spin", "numerics.", 16, 4096, false, 64.0));
  }
  return s;
}

}  // namespace larmor::simulation
