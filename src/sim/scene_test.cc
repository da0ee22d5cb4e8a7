// Scene: YAML loading (errors name the field), closed-form raycasts per primitive, crack draping.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim/scene.h"
#include "sim/scene_spec.h"
#include "sim/scene_spec_testing.h"
#include "sim/simulator.h"

namespace crackscan::sim {
namespace {

const char* kBoxYaml = R"(
name: unit
materials:
  - {name: concrete, type: concrete}
  - {name: steel, type: plain, albedo: [0.3, 0.3, 0.32], concrete: false}
primitives:
  - {name: slab, type: box, center: [0, 0, 0.5], size: [1.0, 0.4, 0.1], material: concrete, object: true}
  - {name: ground, type: plane, center: [0, 0, 0], material: steel}
  - {name: column, type: cylinder, center: [2, 0, 0.5], radius: 0.2, height: 1.0, material: concrete}
cracks:
  - name: ring
    host: slab
    points: [[0.1, -0.2, 0.55], [0.1, 0.2, 0.55], [0.1, 0.2, 0.45], [0.1, -0.2, 0.45], [0.1, -0.2, 0.55]]
    width_mm: [0.3, 0.5, 1.0, 1.0, 0.3]
    depth_mm: 8
distractors:
  - {type: marker, host: slab, center: [-0.2, 0.0, 0.55], diameter_mm: 30}
  - {type: pen, host: slab, points: [[-0.4, -0.1, 0.55], [-0.3, 0.1, 0.55]]}
)";

std::shared_ptr<const SceneSpec> boxSpec() {
  return std::make_shared<const SceneSpec>(parseSceneSpec(kBoxYaml, "unit.yaml"));
}

TEST(SceneSpec, ParsesPrimitivesCracksDistractors) {
  const auto s = boxSpec();
  ASSERT_EQ(s->primitives.size(), 3u);
  EXPECT_EQ(s->primitives[0].type, PrimitiveType::kBox);
  EXPECT_TRUE(s->primitives[0].is_object);
  EXPECT_EQ(s->primitives[2].type, PrimitiveType::kCylinder);
  ASSERT_EQ(s->cracks.size(), 1u);
  EXPECT_EQ(s->cracks[0].width_mm.size(), 5u);
  EXPECT_DOUBLE_EQ(s->cracks[0].depth_mm[3], 8.0);
  ASSERT_EQ(s->distractors.size(), 2u);
  EXPECT_EQ(s->distractors[0].type, DistractorType::kMarker);
}


TEST(SceneSpec, ErrorsNameTheField) {
  const std::string mats = "materials: [{name: c}]\n";
  testing::expectSpecErrorNames(mats + "primitives: [{name: a, type: sphere, material: c}]", "primitives[0].type");
  testing::expectSpecErrorNames(mats + "primitives: [{name: a, type: box, material: c}]", "primitives[0].size");
  testing::expectSpecErrorNames(mats + "primitives: [{name: a, type: box, size: [1, 1, -1], material: c}]", "primitives[0].size");
  testing::expectSpecErrorNames(mats + "primitives: [{name: a, type: box, size: [1, 1, 1], material: x}]",
                   "primitives[0].material");
  const std::string ok = mats + "primitives: [{name: a, type: box, size: [1, 1, 1], material: c}]\n";
  testing::expectSpecErrorNames(ok + "cracks: [{host: a, points: [[0,0,0.5],[0.1,0,0.5]], width_mm: [1, 2, 3]}]",
                   "cracks[0].width_mm");
  testing::expectSpecErrorNames(ok + "cracks: [{host: b, points: [[0,0,0.5],[0.1,0,0.5]], width_mm: 1}]", "cracks[0].host");
  testing::expectSpecErrorNames(ok + "rig: {supersampling: 0}", "rig.supersampling");
  testing::expectSpecErrorNames(ok + "rig: {image_scael: 0.5}", "rig.image_scael");
  testing::expectSpecErrorNames(ok + "trajectory: {duration_s: abc}", "trajectory.duration_s");
  testing::expectSpecErrorNames(ok + "distractors: [{type: graffiti, host: a, points: [[0,0,0],[1,0,0]]}]", "distractors[0].type");
  testing::expectSpecErrorNames("primitives: []", "materials");
}

TEST(Scene, BoxRaycastMatchesClosedForm) {
  Scene scene(boxSpec());
  // Straight down onto the top face at z = 0.55.
  auto hit = scene.raycast({Vec3(0.3, 0.05, 2.0), Vec3(0, 0, -1)});
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->primitive, 0);
  EXPECT_EQ(hit->face, 4);
  EXPECT_NEAR(hit->t, 1.45, 1e-12);
  EXPECT_NEAR((hit->n_world - Vec3::UnitZ()).norm(), 0, 1e-12);
  // Oblique onto the +y side (y = 0.2): from (0, 1, 0.5) direction (0, -1, -0.02)/n.
  const Vec3 d = Vec3(0, -1, -0.02).normalized();
  hit = scene.raycast({Vec3(0, 1, 0.5), d});
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->face, 2);
  EXPECT_NEAR(hit->p_world.y(), 0.2, 1e-12);
  EXPECT_NEAR(hit->t, 0.8 / std::abs(d.y()), 1e-12);
  // Beside the slab: the ground plane.
  hit = scene.raycast({Vec3(0.3, 0.5, 2.0), Vec3(0, 0, -1)});
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->primitive, 1);
  EXPECT_NEAR(hit->t, 2.0, 1e-12);
  // Upwards into the sky: nothing.
  EXPECT_FALSE(scene.raycast({Vec3(0.3, 0.5, 2.0), Vec3(0, 0, 1)}));
  // t_max excludes the hit.
  EXPECT_FALSE(scene.raycast({Vec3(0.3, 0.05, 2.0), Vec3(0, 0, -1)}, 1e-6, 1.0));
}

TEST(Scene, CylinderRaycastMatchesClosedForm) {
  Scene scene(boxSpec());
  // Horizontal ray towards the axis at height 0.6: hits x = 2 - 0.2.
  auto hit = scene.raycast({Vec3(1.0, 0.0, 0.6), Vec3(1, 0, 0)});
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->primitive, 2);
  EXPECT_EQ(hit->face, 0);
  EXPECT_NEAR(hit->t, 0.8, 1e-12);
  EXPECT_NEAR((hit->n_world - Vec3(-1, 0, 0)).norm(), 0, 1e-12);
  // Off-axis by y = 0.1: t = 1 - sqrt(0.2^2 - 0.1^2).
  hit = scene.raycast({Vec3(1.0, 0.1, 0.6), Vec3(1, 0, 0)});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 1.0 - std::sqrt(0.03), 1e-12);
  // From above onto the top cap at z = 1.0.
  hit = scene.raycast({Vec3(2.05, 0.05, 3.0), Vec3(0, 0, -1)});
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->face, 1);
  EXPECT_NEAR(hit->t, 2.0, 1e-12);
  // A tilted cylinder (axis along x, rolled 90 deg about y) hit from above.
  SceneSpec s = *boxSpec();
  s.primitives[2].T_world_local = makePose(Mat3(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY())), Vec3(2, 0, 0.5));
  Scene tilted(std::make_shared<const SceneSpec>(s));
  hit = tilted.raycast({Vec3(2.3, 0.0, 3.0), Vec3(0, 0, -1)});
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->face, 0);
  EXPECT_NEAR(hit->p_world.z(), 0.7, 1e-12);
}

TEST(Scene, BoundedPlaneRaycast) {
  SceneSpec s = *boxSpec();
  s.primitives[1].size = Vec3(1.0, 1.0, 0);
  s.primitives[1].T_world_local = makePose(Mat3(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX())), Vec3(0, 3, 0.5));
  Scene scene(std::make_shared<const SceneSpec>(s));
  // Wall plane at y = 3 facing -y after the rotation; ray along +y hits it at t = 3.
  auto hit = scene.raycast({Vec3(0.3, 0.0, 0.8), Vec3(0, 1, 0)});
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->primitive, 1);
  EXPECT_NEAR(hit->t, 3.0 - 0.0, 1e-12);
  // Outside its 1 x 1 m extent: miss.
  EXPECT_FALSE(scene.raycast({Vec3(0.7, 0.0, 0.8), Vec3(0, 1, 0)}));
}

TEST(Scene, CrackWrapsAroundAllFourFacesAndIsFound) {
  Scene scene(boxSpec());
  ASSERT_EQ(scene.cracks().size(), 1u);
  const CrackGeometry& g = scene.cracks()[0];
  // Perimeter of the 0.4 x 0.1 cross-section = 1000 mm.
  EXPECT_NEAR(g.length_mm(), 1000.0, 1.0);
  // Every dense point lies on the slab's surface.
  for (const Vec3& p : g.points) EXPECT_LT((scene.closestSurfacePoint(0, p) - p).norm(), 1e-9);
  // Looking at each face at the crack: appearance says crack; 3 mm away it does not.
  struct Probe { Vec3 o, d; };
  const Probe probes[] = {{Vec3(0.1, 0.0, 1.0), Vec3(0, 0, -1)},   // top
                          {Vec3(0.1, 1.0, 0.5), Vec3(0, -1, 0)},   // +y side
                          {Vec3(0.1, 0.0, 0.2), Vec3(0, 0, 1)},    // bottom
                          {Vec3(0.1, -1.0, 0.5), Vec3(0, 1, 0)}};  // -y side
  for (const auto& pr : probes) {
    auto hit = scene.raycast({pr.o, pr.d});
    ASSERT_TRUE(hit);
    const Appearance a = scene.appearance(*hit);
    EXPECT_TRUE(a.is_crack) << "at " << hit->p_world.transpose();
    EXPECT_EQ(a.crack_id, 0);
    EXPECT_LT(scene.signedDistanceToCrack(hit->p_world, 0), 0.0);
    auto off = scene.raycast({pr.o + Vec3(0.003, 0, 0), pr.d});
    ASSERT_TRUE(off);
    EXPECT_FALSE(scene.appearance(*off).is_crack);
    EXPECT_TRUE(scene.featureNear(*off, 0.004));
    EXPECT_FALSE(scene.featureNear(*off, 0.001));
  }
  // The crack is darker than the concrete next to it.
  auto on = scene.raycast({Vec3(0.1, 0.0, 1.0), Vec3(0, 0, -1)});
  auto off = scene.raycast({Vec3(0.103, 0.0, 1.0), Vec3(0, 0, -1)});
  EXPECT_LT(scene.appearance(*on).albedo_rgb.mean(), 0.5 * scene.appearance(*off).albedo_rgb.mean());
}

TEST(Scene, GridLookupAgreesWithBruteForce) {
  Scene scene(boxSpec());
  // Dense sweep over the top face near the crack: grid lookup == brute-force footprint test.
  int inside = 0;
  for (int i = -40; i <= 40; ++i)
    for (int j = -50; j <= 50; j += 5) {
      const Vec3 o(0.1 + i * 2.5e-5 * 4, j * 0.004, 1.0);
      auto hit = scene.raycast({o, Vec3(0, 0, -1)});
      ASSERT_TRUE(hit);
      const bool brute = scene.signedDistanceToCrack(hit->p_world, 0) <= 0;
      EXPECT_EQ(scene.appearance(*hit).is_crack, brute) << hit->p_world.transpose();
      inside += brute;
    }
  EXPECT_GT(inside, 0);
}

TEST(Scene, MarkerIsYellowAndRetroReflective) {
  Scene scene(boxSpec());
  auto hit = scene.raycast({Vec3(-0.2, 0.0, 1.0), Vec3(0, 0, -1)});
  ASSERT_TRUE(hit);
  const Appearance a = scene.appearance(*hit);
  EXPECT_EQ(a.marking, MarkingKind::kMarker);
  EXPECT_FALSE(a.is_crack);
  EXPECT_GT(a.lidar_reflectivity, 0.9);
  EXPECT_GT(a.albedo_rgb.x(), 0.8);
  EXPECT_LT(a.albedo_rgb.z(), 0.2);
  auto g = scene.raycast({Vec3(0.3, 0.5, 2.0), Vec3(0, 0, -1)});
  EXPECT_FALSE(scene.appearance(*g).is_concrete);
}

TEST(Scene, LidarReflectivityFollowsAlbedoWhenAsked) {
  // With lidar_albedo 1 the reflectivity tracks the albedo's brightness over the grain and stains
  // (correlation near 1) and stays at the material's level on average; the marker keeps its
  // retro-reflective value.
  std::string yaml = kBoxYaml;
  const std::string from = "{name: concrete, type: concrete}";
  const std::string to = "{name: concrete, type: concrete, grain: 0.2, lidar_reflectivity: 0.4, lidar_albedo: 1}";
  yaml.replace(yaml.find(from), from.size(), to);
  Scene follow(std::make_shared<const SceneSpec>(parseSceneSpec(yaml, "unit.yaml")));
  double sa = 0, sr = 0, saa = 0, srr = 0, sar = 0;
  int n = 0;
  for (int i = 0; i < 400; ++i) {
    const Vec3 o(-0.45 + 0.0023 * i, 0.12, 1.0);  // top face, away from the crack and distractors
    const auto h = follow.raycast({o, Vec3(0, 0, -1)});
    ASSERT_TRUE(h);
    const Appearance a = follow.appearance(*h);
    const double l = 0.2126 * a.albedo_rgb.x() + 0.7152 * a.albedo_rgb.y() + 0.0722 * a.albedo_rgb.z();
    sa += l, sr += a.lidar_reflectivity, saa += l * l, srr += a.lidar_reflectivity * a.lidar_reflectivity;
    sar += l * a.lidar_reflectivity;
    ++n;
  }
  const double corr = (sar / n - sa / n * sr / n) /
                      std::sqrt((saa / n - sa * sa / n / n) * (srr / n - sr * sr / n / n));
  EXPECT_GT(corr, 0.99);
  EXPECT_NEAR(sr / n, 0.4, 0.08);
  auto marker = follow.raycast({Vec3(-0.2, 0.0, 1.0), Vec3(0, 0, -1)});
  EXPECT_GT(follow.appearance(*marker).lidar_reflectivity, 0.9);
  // lidar_albedo out of range names the field.
  std::string bad = kBoxYaml;
  bad.replace(bad.find(from), from.size(), "{name: concrete, type: concrete, lidar_albedo: 2}");
  testing::expectSpecErrorNames(std::string(bad), "lidar_albedo");
}

TEST(SceneSpec, PresetsLoadAndDrape) {
  const auto names = presetNames();
  for (const char* want : {"walkway-slab", "block", "demo"})
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  for (const auto& n : names) {
    SCOPED_TRACE(n);
    auto spec = std::make_shared<const SceneSpec>(presetScene(n));
    Scene scene(spec);
    EXPECT_FALSE(scene.cracks().empty());
    for (const auto& g : scene.cracks()) {
      EXPECT_GT(g.points.size(), 10u);
      for (const Vec3& p : g.points) EXPECT_LT((scene.closestSurfacePoint(g.host, p) - p).norm(), 1e-9);
    }
  }
  const SceneSpec slab = presetScene("walkway-slab");
  const int i = slab.primitiveIndex("slab");
  ASSERT_GE(i, 0);
  EXPECT_TRUE(slab.primitives[i].is_object);
  EXPECT_NEAR(slab.primitives[i].size.x(), 1.58, 1e-12);
  EXPECT_NEAR(slab.primitives[i].size.y(), 0.30, 1e-12);
  EXPECT_NEAR(slab.primitives[i].size.z(), 0.08, 1e-12);
  EXPECT_EQ(slab.rig.calibration.camera.width, 4096);
  EXPECT_NEAR(slab.trajectory.duration_s, 120.0, 1e-12);
  // Main cracks wrap the 760 mm perimeter; width range 0.2-1.8 mm.
  Scene scene(std::make_shared<const SceneSpec>(slab));
  double wmin = 1e9, wmax = 0;
  for (int k = 0; k < 4; ++k) {
    EXPECT_GT(scene.cracks()[k].length_mm(), 760.0) << k;
    for (double w : scene.cracks()[k].width_mm) wmin = std::min(wmin, w), wmax = std::max(wmax, w);
  }
  EXPECT_NEAR(wmin, 0.2, 1e-9);
  EXPECT_NEAR(wmax, 1.8, 1e-9);
  EXPECT_THROW(presetScene("no-such-preset"), std::runtime_error);
}

TEST(Simulator, SummaryJson) {
  SimulationSummary s;
  s.scene = "unit";
  s.image_width = 640;
  s.image_height = 480;
  s.files = {"recording.bag"};
  s.total_bytes = 1234;
  const nlohmann::json j = toJson(s);
  EXPECT_EQ(j["scene"], "unit");
  EXPECT_EQ(j["image_size"], nlohmann::json({640, 480}));
  EXPECT_EQ(j["files"], nlohmann::json({"recording.bag"}));
  EXPECT_EQ(j["total_bytes"].get<std::uint64_t>(), 1234u);
  EXPECT_EQ(j.size(), 20u);
}

}  // namespace
}  // namespace crackscan::sim
