// `crackscan segment predict` (probability + mask per image) and `segment refine` (base prediction
// + prompt-based refinement with QA, src/refine).
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <memory>

#include "app/segment_args.h"
#include "core/atomic_file.h"
#include "core/progress.h"
#include "seg/infer.h"
#include "seg/model_io.h"

namespace crackscan::app {
namespace fs = std::filesystem;

void addSegmentPredictCommand(CLI::App& segment) {
  auto* pr = segment.add_subcommand("predict", "Crack probability map + binary mask for images");
  struct PredictArgs {
    std::string model, in, out;
    seg::PredictOptions opt;
    bool prob16 = false;
    float threshold = -1;
    int threads = 2;
    std::string device = "cpu";
    ClaheArgs clahe;
  };
  auto a = std::make_shared<PredictArgs>();
  pr->add_option("--model", a->model, "model .pt (default: models/crackseg-default.pt)");
  pr->add_option("--in", a->in, "image or folder")->required();
  pr->add_option("--out", a->out, "output folder")->required();
  pr->add_option("--downscale", a->opt.downscale, "run the network at 1/F resolution (F < 1 enlarges: 0.5 = twice the size, for thin cracks)")->capture_default_str();
  pr->add_option("--tile", a->opt.tile, "tile side [px]")->capture_default_str();
  pr->add_option("--overlap", a->opt.overlap, "tile overlap [px]")->capture_default_str();
  pr->add_option("--tile-batch", a->opt.tile_batch, "tiles per forward pass")->capture_default_str();
  pr->add_option("--threshold", a->threshold, "mask threshold (default: the model's)");
  a->clahe.add(pr);
  pr->add_option("--tta", a->opt.tta, "test-time augmentation: average 1, 2 (mirror), 4 (flips) or 8 (flips, transposes) views")->check(CLI::IsMember({1, 2, 4, 8}))->capture_default_str();
  pr->add_flag("--shape-filter", a->opt.shape_filter, "remove non-crack shapes from the mask: long straight lines (joints, saw cuts), compact blobs (pores)");
  pr->add_option("--threads", a->threads, "torch threads")->capture_default_str();
  pr->add_option("--device", a->device, "cpu | cuda | cuda:N")->capture_default_str();
  pr->add_flag("--prob16", a->prob16, "write 16-bit probability PNGs (default 8-bit)");
  pr->callback([a] {
    torch::set_num_threads(a->threads);
    const std::string path = a->model.empty() ? defaultSegModelPath() : a->model;
    auto m = seg::loadModel(path);
    m.net->to(seg::parseDevice(a->device));
    a->clahe.apply(m.norm);
    const float thr = a->threshold >= 0 ? a->threshold : m.threshold;
    ensureDirectory(a->out);
    const auto files = listImages(a->in);
    spdlog::info("predict: {} image(s) with {} (threshold {}, input CLAHE {})", files.size(), path, thr,
                 m.norm.clahe_clip > 0 ? fmt::format("clip {} tile {} px", m.norm.clahe_clip, m.norm.clahe_tile_px) : "off");
    ProgressBar bar("segment predict");
    double mp = 0, secs = 0;
    for (size_t i = 0; i < files.size(); ++i) {
      const cv::Mat img = cv::imread(files[i].string(), cv::IMREAD_COLOR);
      if (img.empty()) throw std::runtime_error("segment predict: cannot read '" + files[i].string() + "'");
      const auto t0 = std::chrono::steady_clock::now();
      const cv::Mat prob = seg::predictProbability(m.net, m.norm, img, a->opt);
      secs += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      mp += img.total() / 1e6;
      const std::string stem = files[i].stem().string();
      cv::Mat out;
      prob.convertTo(out, a->prob16 ? CV_16U : CV_8U, a->prob16 ? 65535.0 : 255.0);
      cv::imwrite((fs::path(a->out) / (stem + "_prob.png")).string(), out);
      cv::imwrite((fs::path(a->out) / (stem + "_mask.png")).string(), seg::binaryMask(prob, thr, a->opt));
      bar.update(i + 1, files.size());
    }
    bar.finish();
    spdlog::info("predict: {:.1f} MP in {:.1f} s ({:.2f} MP/s), written to {}", mp, secs,
                 secs > 0 ? mp / secs : 0.0, a->out);
  });
}

void addSegmentRefineCommand(CLI::App& segment) {
  auto* rf = segment.add_subcommand("refine", "Base prediction + prompt-based refinement with QA (src/refine)");
  struct RefineArgs {
    std::string model, in, out;
    seg::PredictOptions opt;
    float threshold = -1;
    int threads = 2;
    RefinerArgs ref;
  };
  auto a = std::make_shared<RefineArgs>();
  a->ref.refiner = "classic";
  rf->add_option("--model", a->model, "base model .pt (default: models/crackseg-default.pt)");
  rf->add_option("--in", a->in, "image or folder")->required();
  rf->add_option("--out", a->out, "output folder")->required();
  rf->add_option("--downscale", a->opt.downscale, "run the base network at 1/F resolution")->capture_default_str();
  rf->add_option("--tile", a->opt.tile, "tile side [px]")->capture_default_str();
  rf->add_option("--threshold", a->threshold, "base mask threshold (default: the model's)");
  rf->add_option("--threads", a->threads, "torch threads")->capture_default_str();
  a->ref.add(rf);
  rf->callback([a] {
    torch::set_num_threads(a->threads);
    const std::string path = a->model.empty() ? defaultSegModelPath() : a->model;
    auto m = seg::loadModel(path);
    const float thr = a->threshold >= 0 ? a->threshold : m.threshold;
    const auto ropt = a->ref.options(thr);
    auto segmenter = a->ref.makeSegmenter();
    ensureDirectory(a->out);
    const auto files = listImages(a->in);
    spdlog::info("refine: {} image(s), base {} (threshold {}), refiner {}, merge {}, QA {}", files.size(),
                 path, thr, segmenter ? segmenter->name() : "none", a->ref.merge, a->ref.no_qa ? "off" : "on");
    ProgressBar bar("segment refine");
    for (size_t i = 0; i < files.size(); ++i) {
      const cv::Mat img = cv::imread(files[i].string(), cv::IMREAD_COLOR);
      if (img.empty()) throw std::runtime_error("segment refine: cannot read '" + files[i].string() + "'");
      const cv::Mat prob = seg::predictProbability(m.net, m.norm, img, a->opt);
      const auto r = refine::refineImage(img, prob, segmenter.get(), ropt);
      const std::string stem = (fs::path(a->out) / files[i].stem()).string();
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
