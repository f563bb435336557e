// The Sun's direction and the geocentric basis against independent formulas.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "larmor/geo/earth_rotation.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/sun.hpp"
#include "larmor/stats.hpp"
#include "larmor/units.hpp"

namespace larmor::geo {
namespace {

using larmor::units::degree;

// The Astronomical Almanac's low-precision solar coordinates (good to 0.01 deg for 1950-2050),
// of date: mean longitude, mean anomaly, ecliptic longitude, obliquity.
Eigen::Vector3d almanac_sun_of_date(double days_since_j2000) {
  const double n = days_since_j2000;
  const double mean_longitude = (280.460 + 0.9856474 * n) * degree;
  const double anomaly = (357.528 + 0.9856003 * n) * degree;
  const double longitude =
      mean_longitude + (1.915 * std::sin(anomaly) + 0.020 * std::sin(2 * anomaly)) * degree;
  const double obliquity = (23.439 - 0.0000004 * n) * degree;
  return {std::cos(longitude), std::cos(obliquity) * std::sin(longitude),
          std::sin(obliquity) * std::sin(longitude)};
}

TEST(Sun, DirectionOfDateAgreesWithTheAlmanacFormula) {
  for (const char* epoch :
       {"2022-01-12T14:00:00Z", "1978-03-09T08:00:00Z", "2016-06-21T00:00:00Z"}) {
    const FlightClock clock(epoch);
    const EarthRotation rotation(clock, 0.0, 100.0);
    const Eigen::Vector3d of_date =
        rotation.inertial_to_true_of_date(0.0) * sun_direction_inertial(clock, 0.0);
    const double days = clock.tt(0.0).jd() - 2451545.0;
    const double error = std::acos(std::min(1.0, of_date.dot(almanac_sun_of_date(days))));
    EXPECT_LT(error, 0.015 * degree) << epoch;
    // Of date and J2000 differ by the precession since 2000 (50.3 arcsec per year).
    const double precession =
        std::acos(std::min(1.0, of_date.dot(sun_direction_inertial(clock, 0.0))));
    EXPECT_GT(precession, 0.4 * std::abs(days / 365.25) * 50.3 / 3600.0 * degree) << epoch;
  }
}

TEST(Sun, CylindricalShadowIsBehindTheEarthOnly) {
  const Eigen::Vector3d sun(1, 0, 0);
  EXPECT_TRUE(in_cylindrical_shadow({-7.0e6, 1.0e6, 0}, sun));
  EXPECT_FALSE(in_cylindrical_shadow({-7.0e6, 6.5e6, 0}, sun));
  EXPECT_FALSE(in_cylindrical_shadow({7.0e6, 0, 0}, sun));
}

TEST(Geocentric, PositionAndBasisMatchTheGeodeticOnesWhereTheyMust) {
  const double latitude = 60 * degree;
  const double longitude = -102 * degree;
  const Eigen::Vector3d ecef = geocentric_to_ecef(latitude, longitude, 6.8e6);
  EXPECT_NEAR(ecef.norm(), 6.8e6, 1e-6);
  EXPECT_NEAR(std::asin(ecef.z() / ecef.norm()), latitude, 1e-15);
  const Geodetic geodetic = ecef_to_geodetic(ecef);
  const Eigen::Matrix3d nec = nec_to_ecef(latitude, longitude);
  const Eigen::Matrix3d ned = ned_to_ecef(geodetic);
  EXPECT_NEAR((nec.transpose() * nec - Eigen::Matrix3d::Identity()).norm(), 0, 1e-15);
  EXPECT_NEAR(nec.determinant(), 1.0, 1e-15);
  // C points at the centre; E is common; N and C turn about E by geodetic - geocentric latitude.
  EXPECT_NEAR((nec.col(2) + ecef.normalized()).norm(), 0, 1e-15);
  EXPECT_NEAR((nec.col(1) - ned.col(1)).norm(), 0, 1e-12);
  const double turn = std::acos(nec.col(0).dot(ned.col(0)));
  EXPECT_NEAR(turn, geodetic.latitude - latitude, 1e-12);
  EXPECT_GT(turn, 0.15 * degree);
  EXPECT_THROW(geocentric_to_ecef(2.0, 0.0, 6.8e6), std::invalid_argument);
  EXPECT_THROW(geocentric_to_ecef(0.0, 0.0, -1.0), std::invalid_argument);
}

TEST(Stats, MedianQuantileAndRobustSigma) {
  EXPECT_DOUBLE_EQ(stats::median({3, 1, 2}), 2.0);
  EXPECT_DOUBLE_EQ(stats::median({4, 1, 2, 3}), 2.5);
  EXPECT_DOUBLE_EQ(stats::quantile({0, 10, 20, 30, 40}, 0.1), 4.0);
  EXPECT_DOUBLE_EQ(stats::robust_sigma({-1, 1, -1, 1, 0, 100, -100}), 1.4826);
  EXPECT_THROW(stats::median({}), std::invalid_argument);
  EXPECT_THROW(stats::median({1.0, std::nan("")}), std::invalid_argument);
  EXPECT_THROW(stats::quantile({1.0}, 1.5), std::invalid_argument);
}

}  // namespace
}  // namespace larmor::geo
