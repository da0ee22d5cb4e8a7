#pragma once
// Base crack probabilities cached as 16-bit PNGs (DIR/<stem>_prob16.png), so that refinement
// experiments on one model and set skip the network.
#include <opencv2/core.hpp>

#include <functional>
#include <string>

namespace crackscan::seg {

/// DIR/<stem of image_name>_prob16.png ("" when `cache_dir` is empty).
std::string probCachePath(const std::string& cache_dir, const std::string& image_name);

/// The cached probability (CV_32F in [0, 1]) when the file exists, else `predict()`, written to the
/// cache (16 bit) when `cache_dir` is set. Throws naming the file when the cached image is not
/// 16-bit grey of `size`.
cv::Mat cachedProbability(const std::string& cache_dir, const std::string& image_name, cv::Size size,
                          const std::function<cv::Mat()>& predict);

}  // namespace crackscan::seg
