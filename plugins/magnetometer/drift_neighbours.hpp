// The neighbours magnetometer.per_spin_elliptic takes a spin's drift rates from: the adjacent
// rows on either side that were usable before the drift pass (solved, branch at most
// ambiguous) and at most `max_gap` spin counts away. Decided for all spins at once, from the
// flags before the pass, so that no spin's choice depends on another spin's correction or on
// the order the spins are visited in.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace larmor::magnetometer {

struct DriftNeighbours {
  std::optional<std::size_t> before, after;  // row indices
};

// `usable[i]`: row i may serve (and be corrected). Rows that are not usable get no neighbours.
inline std::vector<DriftNeighbours> drift_neighbours(std::span<const std::int64_t> spin,
                                                     const std::vector<bool>& usable,
                                                     std::int64_t max_gap) {
  std::vector<DriftNeighbours> result(spin.size());
  for (std::size_t i = 0; i < spin.size(); ++i) {
    if (!usable[i]) continue;
    if (i > 0 && usable[i - 1] && spin[i] - spin[i - 1] <= max_gap) result[i].before = i - 1;
    if (i + 1 < spin.size() && usable[i + 1] && spin[i + 1] - spin[i] <= max_gap)
      result[i].after = i + 1;
  }
  return result;
}

}  // namespace larmor::magnetometer
