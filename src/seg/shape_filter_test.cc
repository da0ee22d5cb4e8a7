#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>

#include "seg/shape_filter.h"

using namespace crackscan::seg;

namespace {

/// A meandering crack: a smooth random-looking polyline from the left to the right edge.
void drawCrack(cv::Mat& m, int y0, int thickness) {
  std::vector<cv::Point> pts;
  for (int x = 0; x < m.cols; x += 4) {
    const double y = y0 + 18 * std::sin(x / 23.0) + 9 * std::sin(x / 7.3 + 1.0);
    pts.emplace_back(x, static_cast<int>(std::lround(y)));
  }
  cv::polylines(m, pts, false, cv::Scalar(255), thickness, cv::LINE_8);
}

/// A straight line broken into pieces (a joint the network found only in parts).
void drawBrokenLine(cv::Mat& m, cv::Point2d a, cv::Point2d b, int thickness, double piece, double gap) {
  const double len = cv::norm(b - a);
  const cv::Point2d d = (b - a) / len;
  for (double t = 0; t < len; t += piece + gap) {
    const cv::Point2d p = a + d * t, q = a + d * std::min(len, t + piece);
    cv::line(m, cv::Point(cvRound(p.x), cvRound(p.y)), cv::Point(cvRound(q.x), cvRound(q.y)), cv::Scalar(255),
             thickness, cv::LINE_8);
  }
}

}  // namespace

TEST(ShapeFilter, BrokenJointRemovedCrossingCrackKept) {
  cv::Mat m = cv::Mat::zeros(512, 512, CV_8U), crack = m.clone(), joint = m.clone();
  drawCrack(crack, 250, 2);
  // Tilted by ~0.7 deg, as a joint under a slightly rotated camera.
  drawBrokenLine(joint, {120, 0}, {126, 511}, 2, 50, 14);
  m = crack | joint;
  const ShapeFilterResult r = filterCrackShapes(m);
  EXPECT_EQ(r.lines, 1);
  const double joint_px = cv::countNonZero(joint & ~crack);
  const double crack_px = cv::countNonZero(crack);
  EXPECT_GT(cv::countNonZero(joint & ~crack & r.removed) / joint_px, 0.97);
  // Only the crossing (the joint's band) is taken from the crack.
  EXPECT_GT(cv::countNonZero(crack & r.mask) / crack_px, 0.97);
  EXPECT_EQ(cv::countNonZero(r.mask & r.removed), 0);
}

TEST(ShapeFilter, MeanderingCracksAndShortLinesStay) {
  cv::Mat m = cv::Mat::zeros(400, 600, CV_8U);
  drawCrack(m, 100, 3);
  drawCrack(m, 300, 1);
  cv::line(m, {50, 180}, {130, 190}, cv::Scalar(255), 2);  // 80 px: shorter than 120 (0.3 x 400)
  const ShapeFilterResult r = filterCrackShapes(m);
  EXPECT_EQ(r.lines, 0);
  EXPECT_EQ(cv::countNonZero(r.removed), 0);
  EXPECT_EQ(cv::countNonZero(r.mask), cv::countNonZero(m));
}

TEST(ShapeFilter, StraightJointRemovedWholeWideStraightCrackKept) {
  cv::Mat m = cv::Mat::zeros(300, 300, CV_8U);
  cv::line(m, {0, 150}, {299, 146}, cv::Scalar(255), 4);
  ShapeFilterResult r = filterCrackShapes(m);
  EXPECT_GE(r.lines, 1);
  EXPECT_EQ(cv::countNonZero(r.mask), 0);
  // 13 px wide (half-width 6.5 > 4): a wide crack's smooth centreline, not a joint.
  m.setTo(0);
  cv::line(m, {0, 150}, {299, 146}, cv::Scalar(255), 13);
  r = filterCrackShapes(m);
  EXPECT_EQ(r.lines, 0);
  EXPECT_EQ(cv::countNonZero(r.mask), cv::countNonZero(m));
}

TEST(ShapeFilter, ScaledOptionsFollowTheMaskResolution) {
  // The 4 px joint of the test above on a mask at 2.5x resolution (10 px): too wide for the
  // defaults, removed with the options scaled to that resolution.
  cv::Mat m = cv::Mat::zeros(750, 750, CV_8U);
  cv::line(m, {0, 375}, {749, 365}, cv::Scalar(255), 10);
  EXPECT_EQ(cv::countNonZero(filterCrackShapes(m).mask), cv::countNonZero(m));
  const ShapeFilterOptions s = scaledShapeFilterOptions(ShapeFilterOptions{}, 2.5);
  EXPECT_DOUBLE_EQ(s.max_half_width_px, 10.0);
  EXPECT_DOUBLE_EQ(s.min_elongation, ShapeFilterOptions{}.min_elongation);  // a ratio: unscaled
  EXPECT_EQ(cv::countNonZero(filterCrackShapes(m, s).mask), 0);
  EXPECT_THROW(scaledShapeFilterOptions(ShapeFilterOptions{}, 0), std::invalid_argument);
}

TEST(ShapeFilter, DegenerateInputs) {
  EXPECT_THROW(filterCrackShapes(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(filterCrackShapes(cv::Mat::zeros(10, 10, CV_32F)), std::invalid_argument);
  const ShapeFilterResult empty = filterCrackShapes(cv::Mat::zeros(64, 64, CV_8U));
  EXPECT_EQ(empty.lines, 0);
  EXPECT_EQ(cv::countNonZero(empty.mask), 0);
  ShapeFilterOptions bad;
  bad.max_deviation_px = 0;
  try {
    filterCrackShapes(cv::Mat::zeros(64, 64, CV_8U), bad);
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_deviation_px"), std::string::npos);
  }
}

TEST(ShapeFilter, CompactBlobsRemovedThinCracksKept) {
  cv::Mat m = cv::Mat::zeros(300, 300, CV_8U), crack = m.clone();
  drawCrack(crack, 150, 2);
  m = crack.clone();
  cv::circle(m, {60, 40}, 8, cv::Scalar(255), cv::FILLED);         // a pore
  cv::ellipse(m, {200, 60}, {14, 7}, 30, 0, 360, cv::Scalar(255), cv::FILLED);  // a stain
  cv::line(m, {230, 250}, {250, 262}, cv::Scalar(255), 1);         // a short crack piece stays
  ShapeFilterResult r = filterCrackShapes(m);
  EXPECT_EQ(r.blobs, 2);
  EXPECT_EQ(cv::countNonZero(r.mask & ~crack), cv::countNonZero(m(cv::Rect(220, 240, 40, 30))));
  EXPECT_EQ(cv::countNonZero(crack & ~r.mask), 0);
  ShapeFilterOptions keep;
  keep.blobs = false;
  r = filterCrackShapes(m, keep);
  EXPECT_EQ(r.blobs, 0);
  EXPECT_EQ(cv::countNonZero(r.mask), cv::countNonZero(m));
}
