#include "cloud/clean.h"

#include <gtest/gtest.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_types.h>
#include <tbb/global_control.h>

#include <cmath>
#include <random>

namespace crackscan::cloud {
namespace {

// A 0.6 x 0.4 m plane z = 0.1 x (tilted) with 1 mm noise, plus far outliers.
io::PointCloud noisyPlane(int n, int outliers, double noise = 0.001) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, noise);
  io::PointCloud c;
  std::vector<double> id;
  for (int i = 0; i < n; ++i) {
    const double x = 0.6 * u(rng), y = 0.4 * u(rng);
    c.xyz.emplace_back(x, y, 0.1 * x + g(rng));
    id.push_back(i);
  }
  for (int i = 0; i < outliers; ++i) {
    const double x = 0.6 * u(rng);
    c.xyz.emplace_back(x, 0.4 * u(rng), 0.1 * x + 0.03 + 0.3 * u(rng));
    id.push_back(n + i);
  }
  c.setField("id", id, io::ScalarType::kUInt32);
  return c;
}

double rmsPlaneResidual(const io::PointCloud& c) {
  double s = 0;
  for (const auto& p : c.xyz) {
    const double r = (p.z() - 0.1 * p.x()) / std::sqrt(1.01);
    s += r * r;
  }
  return std::sqrt(s / c.size());
}

// SOR / MLS / voxel on the input as it is (no crop, no pre-thinning).
CleanOptions plain() {
  CleanOptions o;
  o.crop = "none";
  o.pre_voxel_m = 0;
  return o;
}

// The own SOR keeps exactly the points PCL's StatisticalOutlierRemoval keeps, on any thread count.
TEST(Clean, StatisticalInliersAreThoseOfPclOnAnyThreadCount) {
  const auto in = noisyPlane(30000, 300);
  auto pc = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : in.xyz) pc->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  for (const auto& [k, ratio] : std::vector<std::pair<int, double>>{{50, 1.0}, {8, 2.0}}) {
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(pc);
    sor.setMeanK(k);
    sor.setStddevMulThresh(ratio);
    pcl::Indices expected;
    sor.filter(expected);
    ASSERT_GT(expected.size(), 25000u);
    for (int threads : {1, 2, 4}) {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
      const std::vector<int> got = statisticalInliers(in, k, ratio);
      EXPECT_EQ(got, std::vector<int>(expected.begin(), expected.end())) << "k " << k << ", " << threads << " threads";
    }
  }
  EXPECT_EQ(statisticalInliers(noisyPlane(5, 0), 8, 1.0).size(), 5u);  // at most k points: all kept
  EXPECT_THROW(statisticalInliers(in, 0, 1.0), std::invalid_argument);
}

TEST(Clean, SorRemovesOutliersAndMlsSmooths) {
  const auto in = noisyPlane(20000, 200);
  CleanOptions o = plain();
  const auto r = cleanCloud(in, o);
  EXPECT_EQ(r.input_points, 20200u);
  EXPECT_LT(r.after_sor, 20100u);
  EXPECT_GT(r.after_sor, 18000u);
  // No outlier survives (ids >= 20000 are outliers).
  const auto& id = r.cloud.field("id");
  int outliers_left = 0;
  for (double v : id) outliers_left += v >= 20000;
  EXPECT_EQ(outliers_left, 0);
  // MLS projection reduces the 1 mm noise clearly.
  EXPECT_LT(rmsPlaneResidual(r.cloud), 0.0006);
  // Normals are unit and perpendicular to the plane (up to sign).
  const Eigen::Vector3d n_true = Eigen::Vector3d(-0.1, 0, 1).normalized();
  const auto &nx = r.cloud.field("nx"), &ny = r.cloud.field("ny"), &nz = r.cloud.field("nz");
  std::size_t good = 0;
  for (std::size_t i = 0; i < r.cloud.size(); ++i)
    good += std::abs(Eigen::Vector3d(nx[i], ny[i], nz[i]).dot(n_true)) > 0.99;
  EXPECT_GT(static_cast<double>(good) / r.cloud.size(), 0.98);  // borders tilt a few
}

TEST(Clean, MultiThreadedMlsKeepsTheInputOrder) {
  // The cleaned cloud follows the input order and is the same on 1 and 2 threads.
  const auto in = noisyPlane(20000, 0);
  CleanOptions o = plain();
  o.threads = 1;
  const auto a = cleanCloud(in, o);
  o.threads = 2;
  const auto b = cleanCloud(in, o);
  ASSERT_EQ(a.cloud.size(), b.cloud.size());
  const auto& id = a.cloud.field("id");
  for (std::size_t i = 1; i < id.size(); ++i) ASSERT_LT(id[i - 1], id[i]) << "at " << i;
  for (std::size_t i = 0; i < a.cloud.size(); ++i) ASSERT_EQ(a.cloud.xyz[i], b.cloud.xyz[i]) << "at " << i;
}

TEST(Clean, CropBoxPathAndVoxel) {
  const auto in = noisyPlane(5000, 0);
  CleanOptions o = plain();
  o.crop = "box";
  o.crop_box = {0, 0, -1, 0.3, 0.4, 1};
  o.sor_k = 0;
  o.mls = false;
  o.voxel_m = 0.05;
  const auto r = cleanCloud(in, o);
  EXPECT_NEAR(static_cast<double>(r.after_crop) / 5000, 0.5, 0.05);
  EXPECT_LE(r.after_voxel, 6u * 8u + 8u);
  for (const auto& p : r.cloud.xyz) EXPECT_LE(p.x(), 0.3f);
  EXPECT_TRUE(r.cloud.has("nx"));

  // The camera path: one pose at the origin (identity calibration).
  CleanOptions path = plain();
  path.crop = "path";
  path.sor_k = 0;
  path.mls = false;
  path.crop_path_radius_m = 0.2;
  EXPECT_THROW(cleanCloud(in, path), std::invalid_argument);  // no trajectory
  CameraTrack track;
  track.T_world_imu = Trajectory({{0, Pose::Identity()}});
  const auto rp = cleanCloud(in, path, &track);
  EXPECT_GT(rp.cloud.size(), 0u);
  for (const auto& p : rp.cloud.xyz) EXPECT_LE(p.norm(), 0.2f + 1e-6f);
}

TEST(Clean, DegenerateInputsAndBadOptions) {
  const auto r = cleanCloud(io::PointCloud{}, plain());
  EXPECT_EQ(r.cloud.size(), 0u);
  CleanOptions bad = plain();
  bad.mls_radius_m = 0;
  EXPECT_THROW(cleanCloud(io::PointCloud{}, bad), std::invalid_argument);
  io::PointCloud nan;
  nan.xyz.emplace_back(std::nanf(""), 0.f, 0.f);
  nan.xyz.emplace_back(0.f, 0.f, 0.f);
  CleanOptions o = plain();
  o.sor_k = 0;
  o.mls = false;
  EXPECT_EQ(cleanCloud(nan, o).after_crop, 1u);
  bad = plain();
  bad.crop = "sphere";
  try {
    bad.check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("crop"), std::string::npos) << e.what();
  }
}

TEST(Clean, DefaultsAreThePipelines) {
  const CleanOptions o;  // `crackscan clean` and `crackscan run` share these
  EXPECT_EQ(o.crop, "view");
  EXPECT_DOUBLE_EQ(o.pre_voxel_m, 0.003);
  EXPECT_DOUBLE_EQ(o.mls_radius_m, 0.02);
  EXPECT_DOUBLE_EQ(o.view_max_depth_m, 1.5);
  EXPECT_DOUBLE_EQ(o.crop_path_radius_m, 1.0);
}

}  // namespace
}  // namespace crackscan::cloud
