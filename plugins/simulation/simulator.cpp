#include "simulator.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <GeographicLib/Geodesic.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numbers>
#include <sstream>
#include <thread>

#include "larmor/atomic_file.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/physics/rlcd.hpp"
#include "larmor/units.hpp"

namespace larmor::simulation {

namespace fs = std::filesystem;
using units::degree;

// ---------------------------------------------------------------------------------------
// Trajectory

TrajectoryModel::TrajectoryModel(const Scenario& scenario)
    : scenario_(scenario),
      line_(GeographicLib::Geodesic::WGS84(),
            scenario.site.latitude / degree,
            scenario.site.longitude / degree,
            scenario.azimuth / degree) {
  // RK4 from launch (s = 0) to past the last row; nodes hold s and ds/dt for Hermite.
  const double t_last = scenario.trajectory_last_s() + 10;
  const auto steps = static_cast<std::size_t>(std::ceil(t_last / node_step_s_));
  const double h = node_step_s_;
  double s = 0;
  s_m_.push_back(s);
  rate_m_per_s_.push_back(ground_rate(s, 0));
  for (std::size_t k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * h;
    const double k1 = rate_m_per_s_.back();
    const double k2 = ground_rate(s + 0.5 * h * k1, t + 0.5 * h);
    const double k3 = ground_rate(s + 0.5 * h * k2, t + 0.5 * h);
    const double k4 = ground_rate(s + h * k3, t + h);
    s += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6;
    s_m_.push_back(s);
    rate_m_per_s_.push_back(ground_rate(s, t + h));
  }
}

double TrajectoryModel::height_m(double t) const {
  const double x = 1 - t / scenario_.apogee_time_s;
  return scenario_.site.height + (scenario_.apogee_height_m - scenario_.site.height) * (1 - x * x);
}

double TrajectoryModel::ground_rate(double s_m, double t) const {
  double lat_deg = 0, lon_deg = 0, azi_deg = 0;
  line_.Position(s_m, lat_deg, lon_deg, azi_deg);
  const double a = geo::wgs84_equatorial_radius();
  const double b = geo::wgs84_polar_radius();
  const double e2 = 1 - (b * b) / (a * a);
  const double sin_lat = std::sin(lat_deg * degree);
  const double w = 1 - e2 * sin_lat * sin_lat;
  const double N = a / std::sqrt(w);
  const double M = a * (1 - e2) / (w * std::sqrt(w));
  const double h = height_m(t);
  const double north = (1 + h / M) * std::cos(azi_deg * degree);
  const double east = (1 + h / N) * std::sin(azi_deg * degree);
  return scenario_.horizontal_speed_m_per_s / std::hypot(north, east);
}

double TrajectoryModel::ground_distance_m(double t) const {
  // Before launch (a margin reaching below t = 0): straight on at the launch rate.
  if (t <= 0) return rate_m_per_s_.front() * t;
  const double x = t / node_step_s_;
  const auto k = std::min(static_cast<std::size_t>(x), s_m_.size() - 2);
  const double u = x - static_cast<double>(k), h = node_step_s_;
  const double u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * s_m_[k] + (u3 - 2 * u2 + u) * h * rate_m_per_s_[k] +
         (-2 * u3 + 3 * u2) * s_m_[k + 1] + (u3 - u2) * h * rate_m_per_s_[k + 1];
}

geo::Geodetic TrajectoryModel::at(double t) const {
  double lat_deg = 0, lon_deg = 0;
  line_.Position(ground_distance_m(t), lat_deg, lon_deg);
  return {lat_deg * degree, lon_deg * degree, height_m(t)};
}

// ---------------------------------------------------------------------------------------
// Products

std::shared_ptr<FlightMeta> make_meta(const Scenario& s, std::optional<double> f_ref_Hz) {
  auto meta = std::make_shared<FlightMeta>();
  meta->name = s.name;
  meta->launch_utc = s.launch_utc;
  meta->station = s.station;
  meta->magnetometer = s.magnetometer;
  meta->magnetometer->f_ref_Hz = f_ref_Hz;
  auto& preflight = meta->magnetometer->bias;  // the calibration the flight states
  preflight.B0_nT += s.preflight_offset.B0_nT;
  preflight.gamma_deg += s.preflight_offset.gamma_deg;
  preflight.psi0_deg += s.preflight_offset.psi0_deg;
  if (s.star_sensor) {
    const auto& star = *s.star_sensor;
    meta->star_sensor = FlightMeta::StarSensor{.eta_deg = star.eta_deg,
                                               .fov_deg = star.fov_deg,
                                               .slit_width_deg = star.slit_width_deg,
                                               .sample_rate_Hz = star.sample_rate_Hz,
                                               .t0_s = star.window_begin_s,
                                               .limiting_magnitude = star.limiting_magnitude};
  }
  if (s.star_camera) meta->star_camera = flight_star_camera(*s.star_camera);
  meta->metadata["scenario"] = s.file.string();
  meta->metadata["seed"] = std::to_string(s.seed);
  return meta;
}

std::shared_ptr<Trajectory> make_trajectory(const Scenario& s) {
  return make_trajectory(s, TrajectoryModel(s));
}

std::shared_ptr<Trajectory> make_trajectory(const Scenario& s, const TrajectoryModel& model) {
  std::vector<double> t, lat, lon, h;
  const double first = s.trajectory_first_s(), last = s.trajectory_last_s();
  const auto rows = static_cast<std::size_t>(std::floor((last - first) / s.row_interval_s + 1e-9));
  for (std::size_t i = 0; i <= rows; ++i) {
    const double ti = first + static_cast<double>(i) * s.row_interval_s;
    const auto p = model.at(ti);
    t.push_back(ti);
    lat.push_back(p.latitude / degree);
    lon.push_back(p.longitude / degree);
    h.push_back(p.height);
  }
  auto trajectory = std::make_shared<Trajectory>();
  trajectory->set(Trajectory::t_s, std::move(t));
  trajectory->set(Trajectory::lat_deg, std::move(lat));
  trajectory->set(Trajectory::lon_deg, std::move(lon));
  trajectory->set(Trajectory::height_m, std::move(h));
  trajectory->metadata["source"] = s.file.string();
  return trajectory;
}

namespace {

// The field along the trajectory in I (nT). The model is evaluated on a uniform time grid
// (FlightField: one ERFA grid for the whole flight) and interpolated by the 4-point cubic
// Lagrange formula: the field changes on the time scales of the trajectory (minutes) and
// the Earth's rotation, so a 0.02 s grid leaves errors ~1e-9 nT in smooth parts and ~1e-3 nT
// next to a sheet face (a kink in the field). The maximum at every interval's midpoint (where
// the cubic's error peaks) is measured against the model and reported.
class FieldAlongTrack {
 public:
  FieldAlongTrack(const FieldModel& model,
                  const geo::FlightClock& clock,
                  const TrajectoryModel& track,
                  double t_begin,
                  double t_end,
                  double step,
                  StageContext& context)
      : track_(track),
        field_(model, clock, t_begin - 3 * step, t_end + 3 * step, context),
        t0_(t_begin - 2 * step),
        step_(step) {
    if (step_ <= 0) return;
    const auto n = static_cast<std::size_t>(std::ceil((t_end - t_begin) / step_)) + 5;
    nodes_.reserve(n);
    for (std::size_t k = 0; k < n; ++k)
      nodes_.push_back(exact(t0_ + static_cast<double>(k) * step_));
    for (std::size_t k = 1; k + 2 < n; ++k) {
      const double t = t0_ + (static_cast<double>(k) + 0.5) * step_;
      max_midpoint_error_nT_ = std::max(max_midpoint_error_nT_, (inertial(t) - exact(t)).norm());
    }
  }

  [[nodiscard]] Eigen::Vector3d exact(double t) const {
    return field_.at(t, track_.at(t)).inertial_nT;
  }

  [[nodiscard]] Eigen::Vector3d inertial(double t) const {
    if (step_ <= 0) return exact(t);
    const double x = (t - t0_) / step_;
    const auto k = std::clamp<std::ptrdiff_t>(static_cast<std::ptrdiff_t>(std::floor(x)), 1,
                                              static_cast<std::ptrdiff_t>(nodes_.size()) - 3);
    const double u = x - static_cast<double>(k);
    const auto i = static_cast<std::size_t>(k);
    // Lagrange weights for nodes at u = -1, 0, 1, 2.
    const double wm = -u * (u - 1) * (u - 2) / 6, w0 = (u + 1) * (u - 1) * (u - 2) / 2,
                 w1 = -(u + 1) * u * (u - 2) / 2, w2 = (u + 1) * u * (u - 1) / 6;
    return wm * nodes_[i - 1] + w0 * nodes_[i] + w1 * nodes_[i + 1] + w2 * nodes_[i + 2];
  }

  [[nodiscard]] double max_midpoint_error_nT() const { return max_midpoint_error_nT_; }
  [[nodiscard]] const FlightField& flight_field() const { return field_; }

 private:
  const TrajectoryModel& track_;
  FlightField field_;
  double t0_, step_;
  std::vector<Eigen::Vector3d> nodes_;
  double max_midpoint_error_nT_ = 0;
};

// splitmix64: the counter phases depend on the seed alone, on every platform and library
// (std::uniform_real_distribution is implementation-defined).
double unit_random(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

// An angle in radians as degrees in [0, 360).
double wrapped_deg(double angle_rad) {
  return geo::wrap_360(angle_rad / degree);
}

// A YAML double-quoted scalar's contents.
std::string yaml_quoted(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c == '\n' ? ' ' : c;
  }
  return out;
}

// The sheets among a model's perturbations, one row each from its truth parameters.
std::shared_ptr<TruthSheets> truth_sheets_of(const FieldModel& model) {
  const std::array columns{TruthSheets::t_enter_s,   TruthSheets::t_exit_s,
                           TruthSheets::J_A_per_m2,  TruthSheets::orientation_deg,
                           TruthSheets::thickness_m, TruthSheets::jump_nT};
  std::array<std::vector<double>, columns.size()> values;
  for (const auto& perturbation : model.perturbations()) {
    if (perturbation->truth_kind != "sheet_current") continue;
    for (std::size_t c = 0; c < columns.size(); ++c) {
      const auto& parameters = perturbation->truth_parameters;
      const auto found = std::find_if(parameters.begin(), parameters.end(),
                                      [&](const auto& p) { return p.first == columns[c].name; });
      if (found == parameters.end())
        throw std::logic_error(fmt::format("sheet perturbation '{}' has no truth parameter {}",
                                           perturbation->description(), columns[c].name));
      values[c].push_back(found->second);
    }
  }
  auto sheets = std::make_shared<TruthSheets>();
  for (std::size_t c = 0; c < columns.size(); ++c) sheets->set(columns[c], std::move(values[c]));
  return sheets;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

namespace {

// A StageContext that keeps the messages of a worker thread for the stage's own context, and
// passes the host's stop request through.
class BufferedContext final : public StageContext {
 public:
  BufferedContext(std::string id, const StageContext& stage) : id_(std::move(id)), stage_(stage) {}
  [[nodiscard]] bool stop_requested() const override { return stage_.stop_requested(); }
  // On the worker's own thread: what it throws, result() rethrows on the stage's.
  void throw_if_stopped() const override { stage_.throw_if_stopped(); }
  [[nodiscard]] std::string_view stage_id() const override { return id_; }
  void log(LogLevel level, std::string message) override {
    messages_.emplace_back(level, std::move(message));
  }
  void progress(double) override {}
  void record_input_file(const std::filesystem::path& file) override { files_.push_back(file); }
  void replay(StageContext& context) const {
    for (const auto& [level, message] : messages_) context.log(level, message);
    for (const auto& file : files_) context.record_input_file(file);
  }

 private:
  std::string id_;
  const StageContext& stage_;
  std::vector<std::pair<LogLevel, std::string>> messages_;
  std::vector<std::filesystem::path> files_;
};

// simulate_stars on a thread started at construction; result() joins it, replays its log and
// rethrows what it threw. The destructor joins too, so an error in the magnetometer part
// never leaves the thread running on a destroyed frame.
class StarSimulationThread {
 public:
  StarSimulationThread(const Scenario& s,
                       const StarCatalogue* catalogue,
                       const std::function<double(double)>& light_time_s,
                       unsigned threads,
                       const StageContext& stage)
      : context_("stars", stage) {
    if (!s.star_sensor) {
      result_ = no_star_data();
      return;
    }
    worker_ = std::jthread([this, &s, catalogue, light_time_s, threads] {
      try {
        result_ = simulate_stars(s, *catalogue, light_time_s, threads, context_);
      } catch (...) {
        error_ = std::current_exception();
      }
    });
  }
  StarSimulation result(StageContext& context) {
    if (worker_.joinable()) worker_.join();
    context_.replay(context);
    if (error_) std::rethrow_exception(error_);
    return std::move(result_);
  }

 private:
  BufferedContext context_;
  StarSimulation result_;
  std::exception_ptr error_;
  std::jthread worker_;  // last: joined before the members it writes are destroyed
};

}  // namespace

SimulatedFlight simulate(const Scenario& s,
                         const FieldModel& model,
                         StageContext& context,
                         const StarCatalogue* catalogue,
                         unsigned threads) {
  const TrajectoryModel track(s);
  return simulate(s, track, make_trajectory(s, track), model, context, catalogue, threads);
}

SimulatedFlight simulate(const Scenario& s,
                         const TrajectoryModel& track,
                         std::shared_ptr<Trajectory> trajectory,
                         const FieldModel& model,
                         StageContext& context,
                         const StarCatalogue* catalogue,
                         unsigned threads) {
  const auto start = std::chrono::steady_clock::now();
  if (s.star_sensor && catalogue == nullptr)
    throw DataError(fmt::format(
        "{}: the scenario has a star_sensor block, but no star catalogue is connected: connect "
        "a starsensor.catalogue stage's catalogue to simulation.flight's input 'catalogue'",
        s.file.string()));
  if (s.star_camera && catalogue == nullptr)
    throw DataError(fmt::format(
        "{}: the scenario has a star_camera block, but no star catalogue is connected: connect "
        "a starsensor.catalogue stage's catalogue to simulation.flight's input 'catalogue'",
        s.file.string()));
  auto meta = make_meta(s, std::nullopt);  // f_ref_Hz once it is known
  const geo::FlightClock clock = meta->clock();
  const auto& attitude = s.attitude;
  const physics::ScalarMagnetometer magnetometer{
      s.magnetometer.K_Hz_per_nT,
      {s.magnetometer.bias.B0_nT, s.magnetometer.bias.gamma_deg * degree,
       s.magnetometer.bias.psi0_deg * degree}};
  const geo::Geodetic station{s.station.lat_deg * degree, s.station.lon_deg * degree,
                              s.station.height_m};
  auto light_time_s = [&](double t) {
    return geo::straight_line_distance(track.at(t), station) / units::speed_of_light_m_per_s;
  };

  // The star sensor, in the same light-time model as the counts, on threads of its own while
  // this one counts the magnetometer's spins: they share nothing but the (const) trajectory
  // model and the scenario.
  StarSimulationThread star_simulation(s, catalogue, light_time_s, threads, context);

  // Payload-time span: the receiver window moved back by the light time (plus 1 ms, so no
  // spin of the window is lost; spins are then selected on their receiver times).
  const double t_begin = s.data_begin_rx_s - light_time_s(s.data_begin_rx_s) - 1e-3;
  const double t_end = s.data_end_rx_s - light_time_s(s.data_end_rx_s);

  // Apparent spin period ~ 2 pi / (omega_s + omega_c cos rho) (physics.md sec. 4.1).
  double shortest_period_s = INFINITY;
  for (double t = t_begin; t <= t_end + 1; t += 1) {
    const auto angles = attitude.angles(t);
    const double rate =
        attitude.spin_rate(t) + attitude.coning_rate * std::cos(angles.coning_angle);
    if (!(rate > 0))
      throw DataError(
          fmt::format("{}: attitude: the apparent spin rate omega_s + omega_c cos rho "
                      "is {} deg/s at t = {} s: expected a positive rate over the "
                      "data window",
                      s.file.string(), rate / degree, t));
    shortest_period_s = std::min(shortest_period_s, 2 * std::numbers::pi / rate);
  }

  const FieldAlongTrack field(model, clock, track, t_begin - 1, t_end + 1, s.field_step_s, context);
  const double grid_seconds = seconds_since(start);
  const Eigen::Vector3d bias_nT = magnetometer.bias.body_vector_nT();
  const double K = magnetometer.K_Hz_per_nT;
  auto frequency = [&](double t) {
    return K * (attitude.body_to_inertial(t).transpose() * field.inertial(t) + bias_nT).norm();
  };

  // Per-spin extremes of f on a grid of 1/128 spin, refined by a parabola through the three
  // samples around each extreme (error ~1e-2 Hz): the level must lie above every spin's
  // minimum and below every spin's maximum.
  double highest_min = -INFINITY, lowest_max = INFINITY;
  {
    const double step = shortest_period_s / 128;
    const auto n = static_cast<std::size_t>(std::ceil((t_end - t_begin) / step)) + 1;
    std::vector<double> f(n);
    for (std::size_t i = 0; i < n; ++i) f[i] = frequency(t_begin + static_cast<double>(i) * step);
    for (std::size_t i = 1; i + 1 < n; ++i) {
      const double curvature = f[i + 1] - 2 * f[i] + f[i - 1];
      const bool is_max = f[i] > f[i - 1] && f[i] >= f[i + 1];
      const bool is_min = f[i] < f[i - 1] && f[i] <= f[i + 1];
      if (!is_max && !is_min) continue;
      const double slope = f[i + 1] - f[i - 1];
      const double value = curvature != 0 ? f[i] - slope * slope / (8 * curvature) : f[i];
      if (is_max) lowest_max = std::min(lowest_max, value);
      if (is_min) highest_min = std::max(highest_min, value);
    }
  }
  if (!(highest_min < lowest_max))
    throw DataError(fmt::format(
        "{}: no fixed RLCD level is crossed by every spin: the largest per-spin minimum of f "
        "({:.1f} Hz) is above the smallest per-spin maximum ({:.1f} Hz) over the data window",
        s.file.string(), highest_min, lowest_max));
  const double f_ref = s.magnetometer.f_ref_Hz ? *s.magnetometer.f_ref_Hz
                                               : std::round(0.5 * (highest_min + lowest_max));
  if (!(f_ref > highest_min && f_ref < lowest_max))
    throw DataError(fmt::format(
        "{}: magnetometer.f_ref_Hz = {} Hz is not crossed by every spin of the data window "
        "({}-{} s receiver time): expected a level between the largest per-spin minimum and the "
        "smallest per-spin maximum of f, {:.1f} < f_ref_Hz < {:.1f} Hz (mid-way {:.0f} Hz)",
        s.f_ref_where, f_ref, s.data_begin_rx_s, s.data_end_rx_s, highest_min, lowest_max,
        0.5 * (highest_min + lowest_max)));

  std::uint64_t random_state = s.seed;
  physics::RlcdSettings settings;
  settings.level_Hz = f_ref;
  settings.reference_frequency_Hz = s.magnetometer.f_R_Hz;
  settings.larmor_phase_cycles = unit_random(random_state);
  settings.reference_phase_cycles = unit_random(random_state);
  settings.search_step_s = shortest_period_s / static_cast<double>(s.search_steps_per_spin);
  settings.t_begin_s = t_begin;
  settings.t_end_s = t_end;
  const auto count_start = std::chrono::steady_clock::now();
  context.throw_if_stopped();
  const auto records = physics::count_spins(frequency, settings);
  context.throw_if_stopped();
  const double count_seconds = seconds_since(count_start);
  if (records.empty())
    throw DataError(fmt::format("{}: no complete spin in the data window", s.file.string()));
  // A crossing missed by the search grid would merge two spins: every period must be close to
  // the apparent one.
  for (const auto& r : records)
    if (r.t3_s - r.t1_s > 1.5 * shortest_period_s * 1.05)
      throw DataError(fmt::format(
          "{}: the spin at t = {:.3f} s lasts {:.4f} s, more than 1.5 apparent periods: crossings "
          "were missed; raise numerics.search_steps_per_spin ({})",
          s.file.string(), r.t1_s, r.t3_s - r.t1_s, s.search_steps_per_spin));

  // Receiver times, the data window and dropouts (all in receiver time).
  struct Kept {
    const physics::SpinRecord* record;
    std::int64_t spin;
    double t1_rx;
  };
  std::vector<double> t1_rx(records.size()), t3_rx(records.size());
  for (std::size_t i = 0; i < records.size(); ++i) {
    t1_rx[i] = records[i].t1_s + light_time_s(records[i].t1_s);
    t3_rx[i] = records[i].t3_s + light_time_s(records[i].t3_s);
  }
  std::vector<std::pair<double, double>> lost;  // receiver-time windows
  std::string dropout_text;
  for (const auto& d : s.dropouts) {
    double duration = d.duration_s.value_or(0);
    if (d.duration_spins) {
      // The apparent period of the spin in progress at the dropout's start.
      std::size_t i = 0;
      while (i + 1 < records.size() && t3_rx[i] <= d.start_rx_s) ++i;
      duration = *d.duration_spins * (t3_rx[i] - t1_rx[i]);
    }
    lost.emplace_back(d.start_rx_s, d.start_rx_s + duration);
  }
  std::vector<Kept> kept;
  std::vector<std::int64_t> dropped_spins;
  std::optional<std::size_t> first;
  for (std::size_t i = 0; i < records.size(); ++i) {
    if (t1_rx[i] < s.data_begin_rx_s || t3_rx[i] > s.data_end_rx_s) continue;
    if (!first) first = i;
    const auto spin = static_cast<std::int64_t>(i - *first);
    const bool in_dropout = std::any_of(lost.begin(), lost.end(), [&](const auto& w) {
      return t1_rx[i] < w.second && t3_rx[i] > w.first;
    });
    if (in_dropout)
      dropped_spins.push_back(spin);
    else
      kept.push_back({&records[i], spin, t1_rx[i]});
  }
  if (kept.empty())
    throw DataError(fmt::format("{}: every spin of the data window is lost", s.file.string()));

  // Products.
  SimulatedFlight out;
  out.f_ref_Hz = f_ref;
  out.f_ref_low_Hz = highest_min;
  out.f_ref_high_Hz = lowest_max;
  out.field_interpolation_error_nT = field.max_midpoint_error_nT();
  out.spins_counted = kept.size() + dropped_spins.size();
  out.spins_dropped = dropped_spins.size();
  meta->magnetometer->f_ref_Hz = f_ref;
  out.meta = std::move(meta);
  out.trajectory = std::move(trajectory);

  const std::size_t n = kept.size();
  std::vector<std::int64_t> spin(n), R1(n), R2(n), C1(n), C2(n);
  std::vector<double> t1(n);
  std::vector<double> t_max(n), t_mid(n), Bg(n), theta(n), theta_c(n), phi_c(n), SRA(n), CRA(n),
      rho(n), RA_C(n), DE_C(n), Bg_mid(n), theta_mid(n);
  for (std::size_t k = 0; k < n; ++k) {
    const auto& r = *kept[k].record;
    spin[k] = kept[k].spin;
    t1[k] = kept[k].t1_rx;
    R1[k] = r.R1;
    R2[k] = r.R2;
    C1[k] = r.C1;
    C2[k] = r.C2;
    // Truth from the model itself (not the interpolated grid) and the attitude.
    t_max[k] = r.t_peak_s;
    t_mid[k] = 0.5 * (r.t1_s + r.t3_s);
    const Eigen::Vector3d B = field.exact(t_max[k]), B_mid = field.exact(t_mid[k]);
    const auto a = physics::field_angles(B, attitude.coning_to_inertial(t_max[k]),
                                         attitude.body_to_inertial(t_max[k]));
    const auto a_mid = physics::field_angles(B_mid, attitude.coning_to_inertial(t_mid[k]),
                                             attitude.body_to_inertial(t_mid[k]));
    const auto angles = attitude.angles(t_max[k]);
    const auto C = attitude.coning_center_ra_de(t_max[k]);
    Bg[k] = B.norm();
    theta[k] = a.theta / degree;
    theta_c[k] = a.theta_c / degree;
    phi_c[k] = wrapped_deg(a.phi_c);
    SRA[k] = wrapped_deg(angles.spin_rotation);
    CRA[k] = wrapped_deg(angles.coning_rotation);
    rho[k] = angles.coning_angle / degree;
    RA_C[k] = wrapped_deg(C.right_ascension);
    DE_C[k] = C.declination / degree;
    Bg_mid[k] = B_mid.norm();
    theta_mid[k] = a_mid.theta / degree;
  }
  auto truth = std::make_shared<TruthSpins>();
  truth->set(TruthSpins::spin, spin);
  truth->set(TruthSpins::t_max_s, std::move(t_max));
  truth->set(TruthSpins::t_mid_s, std::move(t_mid));
  truth->set(TruthSpins::Bg_nT, std::move(Bg));
  truth->set(TruthSpins::theta_deg, std::move(theta));
  truth->set(TruthSpins::theta_c_deg, std::move(theta_c));
  truth->set(TruthSpins::phi_c_deg, std::move(phi_c));
  truth->set(TruthSpins::SRA_deg, std::move(SRA));
  truth->set(TruthSpins::CRA_deg, std::move(CRA));
  truth->set(TruthSpins::rho_deg, std::move(rho));
  truth->set(TruthSpins::RA_C_deg, std::move(RA_C));
  truth->set(TruthSpins::DE_C_deg, std::move(DE_C));
  truth->set(TruthSpins::Bg_mid_nT, std::move(Bg_mid));
  truth->set(TruthSpins::theta_mid_deg, std::move(theta_mid));
  truth->metadata["scenario"] = s.file.string();
  truth->metadata["field_model"] = model.info().name;
  // The bias the simulation flew (flight.yaml may state an offset pre-flight calibration).
  truth->metadata["true_B0_nT"] = fmt::format("{}", s.magnetometer.bias.B0_nT);
  truth->metadata["true_gamma_deg"] = fmt::format("{}", s.magnetometer.bias.gamma_deg);
  truth->metadata["true_psi0_deg"] = fmt::format("{}", s.magnetometer.bias.psi0_deg);
  out.truth = truth;

  auto spins = std::make_shared<SpinCounts>();
  spins->set(SpinCounts::spin, std::move(spin));
  spins->set(SpinCounts::t1_rx_s, std::move(t1));
  spins->set(SpinCounts::R1, std::move(R1));
  spins->set(SpinCounts::R2, std::move(R2));
  spins->set(SpinCounts::C1, std::move(C1));
  spins->set(SpinCounts::C2, std::move(C2));
  spins->set_flags(std::vector<std::uint32_t>(n, 0));
  spins->always_write_flags = true;
  spins->metadata["source"] = s.file.string();
  out.spins = spins;

  // The star sensor (started at the top).
  out.stars = star_simulation.result(context);
  // The star camera of the despun phase.
  out.camera = s.star_camera ? simulate_camera(s, *catalogue, light_time_s, threads, context)
                             : no_camera_data();

  // The field model's perturbations as truth: every sheet as a row, each perturbation's
  // description and parameters in truth_params.yaml (what telemetry.flight_folder reads back).
  out.truth_sheets = truth_sheets_of(model);
  std::string perturbations_text;
  for (const auto& perturbation : model.perturbations()) {
    perturbations_text +=
        fmt::format("  - description: \"{}\"\n", yaml_quoted(perturbation->description()));
    if (!perturbation->truth_kind.empty())
      perturbations_text += fmt::format("    kind: {}\n", perturbation->truth_kind);
    for (const auto& [name, value] : perturbation->truth_parameters)
      perturbations_text += fmt::format("    {}: {}\n", name, value);
  }

  // truth_params.yaml: what the run used, then the scenario verbatim.
  std::string dropped_text;
  for (std::size_t i = 0; i < dropped_spins.size(); ++i)
    dropped_text += fmt::format("{}{}", i ? ", " : "", dropped_spins[i]);
  std::string windows_text;
  for (std::size_t i = 0; i < lost.size(); ++i)
    windows_text += fmt::format("{}[{}, {}]", i ? ", " : "", lost[i].first, lost[i].second);
  std::string scenario_block;
  std::istringstream lines(s.text);
  for (std::string line; std::getline(lines, line);) scenario_block += "  " + line + "\n";
  out.truth_params_yaml = fmt::format(
      "# Simulator truth (formats.md): the parameters of simulation.flight's run.\n"
      "scenario_file: {}\n"
      "seed: {}\n"
      "launch_utc: {}  # the scenario's unless a stage parameter moved it\n"
      "RA_C_ref_deg: {}  # RA of C at t_ref_s (it turns with the Earth when the launch moves)\n"
      "larmor_phase_cycles: {}\n"
      "reference_phase_cycles: {}\n"
      "bias:  # the bias the simulation flew; flight.yaml states the pre-flight calibration\n"
      "  B0_nT: {}\n  gamma_deg: {}\n  psi0_deg: {}\n"
      "field_model:\n  name: \"{}\"\n  source: \"{}\"\n"
      "perturbations:{}\n{}"
      "f_ref_Hz: {}\n"
      "f_ref_allowed_Hz: [{:.3f}, {:.3f}]  # largest per-spin minimum, smallest per-spin maximum\n"
      "spins_in_window: {}\n"
      "dropout_windows_rx_s: [{}]\n"
      "dropped_spins: [{}]\n"
      "numerics:\n  field_step_s: {}\n  field_interpolation_max_error_nT: {:.3e}\n"
      "  search_step_s: {}\n"
      "{}{}"
      "scenario: |\n{}",
      s.file.string(), s.seed, s.launch_utc, s.attitude.coning_center_ra_ref / degree,
      settings.larmor_phase_cycles, settings.reference_phase_cycles, s.magnetometer.bias.B0_nT,
      s.magnetometer.bias.gamma_deg, s.magnetometer.bias.psi0_deg, yaml_quoted(model.info().name),
      yaml_quoted(model.info().source), perturbations_text.empty() ? " []" : "", perturbations_text,
      f_ref, highest_min, lowest_max, out.spins_counted, windows_text, dropped_text, s.field_step_s,
      out.field_interpolation_error_nT, settings.search_step_s, out.stars.truth_params_yaml,
      out.camera.truth_params_yaml, scenario_block);

  // A count is one Larmor cycle in a half spin: the field error's worth is K dB T/2.
  const double error_cycles = K * out.field_interpolation_error_nT * 0.5 * shortest_period_s;
  context.info(
      "simulated {} spins ({} kept, {} lost to dropouts: [{}]) in {:.3f} s: field grid {:.3f} s "
      "(step {} s, max interpolation error {:.2e} nT = {:.1e} Larmor cycles per half spin), "
      "counting {:.3f} s ({:.0f} spins/s); f_ref {} Hz in ({:.1f}, {:.1f}) Hz",
      out.spins_counted, kept.size(), dropped_spins.size(), dropped_text, seconds_since(start),
      grid_seconds, s.field_step_s, out.field_interpolation_error_nT, error_cycles, count_seconds,
      static_cast<double>(records.size()) / count_seconds, f_ref, highest_min, lowest_max);
  if (error_cycles > 0.01)
    context.warn(
        "field interpolation error {:.2e} nT is {:.2e} Larmor cycles per half spin: "
        "lower numerics.field_step_s",
        out.field_interpolation_error_nT, error_cycles);
  return out;
}

// ---------------------------------------------------------------------------------------
// Flight folder

void write_flight_csv(const fs::path& file, const Table& table, const std::string& comment) {
  Table bare = table;
  bare.metadata.clear();
  bare.always_write_flags = false;
  write_file_atomically(file, [&](std::ostream& out) {
    out << comment;
    bare.write(out);
  });
}

void write_flight_folder(const SimulatedFlight& flight, const fs::path& target) {
  const fs::path folder = target.has_filename() ? target : target.parent_path();
  if (fs::exists(folder)) {
    const bool replaceable =
        fs::is_directory(folder) && (fs::is_empty(folder) || fs::exists(folder / "flight.yaml"));
    if (!replaceable)
      throw DataError(fmt::format(
          "output_folder {} exists and is not a flight folder: expected a new path, an empty "
          "folder or an earlier flight folder to replace",
          folder.string()));
  }
  if (folder.has_parent_path()) fs::create_directories(folder.parent_path());
  const std::string pid = std::to_string(::getpid());
  const fs::path building = folder.string() + ".partial-" + pid;
  const fs::path previous = folder.string() + ".previous-" + pid;
  fs::remove_all(building);
  fs::create_directory(building);
  try {
    const std::string header = fmt::format(
        "# Simulated flight '{}' from scenario {} (larmor simulation.flight).\n", flight.meta->name,
        flight.meta->metadata.count("scenario") ? flight.meta->metadata.at("scenario")
                                                : std::string("?"));
    std::ostringstream meta;
    flight.meta->write(meta);
    write_file_atomically(building / "flight.yaml", header + meta.str());
    write_flight_csv(building / "trajectory.csv", *flight.trajectory, header);
    write_flight_csv(building / "magnetometer_spins.csv", *flight.spins, header);
    write_flight_csv(building / "truth_spins.csv", *flight.truth, header);
    write_file_atomically(building / "truth_params.yaml", flight.truth_params_yaml);
    if (flight.stars.simulated) write_star_files(flight.stars, building, header);
    if (flight.camera.simulated) write_camera_files(flight.camera, building, header);
    if (fs::exists(folder)) fs::rename(folder, previous);
    fs::rename(building, folder);
    fs::remove_all(previous);
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(building, ignored);
    if (!fs::exists(folder, ignored) && fs::exists(previous, ignored))
      fs::rename(previous, folder, ignored);
    throw;
  }
}

}  // namespace larmor::simulation
