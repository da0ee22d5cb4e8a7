#include "refine/quality.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "refine/mask_ops.h"

namespace crackscan::refine {

namespace {
std::string fmt2(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}
}  // namespace

void QaOptions::check() const {
  auto bad = [](const char* f, double v) {
    throw std::invalid_argument(std::string("QaOptions.") + f + " = " + std::to_string(v) + " is invalid");
  };
  if (!(tau_w > 0)) bad("tau_w", tau_w);
  if (max_new_holes < 0) bad("max_new_holes", max_new_holes);
  if (!(min_hole_area_px >= 0)) bad("min_hole_area_px", min_hole_area_px);
  if (max_new_components < 0) bad("max_new_components", max_new_components);
  if (!(min_base_coverage >= 0 && min_base_coverage <= 1)) bad("min_base_coverage", min_base_coverage);
  if (!(max_area_ratio > 0)) bad("max_area_ratio", max_area_ratio);
}

QaResult assessCrop(const cv::Mat& base_crop, const cv::Mat& refined_crop, const QaOptions& opt) {
  if (base_crop.size() != refined_crop.size())
    throw std::invalid_argument("assessCrop: base and refined crops differ in size");
  const cv::Mat b = toBinary(base_crop), r = toBinary(refined_crop);
  QaResult q;
  const int nb = cv::countNonZero(b), nr = cv::countNonZero(r);
  q.max_edt_base = maxEdt(b);
  q.max_edt_refined = maxEdt(r);
  q.holes_base = countHoles(b, opt.min_hole_area_px);
  q.holes_refined = countHoles(r, opt.min_hole_area_px);
  q.components_base = countComponents(b);
  q.components_refined = countComponents(r);
  q.base_coverage = nb > 0 ? static_cast<double>(cv::countNonZero(b & r)) / nb : 1.0;
  q.area_ratio = nb > 0 ? static_cast<double>(nr) / nb : (nr > 0 ? INFINITY : 1.0);
  if (nr == 0) {
    q.reason = "empty refined mask";
  } else if (q.max_edt_refined > opt.tau_w * q.max_edt_base) {
    q.reason = "width ratio " + fmt2(q.max_edt_refined / std::max(q.max_edt_base, 1e-9)) + " > " + fmt2(opt.tau_w);
  } else if (q.holes_refined - q.holes_base > opt.max_new_holes) {
    q.reason = "holes " + std::to_string(q.holes_base) + " -> " + std::to_string(q.holes_refined);
  } else if (q.components_refined - q.components_base > opt.max_new_components) {
    q.reason = "components " + std::to_string(q.components_base) + " -> " + std::to_string(q.components_refined);
  } else if (q.base_coverage < opt.min_base_coverage) {
    q.reason = "base coverage " + fmt2(q.base_coverage) + " < " + fmt2(opt.min_base_coverage);
  } else if (q.area_ratio > opt.max_area_ratio) {
    q.reason = "area ratio " + fmt2(q.area_ratio) + " > " + fmt2(opt.max_area_ratio);
  } else {
    q.accepted = true;
    q.reason = "ok";
  }
  return q;
}

}  // namespace crackscan::refine
