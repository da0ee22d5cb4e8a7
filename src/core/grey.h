#pragma once
// One channel of an image in any of the recordings' layouts (grey, BGR, BGRA), depth kept.
#include <opencv2/core.hpp>

namespace crackscan {

/// BGR / BGRA -> grey (cv::cvtColor); a one-channel image is returned as it is (shared data).
cv::Mat greyOf(const cv::Mat& image);

}  // namespace crackscan
