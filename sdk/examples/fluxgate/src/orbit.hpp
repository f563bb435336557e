// The GEI orbit as a function of time: cubic Hermite interpolation of the state vectors with
// their velocities (exact for a cubic path; the 1 s ELFIN steps leave millimetres).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "larmor/table.hpp"

namespace larmor_fluxgate {

class OrbitTrack {
 public:
  // The orbit table's good rows (flag 0); max_step_s: the longest step interpolated across.
  OrbitTrack(const larmor::Table& orbit, double max_step_s);

  // Position (m) in GEI at t_s, or nothing outside the rows or inside a longer step.
  [[nodiscard]] std::optional<Eigen::Vector3d> position_m(double t) const;
  [[nodiscard]] std::size_t rows() const { return t_.size(); }
  [[nodiscard]] const std::vector<double>& times() const { return t_; }
  [[nodiscard]] const std::vector<Eigen::Vector3d>& positions_m() const { return r_; }

 private:
  std::vector<double> t_;
  std::vector<Eigen::Vector3d> r_, v_;  // m, m/s
  double max_step_s_;
};

}  // namespace larmor_fluxgate
