// Ridge tracking time on one image and mask: ridge_bench IMAGE MASK [REPEATS] (median of the repeats).
#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "refine/ridge_tracking.h"

int main(int argc, char** argv) {
  CLI::App app{"Ridge tracking (refine::extendAlongRidges) time on one image and mask"};
  std::string image_path, mask_path;
  int repeats = 5;
  app.add_option("image", image_path, "colour image")->required()->check(CLI::ExistingFile);
  app.add_option("mask", mask_path, "crack mask (0/255)")->required()->check(CLI::ExistingFile);
  app.add_option("repeats", repeats, "runs (median)")->capture_default_str()->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  const cv::Mat img = cv::imread(image_path, cv::IMREAD_COLOR), mask = cv::imread(mask_path, cv::IMREAD_GRAYSCALE);
  if (img.empty() || mask.empty()) {
    std::fprintf(stderr, "cannot read %s or %s\n", image_path.c_str(), mask_path.c_str());
    return 1;
  }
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
