#include "larmor/flight.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <ostream>
#include <stdexcept>

#include "larmor/context.hpp"

namespace larmor {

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
  }
  if (star_sensor) {
    const auto& s = *star_sensor;
    out << fmt::format(
        "star_sensor:\n  eta_deg: {}\n  fov_deg: {}\n  slit_width_deg: {}\n  sample_rate_Hz: {}\n"
        "  t0_s: {}\n  limiting_magnitude: {}\n",
        s.eta_deg, s.fov_deg, s.slit_width_deg, s.sample_rate_Hz, s.t0_s, s.limiting_magnitude);
  }
}

const FlightMeta::Magnetometer& FlightMeta::require_magnetometer() const {
  if (!magnetometer)
    throw DataError(fmt::format("flight '{}' has no magnetometer block in flight.yaml", name));
  return *magnetometer;
}

double Trajectory::first_time_s() const {
  return doubles("t_s").front();
}
double Trajectory::last_time_s() const {
  return doubles("t_s").back();
}

Trajectory::Point Trajectory::at(double t_s) const {
  const auto t = doubles("t_s");
  if (t.empty() || t_s < t.front() || t_s > t.back())
    throw std::out_of_range(fmt::format("flight time {} s is outside the trajectory ({} to {} s)",
                                        t_s, t.empty() ? 0.0 : t.front(),
                                        t.empty() ? 0.0 : t.back()));
  const auto lat = doubles("lat_deg");
  const auto lon = doubles("lon_deg");
  const auto h = doubles("height_m");
  if (t.size() == 1) return {lat[0], lon[0], h[0]};
  // The interval [t[i-1], t[i]] holding t_s; the last one for t_s == t.back().
  const auto upper = std::upper_bound(t.begin(), t.end() - 1, t_s);
  const auto i = static_cast<std::size_t>(upper - t.begin());
  const double w = (t_s - t[i - 1]) / (t[i] - t[i - 1]);
  // Longitude is interpolated across the antimeridian by its shortest way round.
  double dlon = lon[i] - lon[i - 1];
  if (dlon > 180) dlon -= 360;
  if (dlon < -180) dlon += 360;
  double lon_t = lon[i - 1] + w * dlon;
  if (lon_t > 180) lon_t -= 360;
  if (lon_t <= -180) lon_t += 360;
  return {lat[i - 1] + w * (lat[i] - lat[i - 1]), lon_t, h[i - 1] + w * (h[i] - h[i - 1])};
}

}  // namespace larmor
