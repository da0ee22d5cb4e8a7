#include "fusion/fusion.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>

#include "fusion/driver.h"
#include "fusion/normals.h"
#include "fusion/poses.h"
#include "fusion/test_scene.h"
#include "io/ply.h"

namespace crackscan::fusion {
namespace {

namespace fs = std::filesystem;
using testing::TestScene;

std::vector<ViewInput> renderViews(const TestScene& scene, const CameraModel& cam, const std::vector<Pose>& poses,
                                   bool masks) {
  std::vector<ViewInput> views;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    ViewInput v;
    v.T_world_camera = poses[i];
    v.camera = cam;
    cv::Mat mask;
    scene.render(poses[i], cam, &v.image, &mask);
    if (masks) v.crack = mask;
    v.name = "view" + std::to_string(i);
    views.push_back(v);
  }
  return views;
}

std::vector<Pose> ringOfPoses(int n, double radius, double height) {
  std::vector<Pose> poses;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    poses.push_back(testing::lookAt({radius * std::cos(a), radius * std::sin(a), height}, {0.1, 0, 0}));
  }
  return poses;
}

fs::path tempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("crackscan_fusion_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(Fusion, WeightsFollowThePaper) {
  FusionOptions o;
  double s1 = 0, s2 = 0;
  const double w = viewWeight(Eigen::Vector3d(0, 0, o.ideal_distance_m), o, &s1, &s2);
  EXPECT_DOUBLE_EQ(s1, 1.0);
  EXPECT_DOUBLE_EQ(s2, 1.0);
  EXPECT_DOUBLE_EQ(w, 1.0);
  // 45 degrees off axis at distance d0 + sigma.
  const double d = o.ideal_distance_m + o.distance_sigma_m;
  viewWeight(Eigen::Vector3d(d / std::sqrt(2.0), 0, d / std::sqrt(2.0)), o, &s1, &s2);
  EXPECT_NEAR(s1, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(s2, std::exp(-0.5), 1e-12);
}

TEST(Fusion, DistortedProjectionSamplesThePixelThatProjectSays) {
  // Colour encodes the pixel position; a strongly distorted camera.
  CameraModel cam = testing::smallCamera(200, 150, 150);
  cam.dist = {-0.25, 0.06, 0.001, -0.001, 0.0};
  cv::Mat img(cam.height, cam.width, CV_16UC3);
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u)
      img.at<cv::Vec3w>(v, u) = cv::Vec3w(0, static_cast<std::uint16_t>(65535.0 * v / (cam.height - 1)),
                                          static_cast<std::uint16_t>(65535.0 * u / (cam.width - 1)));
  const Pose T = testing::lookAt({0.0, 0.0, 0.5}, {0.0, 0.0, 0.0});
  std::vector<Eigen::Vector3f> pts;
  for (int i = -6; i <= 6; ++i)
    for (int j = -4; j <= 4; ++j) pts.emplace_back(0.04f * i, 0.04f * j, 0.f);
  ViewInput v;
  v.T_world_camera = T;
  v.camera = cam;
  v.image = img;
  FusionOptions o;
  const FusionResult r = fuseViews(testing::toCloud(pts), {v}, o);
  const Pose Tcw = T.inverse();
  double max_err = 0, max_distortion = 0;
  std::size_t checked = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Vec3 pc = Tcw * pts[i].cast<double>();
    const auto uv = cam.project(pc);
    if (!uv || !cam.inImage(*uv, 1.0)) continue;
    ASSERT_EQ(r.view_count[i], 1);
    const double u = r.rgb[i][0] / 255.0 * (cam.width - 1), vv = r.rgb[i][1] / 255.0 * (cam.height - 1);
    max_err = std::max(max_err, (Vec2(u, vv) - *uv).norm());
    const Vec2 pinhole(cam.fx * pc.x() / pc.z() + cam.cx, cam.fy * pc.y() / pc.z() + cam.cy);
    max_distortion = std::max(max_distortion, (pinhole - *uv).norm());
    ++checked;
  }
  EXPECT_GT(checked, 50u);
  EXPECT_GT(max_distortion, 5.0) << "the test needs visible distortion";
  EXPECT_LT(max_err, 1.0);  // 8-bit output quantises to (W - 1) / 255 = 0.8 px
}

TEST(Fusion, RecoversAKnownTextureAndNeverDividesByZero) {
  TestScene scene;
  const CameraModel cam = testing::smallCamera(320, 240, 280);
  const auto poses = ringOfPoses(6, 0.35, 0.55);
  const auto views = renderViews(scene, cam, poses, false);
  const auto pts = scene.samplePoints(0.01);
  FusionOptions o;
  const FusionResult r = fuseViews(testing::toCloud(pts), views, o);
  ASSERT_EQ(r.rgb.size(), pts.size());
  EXPECT_TRUE(r.normals_estimated);
  double sum_err = 0;
  std::size_t n_obs = 0, unobserved_nonzero = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (r.view_count[i] == 0) {
      unobserved_nonzero += (r.rgb[i][0] | r.rgb[i][1] | r.rgb[i][2]) != 0;
      EXPECT_EQ(r.crack_prob[i], 0.f);
      continue;
    }
    const Eigen::Vector3d a = TestScene::albedo(pts[i].cast<double>()) * 255.0;
    for (int c = 0; c < 3; ++c) sum_err += std::abs(a[c] - r.rgb[i][c]);
    ++n_obs;
  }
  EXPECT_EQ(unobserved_nonzero, 0u);
  EXPECT_GT(static_cast<double>(n_obs) / pts.size(), 0.5);
  EXPECT_LT(sum_err / (3.0 * n_obs), 3.0) << "mean absolute colour error [0-255]";
  EXPECT_EQ(r.observed_points, n_obs);
  EXPECT_LT(r.observed_points, pts.size()) << "plane corners far from the ring stay unobserved";
  // Normals of the plane point up (towards the cameras).
  std::size_t up = 0, plane = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (pts[i].z() == 0.f && r.view_count[i] > 0 && std::abs(pts[i].x()) > 0.1) {
      ++plane;
      up += r.normals[i].z() > 0.99f;
    }
  EXPECT_GT(static_cast<double>(up) / plane, 0.98);
}

TEST(Fusion, LabelFusionFromFootprintMasksGivesIoUNearOne) {
  testing::TestSceneOptions so;
  so.with_box = false;
  const TestScene scene(so);
  const CameraModel cam = testing::smallCamera(320, 240, 300);
  const auto views = renderViews(scene, cam, ringOfPoses(5, 0.25, 0.5), true);
  const auto pts = scene.samplePoints(0.004);
  FusionOptions o;
  const FusionResult r = fuseViews(testing::toCloud(pts), views, o);
  std::size_t tp = 0, fp = 0, fn = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (r.view_count[i] == 0) continue;
    const bool g = scene.isCrack(pts[i].cast<double>()), p = r.crack_label[i] != 0;
    tp += g && p;
    fp += p && !g;
    fn += g && !p;
    EXPECT_LE(r.label_views[i], o.top_views);
  }
  ASSERT_GT(tp, 100u);
  const double iou = static_cast<double>(tp) / (tp + fp + fn);
  EXPECT_GT(iou, 0.9);
  EXPECT_EQ(r.crack_points, tp + fp);
}

TEST(Fusion, DegenerateInputs) {
  const CameraModel cam = testing::smallCamera();
  FusionOptions o;
  // Empty cloud.
  TestScene scene;
  const auto views = renderViews(scene, cam, {testing::lookAt({0, 0, 0.5}, {0, 0, 0})}, true);
  const FusionResult empty = fuseViews(io::PointCloud{}, views, o);
  EXPECT_EQ(empty.points, 0u);
  EXPECT_EQ(empty.view_stats.size(), 1u);
  // No views: nothing observed, no NaN.
  const auto pts = scene.samplePoints(0.02);
  const FusionResult none = fuseViews(testing::toCloud(pts), {}, o);
  EXPECT_EQ(none.observed_points, 0u);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    ASSERT_EQ(none.view_count[i], 0);
    ASSERT_FALSE(std::isnan(none.crack_prob[i]));
  }
  // A view that sees nothing.
  ViewInput away = views[0];
  away.T_world_camera = testing::lookAt({0, 0, 0.5}, {0, 0, 2});
  FusionAccumulator acc(testing::toCloud(pts), o);
  const ViewStats st = acc.addView(away);
  EXPECT_EQ(st.frustum_points, 0u);
  EXPECT_EQ(st.visible_points, 0u);
  // Mask of the wrong size: the error names the mask.
  ViewInput bad = views[0];
  bad.crack = cv::Mat(10, 10, CV_8UC1, cv::Scalar(0));
  bad.crack_name = "/masks/1700000000.500000.png";
  try {
    acc.addView(bad);
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("1700000000.500000.png"), std::string::npos) << e.what();
  }
  // Image of the wrong size.
  ViewInput bad_img = views[0];
  bad_img.image = cv::Mat(10, 10, CV_8UC3);
  EXPECT_THROW(acc.addView(bad_img), std::invalid_argument);
  // Bad options name the field.
  FusionOptions bo;
  bo.top_views = 0;
  try {
    bo.check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("top_views"), std::string::npos);
  }
}

// A (2 h + 1)^2 grid on z = 0 at `step` [m] with normals (0, 0, nz); the points also in *pts.
io::PointCloud squarePatch(int h, float step, double nz, std::vector<Eigen::Vector3f>* pts) {
  for (int i = -h; i <= h; ++i)
    for (int j = -h; j <= h; ++j) pts->emplace_back(step * i, step * j, 0.0f);
  io::PointCloud cloud = testing::toCloud(*pts);
  cloud.setField("nx", std::vector<double>(pts->size(), 0.0));
  cloud.setField("ny", std::vector<double>(pts->size(), 0.0));
  cloud.setField("nz", std::vector<double>(pts->size(), nz));
  return cloud;
}

// A lone patch whose outward normal points down (the bottom face of a slab), seen from above: the
// depth test passes it (nothing is in front), only back-face culling can reject it.
TEST(Fusion, BackFaceCullingRejectsSurfacesSeenFromBehind) {
  const CameraModel cam = testing::smallCamera();
  std::vector<Eigen::Vector3f> pts;
  const io::PointCloud cloud = squarePatch(20, 0.005f, -1.0, &pts);
  ViewInput v;
  v.camera = cam;
  v.image = cv::Mat(cam.height, cam.width, CV_8UC3, cv::Scalar(90, 90, 90));
  v.T_world_camera = testing::lookAt({0.02, 0.01, 0.5}, {0, 0, 0});
  FusionOptions o;
  o.normals_outward = true;
  const FusionResult culled = fuseViews(cloud, {v}, o);
  EXPECT_TRUE(culled.back_face_culling);
  EXPECT_EQ(culled.observed_points, 0u);
  EXPECT_EQ(culled.back_facing, pts.size());
  // Seen from below the same patch is front-facing and kept, normals unchanged.
  ViewInput below = v;
  below.T_world_camera = testing::lookAt({0.02, 0.01, -0.5}, {0, 0, 0});
  const FusionResult front = fuseViews(cloud, {below}, o);
  EXPECT_EQ(front.observed_points, pts.size());
  EXPECT_EQ(front.back_facing, 0u);
  EXPECT_FLOAT_EQ(front.normals[0].z(), -1.0f);
  // Normals of unknown sign (normals_outward = false): no culling, the paper's behaviour, and the
  // normal is turned towards the view.
  o.normals_outward = false;
  const FusionResult paper = fuseViews(cloud, {v}, o);
  EXPECT_FALSE(paper.back_face_culling);
  EXPECT_EQ(paper.observed_points, pts.size());
  EXPECT_FLOAT_EQ(paper.normals[0].z(), 1.0f);
  // Off by option.
  o.normals_outward = true;
  o.back_face_culling = false;
  EXPECT_EQ(fuseViews(cloud, {v}, o).observed_points, pts.size());
}

// Two views of a plane at the same distance, one facing it with a crack map of ones, one at 60 deg
// with zeros: the paper's weights tie at the centre point; cos(incidence)^2 weights 1 : 0.25.
TEST(Fusion, IncidenceWeightPrefersFacingViews) {
  const CameraModel cam = testing::smallCamera();
  std::vector<Eigen::Vector3f> pts;
  const io::PointCloud cloud = squarePatch(5, 0.002f, 1.0, &pts);
  const std::size_t centre = pts.size() / 2;
  ASSERT_FLOAT_EQ(pts[centre].norm(), 0.0f);
  ViewInput facing;
  facing.camera = cam;
  facing.image = cv::Mat(cam.height, cam.width, CV_8UC3, cv::Scalar(90, 90, 90));
  facing.crack = cv::Mat(cam.height, cam.width, CV_8UC1, cv::Scalar(255));
  facing.T_world_camera = testing::lookAt({0, 0, 0.5}, {0, 0, 0});
  ViewInput oblique = facing;
  oblique.crack = cv::Mat(cam.height, cam.width, CV_8UC1, cv::Scalar(0));
  const double a = 60.0 * M_PI / 180.0;
  oblique.T_world_camera = testing::lookAt({0.5 * std::sin(a), 0, 0.5 * std::cos(a)}, {0, 0, 0});
  FusionOptions o;
  o.normals_outward = true;
  EXPECT_NEAR(fuseViews(cloud, {facing, oblique}, o).crack_prob[centre], 0.5, 1e-3);
  o.incidence_weight_power = 2.0;
  EXPECT_NEAR(fuseViews(cloud, {facing, oblique}, o).crack_prob[centre], 0.8, 1e-3);
  o.incidence_weight_power = -1.0;
  EXPECT_THROW(o.check(), std::invalid_argument);
}

TEST(Fusion, NormalsOrientedTowardsTheirSensorOrigin) {
  // Box faces scanned from outside: each point's origin lies outside along its true normal.
  TestScene scene;
  const auto pts = scene.samplePoints(0.01);
  std::vector<Eigen::Vector3f> origins, normals;
  std::size_t expected_flips = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3f n = scene.normalAt(pts[i].cast<double>()).cast<float>();
    origins.push_back(pts[i] + 0.4f * n + Eigen::Vector3f(0.05f, -0.03f, 0.02f));
    const bool flip = i % 3 == 0;  // PCA normals have an arbitrary sign
    expected_flips += flip;
    normals.push_back(flip ? Eigen::Vector3f(-n) : n);
  }
  origins[1] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());  // unknown: left alone
  normals[1] = -normals[1];
  EXPECT_EQ(orientNormalsTowards(pts, origins, &normals), expected_flips);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3f n = scene.normalAt(pts[i].cast<double>()).cast<float>();
    ASSERT_FLOAT_EQ(normals[i].dot(n), i == 1 ? -1.0f : 1.0f) << i;
  }
  origins.pop_back();
  EXPECT_THROW(orientNormalsTowards(pts, origins, &normals), std::invalid_argument);
}

TEST(Fusion, OutputCloudHasTheDocumentedFieldsAndTypes) {
  TestScene scene;
  const auto pts = scene.samplePoints(0.05);
  const FusionResult r = fuseViews(testing::toCloud(pts), {}, FusionOptions{});
  const io::PointCloud c = toPointCloud(pts, r);
  const fs::path d = tempDir("ply");
  io::writePly((d / "f.ply").string(), c);
  const io::PointCloud back = io::readPly((d / "f.ply").string());
  EXPECT_EQ(back.size(), pts.size());
  EXPECT_EQ(back.typeOf("red"), io::ScalarType::kUInt8);
  EXPECT_EQ(back.typeOf("nx"), io::ScalarType::kFloat32);
  EXPECT_EQ(back.typeOf("crack_prob"), io::ScalarType::kFloat32);
  EXPECT_EQ(back.typeOf("crack_label"), io::ScalarType::kUInt8);
  EXPECT_EQ(back.typeOf("view_count"), io::ScalarType::kUInt16);
  fs::remove_all(d);
}

TEST(Poses, InterpolationAtImageTimesAndOutOfRange) {
  Calibration calib;
  calib.camera = testing::smallCamera();
  calib.camera_time_offset = 0.1;  // t_imu = t_cam + 0.1 s
  calib.T_imu_lidar = makePose(expSO3(Vec3(0, 0, 0.3)), Vec3(0.05, 0, 0.1));
  calib.T_lidar_camera = makePose(expSO3(Vec3(0.1, -0.2, 0)), Vec3(0.02, -0.03, 0.0));
  const TimeNs t0 = 1'700'000'000LL * kNsPerSecond;
  const Pose A = makePose(expSO3(Vec3(0, 0, 0)), Vec3(0, 0, 1));
  const Pose B = makePose(expSO3(Vec3(0, 0, 1.0)), Vec3(1, 0, 1));
  const Trajectory traj({{t0, A}, {t0 + kNsPerSecond, B}});
  const TimeNs t_image = t0 + fromSeconds(0.4);
  const auto T = cameraPoseAtImage(traj, TrajectoryFrame::kImu, calib, t_image);
  ASSERT_TRUE(T);
  const Pose expected = interpolatePose(A, B, 0.5) * calib.T_imu_lidar * calib.T_lidar_camera;
  EXPECT_LT((T->matrix() - expected.matrix()).norm(), 1e-9);
  // t_imu = 1.05 s: outside.
  EXPECT_FALSE(cameraPoseAtImage(traj, TrajectoryFrame::kImu, calib, t0 + fromSeconds(0.95)));
  // Before the start: t_imu = -0.05 s.
  EXPECT_FALSE(cameraPoseAtImage(traj, TrajectoryFrame::kImu, calib, t0 - fromSeconds(0.15)));
  // Camera trajectories are used as they are.
  const auto Tc = cameraPoseAtImage(traj, TrajectoryFrame::kCamera, calib, t0 + fromSeconds(0.5));
  ASSERT_TRUE(Tc);
  EXPECT_LT((Tc->matrix() - interpolatePose(A, B, 0.5).matrix()).norm(), 1e-9);
}

TEST(Poses, KeyframesByMotionAndOverlap) {
  TestScene scene;
  const auto pts = scene.samplePoints(0.02);
  const CameraModel cam = testing::smallCamera();
  KeyframeOptions ko;
  ko.min_translation_m = 0.095;  // every 10th 1-cm step
  ko.min_rotation_deg = 10;
  ko.min_overlap = 0.0;  // motion only
  KeyframeSelector sel(pts, cam, ko, FusionOptions{});
  int kf = 0;
  for (int i = 0; i <= 100; ++i) {  // 1 m in 1 cm steps
    const auto d = sel.consider(testing::lookAt({-0.5 + 0.01 * i, 0, 0.5}, {-0.5 + 0.01 * i, 0.01, 0}));
    kf += d.keyframe;
  }
  EXPECT_EQ(kf, 11);
  // Camera looking away: never a keyframe.
  EXPECT_EQ(sel.consider(testing::lookAt({0, 0, 0.5}, {0, 0, 2})).reason, "no-points");
  // Overlap alone: a low overlap threshold keeps few frames, a high one many.
  ko.min_translation_m = 10;
  ko.min_rotation_deg = 180;
  ko.min_overlap = 0.95;
  KeyframeSelector sel2(pts, cam, ko, FusionOptions{});
  int kf2 = 0;
  for (int i = 0; i <= 100; ++i) kf2 += sel2.consider(testing::lookAt({-0.5 + 0.01 * i, 0, 0.5}, {-0.5 + 0.01 * i, 0.01, 0})).keyframe;
  EXPECT_GT(kf2, 11);
  EXPECT_LT(kf2, 101);
}

TEST(Driver, ImageFolderMasksOutOfRangeAndMismatch) {
  TestScene scene;
  Calibration calib;
  calib.camera = testing::smallCamera(240, 180, 220);
  calib.camera_time_offset = 0.0;
  const TimeNs t0 = 1'700'000'000LL * kNsPerSecond;
  const fs::path d = tempDir("driver");
  fs::create_directories(d / "images");
  fs::create_directories(d / "masks");
  std::vector<StampedPose> body;
  const auto poses = ringOfPoses(4, 0.3, 0.5);
  for (int i = 0; i < 4; ++i) {
    const TimeNs t = t0 + i * kNsPerSecond;
    cv::Mat img, mask;
    scene.render(poses[i], calib.camera, &img, &mask);
    cv::imwrite((d / "images" / (formatStampSeconds6(t) + ".png")).string(), img);
    cv::imwrite((d / "masks" / (formatStampSeconds6(t) + ".png")).string(), mask);
    body.push_back({t, poses[i]});  // identity extrinsics: body = camera
  }
  // The trajectory ends before the last image.
  body.pop_back();
  const Trajectory traj(body);
  DriverOptions o;
  o.images = d.string();
  o.masks_dir = (d / "masks").string();
  o.keyframes.enabled = false;
  const auto pts = scene.samplePoints(0.01);
  const FusionRun run = fuseRecording(testing::toCloud(pts), traj, calib, o);
  EXPECT_EQ(run.images.size(), 4u);
  EXPECT_EQ(run.out_of_range, 1u);
  EXPECT_EQ(run.fused, 3u);
  EXPECT_EQ(run.images.back().status, "out-of-range");
  bool warned = false;
  for (const auto& w : run.warnings) warned |= w.find("outside the trajectory") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_GT(run.result.crack_points, 0u);
  EXPECT_FALSE(run.images[0].mask.empty());
  writeImagesJson(run, (d / "images.json").string());
  EXPECT_TRUE(fs::exists(d / "images.json"));
  // A mask of the wrong size: the error names the file.
  const std::string bad = (d / "masks" / (formatStampSeconds6(t0) + ".png")).string();
  cv::imwrite(bad, cv::Mat(20, 20, CV_8UC1, cv::Scalar(0)));
  try {
    fuseRecording(testing::toCloud(pts), traj, calib, o);
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

}  // namespace
}  // namespace crackscan::fusion
