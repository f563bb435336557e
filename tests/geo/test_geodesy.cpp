// WGS84 geodesy against hand-derived cases.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "larmor/geo/geodesy.hpp"
#include "larmor/units.hpp"

namespace larmor::geo {
namespace {

using larmor::units::degree;
// WGS84 defining constants (NIMA TR8350.2).
constexpr double kA = 6378137.0;
constexpr double kF = 1.0 / 298.257223563;
constexpr double kB = kA * (1.0 - kF);  // 6356752.314245 m
constexpr double kE2 = kF * (2.0 - kF);

const Geodetic kPokerFlat{65.12 * degree, -147.48 * degree, 200.0};

void expect_vector_near(const Eigen::Vector3d& actual,
                        const Eigen::Vector3d& expected,
                        double tolerance) {
  EXPECT_LT((actual - expected).norm(), tolerance)
      << "actual   " << actual.transpose() << "\nexpected " << expected.transpose();
}

TEST(Geodesy, EllipsoidRadii) {
  EXPECT_DOUBLE_EQ(wgs84_equatorial_radius(), kA);
  EXPECT_NEAR(wgs84_polar_radius(), 6356752.314245, 1e-6);
}

TEST(Geodesy, EquatorPrimeMeridianIsOnTheXAxis) {
  expect_vector_near(geodetic_to_ecef({0.0, 0.0, 0.0}), {kA, 0.0, 0.0}, 1e-9);
  expect_vector_near(geodetic_to_ecef({0.0, 0.0, 1000.0}), {kA + 1000.0, 0.0, 0.0}, 1e-9);
  expect_vector_near(geodetic_to_ecef({0.0, 90.0 * degree, 0.0}), {0.0, kA, 0.0}, 1e-6);
}

TEST(Geodesy, PolesAreOnTheZAxis) {
  expect_vector_near(geodetic_to_ecef({std::numbers::pi / 2, 0.0, 0.0}), {0.0, 0.0, kB}, 1e-6);
  expect_vector_near(geodetic_to_ecef({-std::numbers::pi / 2, 1.0, 10.0}), {0.0, 0.0, -kB - 10.0},
                     1e-6);
}

TEST(Geodesy, GeneralPointMatchesTheTextbookFormula) {
  // X = (N + h) cos(lat) cos(lon), Y = (N + h) cos(lat) sin(lon), Z = (N (1 - e^2) + h) sin(lat),
  // N = a / sqrt(1 - e^2 sin^2 lat).
  const Geodetic p = kPokerFlat;
  const double n = kA / std::sqrt(1.0 - kE2 * std::sin(p.latitude) * std::sin(p.latitude));
  const Eigen::Vector3d expected((n + p.height) * std::cos(p.latitude) * std::cos(p.longitude),
                                 (n + p.height) * std::cos(p.latitude) * std::sin(p.longitude),
                                 (n * (1.0 - kE2) + p.height) * std::sin(p.latitude));
  expect_vector_near(geodetic_to_ecef(p), expected, 1e-6);
}

TEST(Geodesy, EcefToGeodeticRoundTrips) {
  for (const Geodetic& p : {kPokerFlat, Geodetic{-33.9 * degree, 18.4 * degree, 250e3},
                            Geodetic{0.1 * degree, 179.9 * degree, -50.0}}) {
    const Geodetic q = ecef_to_geodetic(geodetic_to_ecef(p));
    EXPECT_NEAR(q.latitude, p.latitude, 1e-12);
    EXPECT_NEAR(q.longitude, p.longitude, 1e-12);
    EXPECT_NEAR(q.height, p.height, 1e-6);
  }
  const Geodetic pole = ecef_to_geodetic({0.0, 0.0, kB + 5.0});
  EXPECT_NEAR(pole.latitude, std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(pole.height, 5.0, 1e-6);
}

TEST(Geodesy, NedBasisAtLatitudeZeroLongitudeZero) {
  const Eigen::Matrix3d ned = ned_to_ecef({0.0, 0.0, 0.0});
  expect_vector_near(ned.col(0), {0.0, 0.0, 1.0}, 1e-15);
  expect_vector_near(ned.col(1), {0.0, 1.0, 0.0}, 1e-15);
  expect_vector_near(ned.col(2), {-1.0, 0.0, 0.0}, 1e-15);
}

TEST(Geodesy, NedBasisAtPokerFlatMatchesHandFormula) {
  const double sl = std::sin(kPokerFlat.latitude);
  const double cl = std::cos(kPokerFlat.latitude);
  const double so = std::sin(kPokerFlat.longitude);
  const double co = std::cos(kPokerFlat.longitude);
  const Eigen::Matrix3d ned = ned_to_ecef(kPokerFlat);
  expect_vector_near(ned.col(0), {-sl * co, -sl * so, cl}, 1e-15);
  expect_vector_near(ned.col(1), {-so, co, 0.0}, 1e-15);
  expect_vector_near(ned.col(2), {-cl * co, -cl * so, -sl}, 1e-15);
  EXPECT_NEAR(ned.determinant(), 1.0, 1e-15);  // right-handed
}

TEST(Geodesy, StraightLineDistances) {
  EXPECT_NEAR(straight_line_distance({0.0, 0.0, 0.0}, {0.0, 90.0 * degree, 0.0}),
              kA * std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(straight_line_distance({0.0, 0.0, 0.0}, {std::numbers::pi / 2, 0.0, 0.0}),
              std::hypot(kA, kB), 1e-6);
  // Along the ellipsoid normal the distance is the height difference.
  Geodetic above = kPokerFlat;
  above.height += 250e3;
  EXPECT_NEAR(straight_line_distance(kPokerFlat, above), 250e3, 1e-6);
  EXPECT_DOUBLE_EQ(straight_line_distance(kPokerFlat, kPokerFlat), 0.0);
}

TEST(Geodesy, LocalDirectionsAtLatitudeZeroLongitudeZero) {
  const Geodetic origin{0.0, 0.0, 0.0};
  const auto check = [&](const Eigen::Vector3d& d, double zenith_deg, double azimuth_deg) {
    const LocalDirection local = local_direction(origin, d);
    EXPECT_NEAR(local.zenith_angle / degree, zenith_deg, 1e-12) << d.transpose();
    EXPECT_NEAR(local.azimuth / degree, azimuth_deg, 1e-12) << d.transpose();
  };
  check({1.0, 0.0, 0.0}, 0.0, 0.0);      // up
  check({-3.0, 0.0, 0.0}, 180.0, 0.0);   // down, any length
  check({0.0, 0.0, 1.0}, 90.0, 0.0);     // north horizon
  check({0.0, 2.0, 0.0}, 90.0, 90.0);    // east
  check({0.0, 0.0, -1.0}, 90.0, 180.0);  // south
  check({0.0, -1.0, 0.0}, 90.0, 270.0);  // west
  check({1.0, -1.0, 0.0}, 45.0, 270.0);  // 45 deg up, west
  check({1.0, 0.0, -1.0}, 45.0, 180.0);
}

TEST(Geodesy, LocalDirectionAtPokerFlatAndInverse) {
  // The ECEF z axis is seen at zenith angle 90 deg - geodetic latitude, due north.
  const LocalDirection pole = local_direction(kPokerFlat, {0.0, 0.0, 1.0});
  EXPECT_NEAR(pole.zenith_angle, 90.0 * degree - kPokerFlat.latitude, 1e-14);
  EXPECT_NEAR(pole.azimuth, 0.0, 1e-14);
  const LocalDirection d{30.0 * degree, 200.0 * degree};
  const LocalDirection back = local_direction(kPokerFlat, ecef_direction(kPokerFlat, d));
  EXPECT_NEAR(back.zenith_angle, d.zenith_angle, 1e-14);
  EXPECT_NEAR(back.azimuth, d.azimuth, 1e-14);
}

TEST(Geodesy, BadInputsThrow) {
  EXPECT_THROW(geodetic_to_ecef({65.12, 0.0, 0.0}), std::invalid_argument);  // degrees
  EXPECT_THROW(geodetic_to_ecef({std::nan(""), 0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(ned_to_ecef({2.0, 0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(ecef_to_geodetic({INFINITY, 0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(local_direction(kPokerFlat, Eigen::Vector3d::Zero()), std::invalid_argument);
  try {
    geodetic_to_ecef({65.12, 0.0, 0.0});
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("65.12"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace larmor::geo
