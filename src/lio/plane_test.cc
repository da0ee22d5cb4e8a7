#include "lio/plane.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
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


TEST(SymmetricEigen, MatchesIterativeSolver) {
  std::mt19937 rng(3);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (int trial = 0; trial < 500; ++trial) {
    // Covariances of thin point sets (as the plane fit sees) and random ones.
    Mat3 Q = Eigen::Quaterniond(nd(rng), nd(rng), nd(rng), nd(rng)).normalized().toRotationMatrix();
    const double thin = trial % 2 ? 1e-6 : 1.0;
    const Vec3 lam(thin * std::abs(nd(rng)), 0.5 + std::abs(nd(rng)), 2.0 + std::abs(nd(rng)));
    const Mat3 C = Q * lam.asDiagonal() * Q.transpose() * 1e-3;
    Eigen::SelfAdjointEigenSolver<Mat3> es(C);
    const Vec3 ev = symmetricEigenvalues(C);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(ev(i), es.eigenvalues()(i), 1e-12) << trial;
    const Vec3 v = eigenvectorOf(C, ev(0));
    EXPECT_NEAR(v.norm(), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(v.dot(es.eigenvectors().col(0))), 1.0, 1e-9) << trial;
  }
  // Repeated eigenvalues and the identity do not produce NaN.
  const Vec3 e = symmetricEigenvalues(Mat3::Identity() * 2.0);
  EXPECT_NEAR(e(0), 2.0, 1e-12);
  EXPECT_NEAR(e(2), 2.0, 1e-12);
  EXPECT_TRUE(eigenvectorOf(Mat3::Identity(), 1.0).allFinite());
  // A double smallest eigenvalue is where acos is ill-conditioned (~1e-8 relative); the plane fit
  // rejects such neighbourhoods anyway (ev1 >= 4 ev0).
  EXPECT_TRUE(symmetricEigenvalues(Vec3(1, 1, 3).asDiagonal().toDenseMatrix()).isApprox(Vec3(1, 1, 3), 1e-7));
  // A double largest one keeps the smallest exact (cos is flat at pi).
  EXPECT_NEAR(symmetricEigenvalues(Vec3(1e-6, 2, 2).asDiagonal().toDenseMatrix())(0), 1e-6, 1e-14);
}

// A close curved member: neighbours on a cylinder of radius 0.3 m (the pier) at +-2.5 to
// +-10 cm around a query on the surface, +-4 cm along the axis. The least-squares plane passes
// 7.8 mm inside the arc at the query (mean of s^2 / 2r); anchored on the 3 nearest, 1 mm. The
// curvature ratio sqrt(l0 / l1) is 5.9 mm / 40 mm = 0.15 (l1: the axial spread).
TEST(FitPlane, CurvedSurfaceAnchorAndCurvature) {
  const double r = 0.3;
  const Vec3 query(r, 0, 0);  // on the surface, normal +x
  std::vector<Vec3> nb;
  for (double s : {0.025, 0.05, 0.075, 0.1})
    for (double sign : {-1.0, 1.0})
      for (double z : {-0.04, 0.04}) nb.push_back(Vec3(r * std::cos(sign * s / r), r * std::sin(sign * s / r), z));
  // Sorted by distance to the query, as the kNN returns them.
  std::sort(nb.begin(), nb.end(), [&](const Vec3& a, const Vec3& b) { return (a - query).norm() < (b - query).norm(); });
  const auto plain = fitPlane(nb, 0.03, 0.0);
  ASSERT_TRUE(plain);
  const auto anchored = fitPlane(nb, 0.03, 0.0, 0.0, 3);
  ASSERT_TRUE(anchored);
  EXPECT_GT(std::abs(plain->signedDistance(query)), 0.007);
  EXPECT_LT(std::abs(anchored->signedDistance(query)), 0.0015);
  EXPECT_NEAR(std::abs(anchored->normal.x()), 1.0, 1e-6);
  EXPECT_FALSE(fitPlane(nb, 0.03, 0.0, 0.1));
  EXPECT_TRUE(fitPlane(nb, 0.03, 0.0, 0.2));
}

}  // namespace
}  // namespace crackscan::lio
