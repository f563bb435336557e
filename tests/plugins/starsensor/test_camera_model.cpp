// The star camera's geometry (plugins/starsensor/camera/camera_model.hpp): pixel <-> direction
// round trips with and without distortion, the field of view of a focal length, and the
// pointing angles against where the celestial pole falls in the image.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "camera/camera_model.hpp"

namespace larmor::starcamera {
namespace {

constexpr double deg = std::numbers::pi / 180;

TEST(CameraModel, TheEdgesOfTheSensorAreHalfTheFieldOfViewFromTheAxis) {
  const auto camera = CameraIntrinsics::from_fov(1024, 768, 11.4);
  EXPECT_NEAR(camera.fov_deg(), 11.4, 1e-12);
  const Eigen::Vector3d left_edge = camera_vector(camera, -0.5, camera.cy);
  const Eigen::Vector3d right_edge = camera_vector(camera, 1023.5, camera.cy);
  EXPECT_NEAR(std::acos(left_edge.dot(right_edge)) / deg, 11.4, 1e-9);
  EXPECT_NEAR(std::acos(left_edge.z()) / deg, 5.7, 1e-9);
}

TEST(CameraModel, PixelsRoundTripThroughDirectionsWithAndWithoutDistortion) {
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> x(-0.5, 1023.5), y(-0.5, 767.5);
  for (const double k1 : {0.0, 0.05, -0.08}) {
    const auto camera = CameraIntrinsics::from_fov(1024, 768, 15, k1);
    for (int i = 0; i < 200; ++i) {
      const double px = x(random), py = y(random);
      const auto back = pixel_of(camera, camera_vector(camera, px, py));
      ASSERT_TRUE(back.has_value());
      EXPECT_NEAR(back->x(), px, 1e-9) << "k1 " << k1;
      EXPECT_NEAR(back->y(), py, 1e-9) << "k1 " << k1;
    }
  }
}

TEST(CameraModel, PositiveDistortionPushesOffAxisStarsOutward) {
  const auto ideal = CameraIntrinsics::from_fov(1024, 768, 15);
  auto barrel = ideal;
  barrel.k1 = 0.05;
  const Eigen::Vector3d direction = camera_vector(ideal, 1000, 700);
  const auto p_ideal = pixel_of(ideal, direction), p_distorted = pixel_of(barrel, direction);
  EXPECT_GT(p_distorted->x() - ideal.cx, p_ideal->x() - ideal.cx);
  EXPECT_GT(p_distorted->y() - ideal.cy, p_ideal->y() - ideal.cy);
  EXPECT_FALSE(pixel_of(ideal, Eigen::Vector3d(0, 0, -1)).has_value());
  EXPECT_TRUE(inside(ideal, *p_ideal));
  EXPECT_FALSE(inside(ideal, Eigen::Vector2d(1024, 10)));
}

TEST(CameraModel, PointingAnglesRoundTrip) {
  std::mt19937_64 random(11);
  std::uniform_real_distribution<double> ra(0, 360), sin_dec(-0.99, 0.99), roll(0, 360);
  for (int i = 0; i < 500; ++i) {
    const Pointing p{ra(random), std::asin(sin_dec(random)) / deg, roll(random)};
    const Pointing back = pointing_of(attitude_of(p));
    EXPECT_NEAR(std::remainder(back.ra_deg - p.ra_deg, 360), 0, 1e-9);
    EXPECT_NEAR(back.dec_deg, p.dec_deg, 1e-9);
    EXPECT_NEAR(std::remainder(back.roll_deg - p.roll_deg, 360), 0, 1e-9);
  }
}

// Roll as tetra3 states it: the angle from the image's up (toward row 0) to the celestial
// north pole, counted toward the image's left. So at roll 0 a point just north of the
// boresight is straight up in the image, at roll 90 straight to the left, and a point just
// east of the boresight (RA larger) is to the left at roll 0, as on a sky seen from inside.
TEST(CameraModel, RollPutsTheNorthPoleWhereTetra3Says) {
  const auto camera = CameraIntrinsics::from_fov(1024, 768, 12);
  const double ra = 120, dec = 35;
  auto pixel_toward = [&](double roll, double d_ra, double d_dec) {
    const Eigen::Quaterniond q = attitude_of({ra, dec, roll});
    const double a = (ra + d_ra) * deg, d = (dec + d_dec) * deg;
    const Eigen::Vector3d star(std::cos(d) * std::cos(a), std::cos(d) * std::sin(a), std::sin(d));
    return *pixel_of(camera, q.conjugate() * star);
  };
  const Eigen::Vector2d north0 = pixel_toward(0, 0, 1);
  EXPECT_NEAR(north0.x(), camera.cx, 1e-6);
  EXPECT_LT(north0.y(), camera.cy - 50);
  const Eigen::Vector2d east0 = pixel_toward(0, 1, 0);
  EXPECT_LT(east0.x(), camera.cx - 30);
  const Eigen::Vector2d north90 = pixel_toward(90, 0, 1);
  EXPECT_LT(north90.x(), camera.cx - 50);
  EXPECT_NEAR(north90.y(), camera.cy, 1e-6);
}

}  // namespace
}  // namespace larmor::starcamera
