// The exact coned-spin model of coned_spin.hpp.

#include "coned_spin.hpp"

#include <algorithm>

#include "larmor/physics/polynomial.hpp"
#include "larmor/physics/rlcd.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::magnetometer::coned {

using larmor::units::degree;

double reference_level_Hz(const ConedPayload& p, double fraction) {
  double lo = 0, hi = 1e300;
  const int n = 200;
  for (int i = 0; i <= n; ++i) {
    const double theta = p.theta_c - p.rho + 2 * p.rho * i / n;
    const double X = physics::peak_X_nT2(p.Bg_nT, theta, p.magnetometer.bias);
    const double m = physics::modulus_k2(p.Bg_nT, theta, p.magnetometer.bias);
    hi = std::min(hi, p.magnetometer.K_Hz_per_nT * std::sqrt(X));
    lo = std::max(lo, p.magnetometer.K_Hz_per_nT * std::sqrt(X * (1 - m)));
  }
  if (!(lo < hi))
    throw DataError(fmt::format(
        "no fixed f_ref is crossed by every spin: largest minimum {} Hz >= smallest maximum {} Hz",
        lo, hi));
  return lo + fraction * (hi - lo);
}

ConedSpin coned_spin(const ConedPayload& p, double coning_phase) {
  const double t_target = coning_phase / p.omega_c;
  const Eigen::Vector3d B_K = -p.Bg_nT * p.tail_K();
  const physics::AttitudeAngles at_target{p.coning_rotation(t_target), p.rho, 0.0};
  const Eigen::Vector3d B_P = physics::precessing_to_coning(at_target).transpose() * B_K;
  const double sra_target = physics::azimuth(B_P) - p.magnetometer.bias.azimuth();
  auto f = [&](double t) {
    const physics::AttitudeAngles angles{p.coning_rotation(t), p.rho,
                                         sra_target + p.omega_s * (t - t_target)};
    return p.magnetometer.frequency_Hz(physics::body_to_coning(angles).transpose() * B_K);
  };
  const double T = p.apparent_period_s();
  physics::RlcdSettings settings;
  settings.level_Hz = p.level_Hz;
  settings.reference_frequency_Hz = p.f_R_Hz;
  settings.search_step_s = T / 128;
  settings.t_begin_s = t_target - 0.75 * T;
  settings.t_end_s = t_target + 1.25 * T;
  for (const auto& spin : physics::count_spins(f, settings)) {
    if (spin.t1_s <= t_target && t_target <= spin.t2_s) {
      ConedSpin out;
      out.counts = {spin.R1_real, spin.R2_real, spin.C1_real, spin.C2_real};
      out.t1_s = spin.t1_s;
      out.t2_s = spin.t2_s;
      out.t3_s = spin.t3_s;
      out.t_peak_s = spin.t_peak_s;
      out.t_max_s = spin.t1_s + spin.R1_real / (2 * p.f_R_Hz);
      return out;
    }
  }
  throw DataError(fmt::format("no complete spin around coning phase {} deg (f_ref {} Hz)",
                              coning_phase / degree, p.level_Hz));
}

physics::FieldBranch nearest_branch(const physics::SpinInversion& inversion, double theta) {
  return std::abs(inversion.plus.theta - theta) <= std::abs(inversion.minus.theta - theta)
             ? inversion.plus
             : inversion.minus;
}

namespace {

// The parameter when given, else `from_flight` (which says what it read), else a DataError.
template <class F>
double resolve(const Param<double>& param,
               const char* missing,
               F&& from_flight,
               std::vector<std::string>& sources) {
  if (const auto given = param.get()) {
    sources.push_back(fmt::format("{}: parameter", param.spec().name));
    return *given;
  }
  if (auto value = from_flight()) {
    sources.push_back(fmt::format("{}: {}", param.spec().name, value->second));
    return value->first;
  }
  throw DataError(fmt::format("{}: not given, and {}", param.spec().name, missing));
}

using Found = std::optional<std::pair<double, std::string>>;

}  // namespace

PayloadValues payload_values(const PayloadParams& params, const PayloadInputs& inputs) {
  PayloadValues v;
  const FlightMeta* flight = inputs.flight.get();
  const FlightMeta::Magnetometer* block =
      flight && flight->magnetometer ? &*flight->magnetometer : nullptr;
  auto from_block = [&](double FlightMeta::Magnetometer::*field, const char* what) {
    return [&, field, what]() -> Found {
      if (!block) return std::nullopt;
      return std::pair{(*block).*field, fmt::format("flight.yaml {}", what)};
    };
  };
  auto from_bias = [&](double FlightMeta::Bias::*field, const char* what) {
    return [&, field, what]() -> Found {
      if (!block) return std::nullopt;
      return std::pair{block->bias.*field, fmt::format("flight.yaml magnetometer.bias.{}", what)};
    };
  };
  const char* no_flight = "input 'flight' (with a magnetometer block) is not connected";
  const double B0 =
      resolve(params.B0, no_flight, from_bias(&FlightMeta::Bias::B0_nT, "B0_nT"), v.sources);
  const double gamma = resolve(params.gamma, no_flight,
                               from_bias(&FlightMeta::Bias::gamma_deg, "gamma_deg"), v.sources);
  const double psi0 = resolve(params.psi0, no_flight,
                              from_bias(&FlightMeta::Bias::psi0_deg, "psi0_deg"), v.sources);
  v.bias = {B0, gamma * degree, psi0 * degree};
  v.K_Hz_per_nT = resolve(
      params.K, no_flight,
      from_block(&FlightMeta::Magnetometer::K_Hz_per_nT, "magnetometer.K_Hz_per_nT"), v.sources);
  v.f_R_Hz =
      resolve(params.f_R, no_flight,
              from_block(&FlightMeta::Magnetometer::f_R_Hz, "magnetometer.f_R_Hz"), v.sources);

  // The span of the per-spin data and its median Bg (unflagged rows).
  std::vector<double> t, Bg;
  if (const PerSpinField* spins = inputs.per_spin.get()) {
    const auto t_mid = (*spins)[PerSpinField::t_mid_s];
    const auto field = (*spins)[PerSpinField::Bg_nT];
    for (std::size_t i = 0; i < spins->rows(); ++i)
      if (spins->flags()[i] == 0 && std::isfinite(t_mid[i]) && std::isfinite(field[i])) {
        t.push_back(t_mid[i]);
        Bg.push_back(field[i]);
      }
  }
  const bool have_span = !t.empty();
  const double first = have_span ? *std::min_element(t.begin(), t.end()) : 0;
  const double last = have_span ? *std::max_element(t.begin(), t.end()) : 0;
  const double middle = 0.5 * (first + last);
  const char* no_spins = "input 'per_spin' is not connected (or has no usable row)";
  v.Bg_nT = resolve(
      params.Bg, no_spins,
      [&]() -> Found {
        if (!have_span) return std::nullopt;
        auto sorted = Bg;
        std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2),
                         sorted.end());
        return std::pair{sorted[sorted.size() / 2],
                         fmt::format("median per-spin Bg of {} spins", sorted.size())};
      },
      v.sources);

  const ConingParameters* coning = inputs.coning.get();
  const char* no_coning = "inputs 'coning' and 'per_spin' are not both connected";
  auto theta_c_at = [&](double at) -> double {
    return coning->value(ConingParameters::theta_c) +
           coning->value(ConingParameters::theta_c_rate) * at;
  };
  auto theta_c_found = [&](double at, const char* where) {
    return [&, at, where]() -> Found {
      if (!coning || !have_span) return std::nullopt;
      return std::pair{theta_c_at(at), fmt::format("coning parameters at {} s ({})", at, where)};
    };
  };
  v.theta_c =
      resolve(params.theta_c, no_coning, theta_c_found(middle, "middle of the data"), v.sources) *
      degree;
  // The two epochs of the bias estimate: the data's first and last spins (given theta_c: both).
  v.theta_c_first =
      params.theta_c.get() || !coning || !have_span ? v.theta_c : theta_c_at(first) * degree;
  v.theta_c_last =
      params.theta_c.get() || !coning || !have_span ? v.theta_c : theta_c_at(last) * degree;
  v.rho = resolve(
              params.rho, no_coning,
              [&]() -> Found {
                if (!coning || !have_span) return std::nullopt;
                if (!coning->coning_measured())
                  return std::pair{coning->value(ConingParameters::rho),
                                   std::string("the coning parameters' upper limit")};
                return std::pair{coning->value(ConingParameters::rho) +
                                     coning->value(ConingParameters::rho_rate) * middle,
                                 fmt::format("coning parameters at {} s", middle)};
              },
              v.sources) *
          degree;

  // The rates: none when the flight leaves them undetermined (no measured coning).
  if (const auto given = params.omega_c.get()) {
    v.omega_c = *given * degree;
    v.sources.push_back("omega_c_deg_per_s: parameter");
  } else if (const ConingCenter* center = inputs.center.get();
             center && std::isfinite(center->value(ConingCenter::omega_c))) {
    v.omega_c = center->value(ConingCenter::omega_c) * degree;
    v.sources.push_back("omega_c_deg_per_s: the coning center's inertial omega_c");
  }
  if (const auto given = params.omega_s.get()) {
    v.omega_s = *given * degree;
    v.sources.push_back("omega_s_deg_per_s: parameter");
  } else if (const SpinFit* fit = inputs.spin_fit.get(); fit && have_span) {
    std::vector<double> coefficients{fit->value(SpinFit::a0)};
    for (const auto& key : {SpinFit::a1, SpinFit::a2})
      if (fit->has(key)) coefficients.push_back(fit->value(key));
    const double rate = physics::polynomial_value(coefficients, middle) * degree;
    if (fit->value(SpinFit::rate) == spin_rate::omega_s) {
      v.omega_s = rate;
      v.sources.push_back(fmt::format("omega_s_deg_per_s: the spin fit at {} s", middle));
    } else if (v.omega_c) {
      v.omega_s = rate - *v.omega_c;
      v.sources.push_back(
          fmt::format("omega_s_deg_per_s: the spin fit (omega_s + omega_c) at {} s", middle));
    }
  }
  return v;
}

}  // namespace larmor::magnetometer::coned
