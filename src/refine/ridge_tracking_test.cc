#include "refine/ridge_tracking.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <random>
#include <stdexcept>

namespace crackscan::refine {
namespace {

/// Textured background (180 +- noise) with a crack along y = 150 + 0.1 (x - 50): 3 px wide and
/// dark for x in [50, 150), then 1 px wide and fainter up to x = 300, then nothing.
cv::Mat crackImage(cv::Mat* mask_wide_part) {
  cv::Mat img(300, 400, CV_8UC1);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 4);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) img.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(180 + noise(rng));
  auto yAt = [](double x) { return 150 + 0.1 * (x - 50); };
  cv::line(img, {50, static_cast<int>(yAt(50))}, {150, static_cast<int>(yAt(150))}, cv::Scalar(60), 3);
  cv::line(img, {150, static_cast<int>(yAt(150))}, {300, static_cast<int>(yAt(300))}, cv::Scalar(120), 1);
  *mask_wide_part = cv::Mat::zeros(img.size(), CV_8U);
  cv::line(*mask_wide_part, {50, static_cast<int>(yAt(50))}, {150, static_cast<int>(yAt(150))}, cv::Scalar(255), 3);
  return img;
}

TEST(RidgeTracking, FollowsTheThinTailAndStopsAtItsEnd) {
  cv::Mat mask;
  const cv::Mat img = crackImage(&mask);
  const RidgeTrackResult r = extendAlongRidges(mask, img);
  EXPECT_EQ(r.ends, 2);
  EXPECT_GE(r.extended, 1);
  // The tail (x 150-300) is covered, nothing beyond x = 310, and no track runs elsewhere.
  int covered = 0;
  for (int x = 155; x <= 295; ++x) {
    const int y = static_cast<int>(150 + 0.1 * (x - 50));
    bool hit = false;
    for (int dy = -2; dy <= 2; ++dy) hit = hit || r.added.at<std::uint8_t>(y + dy, x) > 0;
    covered += hit;
  }
  EXPECT_GT(covered, 130);
  EXPECT_EQ(cv::countNonZero(r.added.colRange(312, 400)), 0);
  EXPECT_EQ(cv::countNonZero(r.added.colRange(0, 45)), 0);
  EXPECT_EQ(cv::countNonZero(r.added & mask), 0);
  EXPECT_LT(r.length_px, 175);
}

TEST(RidgeTracking, NoRidgeNoExtension) {
  cv::Mat mask;
  cv::Mat img = crackImage(&mask);
  img.setTo(180);  // the crack is gone from the image; the mask stays
  const RidgeTrackResult r = extendAlongRidges(mask, img);
  EXPECT_EQ(r.extended, 0);
  EXPECT_EQ(cv::countNonZero(r.added), 0);
}

TEST(RidgeTracking, BadInputsAreNamed) {
  cv::Mat mask;
  const cv::Mat img = crackImage(&mask);
  EXPECT_THROW(extendAlongRidges(mask(cv::Rect(0, 0, 100, 100)), img), std::invalid_argument);
  EXPECT_THROW(extendAlongRidges(cv::Mat(), img), std::invalid_argument);
  RidgeTrackOptions o;
  o.step_px = 0;
  try {
    extendAlongRidges(mask, img, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("step_px"), std::string::npos);
  }
}

}  // namespace
}  // namespace crackscan::refine
