// magnetometer.coning_center: the coning center C (the angular-momentum direction) from theta_c,
// the angle between C and the model field's TAIL u = -B/|B| (physics.md sec. 4.6).
//
// 1. Two-time cone intersection (thesis sec. 2.2.8, 3.2.6). With u1, u2 the model tails in I at
//    the payload's positions at t1, t2 and theta_c1, theta_c2 the measured angles there, C lies
//    on both cones angle(C, u_i) = theta_c,i. Writing C = x u1 + y u2 + z n (n = unit(u1 x u2),
//    gamma = angle(u1, u2)), C.u1 = cos theta_c1 and C.u2 = cos theta_c2 give x and y, and |C| = 1
//    gives z = +-sqrt(1 - |x u1 + y u2|^2): two solutions, mirror images about the plane of
//    u1, u2 (one when they touch, none when 1 - |x u1 + y u2|^2 < 0). When the cones miss, they
//    are closest along the great circle through u1 and u2: the non-closure is the gap there, and
//    the smallest change of theta_c2 that closes them (theta_c1 kept) moves C to the point of
//    cone 1 on that great circle nearest cone 2 (the "touching" solution; in 1978 the thesis
//    raised theta_c2 by about 0.3 deg). Optionally (`trajectory_plane`), as the thesis then did,
//    C is also put on cone 1 inside the trajectory plane.
// 2. Least squares over the whole series: minimise sum_i (angle(C(t_i), u(t_i)) - theta_c,i)^2
//    over RA/DE of C at t1 (optionally with linear RA/DE rates), by Levenberg-Marquardt damped
//    Gauss-Newton with the analytic Jacobian. The covariance is s^2 (J^T J)^-1 with s^2 the
//    residual variance SSR / (n - p). Because u(t) moves nearly along a great circle, C and
//    its mirror image about that circle fit almost equally well: the fit starts from both sides
//    and keeps the lower SSR, and warns when the other minimum is not significantly worse.
//
// Every row reports C at t1 (RA/DE J2000 and of date) and its local direction at the payload's
// position at t1: zenith angle from the geodetic up, azimuth from geodetic north through east.
// The least-squares row comes first (downstream stages use it) and alone carries sigma_RA_deg,
// sigma_DE_deg (of RA and DE themselves, not RA cos DE), corr_RA_DE and the rates (NaN, or 0
// for the rates, on other rows). closure_deg is the two cones' gap (0 when they meet), the
// same on every row; theta_c2_change_deg is angle(C(t2), u2) - theta_c2 of the row's C (the
// minimal closing change on the touching row, 0 on the intersections); series_rms_deg is the
// RMS of angle(C(t_i), u(t_i)) - theta_c,i over the whole series, to compare the rows.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/geo/celestial.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::magnetometer {

namespace {

using physics::angle_between;
using units::degree;
constexpr double not_applicable = std::numeric_limits<double>::quiet_NaN();
// Tails closer than this (rad) define no plane, and the two cones no usable intersection.
constexpr double smallest_tail_separation = 1e-6;

geo::Geodetic geodetic_of(const Trajectory::Point& point) {
  return {point.lat_deg * degree, point.lon_deg * degree, point.height_m};
}

// One usable spin of the theta_c series, with the model tail at its time.
struct Sample {
  double t_s;
  double theta_c;     // rad
  Eigen::Vector3d u;  // unit field tail in I
};

// The two-cone problem at t1, t2.
struct Cones {
  double separation = 0;                    // gamma = angle(u1, u2), rad
  std::vector<Eigen::Vector3d> solutions;   // 0, 1 or 2 intersections (z >= 0 side first)
  double closure = 0;                       // gap between the cones, rad (0 when they meet)
  std::optional<Eigen::Vector3d> touching;  // when they miss: cone 1's point nearest cone 2
  double theta_c2_change = 0;               // rad: angle(touching, u2) - theta_c2
};

Cones intersect_cones(const Eigen::Vector3d& u1,
                      const Eigen::Vector3d& u2,
                      double theta_c1,
                      double theta_c2) {
  Cones cones;
  const Eigen::Vector3d cross = u1.cross(u2);
  const double sin_gamma = cross.norm(), cos_gamma = u1.dot(u2);
  cones.separation = std::atan2(sin_gamma, cos_gamma);
  const Eigen::Vector3d normal = cross / sin_gamma;
  const double c1 = std::cos(theta_c1), c2 = std::cos(theta_c2);
  const double sin2 = sin_gamma * sin_gamma;
  const double x = (c1 - c2 * cos_gamma) / sin2, y = (c2 - c1 * cos_gamma) / sin2;
  const Eigen::Vector3d in_plane = x * u1 + y * u2;
  const double z2 = 1.0 - in_plane.squaredNorm();
  if (z2 >= 0) {
    const double z = std::sqrt(z2);
    cones.solutions.push_back((in_plane + z * normal).normalized());
    if (z > 0) cones.solutions.push_back((in_plane - z * normal).normalized());
    return cones;
  }
  // The cones miss. Cone 1 meets the great circle through u1, u2 at +-theta_c1 from u1 (u2 is
  // at +gamma); those two points are the nearest and farthest of cone 1 from u2, so one of them
  // needs the smallest change of theta_c2, and that change is the gap between the cones.
  const Eigen::Vector3d toward_u2 = normal.cross(u1);  // unit, u1 rotated 90 deg toward u2
  double best_change = std::numeric_limits<double>::infinity();
  for (double sign : {1.0, -1.0}) {
    const Eigen::Vector3d point = std::cos(theta_c1) * u1 + sign * std::sin(theta_c1) * toward_u2;
    const double change = angle_between(point, u2) - theta_c2;
    if (std::abs(change) < std::abs(best_change)) {
      best_change = change;
      cones.touching = point.normalized();
    }
  }
  cones.theta_c2_change = best_change;
  cones.closure = std::abs(best_change);
  return cones;
}

// The least-squares model: C(t) at RA = p0 + p2 (t - t1), DE = p1 + p3 (t - t1) (rates only
// with drift).
Eigen::Vector3d center_at(const Eigen::VectorXd& p, double dt) {
  const double ra = p[0] + (p.size() > 2 ? p[2] * dt : 0.0);
  const double de = p[1] + (p.size() > 2 ? p[3] * dt : 0.0);
  return geo::unit_vector({ra, de});
}

struct Fit {
  Eigen::VectorXd p;           // rad, rad/s
  Eigen::MatrixXd covariance;  // rad^2 (rates: rad^2/s, rad^2/s^2)
  double ssr = 0;              // rad^2
  int iterations = 0;
};

// Residuals r_i = angle(C(t_i), u_i) - theta_c,i and, when `jacobian` is given, dr/dp.
// On the unit sphere d angle(C, u) = g . dC with g = -unit(u - (u.C) C).
double residuals(const std::vector<Sample>& samples,
                 double t1_s,
                 const Eigen::VectorXd& p,
                 Eigen::VectorXd& r,
                 Eigen::MatrixXd* jacobian) {
  const auto n = static_cast<Eigen::Index>(samples.size());
  r.resize(n);
  if (jacobian) jacobian->resize(n, p.size());
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& sample = samples[static_cast<std::size_t>(i)];
    const double dt = sample.t_s - t1_s;
    const Eigen::Vector3d c = center_at(p, dt);
    r[i] = angle_between(c, sample.u) - sample.theta_c;
    if (!jacobian) continue;
    const Eigen::Vector3d perpendicular = sample.u - sample.u.dot(c) * c;
    const double length = perpendicular.norm();
    const Eigen::Vector3d g =
        length > 0 ? Eigen::Vector3d(-perpendicular / length) : Eigen::Vector3d::Zero();
    const double ra = std::atan2(c.y(), c.x()), de = std::asin(std::clamp(c.z(), -1.0, 1.0));
    const Eigen::Vector3d d_ra(-std::cos(de) * std::sin(ra), std::cos(de) * std::cos(ra), 0.0);
    const Eigen::Vector3d d_de(-std::sin(de) * std::cos(ra), -std::sin(de) * std::sin(ra),
                               std::cos(de));
    (*jacobian)(i, 0) = g.dot(d_ra);
    (*jacobian)(i, 1) = g.dot(d_de);
    if (p.size() > 2) {
      (*jacobian)(i, 2) = g.dot(d_ra) * dt;
      (*jacobian)(i, 3) = g.dot(d_de) * dt;
    }
  }
  return r.squaredNorm();
}

// Levenberg-Marquardt (Marquardt's diagonal scaling, so the rates' scale does not matter).
Fit least_squares(const std::vector<Sample>& samples, double t1_s, Eigen::VectorXd p) {
  Eigen::VectorXd r, r_trial;
  Eigen::MatrixXd jacobian;
  double ssr = residuals(samples, t1_s, p, r, &jacobian);
  double damping = 1e-3;
  int iteration = 0;
  for (; iteration < 200; ++iteration) {
    const Eigen::MatrixXd normal = jacobian.transpose() * jacobian;
    const Eigen::VectorXd gradient = jacobian.transpose() * r;
    bool accepted = false;
    Eigen::VectorXd step;
    while (damping < 1e12) {
      Eigen::MatrixXd damped = normal;
      for (Eigen::Index k = 0; k < p.size(); ++k)
        damped(k, k) += damping * std::max(normal(k, k), 1e-30);
      step = damped.ldlt().solve(-gradient);
      const Eigen::VectorXd trial = p + step;
      const double ssr_trial = residuals(samples, t1_s, trial, r_trial, nullptr);
      if (std::isfinite(ssr_trial) && ssr_trial <= ssr) {
        p = trial;
        ssr = residuals(samples, t1_s, p, r, &jacobian);
        damping = std::max(damping / 10, 1e-12);
        accepted = true;
        break;
      }
      damping *= 10;
    }
    // Converged: no step lowers the SSR, or the step is below 1e-13 rad (or rad/s x 1 s).
    if (!accepted || step.cwiseAbs().maxCoeff() < 1e-13) break;
  }
  Fit fit;
  fit.p = p;
  fit.ssr = ssr;
  fit.iterations = iteration;
  const double dof = static_cast<double>(samples.size()) - static_cast<double>(p.size());
  const Eigen::MatrixXd normal = jacobian.transpose() * jacobian;
  fit.covariance = (ssr / dof) * normal.inverse();
  return fit;
}

// RA/DE (rad) of a unit vector.
Eigen::VectorXd radec_parameters(const Eigen::Vector3d& c, bool drift) {
  const auto radec = geo::radec_of(c);
  Eigen::VectorXd p = Eigen::VectorXd::Zero(drift ? 4 : 2);
  p[0] = radec.right_ascension;
  p[1] = radec.declination;
  return p;
}

// One output row.
struct Row {
  std::string method;
  Eigen::Vector3d c;   // unit C at t1 in I
  Eigen::Vector3d c2;  // unit C at t2 in I (differs from c only for least squares with drift)
  double sigma_ra = not_applicable, sigma_de = not_applicable, corr = not_applicable;  // rad
  double ra_rate = 0, de_rate = 0;                                                     // rad/s
  double sigma_ra_rate = not_applicable, sigma_de_rate = not_applicable;               // rad/s
  std::vector<double> series_residuals;  // per sample, rad (C drifting for least squares)
};

}  // namespace

class ConingCenter final : public Stage {
 public:
  Input<Table> theta_c{this, "theta_c",
                       "theta_c per spin: spin, t_mid_s (see time_column), theta_c_deg (angle "
                       "between C and the field's tail); flagged rows are excluded"};
  OptionalInput<Table> fit{
      this, "fit",
      "linear fit of theta_c (one row: theta_c0_deg or theta_c_deg at t = 0, "
      "theta_c_rate_deg_per_s): when connected, theta_c at t1 and t2 come from it"};
  Input<FieldModel> model{this, "model", "field model (gives the field's tail u along the flight)"};
  Input<Trajectory> trajectory{this, "trajectory", "payload track"};
  Input<FlightMeta> flight{this, "flight", "flight metadata (launch_utc)"};
  Output<Table> center{
      this, "center",
      "one row per solution, least_squares first: method (least_squares, intersection_1, "
      "intersection_2, touching, trajectory_plane), t_s, RA_deg, DE_deg (J2000), RA_of_date_deg, "
      "DE_of_date_deg, zenith_angle_deg, azimuth_deg (at the payload at t1), sigma_RA_deg, "
      "sigma_DE_deg, corr_RA_DE, RA_rate_deg_per_s, DE_rate_deg_per_s, sigma_RA_rate_deg_per_s, "
      "sigma_DE_rate_deg_per_s, closure_deg, theta_c2_change_deg, series_rms_deg"};

  Param<double> t1{this,
                   {.name = "t1_s",
                    .unit = "s",
                    .doc = "first time of the cone intersection, and the time every row's C and "
                           "local direction refer to (default: the first usable spin; the "
                           "thesis used 90 s)",
                    .optional = true}};
  Param<double> t2{this,
                   {.name = "t2_s",
                    .unit = "s",
                    .doc = "second time of the cone intersection (default: the last usable "
                           "spin; the thesis used 490 s)",
                    .optional = true}};
  Param<double> window{this,
                       {.name = "theta_c_window_s",
                        .unit = "s",
                        .doc = "without a fit input: theta_c at t1, t2 is a local straight-line "
                               "fit to the spins within this half-width",
                        .default_value = 20.0,
                        .min = 0.0}};
  Param<bool> drift{this,
                    {.name = "drift",
                     .doc = "least squares with linear RA and DE rates of C",
                     .default_value = false}};
  Param<bool> trajectory_plane{
      this,
      {.name = "trajectory_plane",
       .doc = "also report C on cone 1 inside the trajectory plane (the vertical plane of the "
              "flight direction at t1), as the thesis assumed",
       .default_value = false}};
  Param<std::string> time_column{this,
                                 {.name = "time_column",
                                  .doc = "column of the theta_c table with the flight time (s)",
                                  .default_value = "t_mid_s"}};

  void run(StageContext& context) override {
    const auto& track = trajectory.get();
    const double first_s = track.first_time_s(), last_s = track.last_time_s();
    const auto [times, angles] = usable_series(first_s, last_s, context);
    const bool with_drift = drift();
    const std::size_t least = with_drift ? 5 : 3;
    if (times.size() < least)
      throw DataError(fmt::format(
          "theta_c: {} usable spins, expected at least {} (least squares for {} parameters "
          "with a residual variance)",
          times.size(), least, with_drift ? 4 : 2));

    const double t1_s = t1.get().value_or(times.front());
    const double t2_s = t2.get().value_or(times.back());
    check_time("t1_s", t1_s, first_s, last_s);
    check_time("t2_s", t2_s, first_s, last_s);
    if (!(std::abs(t2_s - t1_s) > 0))
      throw DataError(
          fmt::format("t1_s and t2_s are both {} s: expected two different times", t1_s));

    // Field tails in I along the flight, Earth rotation cached over the span used.
    const double span_begin = std::min({t1_s, t2_s, times.front()});
    const double span_end = std::max({t1_s, t2_s, times.back()});
    const FlightField field(model.get(), flight_clock(), span_begin, span_end, context);
    auto tail_at = [&](double t) -> Eigen::Vector3d {
      const Eigen::Vector3d b = field.at(t, geodetic_of(track.at(t))).inertial_nT;
      if (!(b.norm() > 0) || !b.allFinite())
        throw DataError(fmt::format("field model '{}' gives no field direction at t = {} s",
                                    model->info().name, t));
      return -b.normalized();
    };
    std::vector<Sample> samples;
    samples.reserve(times.size());
    for (std::size_t i = 0; i < times.size(); ++i)
      samples.push_back({times[i], angles[i], tail_at(times[i])});

    // 1. The two cones.
    const double theta_c1 = theta_c_at("t1_s", t1_s, times, angles);
    const double theta_c2 = theta_c_at("t2_s", t2_s, times, angles);
    const Eigen::Vector3d u1 = tail_at(t1_s), u2 = tail_at(t2_s);
    if (angle_between(u1, u2) < smallest_tail_separation)
      throw DataError(fmt::format(
          "the field tails at t1_s = {} s and t2_s = {} s are {:.2e} deg apart: the cones "
          "have no usable intersection; choose times further apart",
          t1_s, t2_s, angle_between(u1, u2) / degree));
    const Cones cones = intersect_cones(u1, u2, theta_c1, theta_c2);

    // 2. Least squares over the series, started on both sides of the plane of u1, u2 (the
    // series cannot tell the sides apart when u(t) stays on that great circle).
    const std::vector<Eigen::Vector3d> starts = starting_points(u1, u2, cones);
    std::vector<Fit> minima;
    for (const auto& start : starts) {
      Fit fit_here = least_squares(samples, t1_s, radec_parameters(start, false));
      if (with_drift) {
        Eigen::VectorXd p = Eigen::VectorXd::Zero(4);
        p.head(2) = fit_here.p;
        fit_here = least_squares(samples, t1_s, p);
      }
      minima.push_back(std::move(fit_here));
    }
    std::sort(minima.begin(), minima.end(),
              [](const Fit& a, const Fit& b) { return a.ssr < b.ssr; });
    const Fit& best = minima.front();
    report_other_minimum(minima, samples.size(), t1_s, context);

    std::vector<Row> rows;
    rows.push_back(least_squares_row(best, samples, t1_s, t2_s));
    const char* names[] = {"intersection_1", "intersection_2"};
    for (std::size_t k = 0; k < cones.solutions.size(); ++k)
      rows.push_back(fixed_row(names[k], cones.solutions[k], samples));
    if (cones.touching) rows.push_back(fixed_row("touching", *cones.touching, samples));
    if (trajectory_plane()) {
      const Eigen::Vector3d reference = rows.front().c;
      rows.push_back(fixed_row(
          "trajectory_plane",
          in_trajectory_plane(t1_s, t2_s, field, u1, theta_c1, reference, context), samples));
    }

    auto table = std::make_shared<Table>();
    fill(*table, rows, t1_s, field, track, u2, theta_c2, cones);
    table->metadata["t1_s"] = fmt::format("{}", t1_s);
    table->metadata["t2_s"] = fmt::format("{}", t2_s);
    table->metadata["theta_c1_deg"] = fmt::format("{:.6f}", theta_c1 / degree);
    table->metadata["theta_c2_deg"] = fmt::format("{:.6f}", theta_c2 / degree);
    table->metadata["tail_separation_deg"] = fmt::format("{:.6f}", cones.separation / degree);
    table->metadata["theta_c_source"] = fit.connected() ? "fit" : "local linear fit of theta_c";
    table->metadata["spins_used"] = fmt::format("{}", samples.size());
    table->metadata["field_model"] = model->info().name;

    context.info(
        "{} spins, t1 = {} s, t2 = {} s: theta_c1 = {:.4f} deg, theta_c2 = {:.4f} deg, tails "
        "{:.4f} deg apart; {}",
        samples.size(), t1_s, t2_s, theta_c1 / degree, theta_c2 / degree, cones.separation / degree,
        cones.solutions.empty()
            ? fmt::format("the cones miss by {:.4f} deg (theta_c2 change {:+.4f} deg closes them)",
                          cones.closure / degree, cones.theta_c2_change / degree)
            : fmt::format("{} intersection(s)", cones.solutions.size()));
    for (std::size_t k = 0; k < table->rows(); ++k)
      context.info(
          "{}: RA {:.4f} DE {:.4f} deg (J2000), zenith {:.3f} azimuth {:.3f} deg at t1; sigma RA "
          "{:.4f} DE {:.4f} deg; series RMS {:.5f} deg",
          table->strings("method")[k], table->doubles("RA_deg")[k], table->doubles("DE_deg")[k],
          table->doubles("zenith_angle_deg")[k], table->doubles("azimuth_deg")[k],
          table->doubles("sigma_RA_deg")[k], table->doubles("sigma_DE_deg")[k],
          table->doubles("series_rms_deg")[k]);
    center.put(std::move(table));
  }

 private:
  // Times (s) and theta_c (rad) of the unflagged, finite rows inside the trajectory, sorted.
  std::pair<std::vector<double>, std::vector<double>> usable_series(double first_s,
                                                                    double last_s,
                                                                    StageContext& context) const {
    const auto& table = theta_c.get();
    std::span<const double> t, angle;
    try {
      t = table.doubles(time_column());
      angle = table.doubles("theta_c_deg");
    } catch (const std::out_of_range& error) {
      throw DataError(
          fmt::format("theta_c: {} (time_column is '{}')", error.what(), time_column()));
    }
    std::vector<std::pair<double, double>> rows;
    std::size_t flagged = 0, outside = 0;
    for (std::size_t i = 0; i < table.rows(); ++i) {
      if (table.flags()[i] != 0 || !std::isfinite(t[i]) || !std::isfinite(angle[i])) {
        ++flagged;
      } else if (t[i] < first_s || t[i] > last_s) {
        ++outside;
      } else {
        rows.emplace_back(t[i], angle[i] * degree);
      }
    }
    if (flagged > 0) context.info("theta_c: {} flagged or non-finite rows excluded", flagged);
    if (outside > 0)
      context.warn("theta_c: {} rows outside the trajectory ({} to {} s) excluded", outside,
                   first_s, last_s);
    std::sort(rows.begin(), rows.end());
    std::pair<std::vector<double>, std::vector<double>> series;
    for (const auto& [time, value] : rows) {
      series.first.push_back(time);
      series.second.push_back(value);
    }
    return series;
  }

  static void check_time(const char* name, double t_s, double first_s, double last_s) {
    if (!(t_s >= first_s && t_s <= last_s))
      throw DataError(
          fmt::format("{} ({} s) is outside the trajectory: expected a flight time in [{}, {}] s",
                      name, t_s, first_s, last_s));
  }

  geo::FlightClock flight_clock() const {
    try {
      return geo::FlightClock(flight->launch_utc);
    } catch (const std::invalid_argument& error) {
      throw DataError(fmt::format("flight '{}': launch_utc: {}", flight->name, error.what()));
    }
  }

  // theta_c (rad) at t_s: from the fit input, else a straight line through the spins within
  // theta_c_window_s (a local fit keeps the spin-to-spin noise out of the cones).
  double theta_c_at(const char* name,
                    double t_s,
                    const std::vector<double>& times,
                    const std::vector<double>& angles) const {
    if (fit.connected()) {
      const auto& line = *fit.get();
      try {
        if (line.rows() < 1) throw std::out_of_range("the table has no row");
        // theta_c0_deg, or theta_c_deg as in the coning stages' `parameters` table (both at t = 0).
        const char* intercept = line.has_column("theta_c0_deg") ? "theta_c0_deg" : "theta_c_deg";
        return (line.doubles(intercept)[0] + line.doubles("theta_c_rate_deg_per_s")[0] * t_s) *
               degree;
      } catch (const std::out_of_range& error) {
        throw DataError(fmt::format(
            "fit: {} (expected theta_c0_deg or theta_c_deg, and theta_c_rate_deg_per_s)",
            error.what()));
      }
    }
    double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (std::size_t i = 0; i < times.size(); ++i) {
      if (std::abs(times[i] - t_s) > window()) continue;
      const double x = times[i] - t_s;
      n += 1;
      sx += x;
      sy += angles[i];
      sxx += x * x;
      sxy += x * angles[i];
    }
    const double determinant = n * sxx - sx * sx;
    if (n < 2 || !(determinant > 0))
      throw DataError(fmt::format(
          "{} ({} s): {} usable spins within theta_c_window_s = {} s, expected at least 2 at "
          "different times (widen the window or connect a fit)",
          name, t_s, n, window()));
    // Intercept of the line in x = t - t_s.
    return (sy * sxx - sx * sxy) / determinant;
  }

  // Starting points for the least squares: each intersection, or the touching point, and the
  // point between them tilted out of the plane of u1, u2 to both sides (the plane is a line of
  // symmetry of the two-cone problem, where Gauss-Newton would not leave it).
  static std::vector<Eigen::Vector3d> starting_points(const Eigen::Vector3d& u1,
                                                      const Eigen::Vector3d& u2,
                                                      const Cones& cones) {
    std::vector<Eigen::Vector3d> starts = cones.solutions;
    Eigen::Vector3d middle = cones.touching ? *cones.touching : Eigen::Vector3d::Zero();
    for (const auto& s : cones.solutions) middle += s;
    const Eigen::Vector3d normal = u1.cross(u2).normalized();
    middle -= middle.dot(normal) * normal;
    if (middle.norm() < 1e-9) middle = (u1 + u2).normalized().cross(normal);
    middle.normalize();
    for (double tilt_deg : {0.0, 2.0, -2.0, 10.0, -10.0})
      starts.push_back(std::cos(tilt_deg * degree) * middle + std::sin(tilt_deg * degree) * normal);
    return starts;
  }

  static void report_other_minimum(const std::vector<Fit>& minima,
                                   std::size_t samples,
                                   double t1_s,
                                   StageContext& context) {
    const Fit& best = minima.front();
    const Eigen::Vector3d c_best = center_at(best.p, 0.0);
    for (const auto& other : minima) {
      if (angle_between(center_at(other.p, 0.0), c_best) < 1e-6) continue;
      const auto radec = geo::radec_of(center_at(other.p, 0.0));
      const double variance =
          best.ssr / (static_cast<double>(samples) - static_cast<double>(best.p.size()));
      // The SSR increase in units of the residual variance is a chi-square-like score: below
      // about 4 the series does not tell the two minima apart.
      const double score = (other.ssr - best.ssr) / variance;
      const auto message = fmt::format(
          "least squares: a second minimum at RA {:.4f} DE {:.4f} deg (C at t1 = {} s), series "
          "RMS {:.5f} deg against {:.5f} deg (SSR increase {:.1f} residual variances)",
          radec.right_ascension / degree, radec.declination / degree, t1_s,
          std::sqrt(other.ssr / static_cast<double>(samples)) / degree,
          std::sqrt(best.ssr / static_cast<double>(samples)) / degree, score);
      if (score < 4)
        context.warn("{}: the series cannot tell the mirror solutions apart", message);
      else
        context.info("{}", message);
      return;
    }
  }

  static Row least_squares_row(const Fit& best,
                               const std::vector<Sample>& samples,
                               double t1_s,
                               double t2_s) {
    Row row;
    row.method = "least_squares";
    row.c = center_at(best.p, 0.0);
    row.c2 = center_at(best.p, t2_s - t1_s);
    row.sigma_ra = std::sqrt(best.covariance(0, 0));
    row.sigma_de = std::sqrt(best.covariance(1, 1));
    row.corr = best.covariance(0, 1) / (row.sigma_ra * row.sigma_de);
    if (best.p.size() > 2) {
      row.ra_rate = best.p[2];
      row.de_rate = best.p[3];
      row.sigma_ra_rate = std::sqrt(best.covariance(2, 2));
      row.sigma_de_rate = std::sqrt(best.covariance(3, 3));
    }
    Eigen::VectorXd r;
    residuals(samples, t1_s, best.p, r, nullptr);
    row.series_residuals.assign(r.data(), r.data() + r.size());
    return row;
  }

  static Row fixed_row(std::string method,
                       const Eigen::Vector3d& c,
                       const std::vector<Sample>& samples) {
    Row row;
    row.method = std::move(method);
    row.c = c.normalized();
    row.c2 = row.c;
    for (const auto& sample : samples)
      row.series_residuals.push_back(angle_between(row.c, sample.u) - sample.theta_c);
    return row;
  }

  // C on cone 1 (angle theta_c1 from u1) inside the trajectory plane: the plane of the
  // geodetic up at the payload at t1 and the horizontal part of the displacement from t1 to
  // t2, taken into I at t1. In the plane C = cos(psi) e1 + sin(psi) e2, and
  // C.u1 = R cos(psi - phi) = cos(theta_c1); of the two solutions the one nearer `reference`.
  Eigen::Vector3d in_trajectory_plane(double t1_s,
                                      double t2_s,
                                      const FlightField& field,
                                      const Eigen::Vector3d& u1,
                                      double theta_c1,
                                      const Eigen::Vector3d& reference,
                                      StageContext& context) const {
    const auto& track = trajectory.get();
    const geo::Geodetic p1 = geodetic_of(track.at(t1_s));
    const Eigen::Vector3d displacement =
        geo::geodetic_to_ecef(geodetic_of(track.at(t2_s))) - geo::geodetic_to_ecef(p1);
    const Eigen::Matrix3d ned = geo::ned_to_ecef(p1);
    const Eigen::Vector3d up_ecef = -ned.col(2);
    const Eigen::Vector3d horizontal_ecef = displacement - displacement.dot(up_ecef) * up_ecef;
    if (horizontal_ecef.norm() < 1.0)
      throw DataError(fmt::format(
          "trajectory_plane: the payload moves less than 1 m horizontally between t1_s = {} s "
          "and t2_s = {} s, so the trajectory plane is undefined",
          t1_s, t2_s));
    const Eigen::Matrix3d to_inertial = field.rotation().ecef_to_inertial(t1_s);
    const Eigen::Vector3d e1 = to_inertial * up_ecef;
    const Eigen::Vector3d e2 = to_inertial * horizontal_ecef.normalized();
    const double a = e1.dot(u1), b = e2.dot(u1);
    const double length = std::hypot(a, b), phi = std::atan2(b, a);
    const double ratio = std::cos(theta_c1) / length;
    if (std::abs(ratio) > 1)
      context.warn(
          "trajectory_plane: cone 1 does not reach the trajectory plane; C is the plane's "
          "direction nearest the cone");
    const double half = std::acos(std::clamp(ratio, -1.0, 1.0));
    const Eigen::Vector3d plus = std::cos(phi + half) * e1 + std::sin(phi + half) * e2;
    const Eigen::Vector3d minus = std::cos(phi - half) * e1 + std::sin(phi - half) * e2;
    return angle_between(plus, reference) <= angle_between(minus, reference) ? plus : minus;
  }

  static void fill(Table& table,
                   const std::vector<Row>& rows,
                   double t1_s,
                   const FlightField& field,
                   const Trajectory& track,
                   const Eigen::Vector3d& u2,
                   double theta_c2,
                   const Cones& cones) {
    const geo::Geodetic site = geodetic_of(track.at(t1_s));
    const auto& rotation = field.rotation();
    std::vector<std::string> method;
    std::vector<double> t_s, ra, de, ra_date, de_date, zenith, azimuth, sigma_ra, sigma_de, corr,
        ra_rate, de_rate, sigma_ra_rate, sigma_de_rate, closure, change, rms;
    for (const auto& row : rows) {
      const geo::RaDec radec = geo::radec_of(row.c);
      const geo::RaDec of_date = rotation.radec_j2000_to_of_date(radec, t1_s);
      const geo::LocalDirection local = rotation.radec_to_local(radec, site, t1_s);
      double sum = 0;
      for (double r : row.series_residuals) sum += r * r;
      method.push_back(row.method);
      t_s.push_back(t1_s);
      ra.push_back(radec.right_ascension / degree);
      de.push_back(radec.declination / degree);
      ra_date.push_back(of_date.right_ascension / degree);
      de_date.push_back(of_date.declination / degree);
      zenith.push_back(local.zenith_angle / degree);
      azimuth.push_back(local.azimuth / degree);
      sigma_ra.push_back(row.sigma_ra / degree);
      sigma_de.push_back(row.sigma_de / degree);
      corr.push_back(row.corr);
      ra_rate.push_back(row.ra_rate / degree);
      de_rate.push_back(row.de_rate / degree);
      sigma_ra_rate.push_back(row.sigma_ra_rate / degree);
      sigma_de_rate.push_back(row.sigma_de_rate / degree);
      closure.push_back(cones.closure / degree);
      change.push_back((angle_between(row.c2, u2) - theta_c2) / degree);
      rms.push_back(std::sqrt(sum / static_cast<double>(row.series_residuals.size())) / degree);
    }
    table.add_column("method", "", std::move(method))
        .add_column("t_s", "s", std::move(t_s))
        .add_column("RA_deg", "deg", std::move(ra))
        .add_column("DE_deg", "deg", std::move(de))
        .add_column("RA_of_date_deg", "deg", std::move(ra_date))
        .add_column("DE_of_date_deg", "deg", std::move(de_date))
        .add_column("zenith_angle_deg", "deg", std::move(zenith))
        .add_column("azimuth_deg", "deg", std::move(azimuth))
        .add_column("sigma_RA_deg", "deg", std::move(sigma_ra))
        .add_column("sigma_DE_deg", "deg", std::move(sigma_de))
        .add_column("corr_RA_DE", "", std::move(corr))
        .add_column("RA_rate_deg_per_s", "deg/s", std::move(ra_rate))
        .add_column("DE_rate_deg_per_s", "deg/s", std::move(de_rate))
        .add_column("sigma_RA_rate_deg_per_s", "deg/s", std::move(sigma_ra_rate))
        .add_column("sigma_DE_rate_deg_per_s", "deg/s", std::move(sigma_de_rate))
        .add_column("closure_deg", "deg", std::move(closure))
        .add_column("theta_c2_change_deg", "deg", std::move(change))
        .add_column("series_rms_deg", "deg", std::move(rms));
  }
};

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::ConingCenter,
             "magnetometer.coning_center",
             "Coning center C from theta_c and the field model: two-time cone intersection "
             "and least squares");
