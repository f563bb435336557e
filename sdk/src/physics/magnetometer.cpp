#include "larmor/physics/magnetometer.hpp"

#include <cmath>
#include <numbers>

#include "larmor/units.hpp"

namespace larmor::physics {

Eigen::Vector3d BiasField::body_vector_nT() const {
  const double transverse = B0_nT * std::cos(gamma);
  return {-transverse * std::sin(psi0), transverse * std::cos(psi0), -B0_nT * std::sin(gamma)};
}

double BiasField::azimuth() const {
  return 0.5 * std::numbers::pi + psi0;
}

BiasField bias_1978_preflight() {
  using larmor::units::degree;
  return {9957.0, 7.78 * degree, 22.6 * degree};
}

double ScalarMagnetometer::frequency_Hz(const Eigen::Vector3d& field_body_nT) const {
  return K_Hz_per_nT * (field_body_nT + bias.body_vector_nT()).norm();
}

double peak_X_nT2(double Bg_nT, double theta, const BiasField& bias) {
  return Bg_nT * Bg_nT + bias.B0_nT * bias.B0_nT +
         2.0 * Bg_nT * bias.B0_nT * std::sin(theta + bias.gamma);
}

double modulus_k2(double Bg_nT, double theta, const BiasField& bias) {
  return 4.0 * Bg_nT * bias.B0_nT * std::sin(theta) * std::cos(bias.gamma) /
         peak_X_nT2(Bg_nT, theta, bias);
}

double no_coning_frequency_Hz(
    double Bg_nT, double theta, const BiasField& bias, double K_Hz_per_nT, double psi) {
  const double x = peak_X_nT2(Bg_nT, theta, bias);
  const double k2 = modulus_k2(Bg_nT, theta, bias);
  const double s = std::sin(0.5 * psi);
  return K_Hz_per_nT * std::sqrt(x) * std::sqrt(1.0 - k2 * s * s);
}

}  // namespace larmor::physics
