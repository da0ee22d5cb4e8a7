#include "cloud/mls.h"

#include <gtest/gtest.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>
#include <tbb/global_control.h>

#include <cmath>
#include <random>

namespace crackscan::cloud {
namespace {

// Points on a cylinder of radius `r` [m] around the y axis (a pier seen from outside), 1 mm noise.
std::vector<Eigen::Vector3f> noisyCylinder(int n, double r, double noise, std::vector<Eigen::Vector3f>* truth) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, noise);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < n; ++i) {
    const double a = 1.2 * u(rng), y = 0.4 * u(rng);
    const Eigen::Vector3d t(r * std::sin(a), y, r * std::cos(a));
    if (truth) truth->push_back(t.cast<float>());
    pts.push_back((t + g(rng) * t.normalized().cwiseProduct(Eigen::Vector3d(1, 0, 1))).cast<float>());
  }
  return pts;
}

double radialRms(const std::vector<Eigen::Vector3f>& pts, double r) {
  double s = 0;
  for (const auto& p : pts) s += std::pow(std::hypot(p.x(), p.z()) - r, 2);
  return std::sqrt(s / pts.size());
}

struct PclMls {
  std::vector<Eigen::Vector3f> points, normals;
};

PclMls pclMls(const std::vector<Eigen::Vector3f>& pts, double radius) {
  auto in = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : pts) in->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal> mls;
  mls.setInputCloud(in);
  mls.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  mls.setSearchRadius(radius);
  mls.setPolynomialOrder(2);
  mls.setComputeNormals(true);
  mls.setProjectionMethod(pcl::MLSResult::ORTHOGONAL);
  mls.setUpsamplingMethod(pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal>::NONE);
  mls.setNumberOfThreads(1);
  pcl::PointCloud<pcl::PointNormal> out;
  mls.process(out);
  PclMls r;
  r.points.resize(pts.size(), Eigen::Vector3f::Constant(NAN));
  r.normals.resize(pts.size(), Eigen::Vector3f::Constant(NAN));
  const auto idx = mls.getCorrespondingIndices();
  for (std::size_t k = 0; k < out.size(); ++k) {
    r.points[idx->indices[k]] = out[k].getVector3fMap();
    r.normals[idx->indices[k]] = out[k].getNormalVector3fMap();
  }
  return r;
}

// Same smoothing as PCL's MovingLeastSquares (order 2, orthogonal projection) on a curved member:
// each point within a micrometre of PCL's (float rounding), normals within 0.1 deg, and the
// distance to the true surface as small.
TEST(Mls, SmoothsACylinderAsPclDoes) {
  std::vector<Eigen::Vector3f> truth;
  const double radius = 0.3, noise = 0.001;
  const auto pts = noisyCylinder(40000, radius, noise, &truth);
  const MlsResult own = movingLeastSquares(pts, {0.02, 2});
  const PclMls ref = pclMls(pts, 0.02);
  ASSERT_EQ(own.kept.size(), pts.size());
  std::vector<Eigen::Vector3f> own_pts(own.points), ref_pts;
  double max_d = 0, max_deg = 0;
  for (std::size_t k = 0; k < own.kept.size(); ++k) {
    const std::uint32_t i = own.kept[k];
    ASSERT_TRUE(ref.points[i].allFinite()) << "PCL dropped point " << i;
    ref_pts.push_back(ref.points[i]);
    max_d = std::max(max_d, static_cast<double>((own.points[k] - ref.points[i]).norm()));
    const double c = std::min(1.0, static_cast<double>(std::abs(own.normals[k].dot(ref.normals[i]))));
    max_deg = std::max(max_deg, std::acos(c) * 180 / M_PI);
    EXPECT_NEAR(own.normals[k].norm(), 1.0, 1e-5);
  }
  EXPECT_LT(max_d, 1e-6) << "m";
  EXPECT_LT(max_deg, 0.1);
  const double rms_in = radialRms(pts, radius), rms_own = radialRms(own_pts, radius), rms_ref = radialRms(ref_pts, radius);
  EXPECT_GT(rms_in, 0.0007);
  EXPECT_LT(rms_own, 0.4 * rms_in);
  EXPECT_NEAR(rms_own, rms_ref, 0.02 * rms_ref);
}

TEST(Mls, SameOnAnyThreadCountAndInInputOrder) {
  const auto pts = noisyCylinder(20000, 0.3, 0.001, nullptr);
  MlsResult a, b;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    a = movingLeastSquares(pts);
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    b = movingLeastSquares(pts);
  }
  ASSERT_EQ(a.kept, b.kept);
  for (std::size_t k = 0; k < a.kept.size(); ++k) {
    ASSERT_EQ(a.points[k], b.points[k]) << k;
    ASSERT_EQ(a.normals[k], b.normals[k]) << k;
    if (k > 0) ASSERT_LT(a.kept[k - 1], a.kept[k]);
  }
}

TEST(Mls, IsolatedPointsAreDroppedAndBadOptionsNamed) {
  std::vector<Eigen::Vector3f> pts = {{0, 0, 0}, {0.001f, 0, 0}, {0, 0.001f, 0}, {5, 5, 5}, {NAN, 0, 0}};
  const MlsResult r = movingLeastSquares(pts, {0.02, 2});
  EXPECT_EQ(r.kept, (std::vector<std::uint32_t>{0, 1, 2}));  // 3 neighbours: the plane; far and NaN dropped
  for (const auto& p : r.points) EXPECT_NEAR(p.z(), 0.0f, 1e-7);
  EXPECT_TRUE(movingLeastSquares({}).kept.empty());
  try {
    movingLeastSquares(pts, {0.0, 2});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("radius_m"), std::string::npos);
  }
  EXPECT_THROW(movingLeastSquares(pts, {0.02, 7}), std::invalid_argument);
}

}  // namespace
}  // namespace crackscan::cloud
