#include "larmor/flight/spin.hpp"

namespace larmor {

const Schema& SpinFit::kind_schema() {
  static const Schema schema{
      .name = "SpinFit",
      .doc = "polynomial fit of the spin rate omega_s(t), one row (physics.md sec. 4.5)",
      .columns = {degree, a0, a1, a2, sigma_a0, sigma_a1, sigma_a2, residual_rms,
                  phase_residual_rms, fit_begin, fit_end, intervals, uncorrected_spins},
      .flags = {},
      .pass_through = false};
  return schema;
}

}  // namespace larmor
