#include "lio/voxel_map.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

namespace crackscan::lio {
namespace {

std::vector<double> bruteKnn(const std::vector<Vec3>& pts, const Vec3& q, int k, double r) {
  std::vector<double> d;
  for (const auto& p : pts) {
    const double d2 = (p - q).squaredNorm();
    if (d2 <= r * r) d.push_back(d2);
  }
  std::sort(d.begin(), d.end());
  if (static_cast<int>(d.size()) > k) d.resize(static_cast<std::size_t>(k));
  return d;
}

TEST(VoxelMap, KnnMatchesBruteForce) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  VoxelMap map(0.02, 0.08);
  std::vector<Vec3> pts;
  for (int i = 0; i < 20000; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  for (int i = 0; i < 20000; ++i) pts.emplace_back(u(rng), u(rng), 0.3 + 0.002 * u(rng));  // a plane
  map.insert(pts);
  const std::vector<Vec3> stored = map.points();
  ASSERT_EQ(stored.size(), map.size());
  std::vector<Neighbor> nb;
  for (int trial = 0; trial < 500; ++trial) {
    const Vec3 q(1.2 * u(rng), 1.2 * u(rng), trial % 2 ? 0.3 : 1.2 * u(rng));
    for (int k : {1, 5, 10}) {
      for (double r : {0.03, 0.1, 0.5}) {
        map.knn(q, k, r, nb);
        const auto ref = bruteKnn(stored, q, k, r);
        ASSERT_EQ(nb.size(), ref.size()) << "k=" << k << " r=" << r;
        for (std::size_t i = 0; i < ref.size(); ++i) {
          EXPECT_NEAR(nb[i].dist2, ref[i], 1e-9);
          EXPECT_NEAR((nb[i].p - q).squaredNorm(), nb[i].dist2, 1e-9);
        }
      }
    }
  }
}

TEST(VoxelMap, OnePointPerVoxelRunningMean) {
  VoxelMap map(0.1, 0.4, 3);
  EXPECT_EQ(map.insert({Vec3(0.01, 0.01, 0.01)}), 1u);
  EXPECT_EQ(map.insert({Vec3(0.03, 0.05, 0.07)}), 0u);  // same voxel: averaged
  ASSERT_EQ(map.size(), 1u);
  EXPECT_TRUE(map.points()[0].isApprox(Vec3(0.02, 0.03, 0.04), 1e-6));
  map.insert({Vec3(0.05, 0.06, 0.07)});                  // third point: mean of three
  map.insert({Vec3(0.09, 0.09, 0.09)});                  // beyond max_average: ignored
  EXPECT_TRUE(map.points()[0].isApprox(Vec3(0.03, 0.04, 0.05), 1e-6));
  EXPECT_EQ(map.insert({Vec3(-0.01, 0.0, 0.0)}), 1u);  // negative side is another voxel
  EXPECT_EQ(map.size(), 2u);
}

TEST(VoxelMap, EmptyAndInvalid) {
  VoxelMap map(0.02, 0.08);
  std::vector<Neighbor> nb;
  map.knn(Vec3::Zero(), 5, 1.0, nb);
  EXPECT_TRUE(nb.empty());
  EXPECT_EQ(map.insert({Vec3(NAN, 0, 0)}), 0u);
  EXPECT_THROW(VoxelMap(0.1, 0.05), std::invalid_argument);
  EXPECT_THROW(VoxelMap(0.0, 0.05), std::invalid_argument);
  EXPECT_THROW(VoxelMap(0.01, 0.05, 0), std::invalid_argument);
}

TEST(VoxelMap, PointsWithinMatchesBruteForce) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  VoxelMap map(0.02, 0.08);
  std::vector<Vec3> pts;
  for (int i = 0; i < 30000; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  map.insert(pts);
  const std::vector<Vec3> stored = map.points();
  std::vector<Vec3> got;
  for (int trial = 0; trial < 50; ++trial) {
    const Vec3 c(u(rng), u(rng), u(rng));
    const double r = 0.05 + 0.3 * std::abs(u(rng));
    map.pointsWithin(c, r, got);
    std::size_t expected = 0;
    for (const auto& p : stored) expected += (p - c).squaredNorm() <= r * r;
    ASSERT_EQ(got.size(), expected) << "trial " << trial;
    for (const auto& p : got) EXPECT_LE((p - c).norm(), r + 1e-12);
  }
  map.pointsWithin(Vec3::Zero(), 0.0, got);
  EXPECT_TRUE(got.empty());
  VoxelMap empty(0.02, 0.08);
  empty.pointsWithin(Vec3::Zero(), 1.0, got);
  EXPECT_TRUE(got.empty());
}

TEST(VoxelMap, RemoveFarther) {
  VoxelMap map(0.1, 0.2);
  map.insert({Vec3(0, 0, 0), Vec3(5, 0, 0), Vec3(10, 0, 0)});
  EXPECT_EQ(map.removeFarther(Vec3::Zero(), 6.0), 1u);
  EXPECT_EQ(map.size(), 2u);
}

TEST(VoxelDownsample, CentroidsMatchReference) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::vector<Vec3> pts;
  for (int i = 0; i < 5000; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  const double v = 0.1;
  const auto out = voxelDownsample(pts, v);
  std::map<std::tuple<int, int, int>, std::pair<Vec3, int>> ref;
  auto key = [&](const Vec3& p) {
    return std::make_tuple(int(std::floor(p.x() / v)), int(std::floor(p.y() / v)), int(std::floor(p.z() / v)));
  };
  for (const auto& p : pts) {
    auto& e = ref.try_emplace(key(p), Vec3::Zero(), 0).first->second;
    e.first += p;
    ++e.second;
  }
  ASSERT_EQ(out.size(), ref.size());
  for (const auto& c : out) {
    const auto& e = ref.at(key(c));
    EXPECT_LT((c - e.first / e.second).norm(), 1e-12);
  }
  EXPECT_EQ(voxelDownsample(pts, 0.0).size(), pts.size());
  EXPECT_TRUE(voxelDownsample({}, 0.1).empty());
}

// refine() averages into existing voxels and never adds one (still scans, map hygiene).
TEST(VoxelMap, RefineAveragesWithoutNewVoxels) {
  VoxelMap m(0.1, 0.3);
  m.insert({Vec3(0.05, 0.05, 0.05)});
  EXPECT_EQ(m.refine({Vec3(0.07, 0.05, 0.05), Vec3(0.55, 0.05, 0.05), Vec3(2.0, 2.0, 2.0)}), 1u);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_NEAR(m.points().front().x(), 0.06, 1e-6);
}

}  // namespace
}  // namespace crackscan::lio
