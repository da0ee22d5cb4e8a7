#include "core/camera.h"

#include <gtest/gtest.h>

#include <random>

#include "core/calibration.h"

namespace crackscan {
namespace {

CameraModel fisheye() {
  CameraModel c;
  c.width = 1280; c.height = 1024; c.fx = 400; c.fy = 401; c.cx = 640; c.cy = 512;
  c.model = DistortionModel::kEquidistant;
  c.dist = {-0.01, 0.003, -0.001, 0.0002, 0};
  return c;
}

void expectRoundTrips(const CameraModel& cam, double max_angle_rad) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  int tested = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3 dir = Vec3(u(rng) * std::tan(max_angle_rad), u(rng) * std::tan(max_angle_rad), 1.0);
    const Vec3 p = dir * (0.3 + 5 * std::abs(u(rng)));
    auto px = cam.project(p);
    ASSERT_TRUE(px);
    if (!cam.inImage(*px)) continue;
    auto ray = cam.unproject(*px);
    ASSERT_TRUE(ray) << "pixel " << px->transpose();
    EXPECT_LT((*ray - p.normalized()).norm(), 1e-9);
    auto px2 = cam.project(*ray);
    ASSERT_TRUE(px2);
    EXPECT_LT((*px2 - *px).norm(), 1e-6);
    ++tested;
  }
  EXPECT_GT(tested, 500);
}

TEST(Camera, PinholeRadTanRoundTripReferenceRig) {
  expectRoundTrips(referenceRigCalibration().camera, 0.45);
}

TEST(Camera, StrongRadTanRoundTrip) {
  CameraModel c = referenceRigCalibration().camera;
  c.dist = {-0.28, 0.07, 0.001, -0.0015, 0.0};
  expectRoundTrips(c, 0.35);
}

TEST(Camera, EquidistantFisheyeRoundTrip) { expectRoundTrips(fisheye(), 1.2); }

TEST(Camera, ProjectionMatchesClosedFormWithoutDistortion) {
  CameraModel c = referenceRigCalibration().camera;
  c.dist = {0, 0, 0, 0, 0};
  auto px = c.project(Vec3(0.1, -0.05, 2.0));
  ASSERT_TRUE(px);
  EXPECT_NEAR(px->x(), c.fx * 0.05 + c.cx, 1e-9);
  EXPECT_NEAR(px->y(), c.fy * -0.025 + c.cy, 1e-9);
  EXPECT_FALSE(c.project(Vec3(0, 0, -1)));
}

TEST(Camera, UndistortPixelMovesTowardsPinhole) {
  CameraModel c = referenceRigCalibration().camera;
  c.dist = {-0.2, 0, 0, 0, 0};
  const Vec2 corner(10, 10);
  auto u = c.undistortPixel(corner);
  ASSERT_TRUE(u);
  // Barrel distortion pulls corners inwards, so undistorting pushes them outwards.
  EXPECT_LT(u->x(), corner.x());
  EXPECT_LT(u->y(), corner.y());
  auto back = c.project(Vec3(u->x() - c.cx, (u->y() - c.cy) * c.fx / c.fy, c.fx));
  ASSERT_TRUE(back);
  EXPECT_LT((*back - corner).norm(), 1e-6);
}

TEST(Camera, CheckNamesBadField) {
  CameraModel c;
  try {
    c.check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("resolution"), std::string::npos);
  }
  EXPECT_THROW(distortionModelFromString("kannala"), std::invalid_argument);
}

TEST(Camera, ScaledKeepsPixelCentres) {
  const CameraModel c = referenceRigCalibration().camera;
  const CameraModel h = c.scaled(0.5);
  EXPECT_EQ(h.width, 2048);
  const Vec3 p(0.02, 0.01, 0.5);
  auto a = c.project(p);
  auto b = h.project(p);
  EXPECT_NEAR((a->x() + 0.5) * 0.5 - 0.5, b->x(), 1e-9);
}

}  // namespace
}  // namespace crackscan
