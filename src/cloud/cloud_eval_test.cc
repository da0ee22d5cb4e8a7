#include "cloud/cloud_eval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

namespace crackscan::cloud {
namespace {

// Grid samples (spacing s) on the six faces of an axis-aligned box centred at c, each face pushed
// outwards by `grow` and given Gaussian noise along its normal.
std::vector<Eigen::Vector3f> boxSurface(const Vec3& c, const Vec3& size, double s, double grow, double noise,
                                        unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, noise);
  std::vector<Eigen::Vector3f> out;
  const Vec3 h = 0.5 * size;
  for (int a = 0; a < 3; ++a)
    for (int sign = -1; sign <= 1; sign += 2) {
      const int b = (a + 1) % 3, k = (a + 2) % 3;
      for (double u = -h(b) + 0.5 * s; u < h(b); u += s)
        for (double v = -h(k) + 0.5 * s; v < h(k); v += s) {
          Vec3 q;
          q(a) = sign * (h(a) + grow) + (noise > 0 ? g(rng) : 0.0);
          q(b) = u;
          q(k) = v;
          out.push_back((c + q).cast<float>());
        }
    }
  return out;
}

GtPrimitive box(const Vec3& c, const Vec3& size) {
  GtPrimitive p;
  p.type = GtPrimitive::Type::kBox;
  p.name = "slab";
  p.object = true;
  p.T_world_local = makePose(Mat3::Identity(), c);
  p.size = size;
  return p;
}

TEST(CloudEval, PrimitiveDistances) {
  const GtPrimitive b = box(Vec3(1, 0, 0), Vec3(0.4, 0.2, 0.1));
  EXPECT_NEAR(b.distance(Vec3(1, 0, 0.06)), 0.01, 1e-12);   // above the top
  EXPECT_NEAR(b.distance(Vec3(1, 0, 0.04)), 0.01, 1e-12);   // inside, 1 cm below the top
  EXPECT_NEAR(b.distance(Vec3(1.3, 0.2, 0)), std::hypot(0.1, 0.1), 1e-12);  // off an edge
  GtPrimitive pl;
  pl.type = GtPrimitive::Type::kPlane;
  pl.size = Vec3(2, 2, 0);
  EXPECT_NEAR(pl.distance(Vec3(0.5, 0.5, -0.3)), 0.3, 1e-12);
  EXPECT_NEAR(pl.distance(Vec3(2, 0, 0)), 1.0, 1e-12);
  GtPrimitive cy;
  cy.type = GtPrimitive::Type::kCylinder;
  cy.radius = 0.25;
  cy.height = 1.0;
  EXPECT_NEAR(cy.distance(Vec3(0.5, 0, 0)), 0.25, 1e-12);
  EXPECT_NEAR(cy.distance(Vec3(0.2, 0, 0.1)), 0.05, 1e-12);
  EXPECT_NEAR(cy.distance(Vec3(0, 0, 0.7)), 0.2, 1e-12);
}

TEST(CloudEval, DensityRoughnessDistanceAndWidthOnANoiseFreeBox) {
  const Vec3 c(0, 0, 0.56), size(0.6, 0.3, 0.08);
  const double s = 0.002;  // 2 mm grid: 250 000 points per m^2
  const auto xyz = boxSurface(c, size, s, 0.0, 0.0);
  CloudEvalOptions o;
  o.max_queries = 3000;
  const CloudMetrics m = evaluateCloud(xyz, {box(c, size)}, o);
  EXPECT_EQ(m.object_points, xyz.size());
  // Interior points see pi r^2 / s^2 neighbours; edge points fewer (~a quarter of the samples
  // lie within 10 mm of an edge), so the median is the interior value.
  EXPECT_NEAR(m.density_per_m2.median, 1.0 / (s * s), 0.06 / (s * s));
  EXPECT_LT(m.roughness_m.median, 1e-6);
  ASSERT_TRUE(m.gt_distance_m);
  EXPECT_LT(m.gt_distance_m->max, 1e-6);
  ASSERT_EQ(m.dimensions.size(), 3u);
  for (const auto& d : m.dimensions) {
    EXPECT_TRUE(d.measured) << d.axis;
    EXPECT_NEAR(d.error_m, 0.0, 1e-6) << d.axis;
  }
  EXPECT_EQ(m.dimensions[1].axis, "width");
  EXPECT_NEAR(m.dimensions[1].true_m, 0.3, 1e-12);
}

TEST(CloudEval, KnownOffsetAndNoise) {
  const Vec3 c(0.2, -0.1, 0.5), size(0.6, 0.3, 0.08);
  const double grow = 0.001, noise = 0.0005;
  const auto xyz = boxSurface(c, size, 0.002, grow, noise, 7);
  CloudEvalOptions o;
  o.max_queries = 4000;
  const CloudMetrics m = evaluateCloud(xyz, {box(c, size)}, o);
  // Every face 1 mm out: the width grows by 2 mm, the mean distance is ~1 mm.
  ASSERT_EQ(m.dimensions.size(), 3u);
  for (const auto& d : m.dimensions) EXPECT_NEAR(d.error_m, 2 * grow, 1e-4) << d.axis;
  ASSERT_TRUE(m.gt_distance_m);
  EXPECT_NEAR(m.gt_distance_m->mean, grow, 1e-4);
  // Near the box edges the 10 mm neighbourhood bends over the edge: roughness is larger there.
  EXPECT_GT(m.roughness_m.mean, noise * std::sqrt(2.0 / 3.14159265));
}

TEST(CloudEval, AnUnseenFaceLeavesItsDimensionUnmeasured) {
  const Vec3 c(0, 0, 0.56), size(0.6, 0.3, 0.08);
  auto xyz = boxSurface(c, size, 0.002, 0.0, 0.0);
  std::vector<Eigen::Vector3f> kept;
  for (const auto& p : xyz)
    if (p.y() > c.y() - 0.149) kept.push_back(p);  // drop the -y face
  CloudEvalOptions o;
  o.max_queries = 500;
  const CloudMetrics m = evaluateCloud(kept, {box(c, size)}, o);
  ASSERT_EQ(m.dimensions.size(), 3u);
  EXPECT_EQ(m.dimensions[1].axis, "width");
  EXPECT_FALSE(m.dimensions[1].measured);
  EXPECT_TRUE(std::isnan(m.dimensions[1].measured_m));
  EXPECT_TRUE(m.dimensions[0].measured);
  EXPECT_NEAR(m.dimensions[0].error_m, 0.0, 1e-6);
}

TEST(CloudEval, RoughnessOfANoisyPlaneWithoutGroundTruth) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 0.0005);
  std::vector<Eigen::Vector3f> xyz;
  for (double x = 0; x < 0.3; x += 0.0015)
    for (double y = 0; y < 0.3; y += 0.0015) xyz.emplace_back(x, y, 0.02 * x + g(rng));  // slightly tilted
  CloudEvalOptions o;
  o.max_queries = 5000;
  const CloudMetrics m = evaluateCloud(xyz, {}, o);
  EXPECT_EQ(m.object_points, xyz.size());  // no GT: every point is queried
  EXPECT_FALSE(m.gt_distance_m);
  EXPECT_TRUE(m.dimensions.empty());
  // Gaussian noise sigma along the normal: E|x| = sigma sqrt(2/pi) (plus ~1/n from the fitted plane).
  EXPECT_NEAR(m.roughness_m.mean, 0.0005 * std::sqrt(2.0 / 3.14159265), 0.03 * 0.0005);
  EXPECT_NEAR(m.density_per_m2.median, 1.0 / (0.0015 * 0.0015), 0.06 / (0.0015 * 0.0015));
}

TEST(CloudEval, ReadsObjectJsonAndNamesBadEntries) {
  const auto dir = std::filesystem::temp_directory_path() / "cloud_eval_test";
  std::filesystem::create_directories(dir);
  const auto path = (dir / "object.json").string();
  {
    std::ofstream f(path);
    f << R"({"objects":[{"name":"slab"}],"primitives":[
      {"name":"slab","type":"box","center":[0,0,0.56],"rotation":[[1,0,0],[0,1,0],[0,0,1]],"size_mm":[1580,300,80]},
      {"name":"ground","type":"plane","center":[0,0,0],"rotation":[[1,0,0],[0,1,0],[0,0,1]],"size_mm":[30000,30000]},
      {"name":"bin","type":"cylinder","center":[1,1,0.35],"radius_mm":250,"height_mm":700}]})";
  }
  const auto prims = readGtPrimitives(path);
  ASSERT_EQ(prims.size(), 3u);
  EXPECT_TRUE(prims[0].object);
  EXPECT_FALSE(prims[1].object);
  EXPECT_NEAR(prims[0].size.y(), 0.3, 1e-12);
  EXPECT_NEAR(prims[2].radius, 0.25, 1e-12);
  {
    std::ofstream f(path);
    f << R"({"primitives":[{"name":"x","type":"torus","center":[0,0,0]}]})";
  }
  try {
    readGtPrimitives(path);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("primitives[0]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("torus"), std::string::npos) << e.what();
  }
  EXPECT_THROW(readGtPrimitives((dir / "missing.json").string()), std::runtime_error);
  CloudEvalOptions bad;
  bad.density_radius_m = 0;
  EXPECT_THROW(bad.check(), std::invalid_argument);
}

}  // namespace
}  // namespace crackscan::cloud
