// Random inspection scenes: determinism, validity, the writer's round trip, the seed split, what
// the camera sees along the path, the golden family scenes, and cylinders seen from inside.
#include <gtest/gtest.h>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>

#include "sim/motion.h"
#include "sim/paths.h"
#include "sim/random_scene.h"
#include "sim/scene.h"
#include "sim/scene_spec.h"
#include "sim/scene_writer.h"

namespace crackscan::sim {
namespace {

namespace fs = std::filesystem;

std::string sourceDir() {
  if (const char* e = std::getenv("CRACKSCAN_TEST_SOURCE_DIR"); e && *e) return e;
  return CRACKSCAN_TEST_SOURCE_DIR;
}

/// Camera poses along the true path: every `dt` seconds.
std::vector<Pose> cameraPoses(const SceneSpec& s, double dt) {
  const BodyTrajectory traj(s.trajectory, 1, s.rig.calibration.T_imu_camera());
  std::vector<Pose> out;
  for (double t = 0; t <= traj.duration(); t += dt) out.push_back(traj.T_world_camera(t));
  return out;
}

/// Fraction of the poses whose optical axis hits an `object: true` primitive.
double objectHitFraction(const Scene& scene, const std::vector<Pose>& poses) {
  int hits = 0;
  for (const Pose& T : poses) {
    const Ray ray{T.translation(), T.linear().col(2)};
    const auto hit = scene.raycast(ray);
    if (hit && scene.spec().primitives[hit->primitive].is_object) ++hits;
  }
  return poses.empty() ? 0.0 : static_cast<double>(hits) / poses.size();
}

/// Cracks with a max width >= min_width_mm of which some point is in the image, in front of the
/// camera and not hidden (the ray to it hits it) from at least one pose.
int visibleCracks(const Scene& scene, const std::vector<Pose>& poses, double min_width_mm) {
  const CameraModel& cam = scene.rig().calibration.camera;
  int seen = 0;
  for (const auto& g : scene.cracks()) {
    if (*std::max_element(g.width_mm.begin(), g.width_mm.end()) < min_width_mm) continue;
    bool visible = false;
    for (std::size_t k = 0; k < poses.size() && !visible; ++k) {
      const Pose T_camera_world = poses[k].inverse();
      for (std::size_t i = 0; i < g.points.size() && !visible; i += 15) {
        const Vec3 p_c = T_camera_world * g.points[i];
        if (p_c.z() < 0.2) continue;
        const double u = cam.fx * p_c.x() / p_c.z() + cam.cx, v = cam.fy * p_c.y() / p_c.z() + cam.cy;
        if (u < 0 || v < 0 || u >= cam.width || v >= cam.height) continue;
        const Vec3 o = poses[k].translation();
        const auto hit = scene.raycast(Ray{o, (g.points[i] - o).normalized()});
        visible = hit && (hit->p_world - g.points[i]).norm() < 2e-3;
      }
    }
    if (visible) ++seen;
  }
  return seen;
}

TEST(RandomScene, SameSeedSameYaml) {
  for (std::uint64_t seed : {0, 1, 2, 3, 4, 5, 1234}) {
    EXPECT_EQ(sceneSpecToYaml(randomScene(seed)), sceneSpecToYaml(randomScene(seed))) << seed;
    RandomSceneOptions full;
    full.reduced = false;
    EXPECT_EQ(sceneSpecToYaml(randomScene(seed, full)), sceneSpecToYaml(randomScene(seed, full))) << seed;
  }
  EXPECT_NE(sceneSpecToYaml(randomScene(0)), sceneSpecToYaml(randomScene(6)));  // same type, other scene
}

TEST(RandomScene, SeedsZeroToFiftyNineAreValid) {
  for (std::uint64_t seed = 0; seed < 60; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SceneSpec s = randomScene(seed);
    ASSERT_NO_THROW(s.check());
    EXPECT_EQ(s.name, "random-" + toString(memberTypeForSeed(seed)) + "-" + std::to_string(seed));
    ASSERT_NO_THROW(Scene(std::make_shared<const SceneSpec>(s)));
    ASSERT_NO_THROW(BodyTrajectory(s.trajectory, 1, s.rig.calibration.T_imu_camera()));
    // Reduced recording: 20-40 s, 1-2 Hz, a pixel on the member at most about 0.25 mm.
    EXPECT_GE(s.trajectory.duration_s, 20.0);
    EXPECT_LE(s.trajectory.duration_s, 40.5);
    EXPECT_GE(s.rig.camera_rate_hz, 1.0);
    EXPECT_LE(s.rig.camera_rate_hz, 2.0);
    EXPECT_LE(s.rig.image_scale, 1.0);  // 1 only for a far stand-off
    int objects = 0, wide = 0, hairline = 0;
    for (const auto& p : s.primitives) objects += p.is_object;
    for (const auto& k : s.cracks) {
      const double w = *std::max_element(k.width_mm.begin(), k.width_mm.end());
      for (double x : k.width_mm) {
        EXPECT_GE(x, 0.05);
        EXPECT_LE(x, 3.0);
      }
      wide += w >= 0.3;
      hairline += w < 0.2;
    }
    EXPECT_GE(objects, 1);
    EXPECT_GE(wide, 2);
    EXPECT_GE(hairline, 1);
    EXPECT_FALSE(s.distractors.empty());
    for (const auto& w : s.trajectory.waypoints) {
      // Stand-off 0.35-1.5 m (a little slack for the waver).
      const double d = (w.look_at - w.position).norm();
      EXPECT_GE(d, 0.3);
      EXPECT_LE(d, 1.6);
    }
  }
}

TEST(RandomScene, FullModeIsTheSameSceneLonger) {
  RandomSceneOptions full;
  full.reduced = false;
  for (std::uint64_t seed : {0, 1, 2, 3, 4, 5}) {
    const SceneSpec r = randomScene(seed), f = randomScene(seed, full);
    EXPECT_EQ(r.primitives.size(), f.primitives.size());
    EXPECT_EQ(r.cracks.size(), f.cracks.size());
    EXPECT_EQ(r.cracks.front().points, f.cracks.front().points);
    EXPECT_GT(f.trajectory.duration_s, 1.5 * r.trajectory.duration_s);
    EXPECT_EQ(f.rig.image_scale, 1.0);
    EXPECT_EQ(f.rig.camera_rate_hz, 5.0);
  }
}

TEST(RandomScene, WriterRoundTrip) {
  for (std::uint64_t seed : {0, 1, 2, 3, 4, 5, 17, 1001}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SceneSpec s = randomScene(seed);
    const std::string yaml = sceneSpecToYaml(s);
    const SceneSpec r = parseSceneSpec(yaml, "roundtrip.yaml");
    EXPECT_EQ(sceneSpecToYaml(r), yaml);  // every field is written, so equal text = equal fields
    ASSERT_EQ(r.primitives.size(), s.primitives.size());
    for (std::size_t i = 0; i < s.primitives.size(); ++i) {
      EXPECT_TRUE(r.primitives[i].T_world_local.matrix() == s.primitives[i].T_world_local.matrix()) << i;
      EXPECT_EQ(r.primitives[i].inside, s.primitives[i].inside);
      EXPECT_EQ(r.primitives[i].is_object, s.primitives[i].is_object);
    }
    ASSERT_EQ(r.cracks.size(), s.cracks.size());
    for (std::size_t i = 0; i < s.cracks.size(); ++i) {
      EXPECT_EQ(r.cracks[i].points, s.cracks[i].points);
      EXPECT_EQ(r.cracks[i].width_mm, s.cracks[i].width_mm);
      EXPECT_EQ(r.cracks[i].depth_mm, s.cracks[i].depth_mm);
    }
    ASSERT_EQ(r.trajectory.waypoints.size(), s.trajectory.waypoints.size());
    for (std::size_t i = 0; i < s.trajectory.waypoints.size(); ++i) {
      EXPECT_EQ(r.trajectory.waypoints[i].time_s, s.trajectory.waypoints[i].time_s);
      EXPECT_EQ(r.trajectory.waypoints[i].position, s.trajectory.waypoints[i].position);
      EXPECT_EQ(r.trajectory.waypoints[i].look_at, s.trajectory.waypoints[i].look_at);
    }
    EXPECT_EQ(r.light.direction, s.light.direction);
    EXPECT_EQ(r.light.exposure, s.light.exposure);
    EXPECT_EQ(r.rig.image_scale, s.rig.image_scale);
    EXPECT_EQ(r.geometry_seed, s.geometry_seed);
    EXPECT_EQ(r.materials.size(), s.materials.size());
    EXPECT_EQ(r.distractors.size(), s.distractors.size());
  }
}

TEST(SceneWriter, PresetsRoundTripAndFileIsAtomic) {
  const SceneSpec demo = presetScene("demo");
  const std::string yaml = sceneSpecToYaml(demo);
  EXPECT_EQ(sceneSpecToYaml(parseSceneSpec(yaml, "demo-copy.yaml")), yaml);
  const fs::path dir = fs::temp_directory_path() / ("crackscan-writer-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  saveSceneSpec(demo, (dir / "demo.yaml").string());
  EXPECT_EQ(sceneSpecToYaml(loadSceneSpec((dir / "demo.yaml").string())), yaml);
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1u);  // no temporary left behind
  fs::remove_all(dir);
}

TEST(SceneWriter, RefusesWhatAFileCannotHold) {
  SceneSpec s = randomScene(0);
  s.rig.calibration.camera.fx += 1;
  try {
    sceneSpecToYaml(s);
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rig.calibration"), std::string::npos) << e.what();
  }
  EXPECT_THROW(saveSceneSpec(s, "/nonexistent-dir/x.yaml"), std::runtime_error);
}

TEST(SceneWriter, RpyRoundTrip) {
  for (const Vec3& rpy : {Vec3(0, 0, 37.4), Vec3(90, 0, 127.4), Vec3(10, -20, 30), Vec3(-170, 45, -100)}) {
    const Mat3 R = rotationFromRpyDeg(rpy);
    EXPECT_LT((rotationFromRpyDeg(rpyDegFromRotation(R)) - R).norm(), 1e-12) << rpy.transpose();
  }
  const Mat3 lock = rotationFromRpyDeg(Vec3(0, 90, 30));
  EXPECT_LT((rotationFromRpyDeg(rpyDegFromRotation(lock)) - lock).norm(), 1e-9);
}

TEST(RandomScene, EvaluationSeedsHoldEveryMemberType) {
  EXPECT_FALSE(isEvaluationSeed(0));
  EXPECT_FALSE(isEvaluationSeed(999));
  EXPECT_TRUE(isEvaluationSeed(kFirstEvaluationSeed));
  std::map<MemberType, int> count;
  for (std::uint64_t seed = 1000; seed < 1020; ++seed) ++count[memberTypeForSeed(seed)];
  for (MemberType t : allMemberTypes()) EXPECT_GE(count[t], 3) << toString(t);
  for (std::uint64_t seed = 1000; seed < 1006; ++seed)
    EXPECT_EQ(randomScene(seed).name.find("random-" + toString(memberTypeForSeed(seed))), 0u);
}

TEST(RandomScene, MemberTypeNamesAndOptions) {
  for (MemberType t : allMemberTypes()) EXPECT_EQ(parseMemberType(toString(t)), t);
  try {
    parseMemberType("bridge");
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'bridge'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("girder-web"), std::string::npos);
  }
  RandomSceneOptions o;
  o.member = MemberType::kTunnel;
  EXPECT_EQ(randomScene(0, o).name, "random-tunnel-0");
  o.max_mm_per_px = 0;
  try {
    randomScene(0, o);
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_mm_per_px"), std::string::npos);
  }
}

TEST(RandomScene, CameraOnThePathSeesTheMemberAndWideCracks) {
  for (std::uint64_t seed = 0; seed < 60; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed) + " " + toString(memberTypeForSeed(seed)));
    const auto spec = std::make_shared<const SceneSpec>(randomScene(seed));
    const Scene scene(spec);
    const auto poses = cameraPoses(*spec, 0.5);
    EXPECT_GE(objectHitFraction(scene, poses), 0.9);
    EXPECT_GE(visibleCracks(scene, poses, 0.3), 2);
  }
}

TEST(RandomScene, LidarSeesTheMemberBeyondItsMinimumRange) {
  for (std::uint64_t seed = 0; seed < 24; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed) + " " + toString(memberTypeForSeed(seed)));
    const auto spec = std::make_shared<const SceneSpec>(randomScene(seed));
    const Scene scene(spec);
    const RigSpec& rig = spec->rig;
    const BodyTrajectory traj(spec->trajectory, 1, rig.calibration.T_imu_camera());
    for (double t : {0.0, 0.5 * traj.duration(), traj.duration()}) {
      const Pose T_world_lidar = traj.T_world_imu(t) * rig.calibration.T_imu_lidar;
      int on_member = 0;
      for (int column = 0; column < lidarColumns(rig); column += 4)
        for (int channel = 0; channel < rig.lidar_channels; ++channel) {
          const Ray ray{T_world_lidar.translation(), T_world_lidar.linear() * lidarBeamDirection(rig, column, channel)};
          const auto hit = scene.raycast(ray, rig.lidar_min_range_m, rig.lidar_max_range_m);
          if (hit && spec->primitives[hit->primitive].is_object) ++on_member;
        }
      EXPECT_GE(on_member, 300) << "t " << t;  // of 16000 beams: the member is well covered
    }
  }
}

TEST(RandomScene, PathKeepsTheHandheldLimits) {
  for (std::uint64_t seed = 0; seed < 12; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed) + " " + toString(memberTypeForSeed(seed)));
    const SceneSpec s = randomScene(seed);
    const BodyTrajectory traj(s.trajectory, 1, s.rig.calibration.T_imu_camera());
    const PathStats stats = measurePath(traj, 0.01);
    // The limits hold for the hand's path; tremor adds up to amplitude * 2 pi * 2.5 Hz.
    const double tremor_rate = 2 * M_PI * BodyTrajectoryOptions{}.tremor_max_hz;
    EXPECT_LE(stats.max_speed_m_s, 0.5 + tremor_rate * s.trajectory.tremor_amplitude_m);
    EXPECT_LE(stats.max_turn_deg_s, 45.0 + tremor_rate * s.trajectory.tremor_amplitude_deg);
  }
}

TEST(RandomScene, GoldenFamilyScenesLoadAndAreSeen) {
  for (MemberType t : allMemberTypes()) {
    const std::string path = sourceDir() + "/configs/scenes/family/" + toString(t) + ".yaml";
    SCOPED_TRACE(path);
    ASSERT_TRUE(fs::exists(path));
    const auto spec = std::make_shared<const SceneSpec>(loadSceneSpec(path));
    ASSERT_NO_THROW(spec->check());
    const Scene scene(spec);
    EXPECT_GE(objectHitFraction(scene, cameraPoses(*spec, 1.0)), 0.9);
  }
}

// Cylinder seen from inside (tunnel lining): the visible side faces the axis, the caps are open.
SceneSpec tubeScene(bool inside) {
  SceneSpec s;
  MaterialSpec m;
  m.name = "c";
  s.materials.push_back(m);
  PrimitiveSpec p;
  p.name = "tube";
  p.type = PrimitiveType::kCylinder;
  p.radius = 2.0;
  p.height = 10.0;
  p.inside = inside;
  p.T_world_local = makePose(rotationFromRpyDeg(Vec3(90, 0, 90)), Vec3(0, 0, 1.0));  // axis along world x
  s.primitives.push_back(p);
  CrackSpec k;
  k.name = "ring";
  k.host = 0;
  for (int i = 0; i <= 8; ++i) {
    const double a = -0.4 + 0.1 * i;
    k.points.push_back(Vec3(0.5, 1.9 * std::cos(a), 1.0 + 1.9 * std::sin(a)));
  }
  k.width_mm.assign(k.points.size(), 1.0);
  k.depth_mm.assign(k.points.size(), 5.0);
  s.cracks.push_back(k);
  return s;
}

TEST(SceneInside, RayFromInsideHitsTheLiningWithTheNormalTowardsTheAxis) {
  const Scene scene(std::make_shared<const SceneSpec>(tubeScene(true)));
  const auto hit = scene.raycast(Ray{Vec3(0.5, 0, 1.0), Vec3::UnitY()});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 2.0, 1e-9);
  EXPECT_NEAR(hit->n_world.y(), -1.0, 1e-9);  // towards the axis, i.e. back at the camera
  EXPECT_EQ(hit->face, 0);
  // Open ends: a ray along the axis leaves the tube.
  EXPECT_FALSE(scene.raycast(Ray{Vec3(0, 0, 1.0), Vec3::UnitX()}));
  // Near an end the closest surface point is still on the lining, not on a cap.
  int face = -1;
  const Vec3 q = scene.closestSurfacePoint(0, Vec3(4.9, 0.2, 1.0), &face);
  EXPECT_EQ(face, 0);
  EXPECT_NEAR(std::hypot(q.y(), q.z() - 1.0), 2.0, 1e-9);
  // The crack drapes onto the inner surface with normals towards the axis, and shows there.
  const auto& g = scene.cracks().at(0);
  ASSERT_GT(g.points.size(), 100u);
  for (std::size_t i = 0; i < g.points.size(); i += 50) {
    const Vec3 radial = Vec3(0, g.points[i].y(), g.points[i].z() - 1.0).normalized();
    EXPECT_LT(g.normals[i].dot(radial), -0.99);
  }
  const Vec3 mid = g.points[g.points.size() / 2];
  const Vec3 o(0.5, 0, 1.0);
  const auto on_crack = scene.raycast(Ray{o, (mid - o).normalized()});
  ASSERT_TRUE(on_crack);
  EXPECT_TRUE(scene.appearance(*on_crack).is_crack);
}

TEST(SceneInside, DefaultCylinderIsUnchanged) {
  const Scene scene(std::make_shared<const SceneSpec>(tubeScene(false)));
  const auto hit = scene.raycast(Ray{Vec3(0.5, 0, 1.0), Vec3::UnitY()});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->n_world.y(), 1.0, 1e-9);  // outward
  const auto cap = scene.raycast(Ray{Vec3(0, 0, 1.0), Vec3::UnitX()});
  ASSERT_TRUE(cap);
  EXPECT_NEAR(cap->t, 5.0, 1e-9);
  EXPECT_EQ(cap->face, 1);
}

TEST(SceneInside, YamlFlagOnlyForCylinders) {
  const std::string base = "materials: [{name: c}]\nprimitives:\n";
  const SceneSpec s = parseSceneSpec(base + "  - {name: t, type: cylinder, radius: 2, height: 5, material: c, inside: true}\n",
                                     "inside.yaml");
  EXPECT_TRUE(s.primitives[0].inside);
  try {
    parseSceneSpec(base + "  - {name: b, type: box, size: [1, 1, 1], material: c, inside: true}\n", "bad.yaml");
    FAIL() << "expected a throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("primitives[0].inside"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace crackscan::sim
