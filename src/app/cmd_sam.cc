// `crackscan sam predict`: Segment Anything / MobileSAM from the official checkpoints
// (`sam make-random` in cmd_sam_random.cc).
#include <opencv2/imgcodecs.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <memory>

#include "app/commands.h"
#include "app/sam_args.h"
#include "core/atomic_file.h"
#include "sam/checkpoint.h"
#include "sam/model.h"
#include "sam/npy.h"
#include "sam/predictor.h"
#include "sam/sam_segmenter.h"

namespace crackscan::app {

void addSamMakeRandomCommand(CLI::App& sam);  // cmd_sam_random.cc

namespace fs = std::filesystem;

namespace {

struct SamPredictArgs {
  std::string checkpoint, model = "vit_b", image, points, box, out;
  bool multimask = false, cuda = false;
  int threads = 0;
};

void writePng(const std::string& path, const cv::Mat& m) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", m, buf)) throw std::runtime_error("sam predict: cannot encode '" + path + "'");
  writeFileAtomically(path, std::string(buf.begin(), buf.end()));
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void runPredict(const SamPredictArgs& a) {
  if (a.threads > 0) torch::set_num_threads(a.threads);
  const auto pts = parsePointPrompts(a.points);
  cv::Rect2f box;
  const bool has_box = parseBoxPrompt(a.box, &box);
  if (pts.empty() && !has_box) throw std::runtime_error("sam predict: --points (or --box) gives no prompt");
  const cv::Mat img = cv::imread(a.image, cv::IMREAD_COLOR);
  if (img.empty()) throw std::runtime_error("sam predict: cannot read image '" + a.image + "'");
  for (const auto& p : pts)
    if (p.xy.x < 0 || p.xy.y < 0 || p.xy.x >= img.cols || p.xy.y >= img.rows)
      spdlog::warn("sam predict: point ({}, {}) lies outside the {}x{} image", p.xy.x, p.xy.y, img.cols, img.rows);

  const torch::Device dev = sam::samDevice(a.cuda);
  if (a.cuda && dev.is_cpu()) spdlog::warn("sam predict: --cuda asked but CUDA is not available; using the CPU");
  auto t0 = std::chrono::steady_clock::now();
  sam::Sam net = sam::loadSam(sam::samConfigFor(a.model), a.checkpoint, dev);
  const double t_load = secondsSince(t0);
  spdlog::info("sam: loaded {} ({} parameters) from '{}' in {:.1f} s on {}", a.model, sam::parameterCount(*net),
               a.checkpoint, t_load, dev.str());
  sam::SamPredictor pred(net, dev);
  t0 = std::chrono::steady_clock::now();
  pred.setImage(img);
  const double t_enc = secondsSince(t0);
  t0 = std::chrono::steady_clock::now();
  const sam::SamPrediction r = pred.predict(pts, a.multimask, has_box ? &box : nullptr);
  const double t_dec = secondsSince(t0);
  spdlog::info("sam: image encoder {:.2f} s, prompt + decoder {:.3f} s", t_enc, t_dec);

  ensureDirectory(a.out);
  const fs::path out(a.out);
  const int best = r.best();
  writePng((out / "mask.png").string(), r.masks[best]);
  if (r.masks.size() > 1)
    for (size_t m = 0; m < r.masks.size(); ++m) writePng((out / ("mask_" + std::to_string(m) + ".png")).string(), r.masks[m]);
  sam::writeNpy((out / "low_res_logits.npy").string(), r.low_res_logits.to(torch::kFloat32));
  sam::writeNpy((out / "iou_predictions.npy").string(), r.iou_predictions.to(torch::kFloat32));
  sam::writeNpy((out / "image_embedding.npy").string(), pred.imageEmbedding().to(torch::kCPU, torch::kFloat32));

  nlohmann::json j;
  j["model"] = a.model;
  j["checkpoint"] = a.checkpoint;
  j["image"] = a.image;
  j["image_size"] = {img.cols, img.rows};
  j["input_size"] = {pred.inputSize().width, pred.inputSize().height};
  j["multimask"] = a.multimask;
  j["device"] = dev.str();
  nlohmann::json jp = nlohmann::json::array();
  for (const auto& p : pts) jp.push_back({p.xy.x, p.xy.y, p.label});
  j["points"] = jp;
  if (has_box) j["box"] = {box.x, box.y, box.x + box.width, box.y + box.height};
  std::vector<float> iou(r.iou_predictions.data_ptr<float>(), r.iou_predictions.data_ptr<float>() + r.iou_predictions.numel());
  j["iou_predictions"] = iou;
  j["best"] = best;
  std::vector<int> area;
  for (const auto& m : r.masks) area.push_back(cv::countNonZero(m));
  j["mask_area_px"] = area;
  j["seconds"] = {{"load", t_load}, {"encoder", t_enc}, {"decoder", t_dec}};
  writeFileAtomically((out / "result.json").string(), j.dump(2) + "\n");
  std::printf("%s: %zu mask(s), IoU predictions", a.out.c_str(), r.masks.size());
  for (float v : iou) std::printf(" %.4f", v);
  std::printf(", best %d; encoder %.2f s\n", best, t_enc);
}

}  // namespace

void addSamCommand(CLI::App& app) {
  auto* sam = app.add_subcommand("sam", "Segment Anything / MobileSAM (LibTorch, official checkpoints)");
  sam->require_subcommand(1);
  const auto models = CLI::IsMember({"vit_b", "vit_l", "vit_h", "vit_t"});

  auto args = std::make_shared<SamPredictArgs>();
  auto& p = *args;
  auto* pr = sam->add_subcommand("predict", "Masks for point prompts on one image");
  pr->add_option("--checkpoint", p.checkpoint, "sam_vit_b_01ec64.pth, ..., mobile_sam.pt (or sam make-random)")
      ->required()
      ->check(CLI::ExistingFile);
  pr->add_option("--model", p.model, "vit_b | vit_l | vit_h | vit_t (MobileSAM)")->check(models)->capture_default_str();
  pr->add_option("--image", p.image, "input image")->required()->check(CLI::ExistingFile);
  pr->add_option("--points", p.points, "prompts 'x,y,label;...' in image pixels, label 1 crack / 0 background");
  pr->add_option("--box", p.box, "optional box prompt 'x0,y0,x1,y1' in image pixels");
  pr->add_flag("--multimask", p.multimask, "3 candidate masks instead of 1");
  pr->add_flag("--cuda", p.cuda, "run on CUDA when available");
  pr->add_option("--threads", p.threads, "LibTorch CPU threads (0 = default)")->capture_default_str();
  pr->add_option("--out", p.out, "output folder: mask.png, low_res_logits.npy, iou_predictions.npy, "
                                 "image_embedding.npy, result.json")
      ->required();
  pr->callback([args] { runPredict(*args); });

  addSamMakeRandomCommand(*sam);
}

}  // namespace crackscan::app
