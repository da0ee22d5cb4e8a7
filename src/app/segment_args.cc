#include "app/segment_args.h"

#include <algorithm>
#include <stdexcept>

#include "seg/model_io.h"
#if defined(CRACKSCAN_WITH_SAM) && __has_include("sam/sam_segmenter.h")
#include "sam/sam_segmenter.h"
#define CRACKSCAN_HAVE_SAM_SEGMENTER 1
#endif

namespace crackscan::app {
namespace fs = std::filesystem;

std::string defaultSegModelPath() {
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
      if (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp" || ext == ".tif" || ext == ".tiff")
        out.push_back(e.path());
    }
    std::sort(out.begin(), out.end());
  } else {
    out.emplace_back(in);
  }
  if (out.empty()) throw std::runtime_error("segment predict: no images in '" + in + "'");
  return out;
}

void ClaheArgs::add(CLI::App* c) {
  c->add_option("--clahe", clip, "input CLAHE clip limit: -1 = the model's, 0 = off (docs/segmentation.md)")
      ->capture_default_str();
  c->add_option("--clahe-tile", tile_px, "[px at the network's resolution] input CLAHE tile side (0 = the model's)")
      ->capture_default_str();
}

void ClaheArgs::apply(seg::Normalization& norm) const {
  if (clip >= 0) norm.clahe_clip = clip;
  if (tile_px > 0) norm.clahe_tile_px = tile_px;
  norm.check();
}

void RefinerArgs::add(CLI::App* c) {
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

refine::RefineOptions RefinerArgs::options(float threshold) const {
  refine::RefineOptions o = opt;
  o.threshold = threshold;
  o.apply_qa = !no_qa;
  o.merge = refine::mergeRuleFromString(merge);
  o.check();
  return o;
}

std::unique_ptr<refine::PromptSegmenter> RefinerArgs::makeSegmenter() const {
  if (refiner == "none") return nullptr;
  if (refiner == "classic") return std::make_unique<refine::ClassicSegmenter>(classic);
#ifdef CRACKSCAN_HAVE_SAM_SEGMENTER
  if (sam_checkpoint.empty()) throw std::runtime_error("--refiner sam needs --sam-checkpoint FILE");
  return sam::makeSamPromptSegmenter(sam_checkpoint, sam_model);
#else
  throw std::runtime_error("--refiner sam: SAM refiner not built (src/sam/sam_segmenter.h is missing)");
#endif
}

}  // namespace crackscan::app
