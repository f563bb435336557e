// Time scales of a flight: UTC launch epoch, flight time, TAI, TT, UT1, sidereal time.
//
// Units: flight time `t` in SI seconds since launch; angles in radians; Julian dates in days,
// split in two parts (jd1 + jd2) as ERFA does so that sub-microsecond resolution survives.
// All conversions go through ERFA (leap seconds from ERFA's built-in table, eraDat).
//
// Assumptions (reported by FlightClock::assumptions() for provenance):
// - UT1-UTC is a constant given at construction, zero by default: no IERS data is used.
//   With zero, UT1 is off by up to 0.9 s (Earth rotation angle by up to 14 arcsec).
// - UT1 is taken as UTC *at launch* and then advances with flight time, so it stays
//   continuous when UTC steps at a leap second (the real UT1 does not step either).

#pragma once

#include <string>
#include <string_view>

namespace larmor::geo {

/// A two-part Julian date, jd = jd1 + jd2 (days). Which time scale it is in is given by the
/// function that returned it. In UTC it is ERFA's quasi-Julian date: on a day with a leap
/// second the day's 86401 SI seconds are spread over one unit of JD, so 23:59:60 is
/// representable and the value is continuous and monotonic across the leap second.
struct JulianDate {
  double jd1 = 0.0;  ///< days; the large part (ERFA puts 2400000.5 + integer MJD here)
  double jd2 = 0.0;  ///< days; the small part

  double jd() const { return jd1 + jd2; }                 ///< days, loses ~20 us resolution
  double mjd() const { return (jd1 - 2400000.5) + jd2; }  ///< modified Julian date, days
};

/// Parses an ISO 8601 UTC instant "YYYY-MM-DDThh:mm:ss[.fff...][Z]" into a UTC Julian date
/// (eraDtf2d with "UTC"). The fraction may have any number of digits; the trailing "Z" is
/// optional. ss = 60 is accepted on days that end with a leap second. Offsets other than Z
/// ("+01:00", "-05:00"), missing fields, and out-of-range values throw std::invalid_argument
/// naming the string and the expected form. Dates before 1960 (before UTC existed) throw.
JulianDate parse_utc_iso8601(std::string_view text);

/// Formats a UTC Julian date as "YYYY-MM-DDThh:mm:ss.fffZ" with `decimals` digits of
/// seconds (0..9), through eraD2dtf, so a leap second prints as 23:59:60.
std::string format_utc_iso8601(const JulianDate& utc, int decimals = 3);

/// Time scales as functions of flight time t (SI seconds since launch).
///
/// Flight time is uniform SI time: TAI(t) = TAI(launch) + t, exactly. UTC(t) follows from
/// TAI through ERFA, so a flight across a leap second gets the 23:59:60 second (t -> UTC
/// is continuous and monotonic in ERFA's quasi-JD; see JulianDate). TT = TAI + 32.184 s.
/// UT1(t) = UTC(launch) + (UT1-UTC) + t: see the file comment.
///
/// Immutable after construction; all methods are const and safe to call from several
/// threads. Methods throw std::invalid_argument for a non-finite t.
class FlightClock {
 public:
  /// `launch_utc` as from parse_utc_iso8601. `ut1_minus_utc` in seconds, |value| <= 0.9 s
  /// by definition of UTC; 0 when no IERS value is known. Throws std::invalid_argument for a
  /// launch before 1960 or a bad UT1-UTC.
  explicit FlightClock(const JulianDate& launch_utc, double ut1_minus_utc = 0.0);
  /// Same, from an ISO 8601 UTC string.
  explicit FlightClock(std::string_view launch_utc_iso8601, double ut1_minus_utc = 0.0);

  JulianDate launch_utc() const { return launch_utc_; }

  JulianDate utc(double t) const;  ///< UTC quasi-JD (ERFA convention)
  JulianDate tai(double t) const;  ///< International Atomic Time
  JulianDate tt(double t) const;   ///< Terrestrial Time
  JulianDate ut1(double t) const;  ///< UT1 under the stated UT1-UTC assumption

  /// Flight time (SI s) of a UTC instant: inverse of utc(t).
  double flight_time(const JulianDate& utc) const;

  /// TAI-UTC at launch, seconds (eraDat; 17 s on 1978-03-09).
  double tai_minus_utc_at_launch() const { return tai_minus_utc_launch_; }
  /// The UT1-UTC value used (seconds), as given at construction.
  double ut1_minus_utc() const { return ut1_minus_utc_; }
  /// True when ERFA flags its leap-second table as possibly out of date for the launch
  /// year (more than ~5 years after the table's last update).
  bool leap_second_table_dubious() const { return leap_table_dubious_; }

  /// UTC as a decimal year for field models: year + (whole days elapsed in the year +
  /// fraction of the current day) / (days in that year). Dimensionless (years).
  double decimal_year_utc(double t) const;

  /// Greenwich mean sidereal time, IAU 2006 (eraGmst06), radians in [0, 2pi).
  double gmst(double t) const;
  /// Greenwich apparent sidereal time, IAU 2006/2000A (eraGst06a), radians in [0, 2pi).
  double gast(double t) const;
  /// Earth rotation angle, IAU 2000 (eraEra00), radians in [0, 2pi).
  double earth_rotation_angle(double t) const;

  /// One-paragraph statement of the time-scale assumptions and data used (ERFA version,
  /// leap-second source, TAI-UTC at launch, UT1-UTC), for provenance records.
  std::string assumptions() const;

 private:
  JulianDate launch_utc_;
  JulianDate launch_tai_;
  JulianDate launch_ut1_;
  double tai_minus_utc_launch_ = 0.0;
  double ut1_minus_utc_ = 0.0;
  bool leap_table_dubious_ = false;
};

}  // namespace larmor::geo
