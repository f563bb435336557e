#include "larmor/geo/time.hpp"

#include <erfa.h>
#include <erfaextra.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>

namespace larmor::geo {
namespace {

constexpr double kSecondsPerDay = 86400.0;
// UTC began in 1960; eraDat returns TAI-UTC = 0 with only a warning before that, which
// would silently put every time scale off by the real offset.
constexpr int kFirstUtcYear = 1960;

// ERFA sets up its leap-second table through unsynchronised globals on the first eraDat
// call. Doing that once under C++'s thread-safe static initialisation leaves every later
// call read-only, so FlightClock's const methods can run on several threads.
void ensure_leap_second_table() {
  static const bool ready = [] {
    double unused = 0.0;
    eraDat(2000, 1, 1, 0.0, &unused);
    return true;
  }();
  (void)ready;
}

[[noreturn]] void throw_bad_iso(std::string_view text, const std::string& why) {
  throw std::invalid_argument("parse_utc_iso8601: '" + std::string(text) +
                              "' is not a valid UTC instant (" + why +
                              "); expected YYYY-MM-DDThh:mm:ss[.fff][Z], e.g. "
                              "1978-03-09T08:13:10Z");
}

// Reads exactly `width` decimal digits at `pos`; anything else is a format error.
int read_digits(std::string_view text, std::size_t pos, std::size_t width, const char* field) {
  if (pos + width > text.size()) {
    throw_bad_iso(text, std::string("the string ends before the ") + field);
  }
  int value = 0;
  for (std::size_t i = pos; i < pos + width; ++i) {
    const char c = text[i];
    if (c < '0' || c > '9') {
      throw_bad_iso(text, std::string(field) + " must be " + std::to_string(width) +
                              " digits, found '" + std::string(text.substr(pos, width)) + "'");
    }
    value = value * 10 + (c - '0');
  }
  return value;
}

void expect_char(std::string_view text, std::size_t pos, char expected, const char* where) {
  if (pos >= text.size() || text[pos] != expected) {
    const std::string found =
        pos >= text.size() ? std::string("end of string") : "'" + std::string(1, text[pos]) + "'";
    throw_bad_iso(text, std::string("expected '") + expected + "' " + where + ", found " + found);
  }
}

void require_finite(double t, const char* what) {
  if (!std::isfinite(t)) {
    throw std::invalid_argument(std::string("FlightClock::") + what +
                                ": flight time t must be finite (seconds since launch), got " +
                                std::to_string(t));
  }
}

struct CalendarDate {
  int year = 0;
  int month = 0;
  int day = 0;
  double fraction = 0.0;  // of the day
};

CalendarDate calendar_of(const JulianDate& jd, const char* caller) {
  CalendarDate c;
  if (eraJd2cal(jd.jd1, jd.jd2, &c.year, &c.month, &c.day, &c.fraction) != 0) {
    throw std::invalid_argument(std::string(caller) + ": Julian date " + std::to_string(jd.jd()) +
                                " is outside ERFA's calendar range");
  }
  return c;
}

double mjd_at_0h(int year, int month, int day) {
  double djm0 = 0.0;
  double djm = 0.0;
  if (eraCal2jd(year, month, day, &djm0, &djm) != 0) {
    throw std::invalid_argument("calendar date " + std::to_string(year) + "-" +
                                std::to_string(month) + "-" + std::to_string(day) +
                                " is not valid");
  }
  return djm;
}

}  // namespace

JulianDate parse_utc_iso8601(std::string_view text) {
  ensure_leap_second_table();
  // Fixed layout: YYYY-MM-DDThh:mm:ss, offsets 0..18.
  const int year = read_digits(text, 0, 4, "year");
  expect_char(text, 4, '-', "after the year");
  const int month = read_digits(text, 5, 2, "month");
  expect_char(text, 7, '-', "after the month");
  const int day = read_digits(text, 8, 2, "day");
  expect_char(text, 10, 'T', "between date and time");
  const int hour = read_digits(text, 11, 2, "hour");
  expect_char(text, 13, ':', "after the hour");
  const int minute = read_digits(text, 14, 2, "minute");
  expect_char(text, 16, ':', "after the minute");
  read_digits(text, 17, 2, "second");

  std::size_t end = 19;
  if (end < text.size() && text[end] == '.') {
    ++end;
    const std::size_t first_fraction_digit = end;
    while (end < text.size() && text[end] >= '0' && text[end] <= '9') ++end;
    if (end == first_fraction_digit) throw_bad_iso(text, "no digits after the decimal point");
  }
  // from_chars on the whole "ss.fff" keeps the fraction correctly rounded.
  double second = 0.0;
  const auto [ptr, ec] = std::from_chars(text.data() + 17, text.data() + end, second);
  if (ec != std::errc() || ptr != text.data() + end) throw_bad_iso(text, "unreadable seconds");

  const std::size_t seconds_end = end;
  if (end < text.size()) {
    const char c = text[end];
    if (c == '+' || c == '-') {
      throw_bad_iso(text, "UTC offset '" + std::string(text.substr(end)) +
                              "' is not accepted; convert the instant to UTC and write 'Z'");
    }
    if (c != 'Z') {
      throw_bad_iso(text, "unexpected '" + std::string(text.substr(end)) + "' after the seconds");
    }
    ++end;
    if (end != text.size()) {
      throw_bad_iso(text, "unexpected '" + std::string(text.substr(end)) + "' after 'Z'");
    }
  }

  if (year < kFirstUtcYear) {
    throw_bad_iso(text, "year " + std::to_string(year) + " is before " +
                            std::to_string(kFirstUtcYear) + ", when UTC began");
  }
  if (month < 1 || month > 12) throw_bad_iso(text, "month " + std::to_string(month) + " not 1-12");
  if (hour > 23) throw_bad_iso(text, "hour " + std::to_string(hour) + " not 0-23");
  if (minute > 59) throw_bad_iso(text, "minute " + std::to_string(minute) + " not 0-59");

  JulianDate jd;
  const int status = eraDtf2d("UTC", year, month, day, hour, minute, second, &jd.jd1, &jd.jd2);
  if (status == -3) {
    throw_bad_iso(text, "day " + std::to_string(day) + " does not exist in " +
                            std::to_string(year) + "-" + std::to_string(month));
  }
  if (status < 0) {
    throw_bad_iso(text, "ERFA eraDtf2d rejected it (status " + std::to_string(status) + ")");
  }
  if (status >= 2) {
    throw_bad_iso(text, "second " + std::string(text.substr(17, seconds_end - 17)) +
                            " is past the end of the minute; 60 is valid only in the last "
                            "minute of a day that ends with a leap second");
  }
  return jd;
}

std::string format_utc_iso8601(const JulianDate& utc, int decimals) {
  ensure_leap_second_table();
  if (decimals < 0 || decimals > 9) {
    throw std::invalid_argument("format_utc_iso8601: decimals must be 0..9, got " +
                                std::to_string(decimals));
  }
  int iy = 0;
  int im = 0;
  int id = 0;
  int ihmsf[4] = {0, 0, 0, 0};
  if (eraD2dtf("UTC", decimals, utc.jd1, utc.jd2, &iy, &im, &id, ihmsf) < 0) {
    throw std::invalid_argument("format_utc_iso8601: UTC Julian date " + std::to_string(utc.jd()) +
                                " cannot be converted to a calendar");
  }
  char buffer[64];
  int n = std::snprintf(buffer, sizeof buffer, "%04d-%02d-%02dT%02d:%02d:%02d", iy, im, id,
                        ihmsf[0], ihmsf[1], ihmsf[2]);
  if (decimals > 0) {
    n += std::snprintf(buffer + n, sizeof buffer - static_cast<std::size_t>(n), ".%0*d", decimals,
                       ihmsf[3]);
  }
  std::snprintf(buffer + n, sizeof buffer - static_cast<std::size_t>(n), "Z");
  return buffer;
}

FlightClock::FlightClock(const JulianDate& launch_utc, double ut1_minus_utc)
    : launch_utc_(launch_utc), ut1_minus_utc_(ut1_minus_utc) {
  ensure_leap_second_table();
  if (!std::isfinite(launch_utc.jd1) || !std::isfinite(launch_utc.jd2)) {
    throw std::invalid_argument("FlightClock: launch UTC Julian date must be finite");
  }
  // UTC keeps |UT1-UTC| < 0.9 s; allow a little slack for rounding of published values.
  if (!std::isfinite(ut1_minus_utc) || std::abs(ut1_minus_utc) > 1.0) {
    throw std::invalid_argument("FlightClock: UT1-UTC must be within +-1 s, got " +
                                std::to_string(ut1_minus_utc) + " s");
  }
  const CalendarDate date = calendar_of(launch_utc, "FlightClock");
  if (date.year < kFirstUtcYear) {
    throw std::invalid_argument("FlightClock: launch year " + std::to_string(date.year) +
                                " is before " + std::to_string(kFirstUtcYear) +
                                ", when UTC began; ERFA has no leap-second data for it");
  }
  const int status = eraUtctai(launch_utc.jd1, launch_utc.jd2, &launch_tai_.jd1, &launch_tai_.jd2);
  if (status < 0) {
    throw std::invalid_argument("FlightClock: ERFA cannot convert launch UTC JD " +
                                std::to_string(launch_utc.jd()) + " to TAI");
  }
  leap_table_dubious_ = status == 1;
  if (eraDat(date.year, date.month, date.day, date.fraction, &tai_minus_utc_launch_) < 0) {
    throw std::invalid_argument("FlightClock: ERFA has no TAI-UTC for the launch date");
  }
  // eraUtcut1 reads UTC as a clock (seconds since 0h of the day), not as the stretched
  // quasi-JD, so UT1 = UTC holds at launch even on a leap-second day.
  if (eraUtcut1(launch_utc.jd1, launch_utc.jd2, ut1_minus_utc, &launch_ut1_.jd1, &launch_ut1_.jd2) <
      0) {
    throw std::invalid_argument("FlightClock: ERFA cannot convert launch UTC to UT1");
  }
}

FlightClock::FlightClock(std::string_view launch_utc_iso8601, double ut1_minus_utc)
    : FlightClock(parse_utc_iso8601(launch_utc_iso8601), ut1_minus_utc) {}

JulianDate FlightClock::tai(double t) const {
  require_finite(t, "tai");
  return {launch_tai_.jd1, launch_tai_.jd2 + t / kSecondsPerDay};
}

JulianDate FlightClock::utc(double t) const {
  require_finite(t, "utc");
  const JulianDate a = tai(t);
  JulianDate u;
  if (eraTaiutc(a.jd1, a.jd2, &u.jd1, &u.jd2) < 0) {
    throw std::invalid_argument(
        "FlightClock::utc: ERFA cannot convert TAI to UTC at t = " + std::to_string(t) + " s");
  }
  return u;
}

JulianDate FlightClock::tt(double t) const {
  require_finite(t, "tt");
  const JulianDate a = tai(t);
  JulianDate r;
  eraTaitt(a.jd1, a.jd2, &r.jd1, &r.jd2);
  return r;
}

JulianDate FlightClock::ut1(double t) const {
  require_finite(t, "ut1");
  return {launch_ut1_.jd1, launch_ut1_.jd2 + t / kSecondsPerDay};
}

double FlightClock::flight_time(const JulianDate& utc) const {
  JulianDate a;
  if (!std::isfinite(utc.jd1) || !std::isfinite(utc.jd2) ||
      eraUtctai(utc.jd1, utc.jd2, &a.jd1, &a.jd2) < 0) {
    throw std::invalid_argument("FlightClock::flight_time: cannot convert UTC JD " +
                                std::to_string(utc.jd()) + " to TAI");
  }
  return ((a.jd1 - launch_tai_.jd1) + (a.jd2 - launch_tai_.jd2)) * kSecondsPerDay;
}

double FlightClock::decimal_year_utc(double t) const {
  const CalendarDate d = calendar_of(utc(t), "FlightClock::decimal_year_utc");
  const double jan1 = mjd_at_0h(d.year, 1, 1);
  const double days_in_year = mjd_at_0h(d.year + 1, 1, 1) - jan1;
  const double days_elapsed = mjd_at_0h(d.year, d.month, d.day) - jan1 + d.fraction;
  return d.year + days_elapsed / days_in_year;
}

double FlightClock::gmst(double t) const {
  const JulianDate u = ut1(t);
  const JulianDate e = tt(t);
  return eraGmst06(u.jd1, u.jd2, e.jd1, e.jd2);
}

double FlightClock::gast(double t) const {
  const JulianDate u = ut1(t);
  const JulianDate e = tt(t);
  return eraGst06a(u.jd1, u.jd2, e.jd1, e.jd2);
}

double FlightClock::earth_rotation_angle(double t) const {
  const JulianDate u = ut1(t);
  return eraEra00(u.jd1, u.jd2);
}

std::string FlightClock::assumptions() const {
  std::ostringstream out;
  out << "Time scales through ERFA " << eraVersion() << " (SOFA " << eraSofaVersion()
      << "). Leap seconds from ERFA's built-in table: TAI-UTC at launch = " << tai_minus_utc_launch_
      << " s"
      << (leap_table_dubious_ ? " (ERFA flags its table as possibly out of date for this year)"
                              : "")
      << ". Flight time is SI seconds: TAI = TAI(launch) + t, TT = TAI + 32.184 s. UT1-UTC = "
      << ut1_minus_utc_ << " s"
      << (ut1_minus_utc_ == 0.0 ? " (assumed; no IERS Earth-orientation data used)" : "")
      << ", fixed at launch; UT1 then advances with flight time (continuous across leap "
         "seconds).";
  return out.str();
}

}  // namespace larmor::geo
