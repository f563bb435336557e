#include "larmor/flight/flight.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <ostream>
#include <stdexcept>

#include "larmor/context.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/units.hpp"

namespace larmor {

const char* flight::library_version() {
  return LARMOR_FLIGHT_VERSION_STRING;
}

void FlightMeta::write(std::ostream& out) const {
  out << fmt::format("name: {}\nlaunch_utc: {}\n", name, launch_utc);
  out << fmt::format("station:\n  lat_deg: {}\n  lon_deg: {}\n  height_m: {}\n", station.lat_deg,
                     station.lon_deg, station.height_m);
  if (magnetometer) {
    const auto& m = *magnetometer;
    out << fmt::format("magnetometer:\n  K_Hz_per_nT: {}\n  f_R_Hz: {}\n", m.K_Hz_per_nT, m.f_R_Hz);
    if (m.f_ref_Hz) out << fmt::format("  f_ref_Hz: {}\n", *m.f_ref_Hz);
    out << fmt::format(
        "  bias:\n    B0_nT: {}\n    gamma_deg: {}\n    psi0_deg: {}\n    sigma_B0_nT: {}\n"
        "    sigma_gamma_deg: {}\n",
        m.bias.B0_nT, m.bias.gamma_deg, m.bias.psi0_deg, m.bias.sigma_B0_nT,
        m.bias.sigma_gamma_deg);
    if (m.bias.sigma_psi0_deg > 0)
      out << fmt::format("    sigma_psi0_deg: {}\n", m.bias.sigma_psi0_deg);
  }
  if (star_sensor) {
    const auto& s = *star_sensor;
    out << fmt::format(
        "star_sensor:\n  eta_deg: {}\n  fov_deg: {}\n  slit_width_deg: {}\n  sample_rate_Hz: {}\n"
        "  t0_s: {}\n  limiting_magnitude: {}\n",
        s.eta_deg, s.fov_deg, s.slit_width_deg, s.sample_rate_Hz, s.t0_s, s.limiting_magnitude);
  }
  if (star_camera) {
    // Shortest round-trip numbers ({}), so the block reads back to the same values.
    const auto& c = *star_camera;
    const auto& q = c.q_body_from_camera;
    out << fmt::format("star_camera:\n  q_body_from_camera: [{}, {}, {}, {}]\n", q[0], q[1], q[2],
                       q[3]);
    if (c.pixel_size_um && c.focal_length_mm)
      out << fmt::format("  pixel_size_um: {}\n  focal_length_mm: {}\n", *c.pixel_size_um,
                         *c.focal_length_mm);
    if (c.fov_deg) out << fmt::format("  fov_deg: {}\n", *c.fov_deg);
    out << fmt::format("  fov_min_deg: {}\n  fov_max_deg: {}\n", c.fov_min_deg, c.fov_max_deg);
    if (c.distortion_k1) out << fmt::format("  distortion_k1: {}\n", *c.distortion_k1);
  }
}

const FlightMeta::Magnetometer& FlightMeta::require_magnetometer() const {
  if (!magnetometer)
    throw DataError(fmt::format("flight '{}' has no magnetometer block in flight.yaml", name));
  return *magnetometer;
}

geo::FlightClock FlightMeta::clock() const {
  try {
    return geo::FlightClock(launch_utc);
  } catch (const std::invalid_argument& error) {
    throw DataError(fmt::format("flight '{}': launch_utc: {}", name, error.what()));
  }
}

const Schema& Trajectory::kind_schema() {
  static const Schema schema{
      .name = "Trajectory",
      .doc = "trajectory.csv (formats.md); other columns of the file are passed on",
      .columns = {t_s, lat_deg, lon_deg, height_m, vn_mps.optional(), ve_mps.optional(),
                  vu_mps.optional()},
      .flags = {},
      .pass_through = true};
  return schema;
}

const Schema& SpinCounts::kind_schema() {
  static const Schema schema{
      .name = "SpinCounts",
      .doc = "magnetometer_spins.csv (formats.md) on receiver time; other columns passed on",
      .columns = {spin, t1_rx_s, R1, R2, C1, C2, quality.optional()},
      .flags = {{spin_flag::ground_quality, "ground_quality",
                 "ground-station quality flag (`quality` column non-zero)"},
                {spin_flag::out_of_order, "out_of_order",
                 "out of order (spin or time code not increasing)"},
                {spin_flag::duplicate, "duplicate",
                 "duplicated spin (the same spin number as an earlier row)"},
                {spin_flag::negative, "negative", "negative count, spin or time code"},
                {spin_flag::period_range, "period_range", "period (R1+R2)/f_R outside 0.05-10 s"},
                {spin_flag::field_range, "field_range",
                 "C1+C2 implies a field outside 1,000-100,000 nT"},
                {spin_flag::count_outlier, "count_outlier",
                 "C1+C2 or R1+R2 off the running median of its neighbours"}},
      .pass_through = true};
  return schema;
}

const Schema& TimedSpinCounts::kind_schema() {
  static const Schema schema = SpinCounts::kind_schema().extended(
      "TimedSpinCounts", {t1_s, light_time_s},
      {{spin_flag::no_trajectory, "no_trajectory", "time code outside the trajectory"}});
  return schema;
}

const Schema& PerSpinField::kind_schema() {
  static const Schema schema{
      .name = "PerSpinField",
      .doc = "the field per spin from the RLCD counts (physics.md sec. 4.2)",
      .columns = {spin, t_max_s, t_mid_s, period_s, Bg_nT, theta_deg, branch},
      .flags = {{per_spin_flag::no_solution, "no_solution", "the counts admit no (Bg, theta)"},
                {per_spin_flag::drift_uncorrected, "drift_uncorrected",
                 "no usable neighbour for the drift correction"},
                {per_spin_flag::branch_jump, "branch_ambiguous",
                 "continuity could not decide the branch"}},
      .pass_through = false};
  return schema;
}

const Schema& TruthSpins::kind_schema() {
  static const Schema schema{
      .name = "TruthSpins",
      .doc =
          "truth_spins.csv of a simulated flight (formats.md); no rows when there is none; "
          "other columns of the file are passed on",
      .columns = {spin, t_max_s, t_mid_s, Bg_nT, theta_deg, theta_c_deg, phi_c_deg, SRA_deg,
                  CRA_deg, rho_deg, RA_C_deg, DE_C_deg, Bg_mid_nT, theta_mid_deg},
      .flags = {},
      .pass_through = true};
  return schema;
}

double Trajectory::first_time_s() const {
  return (*this)[t_s].front();
}
double Trajectory::last_time_s() const {
  return (*this)[t_s].back();
}

Trajectory::Point Trajectory::at(double time_s) const {
  return Cursor(*this).at(time_s);
}

geo::Geodetic Trajectory::geodetic_at(double time_s) const {
  return Cursor(*this).geodetic_at(time_s);
}

Trajectory::Cursor::Cursor(const Trajectory& trajectory)
    : t_(trajectory[t_s]),
      lat_(trajectory[lat_deg]),
      lon_(trajectory[lon_deg]),
      height_(trajectory[height_m]) {}

geo::Geodetic Trajectory::Cursor::geodetic_at(double time_s) const {
  const auto p = at(time_s);
  return {p.lat_deg * units::degree, p.lon_deg * units::degree, p.height_m};
}

Trajectory::Point Trajectory::Cursor::at(double time_s) const {
  const auto& t = t_;
  if (t.empty() || time_s < t.front() || time_s > t.back())
    throw std::out_of_range(fmt::format("flight time {} s is outside the trajectory ({} to {} s)",
                                        time_s, t.empty() ? 0.0 : t.front(),
                                        t.empty() ? 0.0 : t.back()));
  if (t.size() == 1) return {lat_[0], lon_[0], height_[0]};
  // The interval [t[i-1], t[i]] holding time_s, with t[i] the first time after time_s (the
  // last interval for time_s == t.back()): the remembered one when it still holds, else found
  // by bisection.
  const std::size_t last = t.size() - 1;
  std::size_t i = interval_;
  const bool holds = i >= 1 && i <= last && t[i - 1] <= time_s && (i == last || time_s < t[i]);
  if (!holds) {
    i = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end() - 1, time_s) - t.begin());
    interval_ = i;
  }
  const double w = (time_s - t[i - 1]) / (t[i] - t[i - 1]);
  // Longitude is interpolated across the antimeridian by its shortest way round.
  const double dlon = geo::wrap_180(lon_[i] - lon_[i - 1]);
  const double lon_t = geo::wrap_180(lon_[i - 1] + w * dlon);
  return {lat_[i - 1] + w * (lat_[i] - lat_[i - 1]), lon_t,
          height_[i - 1] + w * (height_[i] - height_[i - 1])};
}

}  // namespace larmor

namespace larmor {

std::string Trajectory::describe(const Gap& gap) {
  const auto utc = gap.start_utc.empty()
                       ? std::string()
                       : fmt::format(" (UTC {} to {})", gap.start_utc, gap.end_utc);
  return fmt::format("from {} s to {} s{}, {} s without a fix", gap.start_s, gap.end_s, utc,
                     gap.end_s - gap.start_s);
}

std::size_t Trajectory::warn_interpolation_across_gaps(StageContext& context,
                                                       std::span<const double> times_s,
                                                       std::string_view what) const {
  std::size_t crossed = 0;
  for (const auto& gap : gaps) {
    std::size_t inside = 0;
    double first = 0, last = 0;
    for (const double t : times_s)
      if (t > gap.start_s && t < gap.end_s) {
        if (inside++ == 0) first = last = t;
        first = std::min(first, t);
        last = std::max(last, t);
      }
    if (inside == 0) continue;
    ++crossed;
    context.warn("the track is interpolated across its gap {}: {} {} from {} s to {} s",
                 describe(gap), inside, what, first, last);
  }
  return crossed;
}

std::size_t Trajectory::warn_interpolation_across_gaps(StageContext& context,
                                                       double first_s,
                                                       double last_s,
                                                       std::string_view what) const {
  std::size_t crossed = 0;
  for (const auto& gap : gaps) {
    if (!(first_s < gap.end_s && last_s > gap.start_s)) continue;
    ++crossed;
    context.warn("the track is interpolated across its gap {}: {} from {} s to {} s", describe(gap),
                 what, std::max(first_s, gap.start_s), std::min(last_s, gap.end_s));
  }
  return crossed;
}

}  // namespace larmor
