// magnetometer.coning_center: the coning center C (the angular-momentum direction) from theta_c,
// the angle between C and the model field's TAIL u = -B/|B| (physics.md sec. 4.6), and the
// inertial coning rate omega_c.
//
// The geometry is larmor/physics/cone.hpp (shared with any instrument that measures theta_c):
// 1. the two-time cone intersection at t1, t2 (thesis sec. 2.2.8, 3.2.6), with the "touching"
//    solution when the cones miss (in 1978 the thesis raised theta_c2 by about 0.3 deg);
//    optionally (`trajectory_plane`), as the thesis then did, C on cone 1 inside the trajectory
//    plane;
// 2. least squares over the whole series (Ceres), started on both sides of the plane of u1, u2,
//    with the covariance s^2 (J^T J)^-1; a warning when the mirror minimum is not
//    significantly worse.
// 3. omega_c. The coning stages fit theta(t), modulated at omega_theta = omega_c - dphi_c/dt
//    (phi_c the tail's azimuth about C, which moves as the payload flies through the field).
//    With C known, dphi_c/dt over the series gives the inertial rate dCRA/dt, omega_c =
//    omega_theta + dphi_c/dt, the canonical omega_c that spin_phase, a star sensor and the
//    simulator's truth use. Without measured coning (coning_status upper_limit) it is NaN.
//
// Every row reports C at t_ref_s (default t1; RA/DE J2000 and of date) and its local direction
// at the payload's position then: zenith angle from the geodetic up, azimuth from geodetic north
// through east. With `drift` the least-squares C moves, so C at t_ref differs from C at t1. The
// least-squares row comes first and alone carries sigmas, corr_RA_DE and the rates.
// closure_deg is the two cones' gap (0 when they meet), the same on every row;
// theta_c2_change_deg is angle(C(t2), u2) - theta_c2 of the row's C; series_rms_deg the RMS of
// angle(C(t_i), u(t_i)) - theta_c,i over the series, to compare the rows.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "larmor/flight/coning.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/geo/celestial.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/cone.hpp"
#include "larmor/physics/polynomial.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::magnetometer {

namespace {

using physics::angle_between;
using units::degree;
constexpr double not_applicable = std::numeric_limits<double>::quiet_NaN();
// Tails closer than this (rad) define no plane, and the two cones no usable intersection.
constexpr double smallest_tail_separation = 1e-6;

// One output row before it is placed on the sky.
struct Row {
  std::string method;
  physics::CenterTrack track;            // C(t); rates only for least squares with drift
  Eigen::MatrixXd covariance;            // of the track's parameters; empty for fixed rows
  std::vector<double> series_residuals;  // rad
};

}  // namespace

class ConingCenter final : public Stage {
 public:
  Input<ThetaCSeries> theta_c{this,
                              "theta_c",
                              "theta_c per spin (magnetometer.theta_c); flagged rows are excluded",
                              {ThetaCSeries::t_mid_s, ThetaCSeries::theta_c}};
  OptionalInput<ThetaCFit> fit{
      this,
      "fit",
      "linear fit of theta_c: when connected, theta_c at t1 and t2 come from it",
      {ThetaCFit::theta_c0, ThetaCFit::theta_c_rate}};
  OptionalInput<ConingParameters> coning{
      this,
      "coning",
      "coning parameters (omega_theta): when connected, the inertial omega_c is reported",
      {ConingParameters::status, ConingParameters::omega_theta,
       ConingParameters::sigma_omega_theta}};
  Input<FieldModel> model{this, "model", "field model (gives the field's tail u along the flight)"};
  Input<Trajectory> trajectory{this, "trajectory", "payload track"};
  Input<FlightMeta> flight{this, "flight", "flight metadata (launch_utc)"};
  Output<larmor::ConingCenter> center{this, "center",
                                      "one row per solution, least_squares first, C at t_ref_s"};
  Output<Quantities> quantities{
      this, "quantities",
      "RA_C, DE_C, zenith_C, azimuth_C at t_ref_s with sigmas (least squares); omega_c"};

  Param<double> t1{this,
                   {.name = "t1_s",
                    .unit = "s",
                    .doc = "first time of the cone intersection and the epoch of the fit "
                           "(default: the first usable spin; the thesis used 90 s)",
                    .optional = true}};
  Param<double> t2{this,
                   {.name = "t2_s",
                    .unit = "s",
                    .doc = "second time of the cone intersection (default: the last usable "
                           "spin; the thesis used 490 s)",
                    .optional = true}};
  Param<double> t_ref{this,
                      {.name = "t_ref_s",
                       .unit = "s",
                       .doc = "the time every row's C and local direction refer to (default: t1)",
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
    const double t_ref_s = t_ref.get().value_or(t1_s);
    check_time("t1_s", t1_s, first_s, last_s);
    check_time("t2_s", t2_s, first_s, last_s);
    check_time("t_ref_s", t_ref_s, first_s, last_s);
    if (!(std::abs(t2_s - t1_s) > 0))
      throw DataError(
          fmt::format("t1_s and t2_s are both {} s: expected two different times", t1_s));

    // Field tails in I along the flight, Earth rotation cached over the span used.
    const double span_begin = std::min({t1_s, t2_s, t_ref_s, times.front()});
    const double span_end = std::max({t1_s, t2_s, t_ref_s, times.back()});
    const FlightField field(model.get(), flight->clock(), span_begin, span_end, context);
    const auto position = track.cursor();
    track.warn_interpolation_across_gaps(context, times, "field tails at the theta_c samples");
    auto tail_at = [&](double t) -> Eigen::Vector3d {
      const Eigen::Vector3d b = field.at(t, position.geodetic_at(t)).inertial_nT;
      if (!(b.norm() > 0) || !b.allFinite())
        throw DataError(fmt::format("field model '{}' gives no field direction at t = {} s",
                                    model->info().name, t));
      return -b.normalized();
    };
    std::vector<physics::ConeSample> samples;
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
    const auto cones = physics::intersect_cones(u1, u2, theta_c1, theta_c2);

    // 2. Least squares over the series, started on both sides of the plane of u1, u2.
    const auto minima = physics::fit_coning_center(
        samples, t1_s, physics::center_starting_points(u1, u2, cones), with_drift);
    report_other_minimum(minima, t1_s, context);

    std::vector<Row> rows;
    rows.push_back({"least_squares", minima.front().track, minima.front().covariance,
                    minima.front().residuals});
    const char* names[] = {"intersection_1", "intersection_2"};
    for (std::size_t k = 0; k < cones.solutions.size(); ++k)
      rows.push_back(fixed_row(names[k], cones.solutions[k], samples));
    if (cones.touching) rows.push_back(fixed_row("touching", *cones.touching, samples));
    if (trajectory_plane())
      rows.push_back(fixed_row("trajectory_plane",
                               in_trajectory_plane(t1_s, t2_s, field, u1, theta_c1,
                                                   rows.front().track.at(t1_s), context),
                               samples));

    // 3. The inertial coning rate, per row (dphi_c/dt depends on where C is).
    const ConingParameters* parameters = coning.get();
    const bool coning_measured = parameters && parameters->coning_measured();
    const double omega_theta = coning_measured
                                   ? parameters->value(ConingParameters::omega_theta) * degree
                                   : not_applicable;
    const double sigma_omega_theta =
        coning_measured ? parameters->value(ConingParameters::sigma_omega_theta) * degree
                        : not_applicable;

    auto table = center.make();
    fill(*table, rows, samples, t_ref_s, t2_s, field, u2, theta_c2, cones, omega_theta,
         sigma_omega_theta);
    table->metadata["t1_s"] = fmt::format("{}", t1_s);
    table->metadata["t2_s"] = fmt::format("{}", t2_s);
    table->metadata["t_ref_s"] = fmt::format("{}", t_ref_s);
    table->metadata["theta_c1_deg"] = fmt::format("{:.6f}", theta_c1 / degree);
    table->metadata["theta_c2_deg"] = fmt::format("{:.6f}", theta_c2 / degree);
    table->metadata["tail_separation_deg"] = fmt::format("{:.6f}", cones.separation / degree);
    table->metadata["theta_c_source"] = fit ? "fit" : "local linear fit of theta_c";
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
    const auto& out = *table;
    for (std::size_t k = 0; k < out.rows(); ++k)
      context.info(
          "{}: RA {:.4f} DE {:.4f} deg (J2000), zenith {:.3f} azimuth {:.3f} deg at {} s; sigma "
          "RA {:.4f} DE {:.4f} deg; series RMS {:.5f} deg; omega_c {:.5f} deg/s",
          out.value(larmor::ConingCenter::method, k), out.value(larmor::ConingCenter::ra, k),
          out.value(larmor::ConingCenter::de, k), out.value(larmor::ConingCenter::zenith, k),
          out.value(larmor::ConingCenter::azimuth, k), t_ref_s,
          out.value(larmor::ConingCenter::sigma_ra, k),
          out.value(larmor::ConingCenter::sigma_de, k),
          out.value(larmor::ConingCenter::series_rms, k),
          out.value(larmor::ConingCenter::omega_c, k));
    quantities.put(quantities_of(out, rows.front(), t_ref_s, field, parameters));
    center.put(std::move(table));
  }

 private:
  // Times (s) and theta_c (rad) of the unflagged, finite rows inside the trajectory, sorted.
  std::pair<std::vector<double>, std::vector<double>> usable_series(double first_s,
                                                                    double last_s,
                                                                    StageContext& context) const {
    const auto& table = theta_c.get();
    const auto t = table[ThetaCSeries::t_mid_s];
    const auto angle = table[ThetaCSeries::theta_c];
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

  // theta_c (rad) at t_s: from the fit input, else a straight line through the spins within
  // theta_c_window_s (a local fit keeps the spin-to-spin noise out of the cones).
  double theta_c_at(const char* name,
                    double t_s,
                    const std::vector<double>& times,
                    const std::vector<double>& angles) const {
    if (const ThetaCFit* line = fit.get())
      return (line->value(ThetaCFit::theta_c0) + line->value(ThetaCFit::theta_c_rate) * t_s) *
             degree;
    std::vector<double> x, y;
    for (std::size_t i = 0; i < times.size(); ++i) {
      if (std::abs(times[i] - t_s) > window()) continue;
      x.push_back(times[i] - t_s);
      y.push_back(angles[i]);
    }
    const bool spread = x.size() >= 3 && *std::max_element(x.begin(), x.end()) >
                                             *std::min_element(x.begin(), x.end());
    if (!spread)
      throw DataError(fmt::format(
          "{} ({} s): {} usable spins within theta_c_window_s = {} s, expected at least 3 at "
          "different times (widen the window or connect a fit)",
          name, t_s, x.size(), window()));
    return physics::fit_polynomial(x, y, 1).coefficients[0];  // the line's value at t_s
  }

  static void report_other_minimum(const std::vector<physics::CenterFit>& minima,
                                   double t1_s,
                                   StageContext& context) {
    if (minima.size() < 2) return;
    const auto& best = minima.front();
    const auto& other = minima[1];
    const auto radec = geo::radec_of(other.track.at(t1_s));
    const double samples = static_cast<double>(best.residuals.size());
    // The SSR increase in units of the residual variance is a chi-square-like score: below
    // about 4 the series does not tell the two minima apart.
    const double score = (other.ssr - best.ssr) / best.residual_variance();
    const auto message = fmt::format(
        "least squares: a second minimum at RA {:.4f} DE {:.4f} deg (C at t1 = {} s), series "
        "RMS {:.5f} deg against {:.5f} deg (SSR increase {:.1f} residual variances)",
        radec.right_ascension / degree, radec.declination / degree, t1_s,
        std::sqrt(other.ssr / samples) / degree, std::sqrt(best.ssr / samples) / degree, score);
    if (score < 4)
      context.warn("{}: the series cannot tell the mirror solutions apart", message);
    else
      context.info("{}", message);
  }

  static Row fixed_row(std::string method,
                       const Eigen::Vector3d& c,
                       const std::vector<physics::ConeSample>& samples) {
    Row row;
    row.method = std::move(method);
    const auto radec = geo::radec_of(c);
    row.track.ra = radec.right_ascension;
    row.track.de = radec.declination;
    row.series_residuals = physics::center_residuals(samples, row.track);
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
    const geo::Geodetic p1 = track.geodetic_at(t1_s);
    const Eigen::Vector3d displacement =
        geo::geodetic_to_ecef(track.geodetic_at(t2_s)) - geo::geodetic_to_ecef(p1);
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

  // The sigma of dphi_c/dt that C's covariance gives (rad/s): the rate's numerical gradient in
  // the fitted parameters through their covariance; 0 for the fixed rows, which have none.
  static double tail_rate_sigma(const Row& row,
                                const std::vector<physics::ConeSample>& samples,
                                double tail_rate) {
    const auto n = row.covariance.rows();
    if (n == 0) return 0.0;
    Eigen::VectorXd gradient(n);
    double* parameters[] = {nullptr, nullptr, nullptr, nullptr};
    physics::CenterTrack moved = row.track;
    parameters[0] = &moved.ra;
    parameters[1] = &moved.de;
    parameters[2] = &moved.ra_rate;
    parameters[3] = &moved.de_rate;
    for (Eigen::Index k = 0; k < n; ++k) {
      const double step = k < 2 ? 1e-6 : 1e-9;  // rad, rad/s
      *parameters[k] += step;
      gradient[k] = (physics::tail_azimuth_rate(samples, moved) - tail_rate) / step;
      *parameters[k] -= step;
    }
    return std::sqrt(gradient.dot(row.covariance * gradient));
  }

  // RA/DE (rad) of the track at t and their 2x2 covariance (rad^2): the fitted parameters'
  // covariance carried from the epoch by RA(t) = RA + RA_rate (t - epoch), DE likewise.
  static Eigen::Matrix2d radec_covariance_at(const Row& row, double t_s) {
    if (row.covariance.size() == 0) return Eigen::Matrix2d::Constant(not_applicable);
    Eigen::MatrixXd carry = Eigen::MatrixXd::Zero(2, row.covariance.rows());
    carry(0, 0) = carry(1, 1) = 1;
    if (row.covariance.rows() == 4) carry(0, 2) = carry(1, 3) = t_s - row.track.epoch_s;
    return carry * row.covariance * carry.transpose();
  }

  void fill(larmor::ConingCenter& table,
            const std::vector<Row>& rows,
            const std::vector<physics::ConeSample>& samples,
            double t_ref_s,
            double t2_s,
            const FlightField& field,
            const Eigen::Vector3d& u2,
            double theta_c2,
            const physics::ConeIntersection& cones,
            double omega_theta,
            double sigma_omega_theta) const {
    using Kind = larmor::ConingCenter;
    const geo::Geodetic site = trajectory->geodetic_at(t_ref_s);
    const auto& rotation = field.rotation();
    std::vector<std::string> method;
    std::vector<double> t_s, ra, de, ra_date, de_date, zenith, azimuth, sigma_ra, sigma_de, corr,
        ra_rate, de_rate, sigma_ra_rate, sigma_de_rate, closure, change, rms, phi_rate, omega_c,
        sigma_omega_c;
    for (const auto& row : rows) {
      const geo::RaDec radec = geo::radec_of(row.track.at(t_ref_s));
      const geo::RaDec of_date = rotation.radec_j2000_to_of_date(radec, t_ref_s);
      const geo::LocalDirection local = rotation.radec_to_local(radec, site, t_ref_s);
      const Eigen::Matrix2d covariance = radec_covariance_at(row, t_ref_s);
      const bool fitted = row.covariance.size() > 0;
      double sum = 0;
      for (double r : row.series_residuals) sum += r * r;
      const double tail_rate = physics::tail_azimuth_rate(samples, row.track);
      method.push_back(row.method);
      t_s.push_back(t_ref_s);
      ra.push_back(radec.right_ascension / degree);
      de.push_back(radec.declination / degree);
      ra_date.push_back(of_date.right_ascension / degree);
      de_date.push_back(of_date.declination / degree);
      zenith.push_back(local.zenith_angle / degree);
      azimuth.push_back(local.azimuth / degree);
      sigma_ra.push_back(std::sqrt(covariance(0, 0)) / degree);
      sigma_de.push_back(std::sqrt(covariance(1, 1)) / degree);
      corr.push_back(covariance(0, 1) / std::sqrt(covariance(0, 0) * covariance(1, 1)));
      ra_rate.push_back(row.track.ra_rate / degree);
      de_rate.push_back(row.track.de_rate / degree);
      const bool rates = fitted && row.covariance.rows() == 4;
      sigma_ra_rate.push_back(rates ? std::sqrt(row.covariance(2, 2)) / degree : not_applicable);
      sigma_de_rate.push_back(rates ? std::sqrt(row.covariance(3, 3)) / degree : not_applicable);
      closure.push_back(cones.closure / degree);
      // C(t2) of the row: the drifting least-squares C has moved by t2.
      change.push_back((angle_between(row.track.at(t2_s), u2) - theta_c2) / degree);
      rms.push_back(std::sqrt(sum / static_cast<double>(row.series_residuals.size())) / degree);
      phi_rate.push_back(tail_rate / degree);
      omega_c.push_back((omega_theta + tail_rate) / degree);
      sigma_omega_c.push_back(
          std::hypot(sigma_omega_theta, tail_rate_sigma(row, samples, tail_rate)) / degree);
    }
    table.set(Kind::method, std::move(method))
        .set(Kind::t_s, std::move(t_s))
        .set(Kind::ra, std::move(ra))
        .set(Kind::de, std::move(de))
        .set(Kind::ra_of_date, std::move(ra_date))
        .set(Kind::de_of_date, std::move(de_date))
        .set(Kind::zenith, std::move(zenith))
        .set(Kind::azimuth, std::move(azimuth))
        .set(Kind::sigma_ra, std::move(sigma_ra))
        .set(Kind::sigma_de, std::move(sigma_de))
        .set(Kind::corr, std::move(corr))
        .set(Kind::ra_rate, std::move(ra_rate))
        .set(Kind::de_rate, std::move(de_rate))
        .set(Kind::sigma_ra_rate, std::move(sigma_ra_rate))
        .set(Kind::sigma_de_rate, std::move(sigma_de_rate))
        .set(Kind::closure, std::move(closure))
        .set(Kind::theta_c2_change, std::move(change))
        .set(Kind::series_rms, std::move(rms))
        .set(Kind::tail_azimuth_rate, std::move(phi_rate))
        .set(Kind::omega_c, std::move(omega_c))
        .set(Kind::sigma_omega_c, std::move(sigma_omega_c));
  }

  // The least-squares row as quantities at t_ref; the local direction's sigmas carry the RA/DE
  // covariance through the (numerical) Jacobian of the local direction.
  std::shared_ptr<Quantities> quantities_of(const larmor::ConingCenter& table,
                                            const Row& best,
                                            double t_ref_s,
                                            const FlightField& field,
                                            const ConingParameters* parameters) const {
    using Kind = larmor::ConingCenter;
    const geo::Geodetic site = trajectory->geodetic_at(t_ref_s);
    const Eigen::Matrix2d covariance = radec_covariance_at(best, t_ref_s);
    const geo::RaDec radec = geo::radec_of(best.track.at(t_ref_s));
    auto local_of = [&](double ra, double de) {
      const auto local = field.rotation().radec_to_local({ra, de}, site, t_ref_s);
      return Eigen::Vector2d(local.zenith_angle, local.azimuth);
    };
    const double h = 1e-7;  // rad
    Eigen::Matrix2d jacobian;
    jacobian.col(0) = (local_of(radec.right_ascension + h, radec.declination) -
                       local_of(radec.right_ascension - h, radec.declination)) /
                      (2 * h);
    jacobian.col(1) = (local_of(radec.right_ascension, radec.declination + h) -
                       local_of(radec.right_ascension, radec.declination - h)) /
                      (2 * h);
    const Eigen::Matrix2d local_covariance = jacobian * covariance * jacobian.transpose();

    QuantitiesBuilder builder("magnetometer.coning_center");
    builder.measured("RA_C", table.value(Kind::ra), table.value(Kind::sigma_ra), "deg", t_ref_s)
        .measured("DE_C", table.value(Kind::de), table.value(Kind::sigma_de), "deg", t_ref_s)
        .measured("zenith_C", table.value(Kind::zenith), std::sqrt(local_covariance(0, 0)) / degree,
                  "deg", t_ref_s)
        .measured("azimuth_C", table.value(Kind::azimuth),
                  std::sqrt(local_covariance(1, 1)) / degree, "deg", t_ref_s);
    if (parameters && parameters->coning_measured())
      builder.measured("omega_c", table.value(Kind::omega_c), table.value(Kind::sigma_omega_c),
                       "deg/s");
    else if (parameters)
      builder.undetermined("omega_c", "deg/s");
    return builder.build();
  }
};

}  // namespace larmor::magnetometer

LARMOR_STAGE(larmor::magnetometer::ConingCenter,
             "magnetometer.coning_center",
             "Coning center C from theta_c and the field model (two-time cone intersection "
             "and least squares) and the inertial coning rate omega_c");
