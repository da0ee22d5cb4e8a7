#include "fusion/visibility.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "fusion/normals.h"
#include "fusion/test_scene.h"

namespace crackscan::fusion {
namespace {

using testing::TestScene;

struct Agreement {
  double hpr = 0, zbuf = 0, mutual = 0;  // accuracy against the ray-cast truth, and between the two
  std::size_t hidden = 0, n = 0;
  double hpr_hidden_recall = 0, zbuf_hidden_recall = 0;  // truly hidden points found hidden
};

Agreement compare(const TestScene& scene, const Pose& T_world_camera, const CameraModel& cam, double spacing) {
  const auto pts = scene.samplePoints(spacing);
  FusionOptions o;
  const FrustumPoints fp = frustumCull(pts, T_world_camera, cam, o);
  std::vector<Eigen::Vector3f> nc(fp.index.size());
  for (std::size_t k = 0; k < fp.index.size(); ++k)
    nc[k] = T_world_camera.linear().transpose().cast<float>() * scene.normalAt(pts[fp.index[k]].cast<double>()).cast<float>();
  o.zbuffer_scale = autoZBufferScale(fp.p_camera, cam, spacing, o.zbuffer_cells_per_spacing);
  const VisibilityResult h = hiddenPointRemoval(fp.p_camera, o.hpr_gamma);
  const VisibilityResult z = zbufferVisibility(fp.p_camera, fp.pixel, cam, o, &nc);
  EXPECT_TRUE(h.ok) << h.error;
  Agreement a;
  a.n = fp.index.size();
  std::size_t ok_h = 0, ok_z = 0, same = 0, hid_h = 0, hid_z = 0;
  for (std::size_t k = 0; k < fp.index.size(); ++k) {
    const bool truth = scene.visibleFrom(T_world_camera.translation(), pts[fp.index[k]].cast<double>());
    ok_h += (h.visible[k] != 0) == truth;
    ok_z += (z.visible[k] != 0) == truth;
    same += h.visible[k] == z.visible[k];
    if (!truth) {
      ++a.hidden;
      hid_h += h.visible[k] == 0;
      hid_z += z.visible[k] == 0;
    }
  }
  a.hpr = static_cast<double>(ok_h) / a.n;
  a.zbuf = static_cast<double>(ok_z) / a.n;
  a.mutual = static_cast<double>(same) / a.n;
  a.hpr_hidden_recall = a.hidden ? static_cast<double>(hid_h) / a.hidden : 1.0;
  a.zbuf_hidden_recall = a.hidden ? static_cast<double>(hid_z) / a.hidden : 1.0;
  std::printf("points %zu hidden %zu | accuracy HPR %.4f z-buffer %.4f agree %.4f | hidden found HPR %.4f z-buffer %.4f\n",
              a.n, a.hidden, a.hpr, a.zbuf, a.mutual, a.hpr_hidden_recall, a.zbuf_hidden_recall);
  return a;
}

TEST(Visibility, FrustumUsesTheDistortedProjection) {
  const CameraModel cam = testing::smallCamera();
  const Pose T = testing::lookAt({0.1, -0.05, 0.6}, {0, 0, 0});
  TestScene scene;
  const auto pts = scene.samplePoints(0.01);
  FusionOptions o;
  const FrustumPoints fp = frustumCull(pts, T, cam, o);
  ASSERT_GT(fp.index.size(), 1000u);
  const Pose Tcw = T.inverse();
  double max_err = 0;
  for (std::size_t k = 0; k < fp.index.size(); ++k) {
    const auto uv = cam.project(Tcw * pts[fp.index[k]].cast<double>());
    ASSERT_TRUE(uv);
    max_err = std::max(max_err, (*uv - fp.pixel[k].cast<double>()).norm());
    EXPECT_TRUE(cam.inImage(*uv));
  }
  EXPECT_LT(max_err, 1e-3);
  // And nothing inside the image was dropped.
  std::size_t expected = 0;
  for (const auto& p : pts) {
    const Vec3 pc = Tcw * p.cast<double>();
    if (pc.z() < o.min_depth_m) continue;
    const auto uv = cam.project(pc);
    if (uv && cam.inImage(*uv, o.image_border_px)) ++expected;
  }
  EXPECT_EQ(expected, fp.index.size());
}

TEST(Visibility, HprAndZBufferAgreeBehindAWall) {
  testing::TestSceneOptions so;
  so.box_lo = {-0.15, -0.02, 0.0};  // a wall 2 cm thick, 20 cm high
  so.box_hi = {0.15, 0.02, 0.2};
  const TestScene scene(so);
  const CameraModel cam = testing::smallCamera(400, 300, 300);
  const Pose T = testing::lookAt({0.0, -0.45, 0.45}, {0.0, 0.1, 0.0});
  const Agreement a = compare(scene, T, cam, 0.004);
  ASSERT_GT(a.hidden, 500u) << "the configuration must hide points behind the wall";
  EXPECT_GT(a.zbuf, 0.96);
  EXPECT_GT(a.hpr, 0.94);
  EXPECT_GT(a.zbuf_hidden_recall, 0.94);
  EXPECT_GT(a.hpr_hidden_recall, 0.95);
  EXPECT_GT(a.mutual, 0.93);
}

TEST(Visibility, BoxBackFacesAreHidden) {
  TestScene scene;  // 10 x 10 x 15 cm box on the plane
  const CameraModel cam = testing::smallCamera(400, 300, 300);
  const Pose T = testing::lookAt({0.35, 0.25, 0.4}, {0.0, 0.0, 0.05});
  const Agreement a = compare(scene, T, cam, 0.004);
  ASSERT_GT(a.hidden, 200u);
  EXPECT_GT(a.zbuf, 0.96);
  EXPECT_GT(a.hpr, 0.95);
  EXPECT_GT(a.hpr_hidden_recall, 0.94);
  EXPECT_GT(a.zbuf_hidden_recall, 0.94);
}

TEST(Visibility, DegenerateInputs) {
  const CameraModel cam = testing::smallCamera();
  FusionOptions o;
  EXPECT_TRUE(frustumCull({}, Pose::Identity(), cam, o).index.empty());
  EXPECT_EQ(hiddenPointRemoval({}, 3.0).num_visible, 0u);
  const std::vector<Eigen::Vector3f> three{{0, 0, 1}, {0.1f, 0, 1}, {0, 0.1f, 1}};
  EXPECT_EQ(hiddenPointRemoval(three, 3.0).num_visible, 3u);
  EXPECT_EQ(zbufferVisibility({}, {}, cam, o).num_visible, 0u);
  // Camera looking away from the cloud.
  TestScene scene;
  const Pose away = testing::lookAt({0, 0, 0.5}, {0, 0, 2.0});
  EXPECT_TRUE(frustumCull(scene.samplePoints(0.02), away, cam, o).index.empty());
}

TEST(Normals, PlaneNormalsAndSpacing) {
  testing::TestSceneOptions so;
  so.with_box = false;
  const TestScene scene(so);
  const auto pts = scene.samplePoints(0.01);
  const NormalsResult r = estimateNormals(pts, 12);
  EXPECT_EQ(r.failed, 0u);
  EXPECT_NEAR(r.median_spacing_m, 0.01, 1e-4);
  for (const auto& n : r.normals) ASSERT_NEAR(std::abs(n.z()), 1.0, 1e-4);
  EXPECT_NEAR(medianPointSpacing(pts), 0.01, 1e-4);
  EXPECT_EQ(estimateNormals({}, 12).normals.size(), 0u);
  // Non-finite and far outlier points neither break nor slow the neighbour grid.
  auto bad = pts;
  bad.emplace_back(NAN, 0.f, 0.f);
  bad.emplace_back(1e13f, 2e13f, -8e5f);
  const NormalsResult rb = estimateNormals(bad, 12);
  EXPECT_EQ(rb.failed, 2u);
  EXPECT_NEAR(rb.median_spacing_m, 0.01, 1e-4);
}

}  // namespace
}  // namespace crackscan::fusion
