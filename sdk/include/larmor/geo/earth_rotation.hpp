// Rotation between the Earth-fixed frame and the inertial frame over a flight.
//
// Frames:
// - ECEF: WGS84 Earth-fixed (geodesy.hpp), taken as ERFA's ITRS with the polar motion
//   xp = yp = 0 (error < 0.5 arcsec; the tiny TIO locator s' is kept).
// - I: inertial, mean equator and equinox of J2000, realised as the GCRS axes (ICRS-aligned;
//   the 23 mas frame bias between the two is part of ERFA's matrices, and the project treats
//   I and GCRS as one frame). Aberration is ignored: these are geometric directions.
// - of date: true equator and equinox of date (IAU 2006 precession, IAU 2000A nutation).
// Matrices act on column vectors of components: v_I = ecef_to_inertial(t) * v_ECEF.
// Units: flight time t in SI seconds since launch (FlightClock), angles in radians.
//
// Method: ECEF -> I = C2I(t)^T * Rz(ERA(t) + s'(t)), where C2I is ERFA's IAU 2006/2000A
// celestial-to-intermediate matrix (as eraC2i06a), ERA the Earth rotation angle (eraEra00)
// at UT1(t) and s' the TIO locator (eraSp00). Everything ERFA computes is evaluated once, on a
// time grid at construction: C2I, the J2000 -> of-date matrix (as eraPnm06a) and ERA + s'. A
// query calls no ERFA function: it interpolates between the two grid nodes around t.
// - ERA + s' linearly: ERA is linear in UT1 and s' in TT, and both advance uniformly with
//   flight time (time.hpp), so this is exact to rounding.
// - C2I and the of-date matrix element by element: they turn by at most ~1e-11 rad per second
//   (precession and nutation), so between nodes the straight line stays on the rotation to
//   (angle step)^2 / 8, 2e-16 rad at the largest step, 3600 s. What the grid misses is the
//   curvature of nutation, whose fastest terms have periods of days: the error grows as step^2.
// Measured against eraC2t06a (test_earth_rotation): 4e-14 rad at a 10 s step (rounding of
// ERA's few radians), 1.5e-13 rad at 300 s and 2e-11 rad at 3600 s, all far below ERFA's own
// model accuracy (~1e-9 rad).

#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <utility>
#include <vector>

#include "larmor/geo/celestial.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"

namespace larmor::geo {

class EarthRotation {
 public:
  /// Builds the whole grid on [t_begin, t_end] (flight time, s) with nodes no more than
  /// `grid_step` seconds apart, nor more than 3600 s (about 40 us of ERFA work per node; the
  /// cap keeps the Earth's turn between nodes unambiguous). The span is fixed: any
  /// later query outside it throws, so every const method is read-only and safe to call from
  /// several threads at once. Throws std::invalid_argument for a non-finite or reversed span,
  /// a non-positive step, or more than 10 million grid nodes.
  EarthRotation(const FlightClock& clock, double t_begin, double t_end, double grid_step = 10.0);

  const FlightClock& clock() const { return clock_; }
  double t_begin() const { return t_begin_; }
  double t_end() const { return t_end_; }
  /// Actual grid spacing, seconds (the span divided into equal steps <= grid_step).
  double grid_step() const { return step_; }

  /// v_I = ecef_to_inertial(t) * v_ECEF. Throws std::invalid_argument for t outside
  /// [t_begin, t_end] (no tolerance) or non-finite.
  Eigen::Matrix3d ecef_to_inertial(double t) const;
  /// Transpose of ecef_to_inertial(t).
  Eigen::Matrix3d inertial_to_ecef(double t) const;
  /// v_of_date = inertial_to_true_of_date(t) * v_I (bias-precession-nutation, as eraPnm06a
  /// at TT(t)). Same range rule as ecef_to_inertial.
  Eigen::Matrix3d inertial_to_true_of_date(double t) const;

  /// Zenith angle and azimuth at `site` of a direction given by RA/DE in I.
  LocalDirection radec_to_local(const RaDec& radec_j2000, const Geodetic& site, double t) const;
  /// RA/DE in I of a local direction at `site`.
  RaDec local_to_radec_j2000(const LocalDirection& local, const Geodetic& site, double t) const;
  /// RA/DE of date (true equator and equinox) of a local direction at `site`.
  RaDec local_to_radec_of_date(const LocalDirection& local, const Geodetic& site, double t) const;
  /// I -> of date and back for RA/DE.
  RaDec radec_j2000_to_of_date(const RaDec& radec_j2000, double t) const;
  RaDec radec_of_date_to_j2000(const RaDec& radec_of_date, double t) const;

 private:
  // One matrix per grid node, interpolated element by element: M(t) = M_k + s (M_k+1 - M_k),
  // s in [0, 1] (see the file comment for why that stays a rotation).
  struct Track {
    std::vector<Eigen::Matrix3d> nodes;
    Eigen::Matrix3d at(std::size_t interval, double s) const;
  };

  // Interval index and fraction for t; validates t.
  std::pair<std::size_t, double> locate(double t, const char* caller) const;

  FlightClock clock_;
  double t_begin_;
  double t_end_;
  double step_ = 0.0;
  std::size_t intervals_ = 1;
  Track i2c_;  // celestial intermediate system -> GCRS (C2I transposed)
  Track npb_;  // GCRS -> true equator and equinox of date
  // ERA + s' at each node (rad), and its advance over each interval (rad, < pi).
  std::vector<double> angle_;
  std::vector<double> angle_step_;
};

}  // namespace larmor::geo
