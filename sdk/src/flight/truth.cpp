#include "larmor/flight/truth.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "larmor/context.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/physics/polynomial.hpp"

namespace larmor {

namespace {

constexpr double full_turn_deg = 360.0;
constexpr std::size_t fewest_rows = 5;
// The local cubic through the nearest spins: nine spins span about 3.6 s in 1978, short
// against the attitude's and the field's time scales, so the cubic is exact to rounding for a
// polynomial attitude and to far below any reduction's error otherwise.
constexpr std::size_t local_spins = 9;
constexpr int local_degree = 3;

// Continuous angles: each step taken as the shortest way round.
std::vector<double> unwrapped_deg(std::span<const double> angles) {
  std::vector<double> out(angles.begin(), angles.end());
  for (std::size_t i = 1; i < out.size(); ++i)
    out[i] = out[i - 1] + std::remainder(angles[i] - angles[i - 1], full_turn_deg);
  return out;
}

// SRA advances by almost a full turn between peaks (the magnetometer's apparent spin rate is
// omega_s + omega_c cos rho), so it is unwrapped about a turn per spin counter step minus the
// coning rotation, which advances by only ~18 deg per spin and unwraps by itself.
std::vector<double> unwrapped_sra_deg(std::span<const double> sra,
                                      std::span<const std::int64_t> spin,
                                      std::span<const double> cra_unwrapped) {
  std::vector<double> out(sra.begin(), sra.end());
  for (std::size_t i = 1; i < out.size(); ++i) {
    const double expected = full_turn_deg * static_cast<double>(spin[i] - spin[i - 1]) -
                            (cra_unwrapped[i] - cra_unwrapped[i - 1]);
    out[i] = out[i - 1] + expected + std::remainder(sra[i] - sra[i - 1] - expected, full_turn_deg);
  }
  return out;
}

// Value and rate at t of a cubic through the truth spins nearest t.
struct Local {
  double value, rate;
};

class LocalFit {
 public:
  LocalFit(std::span<const double> t, double at) {
    const auto n = t.size();
    count_ = std::min(n, local_spins);
    const auto next =
        static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), at) - t.begin());
    first_ = std::min(next > local_spins / 2 ? next - local_spins / 2 : 0, n - count_);
    for (std::size_t i = first_; i < first_ + count_; ++i) dt_.push_back(t[i] - at);
  }
  [[nodiscard]] Local of(std::span<const double> y) const {
    // About the window's first value, so large unwrapped angles keep their digits.
    const double offset = y[first_];
    std::vector<double> dy;
    for (std::size_t i = first_; i < first_ + count_; ++i) dy.push_back(y[i] - offset);
    const auto c = physics::fit_polynomial(dt_, dy, local_degree).coefficients;
    return {offset + c[0], c[1]};
  }

 private:
  std::size_t first_ = 0, count_ = 0;
  std::vector<double> dt_;
};

// Intercept (value at t = 0) and slope of the least-squares line.
struct Line {
  double at_zero, slope;
};
Line line_fit(std::span<const double> t, std::span<const double> y) {
  const auto c = physics::fit_polynomial(t, y, 1).coefficients;
  return {c[0], c[1]};
}

}  // namespace

std::shared_ptr<Quantities> truth_quantities(const TruthSpins& truth,
                                             std::span<const double> times_s) {
  QuantitiesBuilder rows("truth");
  // A true value is measured exactly: value and truth alike, no sigma.
  const auto measured = [&rows](std::string_view quantity, double value, std::string_view unit,
                                double t_s = no_value) {
    rows.add({.quantity = std::string(quantity),
              .t_s = t_s,
              .unit = std::string(unit),
              .value = value,
              .truth = value});
  };
  const std::size_t n = truth.rows();
  if (n == 0) return rows.build();
  if (n < fewest_rows)
    throw DataError(
        fmt::format("truth_spins: {} rows are too few for the truth quantities "
                    "(at least {} spins)",
                    n, fewest_rows));
  const auto t = truth[TruthSpins::t_max_s];
  for (std::size_t i = 1; i < n; ++i)
    if (!(t[i] > t[i - 1]))
      throw DataError(fmt::format("truth_spins: row {}: t_max_s {} does not increase (previous {})",
                                  i + 1, t[i], t[i - 1]));

  const auto cra = unwrapped_deg(truth[TruthSpins::CRA_deg]);
  const auto phi_c = unwrapped_deg(truth[TruthSpins::phi_c_deg]);
  const auto sra = unwrapped_sra_deg(truth[TruthSpins::SRA_deg], truth[TruthSpins::spin], cra);
  std::vector<double> modulation_phase(n), total_phase(n);
  for (std::size_t i = 0; i < n; ++i) {
    modulation_phase[i] = cra[i] - phi_c[i];
    total_phase[i] = cra[i] + sra[i];
  }
  const auto ra = unwrapped_deg(truth[TruthSpins::RA_C_deg]);
  const auto de = truth[TruthSpins::DE_C_deg];

  const auto rho = line_fit(t, truth[TruthSpins::rho_deg]);
  const auto theta_c = line_fit(t, truth[TruthSpins::theta_c_deg]);
  measured("omega_c", line_fit(t, cra).slope, "deg/s");
  measured("omega_theta", line_fit(t, modulation_phase).slope, "deg/s");
  measured("rho_0", rho.at_zero, "deg");
  measured("rho_rate", rho.slope, "deg/s");
  measured("theta_c_0", theta_c.at_zero, "deg");
  measured("theta_c_rate", theta_c.slope, "deg/s");

  for (const double at : times_s) {
    if (!(at >= t.front() && at <= t.back())) continue;
    const LocalFit local(t, at);
    const auto cra_at = local.of(cra);
    const auto sra_at = local.of(sra);
    measured("RA_C", geo::wrap_360(local.of(ra).value), "deg", at);
    measured("DE_C", local.of(de).value, "deg", at);
    measured("CRA", geo::wrap_360(cra_at.value), "deg", at);
    measured("SRA", geo::wrap_360(sra_at.value), "deg", at);
    measured("CRA_plus_SRA", geo::wrap_360(local.of(total_phase).value), "deg", at);
    measured("phi_c", geo::wrap_360(local.of(phi_c).value), "deg", at);
    measured("omega_s", sra_at.rate, "deg/s", at);
    measured("omega_s_plus_omega_c", sra_at.rate + cra_at.rate, "deg/s", at);
  }
  auto table = rows.build();
  for (const auto& [key, value] : truth.metadata)
    if (key == "scenario" || key == "field_model") table->metadata[key] = value;
  return table;
}

}  // namespace larmor
