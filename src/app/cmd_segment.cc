#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>

#include "app/commands.h"
#include "core/atomic_file.h"
#include "core/progress.h"
#include "refine/classic_segmenter.h"
#include "refine/mask_ops.h"
#include "refine/refine.h"
#include "seg/infer.h"
#include "seg/model_io.h"
#include "seg/train.h"
#if defined(CRACKSCAN_WITH_SAM) && __has_include("sam/sam_segmenter.h")
#include "sam/sam_segmenter.h"
#define CRACKSCAN_HAVE_SAM_SEGMENTER 1
#endif

namespace crackscan::app {

namespace fs = std::filesystem;

namespace {

// Default model: models/crackseg-default.pt relative to the source tree or the working directory.
std::string defaultModelPath() {
#ifdef CRACKSCAN_SOURCE_DIR
  return seg::defaultModelPath(CRACKSCAN_SOURCE_DIR);
#else
  return seg::defaultModelPath();
#endif
}

std::vector<fs::path> listImages(const std::string& in) {
  std::vector<fs::path> out;
  if (fs::is_directory(in)) {
    for (const auto& e : fs::directory_iterator(in)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
      if (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp" || ext == ".tif" ||
          ext == ".tiff")
        out.push_back(e.path());
    }
    std::sort(out.begin(), out.end());
  } else {
    out.emplace_back(in);
  }
  if (out.empty()) throw std::runtime_error("segment predict: no images in '" + in + "'");
  return out;
}

// Refinement settings shared by `segment eval` and `segment refine` (src/refine).
// `--clahe` / `--clahe-tile` on predict and eval: a one-run override of the model's input CLAHE.
struct ClaheArgs {
  float clip = -1;  // -1 = the model's, 0 = off
  int tile_px = 0;  // 0 = the model's
  void add(CLI::App* c) {
    c->add_option("--clahe", clip, "input CLAHE clip limit: -1 = the model's, 0 = off (docs/segmentation.md)")
        ->capture_default_str();
    c->add_option("--clahe-tile", tile_px,
                  "[px at the network's resolution] input CLAHE tile side (0 = the model's)")
        ->capture_default_str();
  }
  void apply(seg::Normalization& norm) const {
    if (clip >= 0) norm.clahe_clip = clip;
    if (tile_px > 0) norm.clahe_tile_px = tile_px;
    norm.check();
  }
};

struct RefinerArgs {
  std::string refiner = "none";  // none | classic | sam
  std::string sam_checkpoint, sam_model = "vit_b";
  std::string merge = "replace";
  bool no_qa = false;
  refine::RefineOptions opt;
  refine::ClassicOptions classic;

  void add(CLI::App* c) {
    c->add_option("--refiner", refiner, "prompt-based refinement: none | classic | sam")
        ->check(CLI::IsMember({"none", "classic", "sam"}))->capture_default_str();
    c->add_option("--sam-checkpoint", sam_checkpoint, "SAM / MobileSAM checkpoint (--refiner sam)");
    c->add_option("--sam-model", sam_model, "vit_b | vit_l | vit_h | vit_t")->capture_default_str();
    c->add_flag("--no-qa", no_qa, "ablation: accept every refined crop (no quality assessment)");
    c->add_option("--merge", merge, "accepted crops: union | replace")
        ->check(CLI::IsMember({"union", "replace"}))->capture_default_str();
    c->add_flag("--multimask", opt.multimask, "ask for multimask candidates (first passing QA wins)");
    c->add_option("--tau-w", opt.qa.tau_w, "QA: max EDT ratio refined / base")->capture_default_str();
    c->add_option("--min-hole-area", opt.qa.min_hole_area_px, "QA: smaller holes are not counted [px]")
        ->capture_default_str();
    c->add_option("--max-new-holes", opt.qa.max_new_holes, "QA: holes a crop may gain")->capture_default_str();
    c->add_option("--min-spacing", opt.prompts.min_spacing_px, "prompts: min distance [px]")->capture_default_str();
    c->add_option("--max-prompts", opt.prompts.max_positive, "prompts: positives per crop")->capture_default_str();
    c->add_option("--negatives", opt.prompts.max_negative, "prompts: negatives per crop")->capture_default_str();
    c->add_option("--grow-threshold", classic.grow_threshold, "classic: crackness to grow")->capture_default_str();
    c->add_option("--grow-band", classic.grow_band_px, "classic: growth band around base [px]")->capture_default_str();
    c->add_option("--min-contrast", classic.min_contrast, "classic: growth contrast")->capture_default_str();
    c->add_option("--prior-weight", classic.prior_weight, "classic: weight of the base probability")->capture_default_str();
    c->add_option("--max-gap", classic.max_gap_px, "classic: longest bridge [px]")->capture_default_str();
    c->add_option("--gate-base", classic.gate_base, "classic: base pixels must reach --grow-threshold too")
        ->capture_default_str();
    c->add_option("--fill-holes", classic.fill_holes_px, "classic: fill output holes up to this area [px]")
        ->capture_default_str();
    c->add_option("--bridge-min", classic.bridge_min_crackness, "classic: mean crackness of a bridge")
        ->capture_default_str();
  }

  refine::RefineOptions options(float threshold) const {
    refine::RefineOptions o = opt;
    o.threshold = threshold;
    o.apply_qa = !no_qa;
    o.merge = refine::mergeRuleFromString(merge);
    o.check();
    return o;
  }

  std::unique_ptr<refine::PromptSegmenter> makeSegmenter() const {
    if (refiner == "none") return nullptr;
    if (refiner == "classic") return std::make_unique<refine::ClassicSegmenter>(classic);
#ifdef CRACKSCAN_HAVE_SAM_SEGMENTER
    if (sam_checkpoint.empty()) throw std::runtime_error("--refiner sam needs --sam-checkpoint FILE");
    return sam::makeSamPromptSegmenter(sam_checkpoint, sam_model);
#else
    throw std::runtime_error("--refiner sam: SAM refiner not built (src/sam/sam_segmenter.h is missing)");
#endif
  }
};

nlohmann::json metricsRow(const seg::SegMetrics& s) {
  return nlohmann::json{{"images", s.image_iou.size()}, {"iou", s.iou()},
                        {"mean_image_iou", s.meanImageIou()}, {"precision", s.total.precision()},
                        {"recall", s.total.recall()}, {"f1", s.total.f1()},
                        {"tp", s.total.tp}, {"fp", s.total.fp}, {"fn", s.total.fn}, {"tn", s.total.tn}};
}

// Metrics of one refined evaluation: the final mask (the options' merge rule and QA setting),
// the base mask, and every merge x QA variant computed from the same crops.
struct RefineEvalAcc {
  seg::SegMetrics final_mask, base;
  std::map<std::string, seg::SegMetrics> variants;
  std::map<std::string, refine::Fragmentation> frag;  // per variant name ("final", "base", ...)
  long accepted = 0, rejected = 0, skipped = 0;
  double seconds = 0;

  void addFrag(const std::string& k, const cv::Mat& pred, const cv::Mat& truth) {
    const auto f = refine::fragmentation(pred, truth);
    auto& a = frag[k];
    a.truth_cracks += f.truth_cracks, a.cracks_hit += f.cracks_hit, a.fragments += f.fragments;
  }
  void add(const refine::RefineResult& r, const cv::Mat& truth) {
    final_mask.addImage(r.mask, truth);
    base.addImage(r.base_mask, truth);
    addFrag("final", r.mask, truth);
    addFrag("base", r.base_mask, truth);
    for (auto rule : {refine::MergeRule::kUnion, refine::MergeRule::kReplace})
      for (bool qa : {true, false}) {
        const std::string k = refine::toString(rule) + (qa ? "_qa" : "_noqa");
        const cv::Mat m = refine::composeMask(r, rule, qa);
        variants[k].addImage(m, truth);
        addFrag(k, m, truth);
      }
    accepted += r.accepted();
    rejected += r.rejected();
    skipped += r.skipped();
  }
  void add(const RefineEvalAcc& o) {
    auto merge = [](seg::SegMetrics& a, const seg::SegMetrics& b) {
      a.total.add(b.total);
      a.image_iou.insert(a.image_iou.end(), b.image_iou.begin(), b.image_iou.end());
    };
    merge(final_mask, o.final_mask);
    merge(base, o.base);
    for (const auto& [k, v] : o.variants) merge(variants[k], v);
    for (const auto& [k, f] : o.frag) {
      auto& a = frag[k];
      a.truth_cracks += f.truth_cracks, a.cracks_hit += f.cracks_hit, a.fragments += f.fragments;
    }
    accepted += o.accepted, rejected += o.rejected, skipped += o.skipped, seconds += o.seconds;
  }
  nlohmann::json json() const {
    nlohmann::json j = metricsRow(final_mask);
    j["base"] = metricsRow(base);
    for (const auto& [k, v] : variants) j["variants"][k] = metricsRow(v);
    j["crops"] = {{"accepted", accepted}, {"rejected", rejected}, {"skipped", skipped}};
    // Fragments per truth crack (predicted components touching each touched truth component).
    for (const auto& [k, f] : frag)
      j["fragments_per_crack"][k] = {{"value", f.perCrack()}, {"truth_cracks", f.truth_cracks},
                                     {"cracks_hit", f.cracks_hit}, {"fragments", f.fragments}};
    j["refine_seconds"] = seconds;
    return j;
  }
};

}  // namespace

void addSegmentCommand(CLI::App& app) {
  auto* seg = app.add_subcommand("segment", "2D crack segmentation (DeepLabv3+): train, predict, eval, refine");
  seg->require_subcommand(1);

  // ---- train
  auto* tr = seg->add_subcommand("train", "Train or fine-tune a DeepLabv3+ crack model");
  static seg::TrainOptions t;
  static int threads = 2;
  tr->add_option("--data", t.data, "training roots (images/ + masks/), repeatable")->required();
  tr->add_option("--val", t.val, "validation roots (repeatable)");
  tr->add_option("--val-fraction", t.val_fraction, "hold out this fraction of --data for validation")
      ->capture_default_str();
  tr->add_option("--val-seed", t.val_seed,
                 "seed of the --val-fraction hold-out (-1 = --seed + 7; a fine-tune passes its parent's)")
      ->capture_default_str();
  tr->add_option("--shots", t.subset, "K-shot: use K images of --data (0 = all), fixed --shots-seed")
      ->capture_default_str();
  tr->add_option("--shots-seed", t.subset_seed, "seed of the K-shot subset")->capture_default_str();
  tr->add_option("--backbone", t.model.backbone, "resnet18 | resnet34 | resnet50 | resnet101")
      ->capture_default_str();
  tr->add_option("--width", t.model.width, "backbone stem width (64 = standard ResNet)")
      ->capture_default_str();
  tr->add_option("--output-stride", t.model.output_stride, "16 or 8")->capture_default_str();
  tr->add_option("--aspp-channels", t.model.aspp_channels, "ASPP width")->capture_default_str();
  tr->add_option("--decoder-channels", t.model.decoder_channels, "decoder width")->capture_default_str();
  tr->add_option("--low-level-channels", t.model.low_level_channels, "low-level projection width")
      ->capture_default_str();
  tr->add_option("--epochs", t.epochs, "epochs")->capture_default_str();
  tr->add_option("--crop", t.aug.crop, "training crop side [px]")->capture_default_str();
  tr->add_option("--batch", t.batch, "batch size")->capture_default_str();
  tr->add_option("--samples-per-epoch", t.samples_per_epoch, "crops per epoch (0 = one per image)")
      ->capture_default_str();
  tr->add_option("--lr", t.lr, "base learning rate (poly decay)")->capture_default_str();
  tr->add_option("--optimizer", t.optimizer, "adamw | sgd")->capture_default_str();
  tr->add_option("--weight-decay", t.weight_decay, "weight decay")->capture_default_str();
  tr->add_option("--warmup", t.warmup_iters, "linear warm-up iterations")->capture_default_str();
  tr->add_option("--dice-weight", t.dice_weight, "weight of the Dice term (0 = BCE only)")
      ->capture_default_str();
  tr->add_option("--scale-min", t.aug.scale_min, "augmentation zoom min")->capture_default_str();
  tr->add_option("--scale-max", t.aug.scale_max, "augmentation zoom max")->capture_default_str();
  tr->add_flag("--area-zoom-out", t.aug.area_zoom_out,
              "zoom out by area averaging; crack label where coverage >= --mask-coverage");
  tr->add_option("--mask-coverage", t.aug.mask_coverage, "with --area-zoom-out: crack label coverage")
      ->capture_default_str();
  tr->add_option("--line-distractors", t.aug.line_distractor_prob,
                 "probability per crop of drawing straight dark non-crack lines")->capture_default_str();
  tr->add_option("--fade", t.aug.fade_prob, "probability per crop of fading the cracks")
      ->capture_default_str();
  tr->add_option("--fade-max", t.aug.fade_max, "largest fade towards the background (0-1)")
      ->capture_default_str();
  tr->add_option("--clahe", t.clahe_clip,
                 "input CLAHE clip limit of the trained model (0 = off; -1 = the --init model's)")
      ->capture_default_str();
  tr->add_option("--clahe-tile", t.clahe_tile_px, "[px] input CLAHE tile side (0 = keep)")->capture_default_str();
  tr->add_option("--seed", t.seed, "random seed")->capture_default_str();
  tr->add_option("--threads", threads, "torch threads")->capture_default_str();
  tr->add_option("--out", t.out_dir, "output folder")->required();
  tr->add_option("--resume", t.resume, "checkpoint.pt to continue from");
  tr->add_option("--init", t.init, "model .pt to fine-tune from (its JSON sets the architecture)");
  tr->add_option("--val-tile", t.val_predict.tile, "validation tile [px]")->capture_default_str();
  tr->callback([] {
    t.threads = threads;
    t.command_line = commandLine();
    const auto start = std::chrono::steady_clock::now();
    auto cb = [start](const seg::TrainEvent& e) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (e.kind == seg::TrainEvent::kStart) {
        spdlog::info("train: {} images, {} validation, {} parameters, {} iterations/epoch, from epoch {}",
                     e.train_images, e.val_images, e.parameters, e.iters, e.epoch);
      } else if (e.kind == seg::TrainEvent::kIteration) {
        if (e.iter % 10 == 0 || e.iter == e.iters)
          spdlog::info("epoch {}/{} iter {}/{} loss {:.4f} lr {:.2e} ({:.2f} s/iter, {:.0f} s total)",
                       e.epoch, e.epochs, e.iter, e.iters, e.loss, e.lr, e.seconds / e.iter, el);
      } else {
        spdlog::info("epoch {}/{} done: loss {:.4f} val IoU {:.4f} F1 {:.4f}{} ({:.0f} s, {:.0f} s total)",
                     e.epoch, e.epochs, e.loss, e.val_iou, e.val_f1, e.best ? " (best)" : "",
                     e.seconds, el);
      }
    };
    const auto r = seg::train(t, cb);
    spdlog::info("trained {} epochs; last weights {}; best val IoU {:.4f} at epoch {} ({})",
                 r.epochs_done, r.model_path, r.best_val_iou, r.best_epoch, r.best_model_path);
  });

  // ---- predict
  auto* pr = seg->add_subcommand("predict", "Crack probability map + binary mask for images");
  static std::string p_model, p_in, p_out;
  static seg::PredictOptions p_opt;
  static bool p_16 = false;
  static float p_threshold = -1;
  static int p_threads = 2;
  static ClaheArgs p_clahe;
  pr->add_option("--model", p_model, "model .pt (default: models/crackseg-default.pt)");
  pr->add_option("--in", p_in, "image or folder")->required();
  pr->add_option("--out", p_out, "output folder")->required();
  pr->add_option("--downscale", p_opt.downscale, "run the network at 1/F resolution (F < 1 enlarges: 0.5 = twice the size, for thin cracks)")->capture_default_str();
  pr->add_option("--tile", p_opt.tile, "tile side [px]")->capture_default_str();
  pr->add_option("--overlap", p_opt.overlap, "tile overlap [px]")->capture_default_str();
  pr->add_option("--tile-batch", p_opt.tile_batch, "tiles per forward pass")->capture_default_str();
  pr->add_option("--threshold", p_threshold, "mask threshold (default: the model's)");
  p_clahe.add(pr);
  pr->add_option("--tta", p_opt.tta, "test-time augmentation: average 1, 2 (mirror), 4 (flips) or 8 (flips, transposes) views")->check(CLI::IsMember({1, 2, 4, 8}))->capture_default_str();
  pr->add_flag("--shape-filter", p_opt.shape_filter, "remove non-crack shapes from the mask: long straight lines (joints, saw cuts), compact blobs (pores)");
  pr->add_option("--threads", p_threads, "torch threads")->capture_default_str();
  pr->add_flag("--prob16", p_16, "write 16-bit probability PNGs (default 8-bit)");
  pr->callback([] {
    torch::set_num_threads(p_threads);
    const std::string path = p_model.empty() ? defaultModelPath() : p_model;
    auto m = seg::loadModel(path);
    p_clahe.apply(m.norm);
    const float thr = p_threshold >= 0 ? p_threshold : m.threshold;
    ensureDirectory(p_out);
    const auto files = listImages(p_in);
    spdlog::info("predict: {} image(s) with {} (threshold {}, input CLAHE {})", files.size(), path, thr,
                 m.norm.clahe_clip > 0 ? fmt::format("clip {} tile {} px", m.norm.clahe_clip, m.norm.clahe_tile_px) : "off");
    ProgressBar bar("segment predict");
    double mp = 0, secs = 0;
    for (size_t i = 0; i < files.size(); ++i) {
      const cv::Mat img = cv::imread(files[i].string(), cv::IMREAD_COLOR);
      if (img.empty()) throw std::runtime_error("segment predict: cannot read '" + files[i].string() + "'");
      const auto t0 = std::chrono::steady_clock::now();
      const cv::Mat prob = seg::predictProbability(m.net, m.norm, img, p_opt);
      secs += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      mp += img.total() / 1e6;
      const std::string stem = files[i].stem().string();
      cv::Mat out;
      prob.convertTo(out, p_16 ? CV_16U : CV_8U, p_16 ? 65535.0 : 255.0);
      cv::imwrite((fs::path(p_out) / (stem + "_prob.png")).string(), out);
      cv::imwrite((fs::path(p_out) / (stem + "_mask.png")).string(), seg::binaryMask(prob, thr, p_opt));
      bar.update(i + 1, files.size());
    }
    bar.finish();
    spdlog::info("predict: {:.1f} MP in {:.1f} s ({:.2f} MP/s), written to {}", mp, secs,
                 secs > 0 ? mp / secs : 0.0, p_out);
  });

  // ---- eval
  auto* ev = seg->add_subcommand("eval", "Crack IoU / precision / recall / F1 over labelled sets");
  static std::string e_model;
  static std::vector<std::string> e_data;
  static seg::PredictOptions e_opt;
  static bool e_json = false;
  static float e_threshold = -1;
  static int e_threads = 2;
  static ClaheArgs e_clahe;
  ev->add_option("--model", e_model, "model .pt (default: models/crackseg-default.pt)");
  ev->add_option("--data", e_data, "labelled roots (images/ + masks/), repeatable; one row each + total")
      ->required();
  ev->add_option("--downscale", e_opt.downscale, "run the network at 1/F resolution (F < 1 enlarges: 0.5 = twice the size, for thin cracks)")->capture_default_str();
  ev->add_option("--tile", e_opt.tile, "tile side [px]")->capture_default_str();
  ev->add_option("--overlap", e_opt.overlap, "tile overlap [px]")->capture_default_str();
  ev->add_option("--threshold", e_threshold, "mask threshold (default: the model's)");
  e_clahe.add(ev);
  ev->add_option("--tta", e_opt.tta, "test-time augmentation: average 1, 2 (mirror), 4 (flips) or 8 (flips, transposes) views")->check(CLI::IsMember({1, 2, 4, 8}))->capture_default_str();
  ev->add_flag("--shape-filter", e_opt.shape_filter, "remove non-crack shapes from the masks: long straight lines (joints, saw cuts), compact blobs (pores)");
  ev->add_option("--threads", e_threads, "torch threads")->capture_default_str();
  ev->add_flag("--json", e_json, "JSON output");
  static RefinerArgs e_ref;
  static std::string e_log_dir;
  e_ref.add(ev);
  ev->add_option("--log-dir", e_log_dir, "with --refiner: per-image refine logs + overlays here");
  static std::string e_prob_cache;
  ev->add_option("--prob-cache", e_prob_cache,
                 "with --refiner: reuse base probabilities from DIR/<stem>_prob16.png (written when missing; "
                 "one DIR per model and set)");
  ev->callback([] {
    torch::set_num_threads(e_threads);
    const std::string path = e_model.empty() ? defaultModelPath() : e_model;
    auto m = seg::loadModel(path);
    e_clahe.apply(m.norm);
    const float thr = e_threshold >= 0 ? e_threshold : m.threshold;
    nlohmann::json j;
    j["model"] = path;
    j["threshold"] = thr;
    j["downscale"] = e_opt.downscale;
    j["tta"] = e_opt.tta;
    j["clahe_clip"] = m.norm.clahe_clip;
    j["clahe_tile_px"] = m.norm.clahe_tile_px;
    j["shape_filter"] = e_opt.shape_filter;
    if (e_ref.refiner != "none") {
      if (e_opt.shape_filter)
        throw std::invalid_argument("segment eval: --shape-filter is not supported with --refiner " + e_ref.refiner +
                                    " (the refiner starts from the unfiltered probability)");
      // Base prediction, then refinement; every merge x QA variant from the same crops.
      const auto ropt = e_ref.options(thr);
      auto segmenter = e_ref.makeSegmenter();
      j["refiner"] = segmenter->name();
      j["merge"] = e_ref.merge;
      j["qa"] = !e_ref.no_qa;
      if (!e_log_dir.empty()) ensureDirectory(e_log_dir);
      RefineEvalAcc all;
      for (const auto& d : e_data) {
        const auto samples = seg::loadSamples(seg::listSamples(d));
        ProgressBar bar("eval+refine " + fs::path(d).parent_path().filename().string() + "/" +
                        fs::path(d).filename().string());
        RefineEvalAcc acc;
        for (size_t i = 0; i < samples.size(); ++i) {
          const auto& smp = samples[i];
          cv::Mat prob;
          const std::string cached = e_prob_cache.empty() ? std::string()
              : (fs::path(e_prob_cache) / (fs::path(smp.name).stem().string() + "_prob16.png")).string();
          if (!cached.empty() && fs::exists(cached)) {
            const cv::Mat p16 = cv::imread(cached, cv::IMREAD_UNCHANGED);
            if (p16.type() != CV_16UC1 || p16.size() != smp.image.size())
              throw std::runtime_error("segment eval: bad cached probability '" + cached + "'");
            p16.convertTo(prob, CV_32F, 1.0 / 65535);
          } else {
            prob = seg::predictProbability(m.net, m.norm, smp.image, e_opt);
            if (!cached.empty()) {
              ensureDirectory(e_prob_cache);
              cv::Mat p16;
              prob.convertTo(p16, CV_16U, 65535.0);
              cv::imwrite(cached, p16);
            }
          }
          const auto t0 = std::chrono::steady_clock::now();
          const auto r = refine::refineImage(smp.image, prob, segmenter.get(), ropt);
          acc.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          acc.add(r, smp.mask);
          if (!e_log_dir.empty()) {
            const std::string stem = (fs::path(e_log_dir) / fs::path(smp.name).stem()).string();
            writeFileAtomically(stem + "_refine.json", refine::refineLog(r).dump(1));
            cv::imwrite(stem + "_overlay.png", refine::drawOverlay(smp.image, r));
          }
          bar.update(i + 1, samples.size());
        }
        bar.finish();
        j["sets"][d] = acc.json();
        all.add(acc);
        if (!e_json)
          std::cout << d << ": base IoU " << acc.base.iou() << "  refined IoU " << acc.final_mask.iou()
                    << "  F1 " << acc.base.total.f1() << " -> " << acc.final_mask.total.f1() << "  crops "
                    << acc.accepted << " accepted / " << acc.rejected << " rejected / " << acc.skipped
                    << " skipped  (" << acc.final_mask.image_iou.size() << " images)\n";
      }
      j["total"] = all.json();
      if (e_json) std::cout << j.dump(2) << "\n";
      return;
    }
    seg::SegMetrics all;
    auto row = [](const seg::SegMetrics& s) {
      return nlohmann::json{{"images", s.image_iou.size()}, {"iou", s.iou()},
                            {"mean_image_iou", s.meanImageIou()}, {"precision", s.total.precision()},
                            {"recall", s.total.recall()}, {"f1", s.total.f1()},
                            {"tp", s.total.tp}, {"fp", s.total.fp}, {"fn", s.total.fn}, {"tn", s.total.tn}};
    };
    for (const auto& d : e_data) {
      const auto samples = seg::loadSamples(seg::listSamples(d));
      ProgressBar bar("eval " + fs::path(d).parent_path().filename().string() + "/" +
                      fs::path(d).filename().string());
      const auto s = seg::evaluate(m.net, m.norm, samples, thr, e_opt, bar.callback());
      bar.finish();
      j["sets"][d] = row(s);
      all.total.add(s.total);
      all.image_iou.insert(all.image_iou.end(), s.image_iou.begin(), s.image_iou.end());
      if (!e_json)
        std::cout << d << ": IoU " << s.iou() << "  mean image IoU " << s.meanImageIou() << "  P "
                  << s.total.precision() << "  R " << s.total.recall() << "  F1 " << s.total.f1()
                  << "  (" << s.image_iou.size() << " images)\n";
    }
    j["total"] = row(all);
    if (e_json) std::cout << j.dump(2) << "\n";
    else if (e_data.size() > 1)
      std::cout << "total: IoU " << all.iou() << "  mean image IoU " << all.meanImageIou() << "  F1 "
                << all.total.f1() << "\n";
  });

  // ---- refine
  auto* rf = seg->add_subcommand("refine", "Base prediction + prompt-based refinement with QA (src/refine)");
  static std::string r_model, r_in, r_out;
  static seg::PredictOptions r_opt;
  static float r_threshold = -1;
  static int r_threads = 2;
  static RefinerArgs r_ref;
  r_ref.refiner = "classic";
  rf->add_option("--model", r_model, "base model .pt (default: models/crackseg-default.pt)");
  rf->add_option("--in", r_in, "image or folder")->required();
  rf->add_option("--out", r_out, "output folder")->required();
  rf->add_option("--downscale", r_opt.downscale, "run the base network at 1/F resolution")->capture_default_str();
  rf->add_option("--tile", r_opt.tile, "tile side [px]")->capture_default_str();
  rf->add_option("--threshold", r_threshold, "base mask threshold (default: the model's)");
  rf->add_option("--threads", r_threads, "torch threads")->capture_default_str();
  r_ref.add(rf);
  rf->callback([] {
    torch::set_num_threads(r_threads);
    const std::string path = r_model.empty() ? defaultModelPath() : r_model;
    auto m = seg::loadModel(path);
    const float thr = r_threshold >= 0 ? r_threshold : m.threshold;
    const auto ropt = r_ref.options(thr);
    auto segmenter = r_ref.makeSegmenter();
    ensureDirectory(r_out);
    const auto files = listImages(r_in);
    spdlog::info("refine: {} image(s), base {} (threshold {}), refiner {}, merge {}, QA {}", files.size(),
                 path, thr, segmenter ? segmenter->name() : "none", r_ref.merge, r_ref.no_qa ? "off" : "on");
    ProgressBar bar("segment refine");
    for (size_t i = 0; i < files.size(); ++i) {
      const cv::Mat img = cv::imread(files[i].string(), cv::IMREAD_COLOR);
      if (img.empty()) throw std::runtime_error("segment refine: cannot read '" + files[i].string() + "'");
      const cv::Mat prob = seg::predictProbability(m.net, m.norm, img, r_opt);
      const auto r = refine::refineImage(img, prob, segmenter.get(), ropt);
      const std::string stem = (fs::path(r_out) / files[i].stem()).string();
      cv::Mat p8;
      prob.convertTo(p8, CV_8U, 255.0);
      cv::imwrite(stem + "_prob.png", p8);
      cv::imwrite(stem + "_base.png", r.base_mask);
      cv::imwrite(stem + "_mask.png", r.mask);
      cv::imwrite(stem + "_overlay.png", refine::drawOverlay(img, r));
      nlohmann::json log = refine::refineLog(r);
      log["image"] = files[i].string();
      log["model"] = path;
      writeFileAtomically(stem + "_refine.json", log.dump(1));
      spdlog::info("{}: {} crops ({} accepted, {} rejected, {} skipped), {} -> {} crack px",
                   files[i].filename().string(), r.crops.size(), r.accepted(), r.rejected(), r.skipped(),
                   cv::countNonZero(r.base_mask), cv::countNonZero(r.mask));
      bar.update(i + 1, files.size());
    }
    bar.finish();
  });
}

}  // namespace crackscan::app
