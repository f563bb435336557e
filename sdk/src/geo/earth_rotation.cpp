#include "larmor/geo/earth_rotation.hpp"

#include <erfa.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace larmor::geo {
namespace {

constexpr double kMaxNodes = 1e7;
// The Earth turns 0.26 rad in an hour: well inside the half turn that makes the interval's
// advance of ERA unambiguous.
constexpr double kLargestStep = 3600.0;

Eigen::Matrix3d from_erfa(const double m[3][3]) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = m[i][j];
  }
  return r;
}

}  // namespace

Eigen::Matrix3d EarthRotation::Track::at(std::size_t interval, double s) const {
  const Eigen::Matrix3d& low = nodes[interval];
  return low + s * (nodes[interval + 1] - low);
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
  const double wanted = std::ceil(span / std::min(grid_step, kLargestStep));
  if (wanted + 1.0 > kMaxNodes) {
    throw std::invalid_argument("EarthRotation: span " + std::to_string(span) + " s with step " +
                                std::to_string(grid_step) + " s needs " + std::to_string(wanted) +
                                " grid nodes, more than the limit of 1e7; use a larger step");
  }
  intervals_ = wanted < 1.0 ? 1 : static_cast<std::size_t>(wanted);
  step_ = span / static_cast<double>(intervals_);

  i2c_.nodes.reserve(intervals_ + 1);
  npb_.nodes.reserve(intervals_ + 1);
  angle_.reserve(intervals_ + 1);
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
    i2c_.nodes.push_back(from_erfa(rc2i).transpose());
    npb_.nodes.push_back(from_erfa(rbpn));
    // ERFA: terrestrial = W * Rz_erfa(ERA) * C2I * celestial, Rz_erfa a frame rotation and
    // W = Rz_erfa(s') for zero polar motion (s', the TIO locator, is ~5e-11 rad in 1978 and
    // kept so that the result is eraC2t06a's).
    angle_.push_back(clock_.earth_rotation_angle(t) + eraSp00(tt.jd1, tt.jd2));
  }
  angle_step_.reserve(intervals_);
  for (std::size_t k = 0; k < intervals_; ++k)
    angle_step_.push_back(std::remainder(angle_[k + 1] - angle_[k], 2 * std::numbers::pi));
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
  // The inverse of the frame rotation Rz_erfa(a) is the active rotation by +a about z.
  const double angle = angle_[k] + s * angle_step_[k];
  const double c = std::cos(angle);
  const double sn = std::sin(angle);
  Eigen::Matrix3d rz;
  rz << c, -sn, 0.0, sn, c, 0.0, 0.0, 0.0, 1.0;
  return i2c_.at(k, s) * rz;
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
