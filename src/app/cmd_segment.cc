#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>

#include "app/commands.h"
#include "core/atomic_file.h"
#include "core/progress.h"
#include "seg/infer.h"
#include "seg/model_io.h"
#include "seg/train.h"

namespace crackscan::app {

namespace fs = std::filesystem;

namespace {

// Default model: models/crackseg-default.pt relative to the source tree or the working directory.
std::string defaultModelPath() {
  std::vector<fs::path> cands;
  if (const char* env = std::getenv("CRACKSCAN_MODEL")) cands.emplace_back(env);
  cands.emplace_back("models/crackseg-default.pt");
#ifdef CRACKSCAN_SOURCE_DIR
  cands.emplace_back(fs::path(CRACKSCAN_SOURCE_DIR) / "models/crackseg-default.pt");
#endif
  for (const auto& c : cands)
    if (fs::exists(c)) return c.string();
  return "models/crackseg-default.pt";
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

}  // namespace

void addSegmentCommand(CLI::App& app) {
  auto* seg = app.add_subcommand("segment", "2D crack segmentation (DeepLabv3+): train, predict, eval");
  seg->require_subcommand(1);

  // ---- train
  auto* tr = seg->add_subcommand("train", "Train or fine-tune a DeepLabv3+ crack model");
  static seg::TrainOptions t;
  static int threads = 2;
  tr->add_option("--data", t.data, "training roots (images/ + masks/), repeatable")->required();
  tr->add_option("--val", t.val, "validation roots (repeatable)");
  tr->add_option("--val-fraction", t.val_fraction, "hold out this fraction of --data for validation")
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
  tr->add_option("--seed", t.seed, "random seed")->capture_default_str();
  tr->add_option("--threads", threads, "torch threads")->capture_default_str();
  tr->add_option("--out", t.out_dir, "output folder")->required();
  tr->add_option("--resume", t.resume, "checkpoint.pt to continue from");
  tr->add_option("--init", t.init, "model .pt to fine-tune from (its JSON sets the architecture)");
  tr->add_option("--val-tile", t.val_predict.tile, "validation tile [px]")->capture_default_str();
  tr->callback([] {
    t.threads = threads;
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
  pr->add_option("--model", p_model, "model .pt (default: models/crackseg-default.pt)");
  pr->add_option("--in", p_in, "image or folder")->required();
  pr->add_option("--out", p_out, "output folder")->required();
  pr->add_option("--downscale", p_opt.downscale, "run the network at 1/F resolution")->capture_default_str();
  pr->add_option("--tile", p_opt.tile, "tile side [px]")->capture_default_str();
  pr->add_option("--overlap", p_opt.overlap, "tile overlap [px]")->capture_default_str();
  pr->add_option("--tile-batch", p_opt.tile_batch, "tiles per forward pass")->capture_default_str();
  pr->add_option("--threshold", p_threshold, "mask threshold (default: the model's)");
  pr->add_option("--threads", p_threads, "torch threads")->capture_default_str();
  pr->add_flag("--prob16", p_16, "write 16-bit probability PNGs (default 8-bit)");
  pr->callback([] {
    torch::set_num_threads(p_threads);
    const std::string path = p_model.empty() ? defaultModelPath() : p_model;
    auto m = seg::loadModel(path);
    const float thr = p_threshold >= 0 ? p_threshold : m.threshold;
    ensureDirectory(p_out);
    const auto files = listImages(p_in);
    spdlog::info("predict: {} image(s) with {} (threshold {})", files.size(), path, thr);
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
      cv::imwrite((fs::path(p_out) / (stem + "_mask.png")).string(), cv::Mat(prob > thr));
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
  ev->add_option("--model", e_model, "model .pt (default: models/crackseg-default.pt)");
  ev->add_option("--data", e_data, "labelled roots (images/ + masks/), repeatable; one row each + total")
      ->required();
  ev->add_option("--downscale", e_opt.downscale, "run the network at 1/F resolution")->capture_default_str();
  ev->add_option("--tile", e_opt.tile, "tile side [px]")->capture_default_str();
  ev->add_option("--overlap", e_opt.overlap, "tile overlap [px]")->capture_default_str();
  ev->add_option("--threshold", e_threshold, "mask threshold (default: the model's)");
  ev->add_option("--threads", e_threads, "torch threads")->capture_default_str();
  ev->add_flag("--json", e_json, "JSON output");
  ev->callback([] {
    torch::set_num_threads(e_threads);
    const std::string path = e_model.empty() ? defaultModelPath() : e_model;
    auto m = seg::loadModel(path);
    const float thr = e_threshold >= 0 ? e_threshold : m.threshold;
    nlohmann::json j;
    j["model"] = path;
    j["threshold"] = thr;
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
}

}  // namespace crackscan::app
