// Cached Earth rotation against direct ERFA calls and hand-derived sky geometry.
//
// The reference time scales here are built from ERFA primitives in the test itself
// (UTC from eraDtf2d plus t, UT1 = UTC, TT via TAI), not from FlightClock.

#include <erfa.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "larmor/geo/earth_rotation.hpp"
#include "larmor/units.hpp"

namespace larmor::geo {
namespace {

using larmor::units::degree;
const Geodetic kPokerFlat{65.12 * degree, -147.48 * degree, 200.0};

struct ReferenceTimes {
  double utc1, utc2, tt1, tt2;
};

ReferenceTimes reference_times(double t) {
  ReferenceTimes r{};
  double u1 = 0.0;
  double u2 = 0.0;
  EXPECT_EQ(eraDtf2d("UTC", 1978, 3, 9, 8, 13, 10.0, &u1, &u2), 0);
  r.utc1 = u1;
  r.utc2 = u2 + t / 86400.0;  // no leap second within the flight
  double tai1 = 0.0;
  double tai2 = 0.0;
  EXPECT_EQ(eraUtctai(r.utc1, r.utc2, &tai1, &tai2), 0);
  eraTaitt(tai1, tai2, &r.tt1, &r.tt2);
  return r;
}

Eigen::Matrix3d from_erfa(const double m[3][3]) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = m[i][j];
  }
  return r;
}

// Direct celestial(GCRS)-to-terrestrial matrix, polar motion zero, UT1 = UTC.
Eigen::Matrix3d direct_c2t(double t) {
  const ReferenceTimes r = reference_times(t);
  double m[3][3];
  eraC2t06a(r.tt1, r.tt2, r.utc1, r.utc2, 0.0, 0.0, m);
  return from_erfa(m);
}

Eigen::Matrix3d direct_npb(double t) {
  const ReferenceTimes r = reference_times(t);
  double m[3][3];
  eraPnm06a(r.tt1, r.tt2, m);
  return from_erfa(m);
}

double local_apparent_sidereal_time(double t, double longitude) {
  const ReferenceTimes r = reference_times(t);
  return eraGst06a(r.utc1, r.utc2, r.tt1, r.tt2) + longitude;
}

// Rotation angle of a near-identity rotation; Eigen's quaternion route keeps small angles.
double rotation_angle(const Eigen::Matrix3d& r) {
  return Eigen::AngleAxisd(r).angle();
}

double orthonormality_error(const Eigen::Matrix3d& r) {
  return (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
}

double azimuth_difference(double a, double b) {
  return std::remainder(a - b, 2 * std::numbers::pi);
}

class EarthRotationTest : public ::testing::Test {
 protected:
  FlightClock clock_{"1978-03-09T08:13:10Z"};
  EarthRotation rotation_{clock_, 0.0, 600.0, 10.0};
};

TEST_F(EarthRotationTest, MatchesDirectErfaAtRandomTimes) {
  std::mt19937_64 random(19780309);
  std::uniform_real_distribution<double> time(0.0, 600.0);
  std::vector<double> times{0.0, 5.0, 10.0, 299.999, 595.0, 600.0};
  for (int i = 0; i < 60; ++i) times.push_back(time(random));
  for (double t : times) {
    const Eigen::Matrix3d mine = rotation_.ecef_to_inertial(t);
    const double angle = rotation_angle(mine * direct_c2t(t));  // identity if equal
    EXPECT_LT(angle, 1e-10) << "t = " << t;                     // the contract
    // C2I drifts only ~1e-10 rad per 150 s, so the contract alone would not notice a broken
    // interpolation; interpolating along the rotation is in fact exact to rounding.
    EXPECT_LT(angle, 1e-13) << "t = " << t;
    EXPECT_LT(rotation_angle(rotation_.inertial_to_ecef(t) * mine), 1e-15) << "t = " << t;
    EXPECT_LT(rotation_angle(rotation_.inertial_to_true_of_date(t) * direct_npb(t).transpose()),
              1e-10)
        << "t = " << t;
  }
}

TEST_F(EarthRotationTest, CoarseGridStillMatches) {
  // Nutation's shortest periods are days: a 300 s grid is still good to ~2e-13 rad.
  const EarthRotation coarse(clock_, 0.0, 600.0, 300.0);
  EXPECT_DOUBLE_EQ(coarse.grid_step(), 300.0);
  for (double t : {17.0, 151.5, 433.3}) {
    EXPECT_LT(rotation_angle(coarse.ecef_to_inertial(t) * direct_c2t(t)), 1e-12) << t;
  }
}

TEST_F(EarthRotationTest, InterpolationErrorAgainstTheExactErfaCallStaysAtRounding) {
  // A query calls no ERFA function: ERA + s' are interpolated linearly (exact: both advance
  // uniformly) and C2I element by element (off the rotation by (angle step)^2 / 8). The
  // header states the error against eraC2t06a; check it at every step up to the 3600 s cap,
  // at times spread over the intervals (the first half-way between nodes, where
  // interpolation is worst), over two hours of flight.
  // Bounds: rounding (~4e-14) up to 60 s, then nutation's curvature, growing as step^2.
  const std::vector<std::pair<double, double>> bounds{
      {10.0, 1e-13}, {60.0, 1e-13}, {300.0, 3e-13}, {3600.0, 4e-11}};
  for (const auto& [step, bound] : bounds) {
    const EarthRotation grid(clock_, 0.0, 7200.0, step);
    double worst = 0.0;
    for (double t = 0.5 * grid.grid_step(); t < 7200.0; t += 7.0 * grid.grid_step() + 0.37)
      worst = std::max(worst, rotation_angle(grid.ecef_to_inertial(t) * direct_c2t(t)));
    std::cout << "grid step " << step << " s: largest angle to eraC2t06a " << worst << " rad\n";
    EXPECT_LT(worst, bound) << "step " << step;
  }
  // A larger step is capped, so the Earth's turn between nodes stays unambiguous.
  EXPECT_DOUBLE_EQ(EarthRotation(clock_, 0.0, 7200.0, 1e6).grid_step(), 3600.0);
  const EarthRotation capped(clock_, 0.0, 86400.0, 1e6);
  EXPECT_LT(rotation_angle(capped.ecef_to_inertial(43210.0) * direct_c2t(43210.0)), 4e-11);
}

TEST_F(EarthRotationTest, MatricesAreOrthonormalRotations) {
  for (double t = 0.0; t <= 600.0; t += 7.3) {
    for (const Eigen::Matrix3d& m :
         {rotation_.ecef_to_inertial(t), rotation_.inertial_to_true_of_date(t)}) {
      EXPECT_LT(orthonormality_error(m), 1e-12) << "t = " << t;
      EXPECT_NEAR(m.determinant(), 1.0, 1e-12) << "t = " << t;
    }
  }
}

TEST_F(EarthRotationTest, EarthTurnsEastwardAboutThePoleOfDateAtTheSiderealRate) {
  // Between two times the Earth-fixed frame turns, as seen in I, by 7.2921e-5 rad/s about
  // the true celestial pole of date (not the J2000 pole: precession tilts it ~0.1 deg).
  const Eigen::AngleAxisd turn(
      Eigen::Matrix3d(rotation_.ecef_to_inertial(200.0) * rotation_.inertial_to_ecef(100.0)));
  EXPECT_NEAR(turn.angle(), 7.292115e-5 * 100.0, 1e-8);
  const Eigen::Vector3d pole = direct_npb(150.0).row(2).transpose();
  EXPECT_GT(turn.axis().dot(pole), 0.0);  // eastward = positive about the north pole
  // The pole itself moves ~1e-9 rad in 100 s, which tilts the axis of a 7e-3 rad turn by
  // up to ~1e-7; the J2000 pole would be off by 2e-3.
  EXPECT_LT(turn.axis().cross(pole).norm(), 1e-6);
  EXPECT_GT(std::acos(pole.z()) / degree, 0.05);
}

TEST_F(EarthRotationTest, TruePoleOfDateIsDueNorthAtColatitude) {
  for (double t : {0.0, 123.4, 600.0}) {
    // J2000 components of the true celestial pole of date: third row of the NPB matrix.
    const Eigen::Vector3d pole = direct_npb(t).row(2).transpose();
    const LocalDirection local = rotation_.radec_to_local(radec_of(pole), kPokerFlat, t);
    EXPECT_NEAR(local.zenith_angle / degree, 90.0 - 65.12, 1e-6) << "t = " << t;
    EXPECT_NEAR(azimuth_difference(local.azimuth, 0.0) / degree, 0.0, 1e-6) << "t = " << t;
  }
}

TEST_F(EarthRotationTest, StarAtLocalSiderealTimeAndLatitudeIsAtTheZenith) {
  for (double t : {0.0, 321.0}) {
    const RaDec of_date{local_apparent_sidereal_time(t, kPokerFlat.longitude), kPokerFlat.latitude};
    const Eigen::Vector3d j2000 = direct_npb(t).transpose() * unit_vector(of_date);
    const LocalDirection local = rotation_.radec_to_local(radec_of(j2000), kPokerFlat, t);
    EXPECT_NEAR(local.zenith_angle / degree, 0.0, 1e-6) << "t = " << t;

    // The same through the library's own of-date conversion.
    const RaDec via_api = rotation_.radec_of_date_to_j2000(of_date, t);
    EXPECT_NEAR(rotation_.radec_to_local(via_api, kPokerFlat, t).zenith_angle / degree, 0.0, 1e-6);

    // And back: the zenith has RA of date = LAST and declination of date = latitude.
    const RaDec zenith = rotation_.local_to_radec_of_date({0.0, 0.0}, kPokerFlat, t);
    EXPECT_NEAR(zenith.declination / degree, 65.12, 1e-6);
    EXPECT_NEAR(azimuth_difference(zenith.right_ascension, of_date.right_ascension) / degree, 0.0,
                1e-6);
  }
}

TEST_F(EarthRotationTest, StarsOnTheMeridian) {
  const double t = 42.0;
  const double last = local_apparent_sidereal_time(t, kPokerFlat.longitude);
  const Eigen::Matrix3d to_j2000 = direct_npb(t).transpose();
  // South of the zenith: declination below the latitude.
  const RaDec south_of_date{last, 45.12 * degree};
  const LocalDirection south =
      rotation_.radec_to_local(radec_of(to_j2000 * unit_vector(south_of_date)), kPokerFlat, t);
  EXPECT_NEAR(south.azimuth / degree, 180.0, 1e-6);
  EXPECT_NEAR(south.zenith_angle / degree, 20.0, 1e-6);
  // North of the zenith, above the pole.
  const RaDec north_of_date{last, 80.0 * degree};
  const LocalDirection north =
      rotation_.radec_to_local(radec_of(to_j2000 * unit_vector(north_of_date)), kPokerFlat, t);
  EXPECT_NEAR(azimuth_difference(north.azimuth, 0.0) / degree, 0.0, 1e-6);
  EXPECT_NEAR(north.zenith_angle / degree, 80.0 - 65.12, 1e-6);
  // Twelve hours of RA away, below the pole: north, at zenith angle 90 - L + (90 - dec).
  const RaDec below_of_date{last + std::numbers::pi, 80.0 * degree};
  const LocalDirection below =
      rotation_.radec_to_local(radec_of(to_j2000 * unit_vector(below_of_date)), kPokerFlat, t);
  EXPECT_NEAR(azimuth_difference(below.azimuth, 0.0) / degree, 0.0, 1e-6);
  EXPECT_NEAR(below.zenith_angle / degree, 90.0 - 65.12 + 10.0, 1e-6);
}

TEST_F(EarthRotationTest, LocalAndJ2000RoundTrip) {
  const LocalDirection local{37.0 * degree, 123.0 * degree};
  const RaDec j2000 = rotation_.local_to_radec_j2000(local, kPokerFlat, 250.0);
  const LocalDirection back = rotation_.radec_to_local(j2000, kPokerFlat, 250.0);
  EXPECT_NEAR(back.zenith_angle, local.zenith_angle, 1e-12);
  EXPECT_NEAR(back.azimuth, local.azimuth, 1e-12);
  // Precession 1978 -> J2000 is about 0.3 deg, so J2000 and of-date RA/DE must differ.
  const RaDec of_date = rotation_.radec_j2000_to_of_date(j2000, 250.0);
  const double separation =
      std::acos(std::clamp(unit_vector(j2000).dot(unit_vector(of_date)), -1.0, 1.0));
  EXPECT_GT(separation / degree, 0.1);
  EXPECT_LT(separation / degree, 0.5);
  const RaDec again = rotation_.radec_of_date_to_j2000(of_date, 250.0);
  EXPECT_NEAR(azimuth_difference(again.right_ascension, j2000.right_ascension), 0.0, 1e-12);
  EXPECT_NEAR(again.declination, j2000.declination, 1e-12);
}

TEST_F(EarthRotationTest, OutsideTheSpanThrows) {
  EXPECT_THROW(rotation_.ecef_to_inertial(-0.001), std::invalid_argument);
  EXPECT_THROW(rotation_.ecef_to_inertial(600.001), std::invalid_argument);
  EXPECT_THROW(rotation_.inertial_to_true_of_date(std::nan("")), std::invalid_argument);
  try {
    rotation_.inertial_to_ecef(700.0);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("700"), std::string::npos) << e.what();
  }
  EXPECT_THROW(EarthRotation(clock_, 10.0, 0.0), std::invalid_argument);
  EXPECT_THROW(EarthRotation(clock_, 0.0, 10.0, 0.0), std::invalid_argument);
  EXPECT_THROW(EarthRotation(clock_, 0.0, 1e9, 1e-3), std::invalid_argument);
}

TEST_F(EarthRotationTest, ZeroLengthSpanWorks) {
  const EarthRotation point(clock_, 60.0, 60.0);
  EXPECT_LT(rotation_angle(point.ecef_to_inertial(60.0) * direct_c2t(60.0)), 1e-10);
}

}  // namespace
}  // namespace larmor::geo
