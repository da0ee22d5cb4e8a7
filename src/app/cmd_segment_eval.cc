// `crackscan segment eval`: crack IoU / precision / recall / F1 over labelled sets, optionally after
// prompt-based refinement (seg/refine_eval.h).
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/segment_args.h"
#include "core/atomic_file.h"
#include "core/progress.h"
#include "seg/infer.h"
#include "seg/model_io.h"
#include "seg/refine_eval.h"

namespace crackscan::app {
namespace {
namespace fs = std::filesystem;

struct EvalArgs {
  std::string model, log_dir, prob_cache;
  std::vector<std::string> data;
  seg::PredictOptions opt;
  bool json = false;
  float threshold = -1;
  int threads = 2;
  std::string device = "cpu";
  ClaheArgs clahe;
  RefinerArgs ref;
};

std::string setLabel(const std::string& d) {
  return fs::path(d).parent_path().filename().string() + "/" + fs::path(d).filename().string();
}

void evalRefined(const EvalArgs& a, seg::LoadedModel& m, float thr, nlohmann::json& j) {
  if (a.opt.shape_filter)
    throw std::invalid_argument("segment eval: --shape-filter is not supported with --refiner " + a.ref.refiner +
                                " (the refiner starts from the unfiltered probability)");
  // Base prediction, then refinement; every merge x QA variant from the same crops.
  const auto ropt = a.ref.options(thr);
  auto segmenter = a.ref.makeSegmenter();
  j["refiner"] = segmenter->name();
  j["merge"] = a.ref.merge;
  j["qa"] = !a.ref.no_qa;
  if (!a.log_dir.empty()) ensureDirectory(a.log_dir);
  seg::RefineEvalAcc all;
  for (const auto& d : a.data) {
    const auto samples = seg::loadSamples(seg::listSamples(d));
    ProgressBar bar("eval+refine " + setLabel(d));
    const seg::RefineEvalAcc acc =
        seg::evaluateRefined(m, samples, a.opt, segmenter.get(), ropt, {a.log_dir, a.prob_cache}, bar.callback());
    bar.finish();
    j["sets"][d] = acc.json();
    all.add(acc);
    if (!a.json)
      std::cout << d << ": base IoU " << acc.base.iou() << "  refined IoU " << acc.final_mask.iou()
                << "  F1 " << acc.base.total.f1() << " -> " << acc.final_mask.total.f1() << "  crops "
                << acc.accepted << " accepted / " << acc.rejected << " rejected / " << acc.skipped
                << " skipped  (" << acc.final_mask.image_iou.size() << " images)\n";
  }
  j["total"] = all.json();
  if (a.json) std::cout << j.dump(2) << "\n";
}

void runEval(const EvalArgs& a) {
  torch::set_num_threads(a.threads);
  const std::string path = a.model.empty() ? defaultSegModelPath() : a.model;
  auto m = seg::loadModel(path);
  m.net->to(seg::parseDevice(a.device));
  if (a.opt.channels_last) seg::toChannelsLast(m.net);
  a.clahe.apply(m.norm);
  const float thr = a.threshold >= 0 ? a.threshold : m.threshold;
  nlohmann::json j{{"model", path}, {"threshold", thr}, {"downscale", a.opt.downscale}, {"tta", a.opt.tta},
                   {"clahe_clip", m.norm.clahe_clip}, {"clahe_tile_px", m.norm.clahe_tile_px},
                   {"shape_filter", a.opt.shape_filter}};
  if (a.ref.refiner != "none") return evalRefined(a, m, thr, j);
  seg::SegMetrics all;
  for (const auto& d : a.data) {
    const auto samples = seg::loadSamples(seg::listSamples(d));
    ProgressBar bar("eval " + setLabel(d));
    const auto s = seg::evaluate(m.net, m.norm, samples, thr, a.opt, bar.callback());
    bar.finish();
    j["sets"][d] = seg::metricsJson(s);
    seg::mergeMetrics(all, s);
    if (!a.json)
      std::cout << d << ": IoU " << s.iou() << "  mean image IoU " << s.meanImageIou() << "  P "
                << s.total.precision() << "  R " << s.total.recall() << "  F1 " << s.total.f1()
                << "  (" << s.image_iou.size() << " images)\n";
  }
  j["total"] = seg::metricsJson(all);
  if (a.json) std::cout << j.dump(2) << "\n";
  else if (a.data.size() > 1)
    std::cout << "total: IoU " << all.iou() << "  mean image IoU " << all.meanImageIou() << "  F1 "
              << all.total.f1() << "\n";
}

}  // namespace

void addSegmentEvalCommand(CLI::App& segment) {
  auto* ev = segment.add_subcommand("eval", "Crack IoU / precision / recall / F1 over labelled sets");
  auto a = std::make_shared<EvalArgs>();
  ev->add_option("--model", a->model, "model .pt (default: models/crackseg-default.pt)");
  ev->add_option("--data", a->data, "labelled roots (images/ + masks/), repeatable; one row each + total")
      ->required();
  ev->add_option("--downscale", a->opt.downscale, "run the network at 1/F resolution (F < 1 enlarges: 0.5 = twice the size, for thin cracks)")->capture_default_str();
  ev->add_option("--tile", a->opt.tile, "tile side [px]")->capture_default_str();
  ev->add_option("--overlap", a->opt.overlap, "tile overlap [px]")->capture_default_str();
  ev->add_option("--threshold", a->threshold, "mask threshold (default: the model's)");
  ev->add_option("--cascade", a->opt.cascade_factor, "coarse pass at 1/F of the network's resolution, fine tiles only where it may hold a crack (0 = off)")->capture_default_str();
  ev->add_option("--cascade-threshold", a->opt.cascade_threshold, "coarse probability that marks a fine tile")->capture_default_str();
  ev->add_option("--cascade-tile", a->opt.cascade_tile, "[px] fine tile side")->capture_default_str();
  ev->add_option("--cascade-margin", a->opt.cascade_margin, "[px] candidates grown by this much")->capture_default_str();
  ev->add_option("--cascade-overlap", a->opt.cascade_overlap, "[px] fine tile overlap")->capture_default_str();
  ev->add_flag("--channels-last", a->opt.channels_last, "NHWC weights and inputs (oneDNN)");
  a->clahe.add(ev);
  ev->add_option("--tta", a->opt.tta, "test-time augmentation: average 1, 2 (mirror), 4 (flips) or 8 (flips, transposes) views")->check(CLI::IsMember({1, 2, 4, 8}))->capture_default_str();
  ev->add_flag("--shape-filter", a->opt.shape_filter, "remove non-crack shapes from the masks: long straight lines (joints, saw cuts), compact blobs (pores)");
  ev->add_option("--threads", a->threads, "torch threads")->capture_default_str();
  ev->add_option("--device", a->device, "cpu | cuda | cuda:N")->capture_default_str();
  ev->add_flag("--json", a->json, "JSON output");
  a->ref.add(ev);
  ev->add_option("--log-dir", a->log_dir, "with --refiner: per-image refine logs + overlays here");
  ev->add_option("--prob-cache", a->prob_cache,
                 "with --refiner: reuse base probabilities from DIR/<stem>_prob16.png (written when missing; "
                 "one DIR per model and set)");
  ev->callback([a] { runEval(*a); });
}

}  // namespace crackscan::app
