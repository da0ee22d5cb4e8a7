#include "core/grey.h"

#include <opencv2/imgproc.hpp>

namespace crackscan {

cv::Mat greyOf(const cv::Mat& image) {
  cv::Mat g;
  if (image.channels() == 3)
    cv::cvtColor(image, g, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4)
    cv::cvtColor(image, g, cv::COLOR_BGRA2GRAY);
  else
    g = image;
  return g;
}

}  // namespace crackscan
