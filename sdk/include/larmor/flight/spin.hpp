#pragma once
// Products of the spin-phase analysis (physics.md sec. 4.5) that more than one family reads.

#include <string_view>

#include "larmor/table.hpp"

namespace larmor {

// One row: the polynomial fit omega_s(t) = a0 + a1 t + a2 t^2 of the per-spin spin rates.
class SpinFit : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "SpinFit";
  static constexpr IntegerColumn degree{"degree", "", "polynomial degree (0 to 2)"};
  static constexpr RealColumn a0{"omega_s_a0_deg_per_s", "deg/s", "omega_s at t = 0"};
  static constexpr RealColumn a1{"omega_s_a1_deg_per_s2", "deg/s^2", "linear coefficient"};
  static constexpr RealColumn a2{"omega_s_a2_deg_per_s3", "deg/s^3", "quadratic coefficient"};
  static constexpr RealColumn sigma_a0{"sigma_omega_s_a0_deg_per_s", "deg/s", "sigma of a0"};
  static constexpr RealColumn sigma_a1{"sigma_omega_s_a1_deg_per_s2", "deg/s^2", "sigma of a1"};
  static constexpr RealColumn sigma_a2{"sigma_omega_s_a2_deg_per_s3", "deg/s^3", "sigma of a2"};
  static constexpr RealColumn residual_rms{"residual_rms_deg_per_s", "deg/s",
                                           "RMS of the per-spin rates about the fit"};
  static constexpr RealColumn phase_residual_rms{"phase_residual_rms_deg", "deg",
                                                 "RMS of the spin phase about the fit's integral"};
  static constexpr RealColumn fit_begin{"fit_begin_s", "s", "first spin time used"};
  static constexpr RealColumn fit_end{"fit_end_s", "s", "last spin time used"};
  static constexpr IntegerColumn intervals{"intervals", "", "spin intervals used"};
  static constexpr IntegerColumn uncorrected_spins{"uncorrected_spins", "",
                                                   "spins without the peak-timing correction"};
  static const Schema& kind_schema();

  SpinFit() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

}  // namespace larmor
