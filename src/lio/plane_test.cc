#include "lio/plane.h"

#include <gtest/gtest.h>

#include <random>

namespace crackscan::lio {
namespace {

TEST(FitPlane, RecoversTiltedPlane) {
  const Vec3 n = Vec3(0.3, -0.2, 0.9).normalized();
  const double d = -0.7;
  // Two in-plane directions.
  const Vec3 a = n.unitOrthogonal(), b = n.cross(a);
  std::vector<Vec3> pts;
  const Vec3 p0 = -d * n;
  for (int i = 0; i < 5; ++i) pts.push_back(p0 + 0.03 * std::cos(i * 1.3) * a + 0.02 * std::sin(i * 2.1) * b);
  auto pl = fitPlane(pts, 0.01);
  ASSERT_TRUE(pl.has_value());
  const double sign = pl->normal.dot(n) > 0 ? 1 : -1;
  EXPECT_NEAR((sign * pl->normal - n).norm(), 0, 1e-9);
  EXPECT_NEAR(sign * pl->d, d, 1e-9);
  EXPECT_LT(pl->max_abs_dist, 1e-9);
}

TEST(FitPlane, ValidityThreshold) {
  std::vector<Vec3> pts = {{0, 0, 0}, {0.2, 0, 0}, {0, 0.2, 0}, {0.2, 0.2, 0}, {0.1, 0.1, 0.05}};
  EXPECT_FALSE(fitPlane(pts, 0.02).has_value());  // one neighbour 5 cm off: > 2 cm from the fit
  EXPECT_TRUE(fitPlane(pts, 0.05).has_value());
  pts.back().z() = 0.004;
  EXPECT_TRUE(fitPlane(pts, 0.01).has_value());
}

TEST(FitPlane, Degenerate) {
  EXPECT_FALSE(fitPlane(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}}, 1.0).has_value());
  EXPECT_FALSE(fitPlane(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}}, 1.0).has_value());
  EXPECT_FALSE(fitPlane(std::vector<Vec3>{{1, 1, 1}, {1, 1, 1}, {1, 1, 1}}, 1.0).has_value());
  EXPECT_FALSE(fitPlane(std::vector<Vec3>{}, 1.0).has_value());
}

TEST(FitPlane, RejectsNoisyLine) {
  // Points of one LiDAR ring: a line with 3 mm noise. Its PCA "normal" is noise.
  std::mt19937_64 rng(9);
  std::normal_distribution<double> nd(0.0, 0.003);
  std::vector<Vec3> pts;
  for (int i = 0; i < 5; ++i) pts.emplace_back(0.01 * i, nd(rng), 1.0 + nd(rng));
  EXPECT_FALSE(fitPlane(pts, 0.05, 0.005).has_value());
  // Two rings 2 cm apart make a plane.
  for (int i = 0; i < 3; ++i) pts.emplace_back(0.01 * i, 0.02, 1.0);
  for (auto& p : pts) p.z() = 1.0;
  EXPECT_TRUE(fitPlane(pts, 0.05, 0.005).has_value());
}

TEST(FitPlane, FromNeighbors) {
  std::vector<Neighbor> nb = {{Vec3(0, 0, 1), 0}, {Vec3(1, 0, 1), 0}, {Vec3(0, 1, 1), 0}, {Vec3(1, 1, 1), 0}};
  auto pl = fitPlane(nb, 1e-6);
  ASSERT_TRUE(pl.has_value());
  EXPECT_NEAR(std::abs(pl->normal.z()), 1.0, 1e-12);
  EXPECT_NEAR(pl->signedDistance(Vec3(5, 5, 3)) * pl->normal.z(), 2.0, 1e-12);
}

}  // namespace
}  // namespace crackscan::lio
