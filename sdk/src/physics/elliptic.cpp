// Carlson duplication (B. C. Carlson, "Numerical computation of real or complex elliptic
// integrals", Numer. Algorithms 10, 1995) and the AGM, written for the inversion's hot path.
#include "larmor/physics/elliptic.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace larmor::physics {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Carlson's stopping rule: iterate until 4^-n Q < A_n, with Q = scale * max|A_0 - x_j|. The
// scales make the truncated Taylor series below (through fifth order) accurate to the relative
// tolerance r = 2^-53: (3 r)^(-1/6) for R_F and (r / 4)^(-1/6) for R_D.
constexpr double kRfStopScale = 379.82022430228585;
constexpr double kRdStopScale = 574.7005687343988;

double max_deviation(double mean, double x, double y, double z) {
  return std::max({std::abs(mean - x), std::abs(mean - y), std::abs(mean - z)});
}

}  // namespace

CarlsonRfRd carlson_rf_rd(double x, double y, double z) {
  const int zero_arguments = (x == 0.0) + (y == 0.0) + (z == 0.0);
  if (!(x >= 0.0 && y >= 0.0 && z >= 0.0) || zero_arguments > 1 || !std::isfinite(x + y + z)) {
    return {kNaN, kNaN};
  }
  const double mean_f0 = (x + y + z) / 3.0;
  const double mean_d0 = (x + y + 3.0 * z) / 5.0;
  const double stop_f = kRfStopScale * max_deviation(mean_f0, x, y, z);
  const double stop_d = kRdStopScale * max_deviation(mean_d0, x, y, z);

  double mean_f = mean_f0;
  double mean_d = mean_d0;
  double xn = x;
  double yn = y;
  double zn = z;
  double quarter_power = 1.0;  // 4^-n
  double rd_tail_sum = 0.0;
  // Both stopping rules are checked so one loop serves both integrals; R_D's is the stricter
  // one in practice, so R_F gets at most one extra (harmless) duplication step.
  while (quarter_power * stop_f >= mean_f || quarter_power * stop_d >= mean_d) {
    const double sx = std::sqrt(xn);
    const double sy = std::sqrt(yn);
    const double sz = std::sqrt(zn);
    const double lambda = sx * sy + sy * sz + sz * sx;
    if (zn > 0.0) rd_tail_sum += quarter_power / (sz * (zn + lambda));  // R_D needs z > 0
    mean_f = 0.25 * (mean_f + lambda);
    mean_d = 0.25 * (mean_d + lambda);
    xn = 0.25 * (xn + lambda);
    yn = 0.25 * (yn + lambda);
    zn = 0.25 * (zn + lambda);
    quarter_power *= 0.25;
  }

  CarlsonRfRd result{};
  {
    const double dx = (mean_f0 - x) * quarter_power / mean_f;
    const double dy = (mean_f0 - y) * quarter_power / mean_f;
    const double dz = -dx - dy;
    const double e2 = dx * dy - dz * dz;
    const double e3 = dx * dy * dz;
    result.rf =
        (1.0 - e2 / 10.0 + e3 / 14.0 + e2 * e2 / 24.0 - 3.0 * e2 * e3 / 44.0) / std::sqrt(mean_f);
  }
  {
    const double dx = (mean_d0 - x) * quarter_power / mean_d;
    const double dy = (mean_d0 - y) * quarter_power / mean_d;
    const double dz = -(dx + dy) / 3.0;
    const double xy = dx * dy;
    const double z2 = dz * dz;
    const double e2 = xy - 6.0 * z2;
    const double e3 = (3.0 * xy - 8.0 * z2) * dz;
    const double e4 = 3.0 * (xy - z2) * z2;
    const double e5 = xy * z2 * dz;
    const double series = 1.0 - 3.0 * e2 / 14.0 + e3 / 6.0 + 9.0 * e2 * e2 / 88.0 -
                          3.0 * e4 / 22.0 - 9.0 * e2 * e3 / 52.0 + 3.0 * e5 / 26.0;
    result.rd =
        z > 0.0 ? quarter_power * series / (mean_d * std::sqrt(mean_d)) + 3.0 * rd_tail_sum : kNaN;
  }
  return result;
}

CompleteElliptic complete_elliptic(double m) {
  if (!(m <= 1.0) || !std::isfinite(m)) return {kNaN, kNaN, kNaN};
  if (m == 1.0) return {kInf, 1.0, -kInf};
  // AGM with a_0 = 1, b_0 = sqrt(1 - m), c_0^2 = m and c_{n+1} = c_n^2 / (4 a_{n+1}):
  // K = pi / (2 a_inf), E = K (1 - S), S = sum_{n>=0} 2^(n-1) c_n^2. Carrying S/m instead of S
  // (c_n^2 / m is a product of positive factors) gives dE/dm = (E - K)/(2m) = -K (S/m) / 2
  // without subtracting two nearly equal numbers when m is small.
  double a = 1.0;
  double b = std::sqrt(1.0 - m);
  double c2 = m;            // c_n^2 (negative for m < 0 at n = 0, which the recursion allows)
  double c2_over_m = 1.0;   // c_n^2 / m
  double weight = 0.5;      // 2^(n-1)
  double sum_over_m = 0.5;  // S / m
  for (int iteration = 0; iteration < 40; ++iteration) {
    const double a_next = 0.5 * (a + b);
    b = std::sqrt(a * b);
    const double factor = c2 / (16.0 * a_next * a_next);
    c2_over_m *= factor;
    c2 *= factor;
    a = a_next;
    weight *= 2.0;
    sum_over_m += weight * c2_over_m;
    // Once c_{n+1} < 1e-8 a, a_{n+1} equals the AGM to ~c^2/a^2 and the next term of S is
    // below 1e-16: both are converged.
    if (c2 <= 1e-16 * a * a) break;
  }
  const double k = std::numbers::pi / (2.0 * a);
  return {k, k * (1.0 - m * sum_over_m), -0.5 * k * sum_over_m};
}

IncompleteElliptic incomplete_elliptic_sin_cos(double sin_phi, double cos_phi, double m) {
  const double s2 = sin_phi * sin_phi;
  const double delta2 = 1.0 - m * s2;
  if (!(delta2 > 0.0) || !(cos_phi >= 0.0)) return {kNaN, kNaN, kNaN};
  const CarlsonRfRd carlson = carlson_rf_rd(cos_phi * cos_phi, delta2, 1.0);
  IncompleteElliptic result{};
  result.first_kind = sin_phi * carlson.rf;
  result.second_kind_dm = -sin_phi * s2 * carlson.rd / 6.0;
  result.second_kind = result.first_kind + 2.0 * m * result.second_kind_dm;
  return result;
}

IncompleteElliptic incomplete_elliptic(double phi, double m) {
  if (!std::isfinite(phi) || !(m <= 1.0) || !std::isfinite(m)) return {kNaN, kNaN, kNaN};
  // Reduce to |phi| <= pi/2, where the Carlson forms hold; each half-period adds 2K, 2E.
  double half_periods = 0.0;
  if (std::abs(phi) > 0.5 * std::numbers::pi) {
    half_periods = std::nearbyint(phi / std::numbers::pi);
    phi -= half_periods * std::numbers::pi;
  }
  IncompleteElliptic result = incomplete_elliptic_sin_cos(std::sin(phi), std::cos(phi), m);
  if (half_periods != 0.0) {
    const CompleteElliptic complete = complete_elliptic(m);
    result.first_kind += 2.0 * half_periods * complete.first_kind;
    result.second_kind += 2.0 * half_periods * complete.second_kind;
    result.second_kind_dm += 2.0 * half_periods * complete.second_kind_dm;
  }
  return result;
}

double elliptic_f(double phi, double m) {
  return incomplete_elliptic(phi, m).first_kind;
}
double elliptic_e(double phi, double m) {
  return incomplete_elliptic(phi, m).second_kind;
}
double complete_elliptic_k(double m) {
  return complete_elliptic(m).first_kind;
}
double complete_elliptic_e(double m) {
  return complete_elliptic(m).second_kind;
}

}  // namespace larmor::physics
