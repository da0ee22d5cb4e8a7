// The odometry's camera aid on hand-made images: a textured plane seen by a pinhole camera from
// two poses, with LiDAR points on the plane for the depth.
#include "lio/visual_aid.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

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

TEST(VisualAid, MatchesGiveReprojectionsOfTheTruePose) {
  const CameraModel cam = testCamera();
  LioOptions o;
  o.visual_image_width_px = 640;
  const cv::Mat tex = planeTexture();
  const Pose T_a = Pose::Identity();
  const Pose T_b = makePose(expSO3(Vec3(0.01, -0.02, 0.005)), Vec3(0.06, 0.02, 0.01));
  VisualTracker tr(o, cam, Pose::Identity(), 0.0);
  EXPECT_TRUE(tr.match(VisualFrame{}, T_a).empty());  // no anchor yet
  tr.addImage({1'000'000'000, renderPlane(tex, cam, T_a)});
  tr.addImage({2'000'000'000, renderPlane(tex, cam, T_b)});
  auto fa = tr.takeFrame(0, 1'500'000'000);
  auto fb = tr.takeFrame(1'500'000'000, 2'500'000'000);
  ASSERT_TRUE(fa && fb);
  tr.anchor(*fa, T_a, planePoints(T_a));
  EXPECT_EQ(tr.stats().anchored_images, 1u);
  // Predicted 1 cm and 0.5 deg off the truth: the inliers fit the true pose to a fraction of a pixel.
  const Pose T_pred = makePose(T_b.rotation() * expSO3(Vec3(0.0087, 0, 0)), T_b.translation() + Vec3(0.01, 0, 0));
  const std::vector<VisualObservation> obs = tr.match(*fb, T_pred);
  ASSERT_GE(obs.size(), 100u);
  double err_true = 0, err_pred = 0;
  auto reproj = [&](const Pose& T_wc, const VisualObservation& ob) {
    const Vec3 c = T_wc.inverse() * ob.p_world;
    return cam.fx * (Vec2(c.x() / c.z(), c.y() / c.z()) - ob.xn).norm();
  };
  for (const auto& ob : obs) {
    err_true += reproj(T_b, ob);
    err_pred += reproj(T_pred, ob);
  }
  err_true /= static_cast<double>(obs.size());
  err_pred /= static_cast<double>(obs.size());
  EXPECT_LT(err_true, 1.0);
  EXPECT_GT(err_pred, 3.0);
  EXPECT_EQ(tr.stats().matched_images, 1u);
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
