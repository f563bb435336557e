#include "larmor/geo/earth_rotation.hpp"

#include <erfa.h>

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>
#include <string>

namespace larmor::geo {
namespace {

constexpr double kMaxNodes = 1e7;

Eigen::Matrix3d from_erfa(const double m[3][3]) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = m[i][j];
  }
  return r;
}

}  // namespace

void EarthRotation::Track::finish() {
  steps.clear();
  steps.reserve(nodes.size() - 1);
  for (std::size_t k = 0; k + 1 < nodes.size(); ++k) {
    // Eigen goes through a quaternion built from off-diagonal differences, which keeps the
    // tiny per-step angle (~1e-9 rad) to full relative precision.
    const Eigen::AngleAxisd delta(Eigen::Matrix3d(nodes[k].transpose() * nodes[k + 1]));
    steps.push_back(delta.axis() * delta.angle());
  }
}

Eigen::Matrix3d EarthRotation::Track::at(std::size_t interval, double s) const {
  const Eigen::Vector3d& w = steps[interval];
  const double angle = w.norm();
  if (angle == 0.0) return nodes[interval];
  return nodes[interval] * Eigen::AngleAxisd(s * angle, w / angle).toRotationMatrix();
}

EarthRotation::EarthRotation(const FlightClock& clock,
                             double t_begin,
                             double t_end,
                             double grid_step)
    : clock_(clock), t_begin_(t_begin), t_end_(t_end) {
  if (!std::isfinite(t_begin) || !std::isfinite(t_end) || t_end < t_begin) {
    throw std::invalid_argument(
        "EarthRotation: flight-time span must be finite with t_begin <= "
        "t_end, got [" +
        std::to_string(t_begin) + ", " + std::to_string(t_end) + "] s");
  }
  if (!std::isfinite(grid_step) || grid_step <= 0.0) {
    throw std::invalid_argument(
        "EarthRotation: grid step must be a positive number of seconds, "
        "got " +
        std::to_string(grid_step));
  }
  const double span = t_end - t_begin;
  const double wanted = std::ceil(span / grid_step);
  if (wanted + 1.0 > kMaxNodes) {
    throw std::invalid_argument("EarthRotation: span " + std::to_string(span) + " s with step " +
                                std::to_string(grid_step) + " s needs " + std::to_string(wanted) +
                                " grid nodes, more than the limit of 1e7; use a larger step");
  }
  intervals_ = wanted < 1.0 ? 1 : static_cast<std::size_t>(wanted);
  step_ = span / static_cast<double>(intervals_);

  c2i_.nodes.reserve(intervals_ + 1);
  npb_.nodes.reserve(intervals_ + 1);
  for (std::size_t k = 0; k <= intervals_; ++k) {
    const double t = k == intervals_ ? t_end : t_begin + static_cast<double>(k) * step_;
    const JulianDate tt = clock_.tt(t);
    // The steps of eraC2i06a, sharing its bias-precession-nutation matrix with the
    // of-date track instead of computing it twice.
    double rbpn[3][3];
    double rc2i[3][3];
    double x = 0.0;
    double y = 0.0;
    eraPnm06a(tt.jd1, tt.jd2, rbpn);
    eraBpn2xy(rbpn, &x, &y);
    const double s = eraS06(tt.jd1, tt.jd2, x, y);
    eraC2ixys(x, y, s, rc2i);
    c2i_.nodes.push_back(from_erfa(rc2i));
    npb_.nodes.push_back(from_erfa(rbpn));
  }
  c2i_.finish();
  npb_.finish();
}

std::pair<std::size_t, double> EarthRotation::locate(double t, const char* caller) const {
  if (!(t >= t_begin_ && t <= t_end_)) {
    throw std::invalid_argument(std::string("EarthRotation::") + caller + ": flight time " +
                                std::to_string(t) + " s is outside the span [" +
                                std::to_string(t_begin_) + ", " + std::to_string(t_end_) +
                                "] s this EarthRotation was built for");
  }
  if (step_ == 0.0) return {0, 0.0};
  const double x = (t - t_begin_) / step_;
  std::size_t k = static_cast<std::size_t>(x);
  if (k >= intervals_) k = intervals_ - 1;
  return {k, x - static_cast<double>(k)};
}

Eigen::Matrix3d EarthRotation::ecef_to_inertial(double t) const {
  const auto [k, s] = locate(t, "ecef_to_inertial");
  // ERFA: terrestrial = W * Rz_erfa(ERA) * C2I * celestial, Rz_erfa a frame rotation and
  // W = Rz_erfa(s') for zero polar motion (s', the TIO locator, is ~5e-11 rad in 1978 and
  // kept so that the result is eraC2t06a's). The inverse of Rz_erfa(a) is the active
  // rotation by +a about z.
  const JulianDate tt = clock_.tt(t);
  const double angle = clock_.earth_rotation_angle(t) + eraSp00(tt.jd1, tt.jd2);
  const double c = std::cos(angle);
  const double sn = std::sin(angle);
  Eigen::Matrix3d rz;
  rz << c, -sn, 0.0, sn, c, 0.0, 0.0, 0.0, 1.0;
  return c2i_.at(k, s).transpose() * rz;
}

Eigen::Matrix3d EarthRotation::inertial_to_ecef(double t) const {
  return ecef_to_inertial(t).transpose();
}

Eigen::Matrix3d EarthRotation::inertial_to_true_of_date(double t) const {
  const auto [k, s] = locate(t, "inertial_to_true_of_date");
  return npb_.at(k, s);
}

LocalDirection EarthRotation::radec_to_local(const RaDec& radec_j2000,
                                             const Geodetic& site,
                                             double t) const {
  return local_direction(site, inertial_to_ecef(t) * unit_vector(radec_j2000));
}

RaDec EarthRotation::local_to_radec_j2000(const LocalDirection& local,
                                          const Geodetic& site,
                                          double t) const {
  return radec_of(ecef_to_inertial(t) * ecef_direction(site, local));
}

RaDec EarthRotation::local_to_radec_of_date(const LocalDirection& local,
                                            const Geodetic& site,
                                            double t) const {
  return radec_of(inertial_to_true_of_date(t) * ecef_to_inertial(t) * ecef_direction(site, local));
}

RaDec EarthRotation::radec_j2000_to_of_date(const RaDec& radec_j2000, double t) const {
  return radec_of(inertial_to_true_of_date(t) * unit_vector(radec_j2000));
}

RaDec EarthRotation::radec_of_date_to_j2000(const RaDec& radec_of_date, double t) const {
  return radec_of(inertial_to_true_of_date(t).transpose() * unit_vector(radec_of_date));
}

}  // namespace larmor::geo
