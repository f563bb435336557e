#include "larmor/physics/inversion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "larmor/physics/elliptic.hpp"

namespace larmor::physics {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kMaxEvaluations = 100;
// Newton's error after a step delta is about c delta^2 with c = g''/(2 g') for the ratio
// g(m) = E(phi1|m)/E(m); over phi1 in [0.3, 1.45], m in [0.01, 0.99] c (1 - m) stays below 0.6
// (measured). Accepting |delta| <= 1e-7 (1 - m) therefore leaves at most 6e-15 in m, i.e.
// below 1e-9 nT in Bg, and saves the confirming evaluation a tighter test would cost.
constexpr double kStepTolerance = 1e-7;

bool positive_finite(double v) {
  return v > 0.0 && std::isfinite(v);
}

// First-order expansion of E(phi|m)/E(m) = ratio about m = 0
// (E(phi|m) ~ phi - m (phi/2 - sin(2 phi)/4)/2, E(m) ~ (pi/2)(1 - m/4)): exact as m -> 0 and
// within a few tens of percent at the m ~ 0.4 of a 45-degree field, a safe cold start.
double linearised_guess(double phi1, double sin_phi1, double cos_phi1, double ratio) {
  const double sin_squared_integral = 0.5 * phi1 - 0.5 * sin_phi1 * cos_phi1;
  const double guess = (phi1 - 0.5 * std::numbers::pi * ratio) /
                       (0.5 * sin_squared_integral - 0.125 * std::numbers::pi * ratio);
  return std::isfinite(guess) ? std::clamp(guess, 1e-6, 0.99) : 0.5;
}

}  // namespace

std::string_view to_string(InversionStatus status) {
  switch (status) {
    case InversionStatus::ok:
      return "ok";
    case InversionStatus::invalid_input:
      return "invalid input";
    case InversionStatus::ratio_out_of_range:
      return "count ratio outside the attainable range";
    case InversionStatus::no_convergence:
      return "no convergence";
    case InversionStatus::negative_discriminant:
      return "negative discriminant";
  }
  return "unknown";
}

SpinInversion invert_spin(const SpinCounts& counts,
                          const InversionSetup& setup,
                          std::optional<double> warm_start_k2) {
  SpinInversion out;
  out.k2 = kNaN;
  out.X_nT2 = kNaN;
  out.spin_period_s = kNaN;
  out.phi1 = kNaN;
  out.plus = {kNaN, kNaN};
  out.minus = {kNaN, kNaN};

  const double cos_gamma = std::cos(setup.gamma);
  if (!positive_finite(counts.R1) || !positive_finite(counts.R2) || !positive_finite(counts.C1) ||
      !positive_finite(counts.C2) || !positive_finite(setup.reference_frequency_Hz) ||
      !positive_finite(setup.K_Hz_per_nT) || !positive_finite(setup.B0_nT) ||
      !positive_finite(cos_gamma)) {
    out.status = InversionStatus::invalid_input;
    return out;
  }

  const double reference_total = counts.R1 + counts.R2;
  const double larmor_total = counts.C1 + counts.C2;
  out.spin_period_s = reference_total / setup.reference_frequency_Hz;
  out.phi1 = 0.5 * std::numbers::pi * counts.R1 / reference_total;
  const double ratio = counts.C1 / larmor_total;
  // E(phi1|m)/E(m) rises monotonically from 2 phi1/pi at m = 0 to sin(phi1) as m -> 1.
  const double ratio_at_m0 = counts.R1 / reference_total;
  const double sin_phi1 = std::sin(out.phi1);
  const double cos_phi1 = std::cos(out.phi1);
  const double ratio_at_m1 = sin_phi1;
  if (!(ratio >= ratio_at_m0 && ratio < ratio_at_m1)) {
    out.status = InversionStatus::ratio_out_of_range;
    return out;
  }

  double m = 0.0;
  double complete_e = 0.5 * std::numbers::pi;
  if (ratio > ratio_at_m0) {
    double lower = 0.0;  // ratio(lower) < target
    double upper = 1.0;  // ratio(upper) > target
    m = (warm_start_k2 && *warm_start_k2 > 0.0 && *warm_start_k2 < 1.0)
            ? *warm_start_k2
            : linearised_guess(out.phi1, sin_phi1, cos_phi1, ratio);
    bool converged = false;
    while (!converged && out.iterations < kMaxEvaluations) {
      ++out.iterations;
      const IncompleteElliptic incomplete = incomplete_elliptic_sin_cos(sin_phi1, cos_phi1, m);
      const CompleteElliptic complete = complete_elliptic(m);
      const double model_ratio = incomplete.second_kind / complete.second_kind;
      const double residual = model_ratio - ratio;
      if (residual == 0.0) {
        complete_e = complete.second_kind;
        converged = true;
        break;
      }
      (residual < 0.0 ? lower : upper) = m;
      const double slope = (incomplete.second_kind_dm - model_ratio * complete.second_kind_dm) /
                           complete.second_kind;
      const double step = -residual / slope;
      if (std::abs(step) <= kStepTolerance * (1.0 - m)) {
        // Take the last step and move E(m) along with it; its error is O(step^2).
        complete_e = complete.second_kind + complete.second_kind_dm * step;
        m += step;
        converged = true;
        break;
      }
      double next = m + step;
      if (!(slope > 0.0 && next > lower && next < upper)) next = 0.5 * (lower + upper);
      if (upper - lower <= 4.0 * std::numeric_limits<double>::epsilon()) {
        // Bisection has pinned m to rounding level (only reachable near m = 0 or 1).
        m = next;
        complete_e = complete_elliptic(m).second_kind;
        converged = true;
        break;
      }
      m = next;
    }
    if (!converged) {
      out.status = InversionStatus::no_convergence;
      return out;
    }
  }
  out.k2 = m;

  const double sqrt_x =
      std::numbers::pi * larmor_total / (2.0 * out.spin_period_s * setup.K_Hz_per_nT * complete_e);
  out.X_nT2 = sqrt_x * sqrt_x;

  const double transverse_bias = setup.B0_nT * cos_gamma;
  const double axial_bias = setup.B0_nT * std::sin(setup.gamma);
  const double field_transverse = m * out.X_nT2 / (4.0 * transverse_bias);  // Bg sin(theta)
  const double peak_transverse = field_transverse + transverse_bias;
  const double discriminant = out.X_nT2 - peak_transverse * peak_transverse;
  if (!(discriminant >= 0.0)) {
    out.status = InversionStatus::negative_discriminant;
    return out;
  }
  const double root = std::sqrt(discriminant);
  const double axial_plus = -axial_bias + root;   // Bg cos(theta), plus branch
  const double axial_minus = -axial_bias - root;  // Bg cos(theta), minus branch
  out.plus = {std::hypot(field_transverse, axial_plus), std::atan2(field_transverse, axial_plus)};
  out.minus = {std::hypot(field_transverse, axial_minus),
               std::atan2(field_transverse, axial_minus)};
  out.status = InversionStatus::ok;
  return out;
}

}  // namespace larmor::physics
