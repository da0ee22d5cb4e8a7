#include "seg/refine_eval.h"

#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <filesystem>

#include "core/atomic_file.h"
#include "seg/prob_cache.h"

namespace crackscan::seg {
namespace {

void addFragmentation(refine::Fragmentation& a, const refine::Fragmentation& f) {
  a.truth_cracks += f.truth_cracks, a.cracks_hit += f.cracks_hit, a.fragments += f.fragments;
}

}  // namespace

nlohmann::json metricsJson(const SegMetrics& s) {
  return nlohmann::json{{"images", s.image_iou.size()}, {"iou", s.iou()},
                        {"mean_image_iou", s.meanImageIou()}, {"precision", s.total.precision()},
                        {"recall", s.total.recall()}, {"f1", s.total.f1()},
                        {"tp", s.total.tp}, {"fp", s.total.fp}, {"fn", s.total.fn}, {"tn", s.total.tn}};
}

void mergeMetrics(SegMetrics& a, const SegMetrics& b) {
  a.total.add(b.total);
  a.image_iou.insert(a.image_iou.end(), b.image_iou.begin(), b.image_iou.end());
}

void RefineEvalAcc::add(const refine::RefineResult& r, const cv::Mat& truth) {
  final_mask.addImage(r.mask, truth);
  base.addImage(r.base_mask, truth);
  addFragmentation(frag["final"], refine::fragmentation(r.mask, truth));
  addFragmentation(frag["base"], refine::fragmentation(r.base_mask, truth));
  for (auto rule : {refine::MergeRule::kUnion, refine::MergeRule::kReplace})
    for (bool qa : {true, false}) {
      const std::string k = refine::toString(rule) + (qa ? "_qa" : "_noqa");
      const cv::Mat m = refine::composeMask(r, rule, qa);
      variants[k].addImage(m, truth);
      addFragmentation(frag[k], refine::fragmentation(m, truth));
    }
  accepted += r.accepted();
  rejected += r.rejected();
  skipped += r.skipped();
}

void RefineEvalAcc::add(const RefineEvalAcc& o) {
  mergeMetrics(final_mask, o.final_mask);
  mergeMetrics(base, o.base);
  for (const auto& [k, v] : o.variants) mergeMetrics(variants[k], v);
  for (const auto& [k, f] : o.frag) addFragmentation(frag[k], f);
  accepted += o.accepted, rejected += o.rejected, skipped += o.skipped, seconds += o.seconds;
}

nlohmann::json RefineEvalAcc::json() const {
  nlohmann::json j = metricsJson(final_mask);
  j["base"] = metricsJson(base);
  for (const auto& [k, v] : variants) j["variants"][k] = metricsJson(v);
  j["crops"] = {{"accepted", accepted}, {"rejected", rejected}, {"skipped", skipped}};
  // Fragments per truth crack (predicted components touching each touched truth component).
  for (const auto& [k, f] : frag)
    j["fragments_per_crack"][k] = {{"value", f.perCrack()}, {"truth_cracks", f.truth_cracks},
                                   {"cracks_hit", f.cracks_hit}, {"fragments", f.fragments}};
  j["refine_seconds"] = seconds;
  return j;
}

RefineEvalAcc evaluateRefined(LoadedModel& m, const std::vector<Sample>& samples, const PredictOptions& predict,
                              refine::PromptSegmenter* segmenter, const refine::RefineOptions& ropt,
                              const RefineEvalOptions& options, const ProgressCallback& progress) {
  namespace fs = std::filesystem;
  RefineEvalAcc acc;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& smp = samples[i];
    const cv::Mat prob = cachedProbability(options.prob_cache, smp.name, smp.image.size(), [&] {
      return predictProbability(m.net, m.norm, smp.image, predict);
    });
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = refine::refineImage(smp.image, prob, segmenter, ropt);
    acc.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    acc.add(r, smp.mask);
    if (!options.log_dir.empty()) {
      const std::string stem = (fs::path(options.log_dir) / fs::path(smp.name).stem()).string();
      writeFileAtomically(stem + "_refine.json", refine::refineLog(r).dump(1));
      cv::imwrite(stem + "_overlay.png", refine::drawOverlay(smp.image, r));
    }
    if (progress) progress(i + 1, samples.size());
  }
  return acc;
}

}  // namespace crackscan::seg
