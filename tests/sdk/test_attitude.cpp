// Frame and attitude conventions of docs/physics.md sec. 3, checked against values derived by
// hand (the derivations are in the comments) and against Eigen's own rotation types.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "larmor/physics/attitude.hpp"
#include "larmor/units.hpp"

namespace larmor::physics {
namespace {

constexpr double kPi = std::numbers::pi;
using larmor::units::degree;

void expect_vector_near(const Eigen::Vector3d& actual,
                        const Eigen::Vector3d& expected,
                        double tolerance) {
  EXPECT_NEAR((actual - expected).norm(), 0.0, tolerance)
      << "actual " << actual.transpose() << " expected " << expected.transpose();
}

TEST(Attitude, RotationsAreActiveAndRightHanded) {
  // Rotating x by +90 deg about z gives y; rotating y by +90 deg about x gives z.
  expect_vector_near(rot_z(0.5 * kPi) * Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 1e-15);
  expect_vector_near(rot_x(0.5 * kPi) * Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(), 1e-15);
  // Eigen's AngleAxis is an active right-handed rotation as well.
  for (double a : {-2.0, 0.3, 1.7}) {
    EXPECT_NEAR(
        (rot_z(a) - Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix()).norm(), 0.0,
        1e-15);
    EXPECT_NEAR(
        (rot_x(a) - Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix()).norm(), 0.0,
        1e-15);
  }
}

TEST(Attitude, RaDeRoundTripAndRange) {
  for (double ra : {0.0, 0.1, 3.0, 4.254, 6.2}) {
    for (double de : {-1.5, -0.3, 0.0, 1.2793}) {
      const geo::RaDec back = geo::radec_of(3.7 * geo::unit_vector({ra, de}));
      EXPECT_NEAR(back.right_ascension, ra, 1e-14);
      EXPECT_NEAR(back.declination, de, 1e-14);
    }
  }
  // (0, -1, 0) is RA 270 deg, not -90 deg.
  EXPECT_NEAR(geo::radec_of({0.0, -1.0, 0.0}).right_ascension, 1.5 * kPi, 1e-15);
  const geo::RaDec almost_zero = geo::radec_of({1.0, -1e-300, 0.0});
  EXPECT_GE(almost_zero.right_ascension, 0.0);
  EXPECT_LT(almost_zero.right_ascension, 2.0 * kPi);
}

TEST(Attitude, ConingFrameAtTheEquator) {
  // C at RA = 0, DE = 0 is x_I. The pole z_I is already perpendicular to it, so y_K = z_I, and
  // x_K = y_K x z_K = z_I x x_I = y_I.
  const Eigen::Matrix3d r_ik = coning_frame(geo::unit_vector({0.0, 0.0}));
  expect_vector_near(r_ik.col(0), Eigen::Vector3d(0, 1, 0), 1e-15);
  expect_vector_near(r_ik.col(1), Eigen::Vector3d(0, 0, 1), 1e-15);
  expect_vector_near(r_ik.col(2), Eigen::Vector3d(1, 0, 0), 1e-15);
}

TEST(Attitude, ConingFrameAtDeclinationSixty) {
  // C at RA 90, DE 60: C = (0, 1/2, sqrt3/2). Pole minus its projection on C:
  // (0,0,1) - (sqrt3/2) C = (0, -sqrt3/4, 1/4), normalised y_K = (0, -sqrt3/2, 1/2);
  // x_K = y_K x z_K = ((-sqrt3/2)(sqrt3/2) - (1/2)(1/2), 0, 0) = (-1, 0, 0).
  const double r3 = std::sqrt(3.0);
  const Eigen::Matrix3d r_ik = coning_frame(geo::unit_vector({90 * degree, 60 * degree}));
  expect_vector_near(r_ik.col(0), Eigen::Vector3d(-1, 0, 0), 1e-15);
  expect_vector_near(r_ik.col(1), Eigen::Vector3d(0, -r3 / 2, 0.5), 1e-15);
  expect_vector_near(r_ik.col(2), Eigen::Vector3d(0, 0.5, r3 / 2), 1e-15);
  EXPECT_NEAR(r_ik.determinant(), 1.0, 1e-15);
}

TEST(Attitude, ConingFrameRejectsThePole) {
  EXPECT_THROW(coning_frame({0.0, 0.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(coning_frame({0.0, 0.0, -2.0}), std::invalid_argument);
  EXPECT_THROW(coning_frame({0.0, 0.0, 0.0}), std::invalid_argument);
}

TEST(Attitude, SpinAxisForConingRotationNinety) {
  // R_KB z_B = Rz(CRA - 180) Rx(rho) z = Rz(-90) (0, -sin rho, cos rho); Rz(-90) maps
  // (x, y) to (y, -x), so z_B^K = (-sin rho, 0, cos rho) = (-sin 10, 0, cos 10).
  const Eigen::Vector3d expected(-std::sin(10 * degree), 0.0, std::cos(10 * degree));
  expect_vector_near(spin_axis_in_coning_frame(10 * degree, 90 * degree), expected, 1e-15);
  const AttitudeAngles angles{90 * degree, 10 * degree, 0.77};
  expect_vector_near(body_to_coning(angles).col(2), expected, 1e-15);
}

TEST(Attitude, BodyXToConingYForCra180Sra90) {
  // CRA = 180, rho = 0: R_KB = Rz(0) Rx(0) Rz(90) = Rz(90), which takes x to y.
  const Eigen::Matrix3d r_kb = body_to_coning({180 * degree, 0.0, 90 * degree});
  expect_vector_near(r_kb * Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 1e-15);
}

TEST(Attitude, FieldAnglesHandCases) {
  // C = x_I, so K has x_K = y_I, y_K = z_I, z_K = x_I. With CRA = 180 and rho = SRA = 0, B = K.
  const Eigen::Matrix3d r_ik = coning_frame({1.0, 0.0, 0.0});
  const Eigen::Matrix3d r_ib = r_ik * body_to_coning({kPi, 0.0, 0.0});
  // Tail 30 deg from C towards x_K: u^I = cos30 x_I + sin30 y_I, field B = -25000 u.
  const Eigen::Vector3d tail(std::cos(30 * degree), std::sin(30 * degree), 0.0);
  const FieldAngles a = field_angles(-25000.0 * tail, r_ik, r_ib);
  EXPECT_NEAR(a.theta, 30 * degree, 1e-15);
  EXPECT_NEAR(a.theta_c, 30 * degree, 1e-15);
  EXPECT_NEAR(a.phi_c, 0.0, 1e-15);
  // Tail 30 deg from C towards y_K = z_I: phi_c = +90 deg.
  const Eigen::Vector3d tail_north(std::cos(30 * degree), 0.0, std::sin(30 * degree));
  EXPECT_NEAR(field_angles(-1.0 * tail_north, r_ik, r_ib).phi_c, 90 * degree, 1e-15);
}

TEST(ConingAttitude, AnglesFollowTheirPolynomials) {
  const ConingAttitude attitude = star_sensor_attitude_1978();
  const double t = 350.0;
  const double dt = t - 200.0;
  const AttitudeAngles a = attitude.angles(t);
  // SRA = SRA_ref + 847.97 dt - 4.6e-4 dt^2 / 2 (deg), integrated by hand.
  EXPECT_NEAR(a.spin_rotation, (135.72 + 847.97 * dt - 4.6e-4 * dt * dt / 2.0) * degree, 1e-10);
  EXPECT_NEAR(a.coning_rotation, (348.29 + 44.32 * dt) * degree, 1e-12);
  EXPECT_NEAR(a.coning_angle, (0.22 + 0.000074 * t) * degree, 1e-15);
  EXPECT_NEAR(attitude.spin_rate(t), (847.97 - 4.6e-4 * dt) * degree, 1e-14);
  const geo::RaDec c = attitude.coning_center_ra_de(t);
  EXPECT_NEAR(c.right_ascension, (243.75 - 1.72e-4 * t) * degree, 1e-14);
  EXPECT_NEAR(c.declination, (73.30 - 1.49e-4 * t) * degree, 1e-14);
}

TEST(ConingAttitude, SpinAxisConesAboutTheCenter) {
  const ConingAttitude attitude = star_sensor_attitude_1978();
  for (double t = 70.0; t < 520.0; t += 37.3) {
    const Eigen::Matrix3d r_ib = attitude.body_to_inertial(t);
    EXPECT_NEAR((r_ib.transpose() * r_ib - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-14);
    EXPECT_NEAR(r_ib.determinant(), 1.0, 1e-14);
    const AttitudeAngles a = attitude.angles(t);
    EXPECT_NEAR(angle_between(r_ib.col(2), attitude.coning_center(t)), a.coning_angle, 1e-12);
    const Eigen::Matrix3d r_ik = attitude.coning_to_inertial(t);
    expect_vector_near(r_ik.transpose() * r_ib.col(2),
                       spin_axis_in_coning_frame(a.coning_angle, a.coning_rotation), 1e-14);
  }
}

TEST(ConingAttitude, ThetaObeysTheSphericalCosineRule) {
  // z_B^K = (sin rho cos(CRA + 90), sin rho sin(CRA + 90), cos rho): azimuth CRA + 90 deg. The
  // spherical law of cosines in the triangle (C, u, z_B) then gives
  // cos theta = cos theta_c cos rho + sin theta_c sin rho cos(CRA + 90 deg - phi_c).
  ConingAttitude attitude = star_sensor_attitude_1978();
  attitude.coning_angle_ref = 3.0 * degree;  // large, so a sign error would show
  const Eigen::Vector3d field_inertial = -50000.0 * geo::unit_vector({1.1, 0.4});
  for (double t = 100.0; t < 110.0; t += 0.37) {
    const FieldAngles f =
        field_angles(field_inertial, attitude.coning_to_inertial(t), attitude.body_to_inertial(t));
    const AttitudeAngles a = attitude.angles(t);
    const double cos_theta = std::cos(f.theta_c) * std::cos(a.coning_angle) +
                             std::sin(f.theta_c) * std::sin(a.coning_angle) *
                                 std::cos(a.coning_rotation + 0.5 * kPi - f.phi_c);
    EXPECT_NEAR(std::cos(f.theta), cos_theta, 1e-13) << t;
  }
}

TEST(ConingAttitude, PositiveSpinTurnsInertialVectorsNegativelyInTheBody) {
  // R_BI = R_KB^T R_KI and R_KB = P Rz(SRA): a fixed inertial vector's body azimuth is its
  // P azimuth minus SRA, so it falls at the spin rate.
  ConingAttitude attitude;
  attitude.coning_center_de_ref = 0.3;
  attitude.spin_rate_coefficients = {2.48 * 2.0 * kPi};
  const Eigen::Vector3d v = geo::unit_vector({2.0, -0.2});
  const double t = 0.01;
  const double before = azimuth(attitude.body_to_inertial(0.0).transpose() * v);
  const double after = azimuth(attitude.body_to_inertial(t).transpose() * v);
  EXPECT_NEAR(std::remainder(after - before, 2.0 * kPi), -2.48 * 2.0 * kPi * t, 1e-12);
}

}  // namespace
}  // namespace larmor::physics
