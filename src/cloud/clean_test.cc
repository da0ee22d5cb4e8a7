#include "cloud/clean.h"

#include <gtest/gtest.h>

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

TEST(Clean, SorRemovesOutliersAndMlsSmooths) {
  const auto in = noisyPlane(20000, 200);
  CleanOptions o;
  o.mls_radius = 0.02;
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
  // MLS threads append in thread order; the output must still follow the input (reproducible).
  const auto in = noisyPlane(20000, 0);
  CleanOptions o;
  o.mls_radius = 0.02;
  o.sor_k = 0;
  o.threads = 2;
  const auto a = cleanCloud(in, o), b = cleanCloud(in, o);
  ASSERT_EQ(a.cloud.size(), b.cloud.size());
  const auto& id = a.cloud.field("id");
  for (std::size_t i = 1; i < id.size(); ++i) ASSERT_LT(id[i - 1], id[i]) << "at " << i;
  for (std::size_t i = 0; i < a.cloud.size(); ++i) ASSERT_EQ(a.cloud.xyz[i], b.cloud.xyz[i]) << "at " << i;
}

TEST(Clean, CropBoxPathAndVoxel) {
  const auto in = noisyPlane(5000, 0);
  CleanOptions o;
  o.crop_box = CropBox{Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0.3, 0.4, 1)};
  o.sor_k = 0;
  o.mls = false;
  o.voxel_size = 0.05;
  const auto r = cleanCloud(in, o);
  EXPECT_NEAR(static_cast<double>(r.after_crop) / 5000, 0.5, 0.05);
  EXPECT_LE(r.after_voxel, 6u * 8u + 8u);
  for (const auto& p : r.cloud.xyz) EXPECT_LE(p.x(), 0.3f);
  EXPECT_TRUE(r.cloud.has("nx"));

  CleanOptions path;
  path.sor_k = 0;
  path.mls = false;
  path.crop_path = {Vec3(0, 0, 0)};
  path.crop_path_radius = 0.2;
  const auto rp = cleanCloud(in, path);
  for (const auto& p : rp.cloud.xyz) EXPECT_LE(p.norm(), 0.2f + 1e-6f);
}

TEST(Clean, DegenerateInputsAndBadOptions) {
  const auto r = cleanCloud(io::PointCloud{}, CleanOptions{});
  EXPECT_EQ(r.cloud.size(), 0u);
  CleanOptions bad;
  bad.mls_radius = 0;
  EXPECT_THROW(cleanCloud(io::PointCloud{}, bad), std::invalid_argument);
  io::PointCloud nan;
  nan.xyz.emplace_back(std::nanf(""), 0.f, 0.f);
  nan.xyz.emplace_back(0.f, 0.f, 0.f);
  CleanOptions o;
  o.sor_k = 0;
  o.mls = false;
  EXPECT_EQ(cleanCloud(nan, o).after_crop, 1u);
}

}  // namespace
}  // namespace crackscan::cloud
