// Trials + medoid (refine_trials.h) and the calib commands' file helpers (report_io.h).
#include "calib/refine_trials.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>

#include "calib/report_io.h"
#include "calib/test_scene.h"

namespace crackscan::calib {
namespace {

namespace fs = std::filesystem;

CameraModel smallCamera() { return testing::smallCamera(false); }
/// The medoid machinery, free of the observability hold (lidar_camera_test.cc tests that).
LidarCameraOptions fastOptions() {
  LidarCameraOptions o = testing::fastNidOptions(1, 1);
  o.hold_unobserved = false;
  return o;
}

TEST(RefineTrials, MedoidIsATrialAndChangesReferToTheGuess) {
  const CameraModel cam = smallCamera();
  const Pose truth = testing::lidarCameraTruth();
  const Pose guess = randomPerturbation(truth, 0.5, 0.01, 3);
  NidCalibrator c({testing::twoPlaneFrame(cam, truth)}, cam, guess, fastOptions());
  const TrialsRefinement t = refineByTrials(c, guess, 3, 0.5, 0.01, 1, truth);
  ASSERT_EQ(t.trials.trials.size(), 3u);
  ASSERT_EQ(t.rotation_error_deg.size(), 3u);
  EXPECT_TRUE(t.result.T_lidar_camera.isApprox(t.trials.T_median));
  EXPECT_TRUE(t.result.T_initial.isApprox(guess));
  EXPECT_DOUBLE_EQ(t.result.nid_initial, c.evaluate(guess).nid);
  EXPECT_DOUBLE_EQ(t.result.rotation_change_deg, rotationDifferenceDeg(guess, t.result.T_lidar_camera));
  EXPECT_LT(rotationDifferenceDeg(t.result.T_lidar_camera, truth), 0.3);
  nlohmann::json j;
  addTrialsJson(t, j);
  EXPECT_EQ(j["trials"].size(), 3u);
  EXPECT_TRUE(j["trials"][0].contains("rotation_error_deg"));
  EXPECT_DOUBLE_EQ(j["rotation_error_deg"]["median"].get<double>(), upperMedian(t.rotation_error_deg));
  // Without truth: no error members.
  const TrialsRefinement u = refineByTrials(c, guess, 2, 0.5, 0.01, 1);
  EXPECT_TRUE(u.rotation_error_deg.empty());
  nlohmann::json k;
  addTrialsJson(u, k);
  EXPECT_FALSE(k.contains("rotation_error_deg"));
  EXPECT_THROW(refineByTrials(c, guess, 0, 0.5, 0.01, 1), std::invalid_argument);
}

TEST(RefineTrials, UpperMedian) {
  EXPECT_EQ(upperMedian({}), 0.0);
  EXPECT_EQ(upperMedian({3, 1, 2}), 2.0);
  EXPECT_EQ(upperMedian({4, 1, 3, 2}), 3.0);
}

TEST(ReportIo, ScaleFramesAndReportDir) {
  const CameraModel cam = smallCamera();
  std::vector<CalibFrame> frames{testing::twoPlaneFrame(cam, testing::lidarCameraTruth())};
  frames[0].mask = cv::Mat(cam.height, cam.width, CV_8UC1, cv::Scalar(255));
  const CameraModel half = scaleFrames(frames, cam, 0.5);
  EXPECT_EQ(half.width, 80);
  EXPECT_EQ(frames[0].image.cols, 80);
  EXPECT_EQ(frames[0].mask.rows, 60);
  EXPECT_THROW(scaleFrames(frames, cam, 0.5), std::runtime_error);  // images no longer the camera's size
  EXPECT_EQ(scaleFrames(frames, cam, 1.0).width, cam.width);
  EXPECT_EQ(reportDir("out/calib.yaml", ""), "out/calib_report");
  EXPECT_EQ(reportDir("out/calib.yaml", "r"), "r");
}

TEST(ReportIo, BoardImagesAreListedAndNamed) {
  const fs::path dir = fs::temp_directory_path() / "crackscan_report_io_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  EXPECT_THROW(listBoardImages(dir.string()), std::runtime_error);
  const cv::Mat grey(40, 60, CV_8UC1, cv::Scalar(128));
  cv::imwrite((dir / "b.PNG").string(), grey);
  cv::imwrite((dir / "a.png").string(), grey);
  cv::imwrite((dir / "c.png").string(), cv::Mat(30, 60, CV_8UC1, cv::Scalar(128)));
  const auto files = listBoardImages(dir.string());
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(fs::path(files[0]).filename(), "a.png");
  BoardSpec board;
  EXPECT_THROW(detectBoards(files, board), std::runtime_error);  // c.png has another size
  const BoardDetections d = detectBoards({files[0], files[1]}, board);
  EXPECT_TRUE(d.views.empty());
  EXPECT_EQ(d.missed.size(), 2u);
  EXPECT_EQ(d.size, cv::Size(60, 40));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace crackscan::calib
