// The slit sensor's forward model (physics::slit_transits, cross_slit, add_boxcar_pulse):
// transit times against the attitude's rotation matrices (body_to_inertial, a separate code
// path from the transit search's closed-form rotations), against a brute-force scan for
// completeness, and against the closed form of a non-coning payload whose C is at the pole;
// boxcar pulses against their exact sample means.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "larmor/physics/attitude.hpp"
#include "larmor/physics/star_sensor.hpp"

using namespace larmor::physics;

namespace {

constexpr double pi = std::numbers::pi;
constexpr double deg = pi / 180;

Eigen::Vector3d unit(double ra, double de) {
  return {std::cos(de) * std::cos(ra), std::cos(de) * std::sin(ra), std::sin(de)};
}

// n . s^B through the attitude's matrices: R_IB(t)^T s.
double normal_component(const ConingAttitude& attitude,
                        const SlitSensor& sensor,
                        const Eigen::Vector3d& star,
                        double t) {
  return sensor.normal().dot(attitude.body_to_inertial(t).transpose() * star);
}

// A strongly coning attitude (rho 3 deg, omega_c 30 deg/s, a drifting C, a spin-rate trend).
ConingAttitude coning_3_deg() {
  ConingAttitude a;
  a.t_ref_s = 100;
  a.coning_center_ra_ref = 95 * deg;
  a.coning_center_de_ref = 52 * deg;
  a.coning_center_ra_rate = 2e-4 * deg;
  a.coning_center_de_rate = -3e-4 * deg;
  a.coning_angle_ref = 3 * deg;
  a.coning_angle_rate = 1e-4 * deg;
  a.coning_rotation_ref = 20 * deg;
  a.coning_rate = 30 * deg;
  a.spin_rotation_ref = 250 * deg;
  a.spin_rate_coefficients = {700 * deg, -1e-3 * deg};
  return a;
}

// Star directions within the band the slit sweeps (45 +- 20 deg from C at t_ref).
std::vector<Eigen::Vector3d> stars_around(const ConingAttitude& attitude, int count) {
  std::mt19937_64 random(42);
  std::uniform_real_distribution<double> polar(25 * deg, 65 * deg), azimuth(0, 2 * pi);
  const Eigen::Matrix3d frame = attitude.coning_to_inertial(attitude.t_ref_s);
  std::vector<Eigen::Vector3d> stars;
  for (int i = 0; i < count; ++i) {
    const double p = polar(random), a = azimuth(random);
    stars.push_back(
        frame * Eigen::Vector3d(std::sin(p) * std::cos(a), std::sin(p) * std::sin(a), std::cos(p)));
  }
  return stars;
}

struct Case {
  const char* name;
  ConingAttitude attitude;
  SlitSensor sensor;
};

std::vector<Case> cases() {
  SlitSensor tilted = slit_sensor_1978();
  tilted.tilt = 2 * deg;
  return {{"1978", star_sensor_attitude_1978(), slit_sensor_1978()},
          {"rho 3 deg", coning_3_deg(), slit_sensor_1978()},
          {"rho 3 deg, slit tilted 2 deg", coning_3_deg(), tilted}};
}

}  // namespace

TEST(SlitTransits, CrossSlitAngleIsZeroAtEveryTransitTo1e10Seconds) {
  for (const auto& c : cases()) {
    std::size_t transits = 0;
    double worst_s = 0;
    for (const auto& star : stars_around(c.attitude, 60)) {
      for (const auto& transit : slit_transits(c.attitude, c.sensor, star, 150, 190)) {
        // The residual in time: the matrix path's n . s^B over its central-difference rate.
        const double t = transit.t_s, dt = 1e-6;
        const double x = normal_component(c.attitude, c.sensor, star, t);
        const double rate = (normal_component(c.attitude, c.sensor, star, t + dt) -
                             normal_component(c.attitude, c.sensor, star, t - dt)) /
                            (2 * dt);
        worst_s = std::max(worst_s, std::abs(x / rate));
        EXPECT_NEAR(transit.cross_rate, std::abs(rate), 1e-6 * std::abs(rate)) << c.name;
        EXPECT_NEAR(transit.width_s, c.sensor.width / std::abs(rate), 1e-6 * transit.width_s);
        const Eigen::Vector3d body = c.attitude.body_to_inertial(t).transpose() * star;
        EXPECT_TRUE(c.sensor.sees(body)) << c.name << " t = " << t;
        EXPECT_NEAR(transit.polar, std::acos(body.z()), 1e-9) << c.name << " t " << t;
        EXPECT_NEAR(transit.along, c.sensor.along_slit_angle(body), 1e-9);
        ++transits;
      }
    }
    EXPECT_GT(transits, 1000u) << c.name;
    EXPECT_LT(worst_s, 1e-10) << c.name;
  }
}

TEST(SlitTransits, FindsEveryCrossingABruteForceScanFinds) {
  for (const auto& c : cases()) {
    for (const auto& star : stars_around(c.attitude, 12)) {
      const double t_begin = 300, t_end = 310;
      const auto transits = slit_transits(c.attitude, c.sensor, star, t_begin, t_end);
      // Sign changes of n . s^B on a 1 ms grid (a star's crossings of the slit plane are half
      // a spin, ~0.2 s, apart), refined by bisection, kept when the star is in the field of
      // view.
      std::vector<double> scanned;
      const double step = 1e-3;
      double t0 = t_begin, f0 = normal_component(c.attitude, c.sensor, star, t0);
      for (double t1 = t_begin + step; t1 <= t_end; t1 += step) {
        const double f1 = normal_component(c.attitude, c.sensor, star, t1);
        if ((f0 < 0) != (f1 < 0)) {
          double a = t0, b = t1, fa = f0;
          for (int i = 0; i < 60; ++i) {
            const double m = 0.5 * (a + b), fm = normal_component(c.attitude, c.sensor, star, m);
            if ((fa < 0) == (fm < 0)) {
              a = m;
              fa = fm;
            } else {
              b = m;
            }
          }
          const double t = 0.5 * (a + b);
          if (c.sensor.sees(c.attitude.body_to_inertial(t).transpose() * star))
            scanned.push_back(t);
        }
        t0 = t1;
        f0 = f1;
      }
      ASSERT_EQ(transits.size(), scanned.size()) << c.name;
      for (std::size_t i = 0; i < scanned.size(); ++i)
        EXPECT_NEAR(transits[i].t_s, scanned[i], 1e-9) << c.name;
    }
  }
}

TEST(SlitTransits, NonConingPayloadWithCAtThePoleMatchesTheClosedForm) {
  // rho = 0 and C at the pole: R_IB = Rz(RA_C + CRA + SRA - 90 deg), so a star at (RA, DE)
  // crosses the untilted slit when CRA + SRA = RA - RA_C (mod 360 deg), at the polar angle
  // 90 deg - DE, with the cross-slit rate (omega_c + omega_s) cos DE.
  ConingAttitude a;
  a.t_ref_s = 200;
  a.coning_center_ra_ref = 30 * deg;
  a.coning_center_de_ref = (90 - 1e-9) * deg;  // the pole itself has no y_K
  a.coning_rotation_ref = 10 * deg;
  a.coning_rate = 40 * deg;
  a.spin_rotation_ref = 100 * deg;
  a.spin_rate_coefficients = {800 * deg};
  const SlitSensor sensor = slit_sensor_1978();
  const double omega = a.coning_rate + a.spin_rate_coefficients[0];
  std::size_t checked = 0;
  for (double de_deg : {31.0, 40.0, 45.0, 52.5, 59.0}) {
    for (double ra_deg : {0.0, 77.0, 181.0, 299.5}) {
      const double ra = ra_deg * deg, de = de_deg * deg;
      const auto transits = slit_transits(a, sensor, unit(ra, de), 150, 160);
      ASSERT_GT(transits.size(), 20u);
      const double phase0 = ra - a.coning_center_ra_ref - a.coning_rotation_ref -
                            a.spin_rotation_ref;  // CRA + SRA must reach it mod 2 pi
      for (const auto& transit : transits) {
        const double turns = std::round((omega * (transit.t_s - a.t_ref_s) - phase0) / (2 * pi));
        const double expected = a.t_ref_s + (phase0 + 2 * pi * turns) / omega;
        EXPECT_NEAR(transit.t_s, expected, 1e-10) << ra_deg << " " << de_deg;
        EXPECT_NEAR(transit.polar, (90 - de_deg) * deg, 1e-9);
        EXPECT_NEAR(transit.cross_rate, omega * std::cos(de), 1e-8);
        ++checked;
      }
      // One transit per turn of CRA + SRA: none missed, none doubled.
      const double turns_end = std::floor((omega * (160 - a.t_ref_s) - phase0) / (2 * pi));
      const double turns_begin = std::floor((omega * (150 - a.t_ref_s) - phase0) / (2 * pi));
      EXPECT_EQ(static_cast<double>(transits.size()), turns_end - turns_begin);
    }
  }
  EXPECT_GT(checked, 400u);
}

TEST(SlitTransits, StarOutsideTheFieldOfViewNeverTransits) {
  const auto a = star_sensor_attitude_1978();
  // C itself and the point opposite: polar angles near 0 and 180 deg.
  EXPECT_TRUE(slit_transits(a, slit_sensor_1978(), a.coning_center(200), 70, 520).empty());
  EXPECT_TRUE(slit_transits(a, slit_sensor_1978(), -a.coning_center(200), 70, 520).empty());
  EXPECT_TRUE(slit_transits(a, slit_sensor_1978(), unit(0, 0.3), 100, 100).empty());
}

TEST(CrossSlit, AngleAndRateMatchTheMatrixPath) {
  const auto a = coning_3_deg();
  SlitSensor sensor = slit_sensor_1978();
  sensor.tilt = -1.5 * deg;
  for (const auto& star : stars_around(a, 20)) {
    for (double t : {80.0, 123.456, 400.0}) {
      const auto cross = cross_slit(a, sensor, star, t);
      const Eigen::Vector3d body = a.body_to_inertial(t).transpose() * star;
      EXPECT_NEAR(cross.angle, sensor.cross_slit_angle(body), 1e-12);
      const double dt = 1e-6;
      const double rate = (sensor.cross_slit_angle(a.body_to_inertial(t + dt).transpose() * star) -
                           sensor.cross_slit_angle(a.body_to_inertial(t - dt).transpose() * star)) /
                          (2 * dt);
      EXPECT_NEAR(cross.rate, rate, 1e-6 * std::max(1.0, std::abs(rate)));
    }
  }
}

TEST(BoxcarPulse, SamplesSumToAreaTimesRateAndStraddleExactly) {
  // A pulse over [1.25, 2.75] samples: 0.75 of sample 1 and 0.75 of sample 2.
  std::vector<float> samples(5, 0.0f);
  add_boxcar_pulse(samples, 0.0, 1.0, 2.0, 1.5, 3.0);  // height 2
  EXPECT_FLOAT_EQ(samples[0], 0.0f);
  EXPECT_FLOAT_EQ(samples[1], 1.5f);
  EXPECT_FLOAT_EQ(samples[2], 1.5f);
  EXPECT_FLOAT_EQ(samples[3], 0.0f);

  // 50 kHz, a 1978-like pulse of 8.3 samples at an arbitrary phase: the sum is area * fs.
  std::vector<float> stream(1000, 0.0f);
  const double fs = 50000, t0 = 70.0, area = 1e-5, width = 1.66e-4;
  for (double phase : {0.0, 0.13, 0.5, 0.87}) {
    std::fill(stream.begin(), stream.end(), 0.0f);
    const double center = t0 + (500 + phase) / fs;
    add_boxcar_pulse(stream, t0, fs, center, width, area);
    double sum = 0;
    int touched = 0;
    for (float v : stream) {
      sum += v;
      touched += v != 0;
    }
    EXPECT_NEAR(sum, area * fs, 1e-6 * area * fs) << phase;
    EXPECT_GE(touched, 9);
    EXPECT_LE(touched, 10);
    // Fully covered samples hold the height, area / width.
    EXPECT_NEAR(stream[500], area / width, 1e-6 * area / width);
  }

  // Inside one sample: the whole area lands there, as a mean over the sample.
  std::fill(stream.begin(), stream.end(), 0.0f);
  add_boxcar_pulse(stream, 0.0, 1000.0, 0.1005, 1e-4, 2e-3);
  EXPECT_FLOAT_EQ(stream[100], 2.0f);
  // The part beyond the stream is dropped: half of a pulse centred on the last sample's end.
  std::fill(stream.begin(), stream.end(), 0.0f);
  add_boxcar_pulse(stream, 0.0, 1000.0, 1.0, 2e-3, 2e-3);
  EXPECT_FLOAT_EQ(stream[999], 1.0f);
  EXPECT_FLOAT_EQ(stream[998], 0.0f);
}

TEST(PulseArea, IsA0TimesTenToTheMinusPoint4V) {
  EXPECT_DOUBLE_EQ(pulse_area(1e-3, 0), 1e-3);
  EXPECT_NEAR(pulse_area(1e-3, 5), 1e-5, 1e-18);
  EXPECT_NEAR(pulse_area(1e-3, 5) / pulse_area(1e-3, 6), std::pow(10.0, 0.4), 1e-12);
}
