#include "cloud/voxel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace crackscan::cloud {
namespace {

TEST(Voxel, ThinAveragesPointsAndFieldsButKeepsARealTime) {
  io::PointCloud c;
  c.xyz = {{0.0001f, 0.0001f, 0}, {0.0009f, 0.0009f, 0}, {0.0105f, 0, 0}, {std::nanf(""), 0, 0}};
  c.setField("intensity", {10, 20, 40, 80});
  c.setField("time", {3.0, 117.0, 50.0, 1.0}, io::ScalarType::kFloat64);  // seen at a loop's start and end
  const io::PointCloud t = voxelThin(c, 0.001);
  ASSERT_EQ(t.size(), 2u);  // the non-finite point is dropped
  EXPECT_NEAR(t.xyz[0].x(), 0.0005, 1e-6);
  EXPECT_DOUBLE_EQ(t.field("intensity")[0], 15);
  EXPECT_DOUBLE_EQ(t.field("intensity")[1], 40);
  // The time stays a real observation (the first), not the mean of 60 s, when the sensor was elsewhere.
  EXPECT_DOUBLE_EQ(t.field("time")[0], 3.0);
  EXPECT_DOUBLE_EQ(t.field("time")[1], 50.0);
  EXPECT_EQ(t.typeOf("time"), io::ScalarType::kFloat64);
  EXPECT_EQ(voxelThin(io::PointCloud{}, 0.01).size(), 0u);
  EXPECT_THROW(voxelThin(c, 0), std::invalid_argument);
}

TEST(Voxel, NegativeCoordinatesGetTheirOwnVoxels) {
  io::PointCloud c;
  c.xyz = {{-0.0004f, 0, 0}, {0.0004f, 0, 0}, {-0.0006f, 0, 0}};
  const io::PointCloud t = voxelThin(c, 0.001);
  ASSERT_EQ(t.size(), 2u);  // floor: [-1 mm, 0) and [0, 1 mm)
  EXPECT_NEAR(t.xyz[0].x(), -0.0005, 1e-7);
  EXPECT_NEAR(t.xyz[1].x(), 0.0004, 1e-7);
}

TEST(Voxel, AccumulatorFedInPiecesEqualsVoxelThinOfTheWhole) {
  io::PointCloud c;
  std::vector<double> in, t;
  for (int i = 0; i < 5000; ++i) {
    const float a = 0.37f * i;
    c.xyz.push_back({0.05f * std::cos(a), 0.05f * std::sin(a), 0.0001f * (i % 7)});
    in.push_back(i % 13);
    t.push_back(100.0 + 0.01 * i);
  }
  c.xyz[17] = {NAN, 0, 0};  // dropped, like voxelThin
  c.setField("intensity", in, io::ScalarType::kFloat32);
  c.setField("time", t, io::ScalarType::kFloat64);
  const io::PointCloud whole = voxelThin(c, 0.004);
  VoxelAccumulator acc(0.004, {"intensity", "time"}, {io::ScalarType::kFloat32, io::ScalarType::kFloat64});
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double v[2] = {in[i], t[i]};
    acc.add(c.xyz[i], v);
  }
  EXPECT_EQ(acc.pointsAdded(), c.size() - 1);
  const io::PointCloud pieces = acc.cloud();
  ASSERT_EQ(pieces.size(), whole.size());
  EXPECT_LT(pieces.size(), c.size() / 2);
  EXPECT_EQ(pieces.xyz, whole.xyz);
  EXPECT_EQ(pieces.field("intensity"), whole.field("intensity"));
  EXPECT_EQ(pieces.field("time"), whole.field("time"));
  EXPECT_EQ(pieces.typeOf("time"), io::ScalarType::kFloat64);
  EXPECT_THROW(VoxelAccumulator(0, {}, {}), std::invalid_argument);
  EXPECT_THROW(VoxelAccumulator(0.01, {"a"}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace crackscan::cloud
