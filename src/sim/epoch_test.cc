// Epochs: YAML round trip and errors, crack growth along the surface (over an edge, the rest of the
// line untouched), the drawn default epoch of the demo, the recording variation, the change truth,
// and a small render of epoch 1 that differs from epoch 0 as the change says.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim/epoch.h"
#include "sim/render.h"
#include "sim/scene.h"
#include "sim/scene_spec.h"
#include "sim/scene_spec_testing.h"
#include "sim/scene_writer.h"

namespace crackscan::sim {
namespace {

// A slab 1 m x 0.4 m x 0.1 m (top at z = 0.55); crack A runs along x on the top face and ends
// 10 mm before the +x edge; crack B is a short one in the middle.
const char* kYaml = R"(
name: epochs
materials:
  - {name: concrete, type: concrete}
primitives:
  - {name: slab, type: box, center: [0, 0, 0.5], size: [1.0, 0.4, 0.1], material: concrete, object: true}
cracks:
  - {name: A, host: slab, points: [[0.2, 0.05, 0.55], [0.49, 0.05, 0.55]], width_mm: [0.4, 0.6], depth_mm: 4}
  - {name: B, host: slab, points: [[-0.2, -0.1, 0.55], [-0.05, -0.1, 0.55]], width_mm: 0.3, depth_mm: 3,
     meander_mm: 2, meander_wavelength_mm: 40}
distractors:
  - {name: P0, type: pen, host: slab, points: [[-0.3, 0.1, 0.55], [-0.2, 0.15, 0.55]]}
epochs:
  - epoch: 1
    cracks:
      - {crack: A, width_add_mm: 0.2, extend_end_mm: 30}
      - {crack: B, width_scale: 1.5, extend_start_mm: 12.5}
    new_cracks:
      - {name: N1, host: slab, points: [[0.0, 0.12, 0.55], [0.1, 0.12, 0.55]], width_mm: [0.3, 0.4]}
    new_distractors:
      - {name: P1, type: pen, host: slab, points: [[0.0, -0.15, 0.55], [0.1, -0.15, 0.55]], width_mm: 0.7}
  - epoch: 2
    removed_cracks: [B]
    removed_distractors: [P0]
    cracks:
      - {crack: N1, extend_start_mm: 5}
)";

SceneSpec spec() { return parseSceneSpec(kYaml, "epochs.yaml"); }

TEST(EpochSpec, ParsesAndRoundTripsThroughYaml) {
  const SceneSpec s = spec();
  ASSERT_EQ(s.epochs.size(), 2u);
  ASSERT_EQ(s.epochs[0].cracks.size(), 2u);
  EXPECT_EQ(s.epochs[0].cracks[0].crack, "A");
  EXPECT_DOUBLE_EQ(s.epochs[0].cracks[0].width_add_mm, 0.2);
  EXPECT_DOUBLE_EQ(s.epochs[0].cracks[1].width_scale, 1.5);
  EXPECT_DOUBLE_EQ(s.epochs[0].cracks[1].extend_start_mm, 12.5);
  ASSERT_EQ(s.epochs[0].new_cracks.size(), 1u);
  EXPECT_EQ(s.epochs[0].new_cracks[0].name, "N1");
  ASSERT_EQ(s.epochs[0].new_distractors.size(), 1u);
  EXPECT_EQ(s.epochs[1].removed_cracks, std::vector<std::string>{"B"});
  EXPECT_EQ(s.epochs[1].removed_distractors, std::vector<std::string>{"P0"});
  const std::string yaml = sceneSpecToYaml(s);
  const SceneSpec r = parseSceneSpec(yaml, "copy.yaml");
  EXPECT_EQ(sceneSpecToYaml(r), yaml);  // every field written: same text = same fields
  ASSERT_EQ(r.epochs.size(), 2u);
  EXPECT_DOUBLE_EQ(r.epochs[0].cracks[1].extend_start_mm, 12.5);
  EXPECT_EQ(r.epochs[0].new_distractors[0].name, "P1");
  // A scene at an epoch (cracks with extend_* keys) round-trips as well.
  const SceneSpec at2 = sceneAtEpoch(s, 2, 7);
  const std::string yaml2 = sceneSpecToYaml(at2);
  EXPECT_NE(yaml2.find("extend_end_mm: 30"), std::string::npos);
  EXPECT_EQ(sceneSpecToYaml(parseSceneSpec(yaml2, "at2.yaml")), yaml2);
}

TEST(EpochSpec, DrawnEpochRoundTripsThroughYaml) {
  SceneSpec s = presetScene("demo");
  s.epochs = {defaultEpoch(s, 1)};
  const std::string yaml = sceneSpecToYaml(s);
  EXPECT_EQ(sceneSpecToYaml(parseSceneSpec(yaml, "demo-epochs.yaml")), yaml);
}


TEST(EpochSpec, ErrorsNameTheField) {
  const std::string base = R"(
materials: [{name: c}]
primitives: [{name: slab, type: box, size: [1, 1, 0.1], material: c}]
cracks: [{name: A, host: slab, points: [[0, 0, 0.05], [0.1, 0, 0.05]], width_mm: 0.3}]
)";
  testing::expectSpecErrorNames(base + "epochs: [{epoch: 1, cracks: [{crack: Z}]}]\n", "epochs[0].cracks[0].crack");
  testing::expectSpecErrorNames(base + "epochs: [{epoch: 2}]\n", "epochs[0].epoch");
  testing::expectSpecErrorNames(base + "epochs: [{epoch: 1, cracks: [{crack: A, width_scale: 0}]}]\n", "epochs[0].cracks[0].width_scale");
  testing::expectSpecErrorNames(base + "epochs: [{epoch: 1, removed_cracks: [A]}, {epoch: 2, cracks: [{crack: A}]}]\n",
              "epochs[1].cracks[0].crack");
  testing::expectSpecErrorNames(base + "epochs: [{epoch: 1, colour: 3}]\n", "epochs[0].colour");
  testing::expectSpecErrorNames(base + "epochs: [{epoch: 1, removed_distractors: [X]}]\n", "epochs[0].removed_distractors[0]");
}

TEST(Epoch, GrowthFollowsTheSurfaceOverTheEdgeAndKeepsTheRest) {
  const SceneSpec s0 = spec();
  const SceneSpec s1 = sceneAtEpoch(s0, 1, 1);
  const Scene a(std::make_shared<const SceneSpec>(sceneAtEpoch(s0, 0, 1)));
  const Scene b(std::make_shared<const SceneSpec>(s1));
  const CrackGeometry& A0 = a.cracks()[0];
  const CrackGeometry& A1 = b.cracks()[0];
  // 10 mm to the edge on the top face, then 20 mm down the +x face.
  EXPECT_NEAR(A1.extension_end_mm, 30.0, 0.5);
  EXPECT_NEAR(A1.length_mm() - A0.length_mm(), 30.0, 0.5);
  EXPECT_NEAR(A1.points.back().x(), 0.5, 1e-9);
  EXPECT_NEAR(A1.points.back().z(), 0.55 - 0.020, 1.5e-3);
  EXPECT_NEAR(A1.normals.back().x(), 1.0, 1e-9);
  EXPECT_NEAR(A1.width_mm.back(), 0.6 + 0.2, 1e-12);
  // The epoch-0 part is the same line (no start growth: same points), widened by 0.2 mm.
  for (std::size_t i = 0; i < A0.points.size(); ++i) {
    ASSERT_LT((A1.points[i] - A0.points[i]).norm(), 1e-12) << i;
    ASSERT_NEAR(A1.width_mm[i], A0.width_mm[i] + 0.2, 1e-12) << i;
  }
  // B grows at its start; its meander is anchored, so the old part keeps its points too.
  const CrackGeometry& B0 = a.cracks()[1];
  const CrackGeometry& B1 = b.cracks()[1];
  EXPECT_NEAR(B1.extension_start_mm, 12.5, 0.5);
  const std::size_t off = B1.points.size() - B0.points.size();
  EXPECT_GT(off, 10u);
  for (std::size_t i = 0; i < B0.points.size(); ++i) {
    ASSERT_LT((B1.points[off + i] - B0.points[i]).norm(), 1e-12) << i;
    ASSERT_NEAR(B1.width_mm[off + i], 1.5 * B0.width_mm[i], 1e-12);
    ASSERT_NEAR(B1.depth_mm[off + i] / B1.width_mm[off + i], B0.depth_mm[i] / B0.width_mm[i], 1e-9);
  }
  EXPECT_NEAR(B1.arc_mm[off], B1.extension_start_mm, 1e-9);
  ASSERT_EQ(b.cracks().size(), 3u);
  EXPECT_EQ(b.cracks()[2].name, "N1");
}

TEST(Epoch, EpochZeroIsTheSceneAsWritten) {
  const SceneSpec s = presetScene("demo");
  const SceneSpec s0 = sceneAtEpoch(s, 0, 5);
  EXPECT_EQ(sceneSpecToYaml(s0), sceneSpecToYaml(s));
  EXPECT_EQ(epochSensorSeed(5, 0), 5u);
  EXPECT_NE(epochSensorSeed(5, 1), 5u);
  EXPECT_NE(epochSensorSeed(5, 1), epochSensorSeed(5, 2));
}

TEST(Epoch, DefaultEpochOfTheDemo) {
  const SceneSpec s = presetScene("demo");
  const EpochSpec e = defaultEpoch(s, 1);
  const EpochOptions o;
  // Three cracks: one stays unchanged, the others widen by 0.05-0.3 mm and grow 10-50 mm per end.
  ASSERT_EQ(e.cracks.size(), 2u);
  for (const auto& c : e.cracks) {
    EXPECT_GE(c.width_add_mm, o.width_add_min_mm);
    EXPECT_LE(c.width_add_mm, o.width_add_max_mm);
    EXPECT_DOUBLE_EQ(c.width_scale, 1.0);
    for (double x : {c.extend_start_mm, c.extend_end_mm}) {
      EXPECT_GE(x, o.extend_min_mm);
      EXPECT_LE(x, o.extend_max_mm);
    }
  }
  ASSERT_EQ(e.new_cracks.size(), 2u);
  ASSERT_EQ(e.new_distractors.size(), 1u);
  EXPECT_EQ(e.new_distractors[0].type, DistractorType::kPen);
  // The same draw for any sensor seed; another epoch draws another change.
  EXPECT_EQ(sceneSpecToYaml(sceneAtEpoch(s, 1, 1)).find("E1-N1") != std::string::npos, true);
  const SceneSpec a = sceneAtEpoch(s, 1, 1), b = sceneAtEpoch(s, 1, 2);
  ASSERT_EQ(a.cracks.size(), 5u);
  for (std::size_t i = 0; i < a.cracks.size(); ++i) {
    EXPECT_EQ(a.cracks[i].points, b.cracks[i].points);
    EXPECT_EQ(a.cracks[i].width_mm, b.cracks[i].width_mm);
  }
  // ...but another recording: path and light.
  EXPECT_NE(a.trajectory.center, b.trajectory.center);
  EXPECT_NE(a.light.direction, b.light.direction);
  EXPECT_LE((a.trajectory.center - s.trajectory.center).cwiseAbs().maxCoeff(), o.path_offset_m);
  // New cracks keep clear of the old ones and of each other, and lie on the member.
  const Scene scene(std::make_shared<const SceneSpec>(a));
  for (std::size_t i = 3; i < 5; ++i) {
    const CrackGeometry& g = scene.cracks()[i];
    EXPECT_GE(g.length_mm(), 0.9 * o.new_length_min_mm);
    EXPECT_TRUE(a.primitives[g.host].is_object);
    for (std::size_t j = 0; j < 3; ++j)
      for (std::size_t k = 0; k < g.points.size(); k += 5)
        EXPECT_GT(scene.signedDistanceToCrack(g.points[k], static_cast<int>(j)), 0.01) << i << " " << j;
  }
}

TEST(Epoch, ChangeTruthListsEveryCrackAndLookAlike) {
  const SceneSpec s = spec();
  std::vector<EpochSpec> applied;
  const SceneSpec s2 = sceneAtEpoch(s, 2, 3, {}, &applied);
  ASSERT_EQ(applied.size(), 2u);
  const auto j = changeTruthJson(s, s2, 2, 3, applied);
  std::map<std::string, nlohmann::json> c;
  for (const auto& k : j["cracks"]) c[k["name"].get<std::string>()] = k;
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c["A"]["status"], "grown");
  EXPECT_NEAR(c["A"]["width_add_mm"].get<double>(), 0.2, 1e-12);
  EXPECT_NEAR(c["A"]["extension_end_mm"].get<double>(), 30.0, 0.5);
  EXPECT_NEAR(c["A"]["extension_start_mm"].get<double>(), 0.0, 1e-12);
  EXPECT_EQ(c["B"]["status"], "removed");
  EXPECT_EQ(c["N1"]["status"], "new");
  EXPECT_NEAR(c["N1"]["extension_start_mm"].get<double>(), 5.0, 0.5);
  std::map<std::string, std::string> d;
  for (const auto& k : j["distractors"]) d[k["name"].get<std::string>()] = k["status"].get<std::string>();
  EXPECT_EQ(d["P0"], "removed");
  EXPECT_EQ(d["P1"], "new");
}

TEST(Epoch, SmallRenderDiffersAsSpecified) {
  // Camera 0.25 m above the end of crack A looking down: epoch 1 shows a wider crack (more mask
  // pixels per length) that reaches the edge.
  const SceneSpec s = spec();
  const SceneSpec s0 = sceneAtEpoch(s, 0, 1), s1 = sceneAtEpoch(s, 1, 1);
  const Scene a(std::make_shared<const SceneSpec>(s0)), b(std::make_shared<const SceneSpec>(s1));
  Mat3 R;
  R.col(0) = Vec3(1, 0, 0);
  R.col(1) = Vec3(0, -1, 0);
  R.col(2) = Vec3(0, 0, -1);
  const Pose T = makePose(R, Vec3(0.42, 0.05, 0.80));
  const CameraModel cam = s.rig.calibration.camera.scaled(0.1);
  const RenderedImage ia = Renderer(a, cam, s0.rig, s0.light).render({T}, 1);
  const RenderedImage ib = Renderer(b, cam, s1.rig, s1.light).render({T}, 1);
  // Columns of the image over x in [0.3, 0.48] (old part): mask coverage grows with the width.
  double cov_a = 0, cov_b = 0, beyond_a = 0, beyond_b = 0;
  const Renderer ra(a, cam, s0.rig, s0.light);
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const Vec3 d = R * ra.rayCamera(u + 0.5, v + 0.5);
      const double t = (0.55 - 0.80) / d.z();
      const double x = 0.42 + t * d.x();
      const double ca = ia.crack_coverage.at<std::uint8_t>(v, u) / 255.0, cb = ib.crack_coverage.at<std::uint8_t>(v, u) / 255.0;
      if (x > 0.30 && x < 0.48) {
        cov_a += ca;
        cov_b += cb;
      }
      if (x > 0.4925 && x < 0.4995) {
        beyond_a += ca;
        beyond_b += cb;
      }
    }
  ASSERT_GT(cov_a, 0);
  // Old part: width 0.52-0.59 mm at epoch 0 (x 0.3-0.48), +0.2 mm at epoch 1: about +36 %.
  EXPECT_NEAR(cov_b / cov_a, (0.555 + 0.2) / 0.555, 0.12);
  EXPECT_NEAR(beyond_a, 0.0, 1e-9);  // nothing past the old tip at epoch 0
  EXPECT_GT(beyond_b, 0.3);          // the grown part reaches the edge
}

TEST(Epoch, NewLinesAreSeenFromThePath) {
  // The walkway's cracks run round all four faces; the path never sees the bottom face (z = 0.52)
  // within 70 deg, so no new crack or pen line may be placed there.
  const SceneSpec s = presetScene("walkway-slab");
  const EpochSpec e = defaultEpoch(s, 1);
  ASSERT_EQ(e.new_cracks.size(), 2u);
  ASSERT_EQ(e.new_distractors.size(), 1u);
  for (const auto& k : e.new_cracks)
    for (const Vec3& p : k.points) EXPECT_GT(p.z(), 0.525) << k.name;
  for (const Vec3& p : e.new_distractors[0].points) EXPECT_GT(p.z(), 0.525);
}

}  // namespace
}  // namespace crackscan::sim
