// Time scales against published values and hand derivations.

#include <erfa.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "larmor/geo/time.hpp"
#include "larmor/units.hpp"

namespace larmor::geo {
namespace {

using larmor::units::degree;
constexpr const char* kLaunch1978 = "1978-03-09T08:13:10Z";

double seconds_between(const JulianDate& later, const JulianDate& earlier) {
  return ((later.jd1 - earlier.jd1) + (later.jd2 - earlier.jd2)) * 86400.0;
}

// Julian day number of a Gregorian date at noon (Fliegel & Van Flandern 1968), written out
// here so the sidereal-time check does not rest on ERFA's calendar code.
long julian_day_number(long y, long m, long d) {
  return (1461 * (y + 4800 + (m - 14) / 12)) / 4 + (367 * (m - 2 - 12 * ((m - 14) / 12))) / 12 -
         (3 * ((y + 4900 + (m - 14) / 12) / 100)) / 4 + d - 32075;
}

TEST(Time, TaiMinusUtcOn1978March9Is17Seconds) {
  const FlightClock clock(kLaunch1978);
  EXPECT_DOUBLE_EQ(clock.tai_minus_utc_at_launch(), 17.0);
  EXPECT_NEAR(seconds_between(clock.tai(0.0), clock.utc(0.0)), 17.0, 1e-6);
  EXPECT_NEAR(seconds_between(clock.tt(0.0), clock.utc(0.0)), 17.0 + 32.184, 1e-6);
  EXPECT_FALSE(clock.leap_second_table_dubious());
}

TEST(Time, LaunchJulianDateIsTheHandDerivedOne) {
  // 1978-03-09 0h is JD 2443576.5 (JDN 2443577 at noon); plus 8h13m10s.
  ASSERT_EQ(julian_day_number(1978, 3, 9), 2443577L);
  const JulianDate jd = parse_utc_iso8601(kLaunch1978);
  const double expected = 2443576.5 + (8 * 3600 + 13 * 60 + 10) / 86400.0;
  EXPECT_NEAR(jd.jd(), expected, 1e-9);  // 1e-9 d ~ 86 us, the resolution of a one-part JD
  EXPECT_NEAR(jd.mjd(), expected - 2400000.5, 1e-9);
}

TEST(Time, GmstAtThe1978LaunchMatchesReferenceAndIau1982Polynomial) {
  const FlightClock clock(kLaunch1978);
  const double gmst_deg = clock.gmst(0.0) / degree;
  EXPECT_NEAR(gmst_deg, 289.96, 0.01);

  // IAU 1982 (Aoki et al.): GMST at 0h UT1 in seconds of time, then the sidereal rate.
  const double jd0 = static_cast<double>(julian_day_number(1978, 3, 9)) - 0.5;
  const double tu = (jd0 - 2451545.0) / 36525.0;
  const double gmst0_s =
      24110.54841 + 8640184.812866 * tu + 0.093104 * tu * tu - 6.2e-6 * tu * tu * tu;
  const double ut1_s = 8 * 3600 + 13 * 60 + 10;
  const double gmst_s = std::fmod(gmst0_s + 1.00273790935 * ut1_s, 86400.0);
  const double hand_deg = std::fmod(gmst_s / 240.0 + 360.0, 360.0);
  // IAU 1982 and IAU 2006 differ by well under a millisecond of time here.
  EXPECT_NEAR(gmst_deg, hand_deg, 1e-4);
}

TEST(Time, SiderealTimeAndRotationAngleAdvanceAtTheSiderealRate) {
  const FlightClock clock(kLaunch1978);
  // Earth's rotation rate 7.292115e-5 rad/s (1.00273781191 revolutions per UT1 day).
  const double rate = 2.0 * std::numbers::pi * 1.00273781191135448 / 86400.0;
  const double dt = 100.0;
  const double two_pi = 2.0 * std::numbers::pi;
  EXPECT_NEAR(
      std::remainder(clock.earth_rotation_angle(dt) - clock.earth_rotation_angle(0.0), two_pi),
      rate * dt, 1e-9);
  EXPECT_NEAR(std::remainder(clock.gmst(dt) - clock.gmst(0.0), two_pi), rate * dt, 1e-8);
  // Equation of the equinoxes in 1978 is below 1.2 s of time (18 arcsec).
  EXPECT_LT(std::abs(clock.gast(0.0) - clock.gmst(0.0)), 18.0 / 3600.0 * degree);
  EXPECT_GT(std::abs(clock.gast(0.0) - clock.gmst(0.0)), 0.0);
}

TEST(Time, DecimalYearOfThe1978Launch) {
  const FlightClock clock(kLaunch1978);
  // Jan (31) + Feb (28) + 8 days elapsed = 67 days, plus 8h13m10s, in a 365-day year.
  const double expected = 1978.0 + (67.0 + (8 * 3600 + 13 * 60 + 10) / 86400.0) / 365.0;
  EXPECT_NEAR(clock.decimal_year_utc(0.0), expected, 1e-10);
  EXPECT_NEAR(clock.decimal_year_utc(86400.0), expected + 1.0 / 365.0, 1e-10);
}

TEST(Time, DecimalYearInALeapYear) {
  const FlightClock clock("1980-03-01T12:00:00Z");
  // Jan (31) + Feb (29) = 60 days elapsed, plus half a day, in a 366-day year.
  EXPECT_NEAR(clock.decimal_year_utc(0.0), 1980.0 + 60.5 / 366.0, 1e-10);
  const FlightClock new_year("1980-01-01T00:00:00Z");
  EXPECT_NEAR(new_year.decimal_year_utc(0.0), 1980.0, 1e-10);
  EXPECT_NEAR(new_year.decimal_year_utc(-1.0), 1980.0 - 1.0 / 86400.0 / 365.0, 1e-10);
}

TEST(Time, FractionalSecondsAndOptionalZ) {
  const FlightClock clock(kLaunch1978);
  EXPECT_NEAR(clock.flight_time(parse_utc_iso8601("1978-03-09T08:13:10.25Z")), 0.25, 1e-9);
  EXPECT_NEAR(clock.flight_time(parse_utc_iso8601("1978-03-09T08:13:10.000001")), 1e-6, 1e-9);
  EXPECT_NEAR(clock.flight_time(parse_utc_iso8601("1978-03-09T08:13:10")), 0.0, 1e-9);
  EXPECT_NEAR(clock.flight_time(parse_utc_iso8601("1978-03-09T08:23:10Z")), 600.0, 1e-9);
  EXPECT_EQ(format_utc_iso8601(clock.utc(1.5)), "1978-03-09T08:13:11.500Z");
  EXPECT_EQ(format_utc_iso8601(clock.utc(0.0), 0), "1978-03-09T08:13:10Z");
}

TEST(Time, UtcAndUt1AgreeAtLaunchWhenUt1MinusUtcIsZero) {
  const FlightClock clock(kLaunch1978);
  EXPECT_NEAR(seconds_between(clock.ut1(0.0), clock.utc(0.0)), 0.0, 1e-6);
  EXPECT_NEAR(seconds_between(clock.ut1(300.0), clock.utc(300.0)), 0.0, 1e-6);
  const FlightClock offset(kLaunch1978, 0.4);
  EXPECT_NEAR(seconds_between(offset.ut1(0.0), offset.utc(0.0)), 0.4, 1e-6);
  EXPECT_NE(clock.assumptions().find("UT1-UTC = 0 s"), std::string::npos) << clock.assumptions();
  EXPECT_NE(clock.assumptions().find("17 s"), std::string::npos) << clock.assumptions();
}

TEST(Time, FlightAcrossTheEndOf1978LeapSecond) {
  // A leap second was inserted at 1978-12-31T23:59:60 (TAI-UTC 17 s -> 18 s).
  const FlightClock clock("1978-12-31T23:59:50Z");
  EXPECT_DOUBLE_EQ(clock.tai_minus_utc_at_launch(), 17.0);
  EXPECT_DOUBLE_EQ(FlightClock("1979-01-01T00:00:00Z").tai_minus_utc_at_launch(), 18.0);

  // 10 s to 23:59:60, one more to midnight, so t = 20 s is 00:00:09.
  EXPECT_EQ(format_utc_iso8601(clock.utc(9.5)), "1978-12-31T23:59:59.500Z");
  EXPECT_EQ(format_utc_iso8601(clock.utc(10.5)), "1978-12-31T23:59:60.500Z");
  EXPECT_EQ(format_utc_iso8601(clock.utc(20.0)), "1979-01-01T00:00:09.000Z");
  EXPECT_NEAR(clock.flight_time(parse_utc_iso8601("1979-01-01T00:00:09Z")), 20.0, 1e-6);
  EXPECT_NEAR(clock.flight_time(parse_utc_iso8601("1978-12-31T23:59:60.25Z")), 10.25, 1e-6);

  // TAI, TT and UT1 run uniformly through it.
  EXPECT_NEAR(seconds_between(clock.tai(20.0), clock.tai(0.0)), 20.0, 1e-6);
  EXPECT_NEAR(seconds_between(clock.tt(20.0), clock.tt(0.0)), 20.0, 1e-6);
  EXPECT_NEAR(seconds_between(clock.ut1(20.0), clock.ut1(0.0)), 20.0, 1e-6);
  double previous = clock.utc(0.0).jd();
  for (double t = 0.25; t <= 20.0; t += 0.25) {
    const double now = clock.utc(t).jd();
    EXPECT_GT(now, previous) << "UTC not monotonic at t = " << t;
    previous = now;
  }
  // After the leap second, UTC is one second behind the uniform UT1 (UT1-UTC went +1 s).
  EXPECT_NEAR(seconds_between(clock.ut1(20.0), parse_utc_iso8601("1979-01-01T00:00:09Z")), 1.0,
              1e-6);
}

void expect_rejected(const std::string& text, const std::string& reason_part) {
  try {
    parse_utc_iso8601(text);
    ADD_FAILURE() << "'" << text << "' was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'" + text + "'"), std::string::npos) << what;
    EXPECT_NE(what.find("YYYY-MM-DDThh:mm:ss"), std::string::npos) << what;
    EXPECT_NE(what.find(reason_part), std::string::npos) << what;
  }
}

TEST(Time, BadIsoStringsGiveClearErrors) {
  expect_rejected("1978-03-09T08:13:10+01:00", "offset");
  expect_rejected("1978-03-09T08:13:10-05:00", "offset");
  expect_rejected("yesterday", "year");
  expect_rejected("", "ends before the year");
  expect_rejected("1978-03-09", "found end of string");
  expect_rejected("1978-03-09 08:13:10Z", "'T'");
  expect_rejected("1978-03-09T08:13Z", "':'");
  expect_rejected("1978-3-09T08:13:10Z", "month");
  expect_rejected("1978-13-09T08:13:10Z", "month 13");
  expect_rejected("1978-02-29T08:13:10Z", "day 29");
  expect_rejected("1978-03-09T24:00:00Z", "hour 24");
  expect_rejected("1978-03-09T08:60:00Z", "minute 60");
  expect_rejected("1978-03-09T08:13:60Z", "second 60 is past");
  expect_rejected("1978-12-30T23:59:60Z", "leap second");
  expect_rejected("1978-03-09T08:13:10.Z", "decimal point");
  expect_rejected("1978-03-09T08:13:10ZZ", "after 'Z'");
  expect_rejected("1978-03-09T08:13:10 ", "after the seconds");
  expect_rejected("1950-01-01T00:00:00Z", "before 1960");
}

TEST(Time, BadClockArgumentsThrow) {
  EXPECT_THROW(FlightClock(kLaunch1978, 2.0), std::invalid_argument);
  const FlightClock clock(kLaunch1978);
  EXPECT_THROW(clock.utc(std::nan("")), std::invalid_argument);
  EXPECT_THROW(clock.gmst(INFINITY), std::invalid_argument);
  EXPECT_THROW(format_utc_iso8601(clock.utc(0.0), 12), std::invalid_argument);
}

}  // namespace
}  // namespace larmor::geo
