#pragma once
// Quality assessment of a refined crop against the base mask (paper section 2): abnormal
// thickening (width ratio), new holes (contours with a parent), broken topology; plus two checks
// the paper leaves implicit (the refined mask must keep part of the base crack and must not
// flood the crop).
#include <opencv2/core.hpp>

#include <limits>
#include <string>

namespace crackscan::refine {

struct QaOptions {
  double tau_w = 2;               ///< reject when max EDT(refined) > tau_w * max EDT(base) (paper: 2)
  int max_new_holes = 0;          ///< reject when holes(refined) - holes(base) exceeds this
  double min_hole_area_px = 0;    ///< [px] smaller holes are not counted (0 = every hole, paper)
  int max_new_components = 1;     ///< reject when components(refined) - components(base) exceeds this
  double min_base_coverage = 0.2; ///< reject when the refined mask covers less than this fraction of
                                  ///< the base crack pixels (it segmented something else); 0 = off
  double max_area_ratio = 4;      ///< reject when area(refined) > this x area(base); inf = off
  void check() const;             ///< throws std::invalid_argument naming the field
};

/// The YAML keys of QaOptions (core/field_visitor.h).
template <class V>
void visitFields(QaOptions& o, V& v) {
  v("tau_w", o.tau_w, "reject when max EDT(refined) > tau_w max EDT(base) (paper 2)");
  v("max_new_holes", o.max_new_holes, "reject when the refined mask gains more holes");
  v("max_new_components", o.max_new_components, "reject when it gains more components");
  v("min_base_coverage", o.min_base_coverage, "reject when it covers less of the base mask");
  v("max_area_ratio", o.max_area_ratio, "reject when it is this much larger");
}

struct QaResult {
  bool accepted = false;
  std::string reason;             ///< "ok" or the first failed check, e.g. "width ratio 3.1 > 2"
  double max_edt_base = 0, max_edt_refined = 0;
  int holes_base = 0, holes_refined = 0;
  int components_base = 0, components_refined = 0;
  double base_coverage = 0;       ///< |refined & base| / |base|
  double area_ratio = 0;          ///< |refined| / |base|
};

/// Both masks CV_8U of the same size, non-zero = crack. An empty refined mask is rejected.
QaResult assessCrop(const cv::Mat& base_crop, const cv::Mat& refined_crop, const QaOptions& opt);

}  // namespace crackscan::refine
