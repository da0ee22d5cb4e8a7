#include "seg/prob_cache.h"

#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <stdexcept>

#include "core/atomic_file.h"

namespace crackscan::seg {
namespace fs = std::filesystem;

std::string probCachePath(const std::string& cache_dir, const std::string& image_name) {
  if (cache_dir.empty()) return {};
  return (fs::path(cache_dir) / (fs::path(image_name).stem().string() + "_prob16.png")).string();
}

cv::Mat cachedProbability(const std::string& cache_dir, const std::string& image_name, cv::Size size,
                          const std::function<cv::Mat()>& predict) {
  const std::string cached = probCachePath(cache_dir, image_name);
  cv::Mat prob;
  if (!cached.empty() && fs::exists(cached)) {
    const cv::Mat p16 = cv::imread(cached, cv::IMREAD_UNCHANGED);
    if (p16.type() != CV_16UC1 || p16.size() != size)
      throw std::runtime_error("segment eval: bad cached probability '" + cached + "'");
    p16.convertTo(prob, CV_32F, 1.0 / 65535);
    return prob;
  }
  prob = predict();
  if (!cached.empty()) {
    ensureDirectory(cache_dir);
    cv::Mat p16;
    prob.convertTo(p16, CV_16U, 65535.0);
    cv::imwrite(cached, p16);
  }
  return prob;
}

}  // namespace crackscan::seg
