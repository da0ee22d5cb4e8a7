#include "refine/refine.h"

#include <opencv2/imgproc.hpp>

#include <stdexcept>

#include "refine/mask_ops.h"

namespace crackscan::refine {

MergeRule mergeRuleFromString(const std::string& s) {
  if (s == "union") return MergeRule::kUnion;
  if (s == "replace") return MergeRule::kReplace;
  throw std::invalid_argument("merge rule '" + s + "' is not one of union, replace");
}

std::string toString(MergeRule m) { return m == MergeRule::kUnion ? "union" : "replace"; }

void RefineOptions::check() const {
  prompts.check();
  qa.check();
  if (!(threshold > 0 && threshold < 1))
    throw std::invalid_argument("RefineOptions.threshold = " + std::to_string(threshold) + " is not in (0, 1)");
}

int RefineResult::accepted() const {
  int n = 0;
  for (const auto& c : crops) n += c.segmented && c.chosen >= 0;
  return n;
}
int RefineResult::rejected() const {
  int n = 0;
  for (const auto& c : crops) n += c.segmented && c.chosen < 0;
  return n;
}
int RefineResult::skipped() const {
  int n = 0;
  for (const auto& c : crops) n += !c.segmented;
  return n;
}

cv::Mat composeMask(const RefineResult& r, MergeRule rule, bool apply_qa) {
  cv::Mat out = r.base_mask.clone();
  std::vector<std::pair<const CropRecord*, int>> acc;
  for (const auto& c : r.crops) {
    if (!c.segmented || c.candidates.empty()) continue;
    const int idx = apply_qa ? c.chosen : 0;
    if (idx >= 0) acc.emplace_back(&c, idx);
  }
  if (rule == MergeRule::kReplace) {
    // Clear first, then add, so overlapping crops do not depend on their order.
    for (const auto& [c, idx] : acc) {
      const cv::Rect roi = c->crop.roi;
      out(roi).setTo(0, r.plan.area_labels(roi) == c->crop.key_area + 1);
    }
  }
  for (const auto& [c, idx] : acc) {
    cv::Mat o = out(c->crop.roi);
    cv::bitwise_or(o, c->candidates[idx], o);
  }
  return out;
}

RefineResult refineImage(const cv::Mat& bgr, const cv::Mat& base_prob, PromptSegmenter* segmenter,
                         const RefineOptions& opt) {
  opt.check();
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("refineImage: image must be a non-empty CV_8UC3 (BGR) image");
  if (base_prob.size() != bgr.size() || base_prob.type() != CV_32FC1)
    throw std::invalid_argument("refineImage: base probability must be CV_32FC1 of the image's size");
  RefineResult r;
  r.segmenter = segmenter ? segmenter->name() : "none";
  r.base_mask = base_prob > opt.threshold;
  if (!segmenter) {
    r.mask = r.base_mask.clone();
    return r;
  }
  r.plan = planPrompts(r.base_mask, base_prob, opt.prompts);
  for (const Crop& crop : r.plan.crops) {
    CropRecord rec;
    rec.crop = crop;
    if (crop.positives() < std::max(1, opt.prompts.min_positive)) {
      rec.skip_reason = "positives " + std::to_string(crop.positives()) + " < " +
                        std::to_string(std::max(1, opt.prompts.min_positive));
      r.crops.push_back(std::move(rec));
      continue;
    }
    segmenter->setImage(bgr(crop.roi).clone());
    segmenter->setBasePrior(base_prob(crop.roi).clone());
    const auto masks = segmenter->segment(crop.prompts, opt.multimask);
    rec.segmented = true;
    for (const auto& m : masks) {
      if (m.mask.size() != crop.roi.size() || m.mask.channels() != 1)
        throw std::runtime_error("refineImage: segmenter '" + r.segmenter + "' returned a " +
                                 std::to_string(m.mask.cols) + "x" + std::to_string(m.mask.rows) +
                                 " mask for a " + std::to_string(crop.roi.width) + "x" +
                                 std::to_string(crop.roi.height) + " crop");
      rec.candidates.push_back(toBinary(m.mask));
      rec.predicted_iou.push_back(m.predicted_iou);
      if (!opt.multimask) break;
    }
    if (rec.candidates.empty()) {
      rec.qa.push_back(QaResult{false, "segmenter returned no mask"});
    } else {
      const cv::Mat base_crop = r.base_mask(crop.roi);
      for (size_t i = 0; i < rec.candidates.size(); ++i) {
        rec.qa.push_back(assessCrop(base_crop, rec.candidates[i], opt.qa));
        if (rec.qa.back().accepted) {
          rec.chosen = static_cast<int>(i);
          break;
        }
      }
    }
    r.crops.push_back(std::move(rec));
  }
  r.mask = composeMask(r, opt.merge, opt.apply_qa);
  return r;
}

nlohmann::json refineLog(const RefineResult& r) {
  using nlohmann::json;
  auto rect = [](const cv::Rect& b) { return json{b.x, b.y, b.width, b.height}; };
  json j;
  j["segmenter"] = r.segmenter;
  j["image_size"] = {r.base_mask.cols, r.base_mask.rows};
  j["base_pixels"] = r.base_mask.empty() ? 0 : cv::countNonZero(r.base_mask);
  j["final_pixels"] = r.mask.empty() ? 0 : cv::countNonZero(r.mask);
  j["crops_accepted"] = r.accepted();
  j["crops_rejected"] = r.rejected();
  j["crops_skipped"] = r.skipped();
  j["key_areas"] = json::array();
  for (const auto& a : r.plan.areas)
    j["key_areas"].push_back({{"box_xywh", rect(a.box)}, {"pixels", a.pixels}, {"width_px", a.width_px}});
  j["crops"] = json::array();
  for (const auto& c : r.crops) {
    json cj;
    cj["roi_xywh"] = rect(c.crop.roi);
    cj["key_area"] = c.crop.key_area;
    cj["prompts_xyl"] = json::array();  // image coordinates
    for (const auto& p : c.crop.prompts)
      cj["prompts_xyl"].push_back({p.xy.x + c.crop.roi.x, p.xy.y + c.crop.roi.y, p.label});
    if (!c.segmented) {
      cj["decision"] = "skipped";
      cj["reason"] = c.skip_reason;
    } else {
      cj["decision"] = c.chosen >= 0 ? "accepted" : "rejected";
      cj["reason"] = c.qa.empty() ? "" : c.qa.back().reason;
      cj["chosen_candidate"] = c.chosen;
      cj["predicted_iou"] = c.predicted_iou;
      cj["qa"] = json::array();
      for (const auto& q : c.qa)
        cj["qa"].push_back({{"accepted", q.accepted}, {"reason", q.reason},
                            {"max_edt_base", q.max_edt_base}, {"max_edt_refined", q.max_edt_refined},
                            {"holes_base", q.holes_base}, {"holes_refined", q.holes_refined},
                            {"components_base", q.components_base},
                            {"components_refined", q.components_refined},
                            {"base_coverage", q.base_coverage}, {"area_ratio", q.area_ratio}});
    }
    j["crops"].push_back(std::move(cj));
  }
  return j;
}

cv::Mat drawOverlay(const cv::Mat& bgr, const RefineResult& r) {
  cv::Mat out = bgr.clone();
  if (r.base_mask.empty() || r.mask.empty()) return out;
  cv::Mat tint = out.clone();
  tint.setTo(cv::Scalar(0, 255, 255), r.base_mask & r.mask);   // kept: yellow
  tint.setTo(cv::Scalar(0, 255, 0), r.mask & ~r.base_mask);    // added: green
  tint.setTo(cv::Scalar(0, 0, 255), r.base_mask & ~r.mask);    // removed: red
  cv::addWeighted(out, 0.4, tint, 0.6, 0, out);
  for (const auto& c : r.crops) {
    const cv::Scalar col = !c.segmented ? cv::Scalar(160, 160, 160)
                           : c.chosen >= 0 ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 0, 255);
    cv::rectangle(out, c.crop.roi, col, 1);
  }
  for (const auto& c : r.crops)
    for (const auto& p : c.crop.prompts) {
      const cv::Point q(cvRound(p.xy.x) + c.crop.roi.x, cvRound(p.xy.y) + c.crop.roi.y);
      cv::circle(out, q, 3, p.label ? cv::Scalar(255, 0, 255) : cv::Scalar(255, 255, 0), cv::FILLED);
    }
  return out;
}

}  // namespace crackscan::refine
