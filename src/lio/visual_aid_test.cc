// The odometry's camera aid on hand-made images: a textured plane seen by a pinhole camera from
// two poses, with LiDAR points on the plane for the depth.
#include "lio/visual_aid.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <utility>

namespace crackscan::lio {
namespace {

CameraModel testCamera() {
  CameraModel c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500;
  c.cx = 320;
  c.cy = 240;
  return c;
}

// Blobs of several sizes on a 2 x 2 m plane at world z = 1 (1 000 px per metre), like concrete grain.
cv::Mat planeTexture() {
  std::mt19937 rng(7);
  cv::Mat tex(2000, 2000, CV_32F, cv::Scalar(0));
  for (int s : {2, 5, 11}) {
    cv::Mat n(2000, 2000, CV_32F);
    cv::randn(n, 0, 1);
    cv::GaussianBlur(n, n, cv::Size(0, 0), s);
    cv::normalize(n, n, 0, 1, cv::NORM_MINMAX);
    tex += n;
  }
  cv::Mat out;
  cv::normalize(tex, out, 0, 255, cv::NORM_MINMAX, CV_8U);
  return out;
}

// The image of the plane z = 1 (world) from T_world_camera.
cv::Mat renderPlane(const cv::Mat& tex, const CameraModel& cam, const Pose& T_wc) {
  cv::Mat mx(cam.height, cam.width, CV_32F), my(cam.height, cam.width, CV_32F);
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const Vec3 d = T_wc.rotation() * Vec3((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      const Vec3 o = T_wc.translation();
      const double s = (1.0 - o.z()) / d.z();
      const Vec3 p = o + s * d;
      mx.at<float>(v, u) = static_cast<float>(1000.0 + 1000.0 * p.x());
      my.at<float>(v, u) = static_cast<float>(1000.0 + 1000.0 * p.y());
    }
  cv::Mat img;
  cv::remap(tex, img, mx, my, cv::INTER_LINEAR);
  return img;
}

// LiDAR-like points on the plane, in the camera frame: rings 1 cm apart.
std::vector<Vec3> planePoints(const Pose& T_wc) {
  std::vector<Vec3> pts;
  const Pose T_cw = T_wc.inverse();
  for (double y = -0.6; y <= 0.6; y += 0.01)
    for (double x = -0.8; x <= 0.8; x += 0.004) pts.push_back(T_cw * Vec3(x, y, 1.0));
  return pts;
}

// The second view of the two-view tests: 6 cm and about 1.3 deg from the first (the identity).
Pose secondView() { return makePose(expSO3(Vec3(0.01, -0.02, 0.005)), Vec3(0.06, 0.02, 0.01)); }

// Queues two images 1 s apart and takes them back as the frames of two consecutive scans.
std::pair<VisualFrame, VisualFrame> twoFrames(VisualTracker& tr, const cv::Mat& first, const cv::Mat& second) {
  tr.addImage({1'000'000'000, first});
  tr.addImage({2'000'000'000, second});
  auto fa = tr.takeFrame(0, 1'500'000'000);
  auto fb = tr.takeFrame(1'500'000'000, 2'500'000'000);
  if (!fa || !fb) throw std::runtime_error("twoFrames: the tracker did not return both images");
  return {std::move(*fa), std::move(*fb)};
}

// Mean reprojection error [px] of the matches at the camera pose T_wc (0 for none).
double meanReprojectionPx(const CameraModel& cam, const std::vector<VisualObservation>& obs, const Pose& T_wc) {
  double sum = 0;
  for (const auto& ob : obs) {
    const Vec3 c = T_wc.inverse() * ob.p_world;
    sum += cam.fx * (Vec2(c.x() / c.z(), c.y() / c.z()) - ob.xn).norm();
  }
  return obs.empty() ? 0.0 : sum / static_cast<double>(obs.size());
}

TEST(VisualAid, DepthFromPointsIntersectsTheLocalPlane) {
  const CameraModel cam = testCamera();
  // A plane tilted by 30 deg about the camera's y axis through (0, 0, 1).
  const Vec3 n = Vec3(std::sin(M_PI / 6), 0, std::cos(M_PI / 6));
  std::vector<Vec3> pts;
  for (double a = -0.5; a <= 0.5; a += 0.01)
    for (double b = -0.4; b <= 0.4; b += 0.01) pts.push_back(Vec3(0, 0, 1) + a * Vec3(n.z(), 0, -n.x()) + b * Vec3::UnitY());
  const std::vector<Vec2> px = {{320, 240}, {200, 300}, {500, 100}};
  std::vector<Vec2> xn;
  for (const auto& p : px) xn.emplace_back((p.x() - cam.cx) / cam.fx, (p.y() - cam.cy) / cam.fy);
  const std::vector<Vec3> d = depthFromPoints(px, xn, cam, pts, 20, 6, 0.005);
  for (std::size_t i = 0; i < px.size(); ++i) {
    ASSERT_TRUE(d[i].allFinite()) << i;
    EXPECT_NEAR(n.dot(d[i] - Vec3(0, 0, 1)), 0.0, 1e-9) << i;                        // on the plane
    EXPECT_NEAR(d[i].x() / d[i].z(), xn[i].x(), 1e-12);                             // on the ray
  }
  // No depth where no point projects near the feature, or where the points lie on one line.
  std::vector<Vec3> line;
  for (double a = -0.5; a <= 0.5; a += 0.002) line.push_back(Vec3(a, 0, 1));
  const std::vector<Vec3> none = depthFromPoints(px, xn, cam, line, 20, 6, 0.005);
  EXPECT_FALSE(none[0].allFinite());
  EXPECT_FALSE(none[1].allFinite());
}

// Map-like points: a 5 cm grid on the plane z = 1 (world), in the camera frame.
std::vector<Vec3> coarsePlanePoints(const Pose& T_wc, double z_world = 1.0) {
  std::vector<Vec3> pts;
  const Pose T_cw = T_wc.inverse();
  for (double y = -0.6; y <= 0.6; y += 0.05)
    for (double x = -0.8; x <= 0.8; x += 0.05) pts.push_back(T_cw * Vec3(x, y, z_world));
  return pts;
}

TEST(VisualAid, FrontLayerHidesTheSurfaceBehind) {
  const CameraModel cam = testCamera();
  // The visible plane at z = 1 and, 0.6 m behind it, another one (the far side of a member, which
  // a map holds and which projects into the same pixels).
  std::vector<Vec3> pts = coarsePlanePoints(Pose::Identity(), 1.0);
  for (const auto& p : coarsePlanePoints(Pose::Identity(), 1.6)) pts.push_back(p);
  const std::vector<Vec2> px = {{320, 240}, {150, 400}};
  std::vector<Vec2> xn;
  for (const auto& p : px) xn.emplace_back((p.x() - cam.cx) / cam.fx, (p.y() - cam.cy) / cam.fy);
  const std::vector<Vec3> mixed = depthFromPoints(px, xn, cam, pts, 128, 6, 0.01);
  EXPECT_FALSE(mixed[0].allFinite());  // two layers: not a plane
  const std::vector<Vec3> front = depthFromPoints(px, xn, cam, pts, 128, 6, 0.01, 0.15);
  for (const auto& d : front) {
    ASSERT_TRUE(d.allFinite());
    EXPECT_NEAR(d.z(), 1.0, 1e-6);
  }
}

// A tunnel lining (radius 2.5 m, axis along the camera's x) 0.35 m in front of the camera, mapped
// only beside the LiDAR's blind spot: a band |y| <= 0.3 m at 0.4 m <= |x| <= 1 m (a spinning
// LiDAR's rings), 5 mm apart, with the lining's far side 4.6 m away behind the same directions.
std::vector<Vec3> liningBand(bool both_sides) {
  const double R = 2.5, d = 0.35;
  std::vector<Vec3> pts;
  for (double x = -1.0; x <= 1.0; x += 0.005)
    for (double y = -0.3; y <= 0.3; y += 0.005) {
      if (std::abs(x) < 0.4 || (!both_sides && x < 0)) continue;
      pts.emplace_back(x, y, std::sqrt(R * R - y * y) - (R - d));
      pts.emplace_back(x, y, 4.65);
    }
  return pts;
}

TEST(VisualAid, SurfaceAroundTheBlindSpotGivesTheDepth) {
  const double R = 2.5, d = 0.35;
  std::vector<Vec2> xn;
  for (double u = -0.6; u <= 0.6 + 1e-9; u += 0.2)
    for (double v = -0.5; v <= 0.5 + 1e-9; v += 0.25) xn.emplace_back(u, v);
  const std::vector<Vec3> got = depthFromSurface(xn, liningBand(true), 1.0, 0.15, 0.01);
  for (std::size_t k = 0; k < xn.size(); ++k) {
    ASSERT_TRUE(got[k].allFinite()) << k;
    // The true depth: the ray z (u, v, 1) on y^2 + (z + R - d)^2 = R^2.
    const double u = xn[k].x(), v = xn[k].y();
    double z = d;
    for (int it = 0; it < 50; ++it) z = std::sqrt(R * R - (z * v) * (z * v)) - (R - d);
    EXPECT_NEAR(got[k].z(), z, 5e-4) << u << " " << v;
    EXPECT_NEAR(got[k].x(), u * got[k].z(), 1e-9);
  }
}

TEST(VisualAid, SurfaceDepthOnlyBetweenThePoints) {
  // Points on one side only: the view would be extrapolated, so no depth at all.
  const std::vector<Vec2> xn = {{0.0, 0.0}, {0.3, 0.2}};
  for (const auto& p : depthFromSurface(xn, liningBand(false), 1.0, 0.15, 0.01)) EXPECT_FALSE(p.allFinite());
  // Both sides, but a ray that meets the lining beyond the band (|y| > 0.3 m): none for it.
  const std::vector<Vec3> got = depthFromSurface({{0.0, 0.0}, {0.0, 1.2}}, liningBand(true), 1.0, 0.15, 0.01);
  EXPECT_TRUE(got[0].allFinite());
  EXPECT_FALSE(got[1].allFinite());
  // Not a smooth surface (points scattered by 5 cm): no depth.
  std::vector<Vec3> rough = liningBand(true);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 0.05);
  for (auto& p : rough)
    if (p.z() < 1) p.z() += n(rng);
  for (const auto& p : depthFromSurface(xn, rough, 1.0, 0.15, 0.01)) EXPECT_FALSE(p.allFinite());
}

TEST(VisualAid, MapGivesTheDepthWhereTheScanHasNone) {
  // A surface inside the LiDAR's minimum range: the scan has no points in view, the map has them
  // (5 cm voxels) from earlier, farther poses.
  const CameraModel cam = testCamera();
  LioOptions o;
  o.visual_image_width_px = 640;
  const cv::Mat tex = planeTexture();
  const Pose T_a = Pose::Identity(), T_b = secondView();
  for (const bool use_map : {false, true}) {
    o.visual_map_depth = use_map;
    VisualTracker tr(o, cam, Pose::Identity(), 0.0);
    auto [fa, fb] = twoFrames(tr, renderPlane(tex, cam, T_a), renderPlane(tex, cam, T_b));
    int calls = 0;
    tr.anchor(fa, T_a, {}, [&] {
      ++calls;
      return coarsePlanePoints(T_a);
    });
    if (!use_map) {
      EXPECT_EQ(calls, 0);
      EXPECT_EQ(tr.stats().anchored_images, 0u);
      EXPECT_TRUE(tr.match(fb, T_b).empty());
      continue;
    }
    EXPECT_EQ(calls, 1);
    EXPECT_EQ(tr.stats().anchored_images, 1u);
    EXPECT_EQ(tr.stats().map_depth_images, 1u);
    EXPECT_GE(tr.stats().map_depth_points, 100u);
    const Pose T_pred = makePose(T_b.rotation(), T_b.translation() + Vec3(0.01, 0, 0));
    const std::vector<VisualObservation> obs = tr.match(fb, T_pred);
    ASSERT_GE(obs.size(), 100u);
    EXPECT_LT(meanReprojectionPx(cam, obs, T_b), 1.0);
  }
  // Where the scan gives enough corners a depth, the map is not asked.
  VisualTracker tr(o, cam, Pose::Identity(), 0.0);
  tr.addImage({1'000'000'000, renderPlane(tex, cam, T_a)});
  int calls = 0;
  tr.anchor(*tr.takeFrame(0, 1'500'000'000), T_a, planePoints(T_a), [&] {
    ++calls;
    return std::vector<Vec3>{};
  });
  EXPECT_EQ(calls, 0);
  EXPECT_EQ(tr.stats().map_depth_images, 0u);
}

// A headlight that moves with the camera on faint texture: its falloff, not the grain, dominates
// the image, and Lucas-Kanade follows the light. The high-pass image tracks the grain.
TEST(VisualAid, HighPassTracksFaintTextureUnderAMovingHeadlight) {
  const CameraModel cam = testCamera();
  const cv::Mat tex = planeTexture();
  const Pose T_a = Pose::Identity();
  const Pose T_b = makePose(expSO3(Vec3(0.0, 0.01, 0.0)), Vec3(0.08, 0.01, 0.0));
  cv::Mat light(cam.height, cam.width, CV_32F);
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const double r2 = (u - 300.0) * (u - 300.0) + (v - 220.0) * (v - 220.0);
      light.at<float>(v, u) = static_cast<float>(0.25 + 0.75 * std::exp(-r2 / (2.0 * 180.0 * 180.0)));
    }
  auto lit = [&](const Pose& T) {
    cv::Mat img;
    renderPlane(tex, cam, T).convertTo(img, CV_32F, 0.12, 110.0);  // faint grain around grey 125
    cv::Mat out;
    cv::multiply(img, light, img);
    img.convertTo(out, CV_8U);
    return out;
  };
  std::size_t inliers[2] = {0, 0};
  double err[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    LioOptions o;
    o.visual_image_width_px = 640;
    o.visual_highpass_sigma_px = k == 0 ? 0.0 : LioOptions{}.visual_highpass_sigma_px;
    VisualTracker tr(o, cam, Pose::Identity(), 0.0);
    auto [fa, fb] = twoFrames(tr, lit(T_a), lit(T_b));
    tr.anchor(fa, T_a, planePoints(T_a));
    const Pose T_pred = makePose(T_b.rotation(), T_b.translation() + Vec3(0.005, 0, 0));
    const std::vector<VisualObservation> obs = tr.match(fb, T_pred);
    inliers[k] = obs.size();
    err[k] = meanReprojectionPx(cam, obs, T_b);
    std::printf("high-pass sigma %.0f px: %zu inliers, %.2f px from the true pose\n", o.visual_highpass_sigma_px,
                inliers[k], err[k]);
  }
  EXPECT_GE(inliers[1], 100u);
  EXPECT_LT(err[1], 1.0);
  EXPECT_GT(inliers[1], 2 * inliers[0]);
}

TEST(VisualAid, MatchesGiveReprojectionsOfTheTruePose) {
  const CameraModel cam = testCamera();
  LioOptions o;
  o.visual_image_width_px = 640;
  const cv::Mat tex = planeTexture();
  const Pose T_a = Pose::Identity(), T_b = secondView();
  VisualTracker tr(o, cam, Pose::Identity(), 0.0);
  EXPECT_TRUE(tr.match(VisualFrame{}, T_a).empty());  // no anchor yet
  auto [fa, fb] = twoFrames(tr, renderPlane(tex, cam, T_a), renderPlane(tex, cam, T_b));
  tr.anchor(fa, T_a, planePoints(T_a));
  EXPECT_EQ(tr.stats().anchored_images, 1u);
  // Predicted 1 cm and 0.5 deg off the truth: the inliers fit the true pose to a fraction of a pixel.
  const Pose T_pred = makePose(T_b.rotation() * expSO3(Vec3(0.0087, 0, 0)), T_b.translation() + Vec3(0.01, 0, 0));
  const std::vector<VisualObservation> obs = tr.match(fb, T_pred);
  ASSERT_GE(obs.size(), 100u);
  EXPECT_LT(meanReprojectionPx(cam, obs, T_b), 1.0);
  EXPECT_GT(meanReprojectionPx(cam, obs, T_pred), 3.0);
  EXPECT_EQ(tr.stats().matched_images, 1u);
}

// A prediction 25 cm off (a moving start: the velocity unknown) puts the anchor's points 125 px
// from where they are; tracking then restarts from the whole image's shift.
TEST(VisualAid, FarOffPredictionFallsBackToTheImageShift) {
  const CameraModel cam = testCamera();
  const cv::Mat tex = planeTexture();
  const Pose T_a = Pose::Identity(), T_b = secondView();
  const Pose T_pred = makePose(T_b.rotation(), T_b.translation() + Vec3(0.25, 0, 0));
  for (const bool fallback : {false, true}) {
    LioOptions o;
    o.visual_image_width_px = 640;
    o.visual_global_shift_fallback = fallback;
    VisualTracker tr(o, cam, Pose::Identity(), 0.0);
    auto [fa, fb] = twoFrames(tr, renderPlane(tex, cam, T_a), renderPlane(tex, cam, T_b));
    tr.anchor(fa, T_a, planePoints(T_a));
    const std::vector<VisualObservation> obs = tr.match(fb, T_pred);
    EXPECT_EQ(tr.stats().shift_fallbacks, fallback ? 1u : 0u);
    if (!fallback) {
      EXPECT_TRUE(obs.empty());
      continue;
    }
    ASSERT_GE(obs.size(), 100u);
    EXPECT_LT(meanReprojectionPx(cam, obs, T_b), 1.0);
  }
}

TEST(VisualAid, TakeFramePicksTheScanIntervalAndCountsTheRest) {
  const CameraModel cam = testCamera();
  VisualTracker tr(LioOptions{}, cam, Pose::Identity(), 0.01);  // camera clock 10 ms behind the IMU
  const cv::Mat img(cam.height, cam.width, CV_8UC1, cv::Scalar(128));
  for (int i = 0; i < 3; ++i) tr.addImage({1'000'000'000LL + i * 100'000'000LL, img});
  tr.addImage({0, cv::Mat()});        // empty: skipped
  tr.addImage({0, cv::Mat(10, 10, CV_8UC1)});  // another camera's size: skipped
  EXPECT_EQ(tr.dropped(), 2u);
  // Images at 1.01, 1.11, 1.21 s (IMU clock): the interval (1.05, 1.25] holds two, the later is used.
  auto f = tr.takeFrame(1'050'000'000, 1'250'000'000);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->t_imu, 1'210'000'000);
  EXPECT_EQ(tr.stats().images_no_scan, 2u);  // 1.01 s (no scan held it) and 1.11 s
  EXPECT_FALSE(tr.takeFrame(1'250'000'000, 2'000'000'000));
}

TEST(VisualAid, BadCameraOrOptionsAreRefusedNamingTheField) {
  CameraModel bad = testCamera();
  bad.fx = 0;
  EXPECT_THROW(VisualTracker(LioOptions{}, bad, Pose::Identity(), 0.0), std::invalid_argument);
  LioOptions o;
  o.visual_min_inliers = 2;
  try {
    VisualTracker(o, testCamera(), Pose::Identity(), 0.0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("visual_min_inliers"), std::string::npos);
  }
}

}  // namespace
}  // namespace crackscan::lio
