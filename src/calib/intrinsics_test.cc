#include "calib/intrinsics.h"

#include <gtest/gtest.h>

#include "calib/test_scene.h"

namespace crackscan::calib {
namespace {

TEST(Intrinsics, RenderedChessboardRecoversTheCamera) {
  CameraModel cam;
  cam.width = 320, cam.height = 240;
  cam.fx = 260, cam.fy = 262, cam.cx = 161.3, cam.cy = 118.6;
  cam.dist = {-0.12, 0.03, 0.0005, -0.0004, 0};
  BoardSpec board;
  board.rows = 5, board.cols = 7, board.square_m = 0.04;
  const auto poses = testing::boardPoses(10, board.rows, board.cols, board.square_m, 0.55, 0.8, 30, 0.15, 3);
  const auto images = renderChessboardViews(cam, poses, board.rows, board.cols, board.square_m, 3);
  std::vector<BoardView> views;
  for (std::size_t i = 0; i < images.size(); ++i) {
    BoardView v;
    v.name = "view" + std::to_string(i);
    if (detectBoard(images[i], board, v)) views.push_back(v);
  }
  ASSERT_GE(views.size(), 8u);
  // One bad view (detections shifted by a few pixels) must be rejected.
  BoardView bad = views[0];
  bad.name = "bad";
  for (std::size_t k = 0; k < bad.image_points.size(); ++k) bad.image_points[k] += cv::Point2f(k % 2 ? 4.f : -4.f, 3.f);
  views.push_back(bad);
  const auto r = calibrateIntrinsics(views, cv::Size(cam.width, cam.height), board);
  EXPECT_FALSE(r.view_used.back());
  EXPECT_EQ(r.views_rejected, 1);
  EXPECT_NEAR(r.camera.fx / cam.fx, 1.0, 0.01);
  EXPECT_NEAR(r.camera.fy / cam.fy, 1.0, 0.01);
  EXPECT_NEAR(r.camera.cx, cam.cx, 2.0);
  EXPECT_LT(r.rms_px, 0.3);
  EXPECT_GT(r.coverage, 0.2);
  EXPECT_FALSE(drawCoverage(views, r, cv::Size(cam.width, cam.height)).empty());
}

TEST(Intrinsics, TooFewViewsIsAnError) {
  BoardSpec board;
  std::vector<BoardView> views(2);
  try {
    calibrateIntrinsics(views, cv::Size(100, 100), board);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("usable views"), std::string::npos);
  }
  board.rows = 1;
  EXPECT_THROW(board.check(), std::invalid_argument);
  BoardView v;
  EXPECT_FALSE(detectBoard(cv::Mat(50, 50, CV_8UC1, cv::Scalar(128)), BoardSpec{}, v));
}

}  // namespace
}  // namespace crackscan::calib
