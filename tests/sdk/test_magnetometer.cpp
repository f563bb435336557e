// Bias-field and magnetometer conventions (docs/physics.md sec. 4), by hand and numerically.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "larmor/physics/attitude.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/units.hpp"

namespace larmor::physics {
namespace {

using larmor::units::degree;

// Ambient field in the body whose tail is at theta from z_B and whose HEAD's transverse part has
// body azimuth head_azimuth: head = Bg (sin th cos a, sin th sin a, -cos th).
Eigen::Vector3d body_field(double Bg_nT, double theta, double head_azimuth) {
  return Bg_nT * Eigen::Vector3d(std::sin(theta) * std::cos(head_azimuth),
                                 std::sin(theta) * std::sin(head_azimuth), -std::cos(theta));
}

TEST(Bias, AzimuthAndAxialSign1978) {
  const BiasField bias = bias_1978_preflight();
  const Eigen::Vector3d b = bias.body_vector_nT();
  // b = B0 cos g (-sin psi0, cos psi0) in the spin plane: atan2(cos psi0, -sin psi0) = 90 + psi0.
  EXPECT_NEAR(azimuth(b) / degree, 112.6, 1e-12);
  EXPECT_NEAR(bias.azimuth() / degree, 112.6, 1e-12);
  EXPECT_LT(b.z(), 0.0);  // tilted towards the tail side, -z_B
  EXPECT_NEAR(b.norm(), 9957.0, 1e-9);
  EXPECT_NEAR(std::asin(-b.z() / b.norm()) / degree, 7.78, 1e-12);
}

TEST(Bias, Psi0IsPositiveAboutPlusZ) {
  // A positive rotation about +z turns +y towards -x: psi0 = +10 deg must give b_x < 0, and
  // b(psi0) must equal Eigen's active rotation of b(0) about z_B.
  const BiasField reference{1000.0, 5 * degree, 0.0};
  const BiasField turned{1000.0, 5 * degree, 10 * degree};
  EXPECT_LT(turned.body_vector_nT().x(), 0.0);
  const Eigen::Vector3d rotated =
      Eigen::AngleAxisd(10 * degree, Eigen::Vector3d::UnitZ()) * reference.body_vector_nT();
  EXPECT_NEAR((turned.body_vector_nT() - rotated).norm(), 0.0, 1e-12);
}

TEST(Magnetometer, PeaksWhereTheFieldHeadMeetsTheBiasAzimuth) {
  const ScalarMagnetometer sensor{kCesiumScaleFactor_Hz_per_nT, bias_1978_preflight()};
  // Sweep the head azimuth over a whole turn on a 0.001-deg grid and refine by a parabola.
  const double step = 0.001 * degree;
  double best_azimuth = 0.0;
  double best_f = -1.0;
  for (int i = 0; i < 360000; ++i) {
    const double f = sensor.frequency_Hz(body_field(50000.0, 45 * degree, i * step));
    if (f > best_f) {
      best_f = f;
      best_azimuth = i * step;
    }
  }
  const double f_minus = sensor.frequency_Hz(body_field(50000.0, 45 * degree, best_azimuth - step));
  const double f_plus = sensor.frequency_Hz(body_field(50000.0, 45 * degree, best_azimuth + step));
  const double refined =
      best_azimuth + 0.5 * step * (f_minus - f_plus) / (f_minus - 2.0 * best_f + f_plus);
  EXPECT_NEAR(refined / degree, 112.6, 1e-4);
}

TEST(Magnetometer, ClosedFormMatchesTheVectorModel) {
  const BiasField bias = bias_1978_preflight();
  const ScalarMagnetometer sensor{kCesiumScaleFactor_Hz_per_nT, bias};
  for (double Bg : {20000.0, 53776.6}) {
    for (double theta_deg : {10.0, 44.5, 80.0, 137.4}) {
      for (double psi = -3.0; psi < 3.2; psi += 0.4) {
        const double theta = theta_deg * degree;
        const double vector_model =
            sensor.frequency_Hz(body_field(Bg, theta, bias.azimuth() + psi));
        EXPECT_NEAR(no_coning_frequency_Hz(Bg, theta, bias, sensor.K_Hz_per_nT, psi), vector_model,
                    1e-9 * vector_model);
      }
      // The peak is the field plus bias magnitude at psi = 0.
      const double peak =
          (body_field(Bg, theta_deg * degree, bias.azimuth()) + bias.body_vector_nT()).norm();
      EXPECT_NEAR(std::sqrt(peak_X_nT2(Bg, theta_deg * degree, bias)), peak, 1e-9 * peak);
    }
  }
}

}  // namespace
}  // namespace larmor::physics
