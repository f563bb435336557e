#include "orbit.hpp"

#include <algorithm>

#include "products.hpp"

namespace larmor_fluxgate {

OrbitTrack::OrbitTrack(const larmor::Table& orbit, double max_step_s) : max_step_s_(max_step_s) {
  const auto t = orbit[t_s];
  const auto x = orbit[pos_gei_x_km], y = orbit[pos_gei_y_km], z = orbit[pos_gei_z_km];
  const auto vx = orbit[vel_gei_x_kms], vy = orbit[vel_gei_y_kms], vz = orbit[vel_gei_z_kms];
  const auto flags = orbit.flags();
  for (std::size_t i = 0; i < orbit.rows(); ++i) {
    if (flags[i] != 0) continue;
    t_.push_back(t[i]);
    r_.emplace_back(1e3 * x[i], 1e3 * y[i], 1e3 * z[i]);
    v_.emplace_back(1e3 * vx[i], 1e3 * vy[i], 1e3 * vz[i]);
  }
}

std::optional<Eigen::Vector3d> OrbitTrack::position_m(double t) const {
  if (t_.size() < 2 || !(t >= t_.front() && t <= t_.back())) return std::nullopt;
  auto upper = std::upper_bound(t_.begin(), t_.end(), t);
  if (upper == t_.end()) --upper;
  const std::size_t k = static_cast<std::size_t>(upper - t_.begin()) - 1;
  const double h = t_[k + 1] - t_[k];
  if (h > max_step_s_) return std::nullopt;
  const double s = (t - t_[k]) / h;
  const double s2 = s * s, s3 = s2 * s;
  const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s;
  const double h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
  return h00 * r_[k] + h10 * h * v_[k] + h01 * r_[k + 1] + h11 * h * v_[k + 1];
}

}  // namespace larmor_fluxgate
