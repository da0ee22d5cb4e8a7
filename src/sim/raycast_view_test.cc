// Ray casts for evaluations: albedo under cloud points, first-surface visibility.
#include "sim/raycast_view.h"

#include <gtest/gtest.h>

#include <cmath>

namespace crackscan::sim {
namespace {

// A grey slab over a darker ground plane.
const char* kYaml = R"(
name: two-surfaces
materials:
  - {name: light, type: plain, albedo: [0.5, 0.5, 0.5], concrete: false}
  - {name: dark, type: plain, albedo: [0.1, 0.2, 0.3], concrete: false}
primitives:
  - {name: slab, type: box, center: [0, 0, 0.5], size: [1.0, 1.0, 0.1], material: light}
  - {name: ground, type: plane, center: [0, 0, 0], material: dark}
)";

Scene scene() { return Scene(std::make_shared<const SceneSpec>(parseSceneSpec(kYaml, "t.yaml"))); }

TEST(Srgb255, MatchesTheSrgbCurve) {
  EXPECT_DOUBLE_EQ(srgb255(0.0), 0.0);
  EXPECT_DOUBLE_EQ(srgb255(1.0), 255.0);
  EXPECT_DOUBLE_EQ(srgb255(2.0), 255.0);
  EXPECT_NEAR(srgb255(0.001), 255 * 12.92 * 0.001, 1e-9);
  EXPECT_NEAR(srgb255(0.5), 255 * (1.055 * std::pow(0.5, 1 / 2.4) - 0.055), 1e-9);
}

TEST(AlbedoAtPoints, ReadsTheSurfaceUnderEachPoint) {
  const Scene s = scene();
  io::PointCloud c;
  c.xyz = {{0.f, 0.f, 0.55f}, {2.f, 0.f, 0.f}, {2.f, 0.f, 0.5f}, {0.f, 0.f, 0.55f}};
  c.fields["nx"] = {0, 0, 0, 0};
  c.fields["ny"] = {0, 0, 0, 0};
  c.fields["nz"] = {1, 1, 1, 0};  // the last normal is missing
  const auto a = albedoAtPoints(s, c);
  ASSERT_EQ(a.size(), 4u);
  EXPECT_NEAR(a[0].x(), srgb255(0.5), 1e-3);
  EXPECT_NEAR(a[1].z(), srgb255(0.3), 1e-3);
  EXPECT_TRUE(std::isnan(a[2].x()));  // nothing within 2 cm under a point in the air
  EXPECT_TRUE(std::isnan(a[3].x()));
  io::PointCloud no_normals;
  no_normals.xyz = {{0.f, 0.f, 0.55f}};
  EXPECT_TRUE(std::isnan(albedoAtPoints(s, no_normals)[0].x()));
}

TEST(FirstSurfaceIsPoint, HiddenBehindTheSlab) {
  const Scene s = scene();
  const Vec3 eye(0, 0, 2);
  EXPECT_TRUE(firstSurfaceIsPoint(s, eye, Vec3(0, 0, 0.55)));   // slab top
  EXPECT_FALSE(firstSurfaceIsPoint(s, eye, Vec3(0, 0, 0.0)));   // ground under the slab
  EXPECT_TRUE(firstSurfaceIsPoint(s, eye, Vec3(3, 0, 0.0)));    // ground beside it
}

}  // namespace
}  // namespace crackscan::sim
