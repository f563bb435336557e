#pragma once
// The pattern database's data, shared by the database (pattern_database.cpp) and the solver
// (pattern_solver.cpp); not an interface for other code (plugins/starsensor/README.md, "Star
// camera: identification and attitude").

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "pattern_solver.hpp"

namespace larmor::starcamera::detail {

// Unit vectors on the sphere binned into the cells of a cube grid, for "every star within an
// angle of a direction" without a pass over the whole catalogue.
class SphereGrid {
 public:
  SphereGrid() = default;
  SphereGrid(const std::vector<Eigen::Vector3d>& vectors, double cell_size);
  // Calls visit(index) for every vector within the angle (rad) of `direction`, and perhaps a few
  // more: the caller tests the angle.
  template <class Visit>
  void for_each_near(const Eigen::Vector3d& direction, double angle_rad, Visit&& visit) const;

 private:
  [[nodiscard]] int cell_index(int i, int j, int k) const { return (i * cells_ + j) * cells_ + k; }
  [[nodiscard]] int coordinate_cell(double c) const;
  int cells_ = 0;
  double cell_size_ = 1;
  std::vector<std::uint32_t> start_;    // per cell, into members_ (cells^3 + 1)
  std::vector<std::uint32_t> members_;  // vector indices, cell by cell
};

// The four stars of a pattern (indices into PatternTable::star_vectors).
using PatternStars = std::array<std::uint16_t, 4>;
// Its five sorted edge ratios in units of 1/65535: a candidate is checked against the image's
// ratios without touching its stars (98 % of the candidates a key gives fail this check).
using PatternRatios = std::array<std::uint16_t, 5>;
inline constexpr double ratio_unit = 65535;

// One slot of the open-addressing table: a key (the quantised edge ratios) and where its
// patterns lie in PatternTable::patterns_by_key. An empty slot has key == empty_key. Patterns
// of one key are contiguous, so a lookup probes distinct keys only (many patterns share a key
// where the sky's ratios cluster; slots of their own would make long probe runs).
struct KeySlot {
  static constexpr std::uint32_t empty_key = 0xFFFFFFFFu;
  std::uint32_t key = empty_key;
  std::uint32_t first = 0, count = 0;
};

class PatternTable final : public PatternDatabase {
 public:
  [[nodiscard]] const PatternDatabaseOptions& options() const override { return options_; }
  [[nodiscard]] std::size_t patterns() const override { return pattern_count_; }
  [[nodiscard]] bool loaded_from_cache() const override { return loaded_from_cache_; }

  // The key of five sorted edge ratios, each in [0, 1].
  [[nodiscard]] std::uint32_t key_of(const std::array<int, 5>& bins) const;
  [[nodiscard]] int bin_of(double ratio) const;
  // Where a key's probe sequence starts (linear probing from there).
  [[nodiscard]] std::size_t home_slot(std::uint32_t key) const {
    std::uint64_t h = key * 0x9E3779B97F4A7C15ull;
    h ^= h >> 29;
    return h & (slots.size() - 1);
  }
  // Calls visit(stars, ratios) for every stored pattern whose key is `key`.
  template <class Visit>
  void for_each_pattern(std::uint32_t key, Visit&& visit) const;

  PatternDatabaseOptions options_;
  bool loaded_from_cache_ = false;
  std::size_t pattern_count_ = 0;
  std::string catalogue_sha256;
  std::size_t catalogue_rows = 0;  // of the catalogue the rows below index

  // Every catalogue star to faintest_V_mag (verification), brightest first.
  std::vector<std::uint32_t> star_rows;  // catalogue row
  std::vector<Eigen::Vector3d> star_vectors;
  SphereGrid star_grid;
  // The pattern stars (a subset of the above, the union over all scales), by index into
  // star_rows.
  std::vector<std::uint32_t> pattern_stars;
  std::vector<KeySlot> slots;                 // size a power of two
  std::vector<PatternStars> patterns_by_key;  // grouped by key
  std::vector<PatternRatios> ratios_by_key;   // the same order
};

// ---- templates ----

template <class Visit>
void SphereGrid::for_each_near(const Eigen::Vector3d& direction,
                               double angle_rad,
                               Visit&& visit) const {
  if (cells_ == 0) return;
  const double chord = 2 * std::sin(std::min(angle_rad, 3.2) / 2);
  int lo[3], hi[3];
  for (int axis = 0; axis < 3; ++axis) {
    lo[axis] = coordinate_cell(direction[axis] - chord);
    hi[axis] = coordinate_cell(direction[axis] + chord);
  }
  for (int i = lo[0]; i <= hi[0]; ++i)
    for (int j = lo[1]; j <= hi[1]; ++j)
      for (int k = lo[2]; k <= hi[2]; ++k) {
        const int cell = cell_index(i, j, k);
        for (std::uint32_t m = start_[cell]; m < start_[cell + 1]; ++m) visit(members_[m]);
      }
}

template <class Visit>
void PatternTable::for_each_pattern(std::uint32_t key, Visit&& visit) const {
  const std::size_t mask = slots.size() - 1;
  for (std::size_t slot = home_slot(key);; slot = (slot + 1) & mask) {
    const KeySlot& s = slots[slot];
    if (s.key == KeySlot::empty_key) return;
    if (s.key == key) {
      for (std::uint32_t p = s.first; p < s.first + s.count; ++p)
        visit(patterns_by_key[p], ratios_by_key[p]);
      return;
    }
  }
}

}  // namespace larmor::starcamera::detail
