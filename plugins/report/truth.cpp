#include "truth.hpp"

#include <cmath>
#include <vector>

#include "larmor/geo/angles.hpp"
#include "larmor/physics/polynomial.hpp"

namespace larmor {

namespace {

constexpr double full_turn_deg = 360.0;
constexpr std::string_view source = "truth";

std::vector<double> unwrapped_deg(std::span<const double> angles) {
  std::vector<double> out(angles.begin(), angles.end());
  for (std::size_t i = 1; i < out.size(); ++i)
    out[i] = out[i - 1] + std::remainder(out[i] - out[i - 1], full_turn_deg);
  return out;
}

std::vector<double> polyfit(std::span<const double> t, std::span<const double> y, int degree) {
  return physics::fit_polynomial(t, y, degree).coefficients;
}

}  // namespace

std::shared_ptr<Quantities> truth_quantities(const TruthSpins& truth,
                                             std::span<const double> times_s) {
  QuantitiesBuilder rows{std::string(source)};
  const auto add = [&rows](std::string_view quantity, double value, std::string_view unit,
                           double t_s) {
    QuantityRow row;
    row.quantity = quantity;
    row.t_s = t_s;
    row.unit = unit;
    row.value = value;
    row.truth = value;
    rows.add(std::move(row));
  };
  // Polynomials of degree up to 3 are fitted below: they need at least five spins.
  constexpr std::size_t min_spins = 5;
  if (truth.rows() < min_spins) return rows.build();

  const auto t = truth[TruthSpins::t_max_s];
  const auto cra = unwrapped_deg(truth[TruthSpins::CRA_deg]);
  // SRA advances by almost a full turn between peaks (the magnetometer's apparent spin is
  // omega_s + omega_c cos rho), so it is unwrapped about 360 deg per spin minus the coning
  // rotation, which advances by only ~18 deg per spin and unwraps by itself.
  const auto spin = truth[TruthSpins::spin];
  const auto sra_raw = truth[TruthSpins::SRA_deg];
  std::vector<double> sra(sra_raw.begin(), sra_raw.end());
  for (std::size_t i = 1; i < sra.size(); ++i) {
    const double expected =
        full_turn_deg * static_cast<double>(spin[i] - spin[i - 1]) - (cra[i] - cra[i - 1]);
    sra[i] = sra[i - 1] + expected +
             std::remainder(sra_raw[i] - sra_raw[i - 1] - expected, full_turn_deg);
  }
  // The simulated attitude is low-order in time: CRA quadratic, rho, theta_c, RA/DE of C
  // linear, SRA cubic (omega_s quadratic).
  const auto cra_fit = polyfit(t, cra, 2);
  const auto coning_rate = physics::polynomial_derivative(cra_fit);
  const auto rho_fit = polyfit(t, truth[TruthSpins::rho_deg], 1);
  const auto theta_c_fit = polyfit(t, truth[TruthSpins::theta_c_deg], 1);
  const auto sra_fit = polyfit(t, sra, 3);
  const auto spin_rate = physics::polynomial_derivative(sra_fit);
  const auto ra_fit = polyfit(t, truth[TruthSpins::RA_C_deg], 1);
  const auto de_fit = polyfit(t, truth[TruthSpins::DE_C_deg], 1);

  // omega_c has no time in the canonical list: its rate at the middle of the truth span.
  const double t_middle = 0.5 * (t.front() + t.back());
  add("omega_c", physics::polynomial_value(coning_rate, t_middle), "deg/s", no_value);
  add("rho_0", rho_fit[0], "deg", no_value);
  add("rho_rate", rho_fit[1], "deg/s", no_value);
  add("theta_c_0", theta_c_fit[0], "deg", no_value);
  add("theta_c_rate", theta_c_fit[1], "deg/s", no_value);
  for (const double at : times_s) {
    const double cra_at = physics::polynomial_value(cra_fit, at);
    const double sra_at = physics::polynomial_value(sra_fit, at);
    const double omega_s = physics::polynomial_value(spin_rate, at);
    add("RA_C", geo::wrap_360(physics::polynomial_value(ra_fit, at)), "deg", at);
    add("DE_C", physics::polynomial_value(de_fit, at), "deg", at);
    add("CRA", geo::wrap_360(cra_at), "deg", at);
    add("SRA", geo::wrap_360(sra_at), "deg", at);
    add("CRA_plus_SRA", geo::wrap_360(cra_at + sra_at), "deg", at);
    add("omega_s", omega_s, "deg/s", at);
    add("omega_s_plus_omega_c", omega_s + physics::polynomial_value(coning_rate, at), "deg/s", at);
  }
  return rows.build();
}

}  // namespace larmor
