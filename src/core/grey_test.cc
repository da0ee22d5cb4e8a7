#include "core/grey.h"

#include <gtest/gtest.h>

namespace crackscan {
namespace {

TEST(Grey, ColourLayoutsBecomeOneChannelWithTheirDepth) {
  const cv::Mat bgr(4, 5, CV_8UC3, cv::Scalar(10, 20, 30)), bgra(4, 5, CV_16UC4, cv::Scalar(100, 200, 300, 7));
  const cv::Mat g = greyOf(bgr), g16 = greyOf(bgra);
  EXPECT_EQ(g.type(), CV_8UC1);
  EXPECT_EQ(g.at<uchar>(0, 0), 22);  // 0.114 B + 0.587 G + 0.299 R = 21.85
  EXPECT_EQ(g16.type(), CV_16UC1);
  const cv::Mat one(3, 3, CV_32FC1, cv::Scalar(0.5));
  EXPECT_EQ(greyOf(one).data, one.data);  // not copied
}

}  // namespace
}  // namespace crackscan
