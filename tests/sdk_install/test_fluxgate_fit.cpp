// The fluxgate example's joint calibration + spin-axis fit (sdk/examples/fluxgate/src/
// calibration_fit.cpp), as a round trip through its exact forward model (predicted_counts):
// a spinning three-axis fluxgate on an ELFIN-like polar orbit (450 km, 6 min at 10 Hz, spin
// period 2.85 s) in a tilted dipole fixed in I, with a known calibration like the README's
// 2022-01-14 reference and white noise. The fit starts from the data alone (its own start),
// with the apparent spin from this file's own zero-crossing timing of one axis.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <numbers>
#include <random>

#include "calibration_fit.hpp"

namespace {

using larmor_fluxgate::ApparentSpin;
using larmor_fluxgate::SensorCalibration;
using larmor_fluxgate::ZoneFit;
using larmor_fluxgate::ZoneSamples;

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180;

struct Truth {
  SensorCalibration calibration;
  Eigen::Vector3d spin_axis;
  double phase0 = 0, omega = 0, alpha = 0;  // at t_ref (the zone's middle)
  double t_ref = 0;
};

// README-like: G ~ 95-113 counts/nT, O/G ~ -900..-77 nT; axes 1 and 2 near the spin plane,
// axis 3 near the spin axis, non-orthogonal by about 0.5 deg.
SensorCalibration readme_like_calibration() {
  SensorCalibration c;
  c.gain_counts_per_nT = {98.5, 95.0, 113.3};
  c.offset_nT = {-904.4, -77.3, -575.6};
  c.polar_deg = {89.6, 90.5, 0.6};
  c.azimuth_deg = {0, 90.4, -37.0};
  return c;
}

// A field turning through a polar-orbit arc: a dipole tilted 10 deg from -Z_I.
Eigen::Vector3d dipole_field(const Eigen::Vector3d& position_km) {
  const double earth_radius_km = 6371.2, b0_nT = 30000;
  const Eigen::Vector3d moment =
      Eigen::AngleAxisd(10 * kDeg, Eigen::Vector3d::UnitY()) * -Eigen::Vector3d::UnitZ();
  const double r = position_km.norm();
  const Eigen::Vector3d u = position_km / r;
  return b0_nT * std::pow(earth_radius_km / r, 3) * (3 * moment.dot(u) * u - moment);
}

struct Orbit {
  Eigen::Vector3d p, q, normal;  // the orbit plane's basis and its normal
  double radius_km = 6371.2 + 450;
  double rate_rad_s = 0;
  double u0 = 0;  // argument of latitude at t = 0
  Orbit() {
    const double inclination = 93 * kDeg, node = 40 * kDeg;
    p = Eigen::Vector3d(std::cos(node), std::sin(node), 0);
    normal = Eigen::Vector3d(std::sin(inclination) * std::sin(node),
                             -std::sin(inclination) * std::cos(node), std::cos(inclination));
    q = normal.cross(p);
    rate_rad_s = std::sqrt(398600.4418 / std::pow(radius_km, 3));
    u0 = 45 * kDeg;  // 45 deg to ~68 deg of latitude in the zone: the field turns ~30 deg
  }
  [[nodiscard]] Eigen::Vector3d position(double t) const {
    const double u = u0 + rate_rad_s * t;
    return radius_km * (std::cos(u) * p + std::sin(u) * q);
  }
};

// The zone: counts from the exact forward model plus white noise (nT, before the gain).
ZoneSamples simulate(const Truth& truth,
                     double noise_nT,
                     unsigned seed,
                     const std::function<Eigen::Vector3d(double)>& field) {
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0, noise_nT);
  ZoneSamples zone;
  for (int k = 0; k < 3600; ++k) {
    const double t = 0.1 * k, dt = t - truth.t_ref;
    const double phase = truth.phase0 + truth.omega * dt + 0.5 * truth.alpha * dt * dt;
    const Eigen::Vector3d b = field(t);
    Eigen::Vector3d counts =
        larmor_fluxgate::predicted_counts(truth.calibration, truth.spin_axis, phase, b);
    for (int i = 0; i < 3; ++i)
      counts[i] +=
          truth.calibration.gain_counts_per_nT[static_cast<std::size_t>(i)] * noise(random);
    zone.t_s.push_back(t);
    zone.counts.push_back(counts);
    zone.model_nT.push_back(b);
  }
  return zone;
}

// The apparent spin from upward zero crossings of one axis (mean removed, linear
// interpolation, a straight line of crossing time against crossing number).
ApparentSpin time_zero_crossings(const ZoneSamples& zone, int axis) {
  double mean = 0;
  for (const auto& c : zone.counts) mean += c[axis];
  mean /= static_cast<double>(zone.counts.size());
  std::vector<double> crossings;
  for (std::size_t k = 1; k < zone.counts.size(); ++k) {
    const double a = zone.counts[k - 1][axis] - mean, b = zone.counts[k][axis] - mean;
    if (a < 0 && b >= 0)
      crossings.push_back(zone.t_s[k - 1] + (zone.t_s[k] - zone.t_s[k - 1]) * a / (a - b));
  }
  const double n = static_cast<double>(crossings.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t j = 0; j < crossings.size(); ++j) {
    sx += static_cast<double>(j);
    sy += crossings[j];
    sxx += static_cast<double>(j * j);
    sxy += static_cast<double>(j) * crossings[j];
  }
  ApparentSpin spin;
  spin.axis = axis;
  spin.period_s = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  spin.t_ref_s = 0.5 * (zone.t_s.front() + zone.t_s.back());
  spin.upward_crossing_s = crossings[crossings.size() / 2];
  spin.sigma_period_s = 1e-5;
  return spin;
}

Truth elfin_like_truth(const Orbit& orbit, unsigned seed) {
  std::mt19937 random(seed + 1000);
  std::uniform_real_distribution<double> uniform(0, 2 * kPi);
  Truth truth;
  truth.calibration = readme_like_calibration();
  // ELFIN's axis is ~178 deg from the orbit normal: -normal tilted by 2 deg.
  truth.spin_axis = (Eigen::AngleAxisd(2 * kDeg, orbit.p) * -orbit.normal).normalized();
  truth.t_ref = 179.95;
  truth.phase0 = uniform(random);
  truth.omega = 2 * kPi / 2.85;
  truth.alpha = 2e-7;
  return truth;
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
}

// (fit - truth) / sigma for every fitted parameter, in parameter_names order.
std::vector<double> pulls(const ZoneFit& fit, const Truth& truth) {
  const auto& c = fit.calibration;
  const auto& t = truth.calibration;
  std::vector<double> difference;
  for (std::size_t i = 0; i < 3; ++i)
    difference.push_back(c.gain_counts_per_nT[i] - t.gain_counts_per_nT[i]);
  for (std::size_t i = 0; i < 3; ++i) difference.push_back(c.offset_nT[i] - t.offset_nT[i]);
  for (std::size_t i = 0; i < 3; ++i)
    difference.push_back((c.polar_deg[i] - t.polar_deg[i]) * kDeg);
  for (std::size_t i = 1; i < 3; ++i)
    difference.push_back(std::remainder((c.azimuth_deg[i] - t.azimuth_deg[i]) * kDeg, 2 * kPi));
  // The axis in the fit's tangent plane at its estimate: e1 = unit(Z x s), e2 = s x e1.
  const Eigen::Matrix3d frame = larmor_fluxgate::spin_frame(fit.spin_axis);
  const Eigen::Vector3d true_axis = truth.spin_axis / truth.spin_axis.dot(fit.spin_axis);
  difference.push_back(frame.col(0).dot(true_axis) * -1);
  difference.push_back(frame.col(1).dot(true_axis) * -1);
  // phi0 is measured from S's x of its own axis, as the truth's is from the true axis.
  difference.push_back(std::remainder(fit.phase_rad - truth.phase0, 2 * kPi));
  difference.push_back(fit.spin_rate_rad_s - truth.omega);
  difference.push_back(fit.spin_acceleration_rad_s2 - truth.alpha);
  std::vector<double> result;
  EXPECT_EQ(fit.parameter_names.size(), difference.size());
  for (std::size_t j = 0; j < difference.size() && j < fit.parameter_names.size(); ++j)
    result.push_back(difference[j] / std::sqrt(fit.covariance(static_cast<Eigen::Index>(j),
                                                              static_cast<Eigen::Index>(j))));
  return result;
}

TEST(FluxgateFit, ForwardModelInvertsExactly) {
  const SensorCalibration c = readme_like_calibration();
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.8, 0.2).normalized();
  const Eigen::Vector3d field(21000, -30500, 18000);
  const Eigen::Vector3d counts = larmor_fluxgate::predicted_counts(c, axis, 1.234, field);
  const Eigen::Vector3d body = larmor_fluxgate::calibrated_field_body(c, counts);
  EXPECT_NEAR(body.norm(), field.norm(), 1e-6);
  // B_B = Rz(phi)^T R_IS^T B_I, independently.
  const Eigen::Matrix3d frame = larmor_fluxgate::spin_frame(axis);
  EXPECT_NEAR(frame.col(2).dot(axis), 1, 1e-15);
  EXPECT_NEAR(frame.col(0).z(), 0, 1e-15);  // x lies in the equator of I
  const Eigen::Vector3d expected =
      Eigen::AngleAxisd(-1.234, Eigen::Vector3d::UnitZ()) * (frame.transpose() * field);
  EXPECT_NEAR((body - expected).norm(), 0, 1e-6);
}

TEST(FluxgateFit, RecoversTheCalibrationAndTheSpinAxisOnAPolarArc) {
  const Orbit orbit;
  const Truth truth = elfin_like_truth(orbit, 1);
  const ZoneSamples zone =
      simulate(truth, 2.0, 1, [&](double t) { return dipole_field(orbit.position(t)); });
  const ApparentSpin apparent = time_zero_crossings(zone, 1);
  const ZoneFit fit = larmor_fluxgate::fit_zone(zone, apparent);
  ASSERT_TRUE(fit.solved) << fit.reason;
  std::cout << "axis error " << angle_deg(fit.spin_axis, truth.spin_axis) << " deg, sigma "
            << fit.sigma_spin_axis_deg << " deg; " << fit.start_candidates << " starts, "
            << fit.iterations << " iterations, field turns " << fit.field_direction_change_deg
            << " deg, tau " << fit.residual_correlation_samples << ", second minimum cost x"
            << fit.second_minimum_cost_ratio << "\n";
  EXPECT_TRUE(fit.axis_determined) << fit.reason;
  EXPECT_GT(fit.field_direction_change_deg, 15);
  EXPECT_LT(angle_deg(fit.spin_axis, truth.spin_axis), 3 * fit.sigma_spin_axis_deg + 1e-9);
  EXPECT_LT(fit.sigma_spin_axis_deg, 0.05);
  EXPECT_NEAR(fit.vector_residual_rms_nT, 2.0 * std::sqrt(3.0), 0.2);
  EXPECT_LT(fit.magnitude_residual_rms_nT, 3.0);
  // The inertial period differs from the apparent one by the field's turn about the axis.
  EXPECT_NEAR(fit.spin_period_s, 2.85, 3 * fit.sigma_spin_period_s + 1e-12);
  EXPECT_NEAR(fit.spin_rate_rad_s - 2 * kPi / apparent.period_s, fit.field_azimuth_rate_rad_s,
              1e-4);
  const auto p = pulls(fit, truth);
  for (std::size_t j = 0; j < p.size(); ++j) {
    std::cout << fit.parameter_names[j] << " pull " << p[j] << " sigma "
              << std::sqrt(
                     fit.covariance(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(j)))
              << "\n";
    EXPECT_LT(std::abs(p[j]), 3.5) << fit.parameter_names[j];
  }
}

TEST(FluxgateFit, PullsAreHonestOverSeeds) {
  const Orbit orbit;
  std::vector<double> all;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    const Truth truth = elfin_like_truth(orbit, seed);
    const double noise = 1.0 + 0.4 * seed;  // 1.4 .. 5 nT
    const ZoneSamples zone =
        simulate(truth, noise, seed, [&](double t) { return dipole_field(orbit.position(t)); });
    const ZoneFit fit = larmor_fluxgate::fit_zone(zone, time_zero_crossings(zone, 1));
    ASSERT_TRUE(fit.solved) << "seed " << seed << ": " << fit.reason;
    const auto p = pulls(fit, truth);
    all.insert(all.end(), p.begin(), p.end());
  }
  double sum2 = 0, largest = 0;
  for (double p : all) {
    sum2 += p * p;
    largest = std::max(largest, std::abs(p));
  }
  const double rms = std::sqrt(sum2 / static_cast<double>(all.size()));
  std::cout << all.size() << " pulls: rms " << rms << ", largest " << largest << "\n";
  EXPECT_GT(rms, 0.7) << "the covariance is too pessimistic";
  EXPECT_LT(rms, 1.3) << "the covariance is too optimistic";
  EXPECT_LT(largest, 4.5);
}

TEST(FluxgateFit, AFixedFieldDirectionLeavesTheAxisUndetermined) {
  const Orbit orbit;
  const Truth truth = elfin_like_truth(orbit, 3);
  // The field barely turns (0.01 deg in 6 min) while its magnitude changes.
  const Eigen::Vector3d direction = Eigen::Vector3d(0.4, 0.5, -0.77).normalized();
  const Eigen::Vector3d turn_axis = direction.cross(Eigen::Vector3d::UnitZ()).normalized();
  const ZoneSamples zone = simulate(truth, 2.0, 3, [&](double t) {
    return Eigen::Vector3d((40000 + 10 * t) *
                           (Eigen::AngleAxisd(0.01 * kDeg * t / 360, turn_axis) * direction));
  });
  const ZoneFit fit = larmor_fluxgate::fit_zone(zone, time_zero_crossings(zone, 1));
  EXPECT_LT(fit.field_direction_change_deg, 0.02);
  EXPECT_FALSE(fit.axis_determined);
  EXPECT_NE(fit.reason.find("turns"), std::string::npos) << fit.reason;
}

TEST(FluxgateFit, BadInputIsReportedNotThrown) {
  ZoneSamples empty;
  ApparentSpin apparent;
  apparent.period_s = 2.85;
  const ZoneFit none = larmor_fluxgate::fit_zone(empty, apparent);
  EXPECT_FALSE(none.solved);
  EXPECT_NE(none.reason.find("usable samples"), std::string::npos) << none.reason;

  const Orbit orbit;
  const Truth truth = elfin_like_truth(orbit, 2);
  ZoneSamples zone =
      simulate(truth, 2.0, 2, [&](double t) { return dipole_field(orbit.position(t)); });
  for (std::size_t k = 100; k < 3600; k += 97) zone.counts[k].x() = std::nan("");
  const ApparentSpin spin = time_zero_crossings(zone, 1);
  const ZoneFit fit = larmor_fluxgate::fit_zone(zone, spin);
  EXPECT_TRUE(fit.solved) << fit.reason;
  EXPECT_EQ(fit.samples_excluded, 37);
  ApparentSpin no_period = spin;
  no_period.period_s = std::nan("");
  EXPECT_FALSE(larmor_fluxgate::fit_zone(zone, no_period).solved);
}

}  // namespace

namespace {

// ELFIN-A's raw axes as the mission-axis-held fit of its 2022-01-12 17:30 UT zone has them:
// axes 1 and 2 in a plane through the spin axis, 19 and 131 deg from it (112 deg apart, not
// 90), axis 3 nearly in the spin plane. Here the axis is 10 deg from the orbit normal, so that
// the field along it changes by thousands of nT in the zone and the spin-axis sensitivity of
// axes 1 and 2 is measurable.
TEST(FluxgateFit, RecoversATiltedNonOrthogonalSensor) {
  const Orbit orbit;
  Truth truth = elfin_like_truth(orbit, 4);
  truth.calibration.gain_counts_per_nT = {112.4, 98.7, 113.6};
  truth.calibration.offset_nT = {-614, -68, -614};
  truth.calibration.polar_deg = {18.6, 130.7, 88.6};
  truth.calibration.azimuth_deg = {0, 5.2, 80.4};
  truth.spin_axis = (Eigen::AngleAxisd(10 * kDeg, orbit.p) * -orbit.normal).normalized();
  const ZoneSamples zone =
      simulate(truth, 3.0, 4, [&](double t) { return dipole_field(orbit.position(t)); });
  const ZoneFit fit = larmor_fluxgate::fit_zone(zone, time_zero_crossings(zone, 2));
  ASSERT_TRUE(fit.solved) << fit.reason;
  EXPECT_TRUE(fit.axis_determined) << fit.reason;
  EXPECT_LT(angle_deg(fit.spin_axis, truth.spin_axis), 3 * fit.sigma_spin_axis_deg + 1e-9);
  const auto p = pulls(fit, truth);
  for (std::size_t j = 0; j < p.size(); ++j)
    EXPECT_LT(std::abs(p[j]), 3.5) << fit.parameter_names[j];
}

}  // namespace

namespace {

// ELFIN-A's real geometry: the same sensor, the axis 2 deg from the orbit normal, so the
// field stays within ~3 deg of the spin plane and its component along the axis changes little.
// Clean, the fit recovers the axis; an unmodelled field along the axis (an 80 s wide bump, as
// a field-aligned current's east-west field is along ELFIN's axis) is absorbed by the axis
// sensitivities and offsets of axes 1 and 2, and the axis moves by degrees or flips to its
// mirror: the fit must then say the axis is undetermined (the pattern of the real zones).
TEST(FluxgateFit, AnUnmodelledFieldAlongTheAxisLeavesItUndetermined) {
  const Orbit orbit;
  for (const double bump_nT : {0.0, 100.0, 300.0}) {
    Truth truth = elfin_like_truth(orbit, 5);
    truth.calibration.gain_counts_per_nT = {112.4, 98.7, 113.6};
    truth.calibration.offset_nT = {-614, -68, -614};
    truth.calibration.polar_deg = {18.6, 130.7, 88.6};
    truth.calibration.azimuth_deg = {0, 5.2, 80.4};
    const Eigen::Vector3d axis = truth.spin_axis;
    ZoneSamples zone = simulate(truth, 3.0, 5, [&](double t) -> Eigen::Vector3d {
      return dipole_field(orbit.position(t)) +
             axis * bump_nT * std::exp(-0.5 * std::pow((t - 220) / 40, 2));
    });
    for (std::size_t k = 0; k < zone.t_s.size(); ++k)
      zone.model_nT[k] = dipole_field(orbit.position(zone.t_s[k]));  // the model lacks the bump
    const ZoneFit fit = larmor_fluxgate::fit_zone(zone, time_zero_crossings(zone, 2));
    ASSERT_TRUE(fit.solved) << fit.reason;
    const double error_deg = angle_deg(fit.spin_axis, truth.spin_axis);
    std::cout << "bump " << bump_nT << " nT: axis error " << error_deg << " deg, sigma "
              << fit.sigma_spin_axis_deg << " deg, G1 " << fit.calibration.gain_counts_per_nT[0]
              << "; " << fit.reason << "\n";
    if (bump_nT == 0) {
      EXPECT_TRUE(fit.axis_determined) << fit.reason;
      EXPECT_LT(error_deg, 3 * fit.sigma_spin_axis_deg);
    } else {
      EXPECT_FALSE(fit.axis_determined) << "axis error " << error_deg << " deg";
    }
  }
}

}  // namespace
