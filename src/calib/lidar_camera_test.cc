#include "calib/lidar_camera.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "calib/lidar_map.h"
#include "calib/pjlab.h"
#include "calib/test_scene.h"

namespace crackscan::calib {
namespace {

CameraModel smallCamera() { return testing::smallCamera(true); }
LidarCameraOptions fastOptions() { return testing::fastNidOptions(2, LidarCameraOptions{}.carry); }

TEST(LidarCamera, NidIsLowestAtTheTruth) {
  const CameraModel cam = smallCamera();
  const Pose truth = testing::lidarCameraTruth();
  NidCalibrator c({testing::twoPlaneFrame(cam, truth)}, cam, truth, fastOptions());
  const double at_truth = c.evaluate(truth).nid;
  const double off = c.evaluate(perturbPose(truth, Vec3(0, 0.02, 0), Vec3::Zero())).nid;
  EXPECT_LT(at_truth, off);
  EXPECT_LT(at_truth, 0.9);
}

TEST(LidarCamera, RefinementRecoversAPerturbation) {
  const CameraModel cam = smallCamera();
  const Pose truth = testing::lidarCameraTruth();
  const Pose guess = randomPerturbation(truth, 1.0, 0.02, 5);
  // The 160 px camera cannot resolve every axis to the observability tolerance (0.4 deg per
  // pixel): the optimum itself is checked here, the holding in AxesNotObservedStayAtTheGuess.
  LidarCameraOptions o = fastOptions();
  o.hold_unobserved = false;
  NidCalibrator c({testing::twoPlaneFrame(cam, truth)}, cam, guess, o);
  const LidarCameraResult r = c.refine(guess);
  EXPECT_TRUE(r.T_lidar_camera.isApprox(r.T_optimum));
  EXPECT_TRUE(r.observability_assessed);
  EXPECT_GE(r.finals.size(), 2u);
  EXPECT_LT(r.nid_final, r.nid_initial);
  EXPECT_LT(rotationDifferenceDeg(r.T_lidar_camera, truth), 0.15);
  EXPECT_LT(translationDifferenceM(r.T_lidar_camera, truth), 0.01);
  EXPECT_EQ(r.starts.size(), 2u);
  const auto axes = c.landscape(r.T_lidar_camera, 1.0, 0.02, 5);
  ASSERT_EQ(axes.size(), 6u);
  for (const auto& a : axes) EXPECT_LE(a.nid[2], *std::max_element(a.nid.begin(), a.nid.end()));
  const cv::Mat ov = c.overlay(0, r.T_lidar_camera);
  EXPECT_EQ(ov.size(), cv::Size(cam.width, cam.height));
  EXPECT_EQ(ov.type(), CV_8UC3);
  EXPECT_FALSE(drawLandscape(axes).empty());
}

TEST(LidarCamera, AxesNotObservedStayAtTheGuess) {
  const CameraModel cam = smallCamera();
  const Pose truth = testing::lidarCameraTruth();
  const Pose guess = randomPerturbation(truth, 1.0, 0.02, 5);
  LidarCameraOptions o = fastOptions();
  o.observability.tolerance_translation_m = 1e-7;  // the two starts do not agree this closely on every axis
  NidCalibrator c({testing::twoPlaneFrame(cam, truth)}, cam, guess, o);
  std::vector<RefineProgress> seen;
  const LidarCameraResult r = c.refine(guess, [&](const RefineProgress& p) { seen.push_back(p); });
  ASSERT_TRUE(r.observability_assessed);
  const auto x = axisCoordinates(guess, r.T_lidar_camera), x_opt = axisCoordinates(guess, r.T_optimum);
  for (int a = 0; a < 6; ++a) {
    if (r.observability.axes[a].observed)
      EXPECT_NEAR(x(a), x_opt(a), 1e-9) << r.observability.axes[a].name;
    else
      EXPECT_NEAR(x(a), 0.0, 1e-9) << r.observability.axes[a].name;
  }
  EXPECT_FALSE(r.observability.allObserved());
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.back().find("kept at the guess"), std::string::npos) << r.warnings.back();
  // Progress: every Nelder-Mead run and the observability step, in order, ending complete.
  ASSERT_GE(seen.size(), 3u);
  EXPECT_EQ(seen.front().done, 0);
  EXPECT_EQ(seen.back().done, seen.back().total);
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_GE(seen[i].done, seen[i - 1].done);
}

TEST(LidarCamera, TrustRegionBoundsTheResult) {
  // The truth lies 1 deg / 2 cm from the guess; a 0.3 deg / 5 mm region must hold the result back.
  const CameraModel cam = smallCamera();
  const Pose truth = testing::lidarCameraTruth();
  const Pose guess = randomPerturbation(truth, 1.0, 0.02, 5);
  LidarCameraOptions o = fastOptions();
  o.max_rotation_deg = 0.3;
  o.max_translation_m = 0.005;
  NidCalibrator c({testing::twoPlaneFrame(cam, truth)}, cam, guess, o);
  const LidarCameraResult r = c.refine(guess);
  EXPECT_LE(rotationDifferenceDeg(r.T_lidar_camera, guess), 0.3 + 1e-9);
  EXPECT_LE(translationDifferenceM(r.T_lidar_camera, guess), 0.005 + 1e-9);
  EXPECT_LE(r.nid_final, r.nid_initial);
  o.max_rotation_deg = 0;
  EXPECT_THROW(NidCalibrator({testing::twoPlaneFrame(cam, truth)}, cam, guess, o), std::invalid_argument);
}

TEST(LidarCamera, OcclusionDropsPointsBehindASurface) {
  // Background points 8 m away behind the 2 m plane (left half) must not be sampled.
  const CameraModel cam = smallCamera();
  const Pose truth = testing::lidarCameraTruth();
  CalibFrame f = testing::twoPlaneFrame(cam, truth);
  const std::size_t surface_points = f.points_lidar.size();
  for (int y = 1; y < cam.height; y += 2)
    for (int x = 1; x < cam.width / 2 - 10; x += 2) {
      const auto ray = cam.unproject(Vec2(x, y));
      f.points_lidar.push_back((truth * Vec3(*ray / ray->z() * 8.0)).cast<float>());
      f.intensity.push_back(static_cast<float>((x * 7 + y * 13) % 100));
    }
  LidarCameraOptions o = fastOptions();
  o.max_points_per_frame = f.points_lidar.size();
  const NidCalibrator with({f}, cam, truth, o);
  o.occlusion = LidarCameraOptions::Occlusion::kNone;
  const NidCalibrator without({f}, cam, truth, o);
  const NidEvaluation ew = with.evaluate(truth), en = without.evaluate(truth);
  EXPECT_GT(en.points, f.points_lidar.size() * 9 / 10);
  EXPECT_LE(ew.points, surface_points);
  EXPECT_GT(ew.points, surface_points * 8 / 10);
  EXPECT_LT(ew.nid, en.nid);
}

TEST(LidarCamera, NoOverlapNamesTheFrame) {
  const CameraModel cam = smallCamera();
  const Pose truth = testing::lidarCameraTruth();
  CalibFrame f = testing::twoPlaneFrame(cam, truth);
  // Everything behind the camera.
  const Pose flipped = truth * makePose(expSO3(Vec3(0, M_PI, 0)), Vec3::Zero());
  NidCalibrator c({f}, cam, truth, fastOptions());
  try {
    c.refine(flipped);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no overlap"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("synthetic"), std::string::npos) << e.what();
  }
}

TEST(LidarCamera, BadInputsAreNamed) {
  const CameraModel cam = smallCamera();
  const Pose truth = testing::lidarCameraTruth();
  CalibFrame empty = testing::twoPlaneFrame(cam, truth);
  empty.name = "scan_0042.pcd";
  empty.points_lidar.clear();
  empty.intensity.clear();
  try {
    NidCalibrator c({empty}, cam, truth);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("scan_0042.pcd"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no points"), std::string::npos) << e.what();
  }
  CalibFrame small = testing::twoPlaneFrame(cam, truth);
  small.name = "img.png";
  cv::resize(small.image, small.image, cv::Size(100, 80));
  try {
    NidCalibrator c({small}, cam, truth);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("img.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("100x80"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("160x120"), std::string::npos) << e.what();
  }
  EXPECT_THROW(NidCalibrator({}, cam, truth), std::invalid_argument);
  LidarCameraOptions bad;
  bad.starts = 0;
  try {
    bad.check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("starts"), std::string::npos);
  }
}

TEST(LidarCamera, MapFramesFromScansAndTrajectory) {
  // Two scans of the same points from LiDAR poses 1 m apart; the map at the image time puts
  // them back where the LiDAR at that time sees them.
  Calibration calib;
  calib.camera = smallCamera();
  io::Recording rec;
  const TimeNs t0 = 1'000'000'000'000LL;
  std::vector<StampedPose> poses;
  for (int k = 0; k <= 20; ++k) poses.push_back({t0 + k * 100'000'000LL, makePose(Mat3::Identity(), Vec3(0.1 * k, 0, 0))});
  const Trajectory traj(poses);
  for (int k = 0; k < 2; ++k) {
    LidarScan s;
    s.stamp = t0 + (5 + k) * 100'000'000LL;
    s.has_point_times = false;
    const double x_lidar = 0.1 * (5 + k);
    s.points.push_back({static_cast<float>(3.0 - x_lidar), 0.f, 0.f, 10.f, 0.f, 0});
    rec.scans.push_back(s);
  }
  ImageFrame img;
  img.stamp = t0 + 5 * 100'000'000LL;
  img.image = cv::Mat(120, 160, CV_8UC1, cv::Scalar(0));
  rec.images.push_back(img);
  MapFrameOptions o;
  o.frames = 1;
  o.voxel_m = 0.01;
  const auto frames = buildMapFrames(rec, traj, calib, o);
  ASSERT_EQ(frames.size(), 1u);
  ASSERT_EQ(frames[0].points_lidar.size(), 1u);  // both scans land in one voxel
  EXPECT_NEAR(frames[0].points_lidar[0].x(), 2.5, 1e-4);
  io::Recording none;
  EXPECT_THROW(buildMapFrames(none, traj, calib, o), std::runtime_error);
}

TEST(LidarCamera, MapFramesPreferImagesTheMapCovers) {
  // Four images 5 s apart, a static rig; the scans around images 2 and 3 fill the view, the one
  // around image 1 has a single point in it, the one around image 0 sees only behind the camera.
  Calibration calib;
  calib.camera = smallCamera();
  io::Recording rec;
  const TimeNs t0 = 1'000'000'000'000LL, step = 5'000'000'000LL;
  const Trajectory traj({{t0 - step, Pose::Identity()}, {t0 + 4 * step, Pose::Identity()}});
  for (int k = 0; k < 4; ++k) {
    LidarScan s;
    s.stamp = t0 + k * step;
    s.has_point_times = false;
    const int n = k >= 2 ? 15 : 1;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const float x = n == 1 ? 0.f : -1.5f + 3.f * i / (n - 1), y = n == 1 ? 0.f : -1.1f + 2.2f * j / (n - 1);
        s.points.push_back({x, y, k == 0 ? -3.f : 3.f, 10.f, 0.f, 0});
      }
    rec.scans.push_back(s);
    ImageFrame img;
    img.stamp = s.stamp;
    img.image = cv::Mat(120, 160, CV_8UC1, cv::Scalar(0));
    rec.images.push_back(img);
  }
  MapFrameOptions o;
  o.frames = 2;
  o.candidates = 4;
  MapFramesReport rep;
  const auto frames = buildMapFrames(rec, traj, calib, o, &rep);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].points_lidar.size(), 225u);
  EXPECT_EQ(frames[1].points_lidar.size(), 225u);
  ASSERT_EQ(rep.coverage.size(), 2u);
  EXPECT_GT(rep.coverage[0], 0.05);  // scored on every 16th point: 14 of 225 here
  // Evenly spread instead (candidates 0): images 0 and 2.
  o.candidates = 0;
  const auto even = buildMapFrames(rec, traj, calib, o);
  ASSERT_EQ(even.size(), 2u);
  EXPECT_EQ(even[0].points_lidar.size(), 1u);
}

TEST(Pjlab, ReadersNameTheFile) {
  const auto dir = std::filesystem::temp_directory_path() / "calib_test_pjlab";
  std::filesystem::create_directories(dir);
  const std::string bad = (dir / "bad-intrinsic.json").string();
  std::ofstream(bad) << R"({"cam": {"param": {"img_dist_w": 10, "img_dist_h": 10, "cam_K": {"data": [[1, 0]]}}}})";
  try {
    readPjlabIntrinsics(bad);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cam_K"), std::string::npos);
  }
  // $CRACKSCAN_SHARED_DIR, else the compile-time <source>/../shared (src/calib/CMakeLists.txt).
  const char* shared = std::getenv("CRACKSCAN_SHARED_DIR");
#ifdef CALIB_TEST_SHARED_DIR
  const std::string base = shared ? shared : CALIB_TEST_SHARED_DIR;
#else
  const std::string base = shared ? shared : "";
#endif
  const std::string real = base + "/data/lidar-camera/manual_calib";
  if (base.empty() || !std::filesystem::exists(real)) GTEST_SKIP() << "no shared data at '" << real << "'";
  const PjlabSample s = loadPjlabDir(real);
  // LiDAR x (forward) is the camera's viewing direction: T_lidar_camera's z axis ~ +x.
  EXPECT_GT(s.calib.T_lidar_camera.rotation()(0, 2), 0.99);
  EXPECT_EQ(s.calib.camera.width, 1920);
}

}  // namespace
}  // namespace crackscan::calib
