// Ridge tracking time on one image and mask: ridge_bench IMAGE MASK [REPEATS] (median of the repeats).
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "refine/ridge_tracking.h"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: ridge_bench IMAGE MASK [REPEATS]\n");
    return 2;
  }
  const cv::Mat img = cv::imread(argv[1], cv::IMREAD_COLOR), mask = cv::imread(argv[2], cv::IMREAD_GRAYSCALE);
  if (img.empty() || mask.empty()) {
    std::fprintf(stderr, "cannot read %s or %s\n", argv[1], argv[2]);
    return 1;
  }
  const int repeats = argc > 3 ? std::stoi(argv[3]) : 5;
  std::vector<double> ms;
  crackscan::refine::RidgeTrackResult r;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    r = crackscan::refine::extendAlongRidges(mask, img);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  std::printf("%dx%d: %d ends, %d extended by %.0f px; median %.1f ms (min %.1f, %d runs)\n", img.cols, img.rows, r.ends,
              r.extended, r.length_px, ms[ms.size() / 2], ms.front(), repeats);
  return 0;
}
