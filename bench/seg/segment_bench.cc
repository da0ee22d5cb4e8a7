// Benchmark: megapixels per second of crack prediction (tiled, full resolution) on this machine.
// Usage: segment_bench [--model FILE] [--width W --backbone B] [--size WxH] [--tile N]
//        [--overlap M] [--downscale F] [--threads T] [--repeats R] [--train-crop C --batch B]
#include <CLI/CLI.hpp>
#include <torch/torch.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "seg/infer.h"
#include "seg/model_io.h"
#include "seg/train.h"

using namespace crackscan::seg;

int run(int argc, char** argv) {
  std::string model_path;
  SegModelConfig cfg;
  int w = 4096, h = 3000, threads = 2, repeats = 1, train_crop = 0, batch = 8;
  PredictOptions po;
  po.tile = 1024;
  std::string size = "4096x3000";
  CLI::App app{"Megapixels per second of crack prediction (tiled, full resolution), or training steps per second"};
  app.add_option("--model", model_path, "model file (default: a random DeepLabv3+ of the flags below)");
  app.add_option("--width", cfg.width, "backbone width")->capture_default_str();
  app.add_option("--backbone", cfg.backbone, "backbone name")->capture_default_str();
  app.add_option("--decoder", cfg.decoder_channels, "decoder channels")->capture_default_str();
  app.add_option("--aspp", cfg.aspp_channels, "ASPP channels")->capture_default_str();
  app.add_option("--os", cfg.output_stride, "output stride")->capture_default_str();
  app.add_option("--size", size, "[px] image WxH")->capture_default_str();
  app.add_option("--tile", po.tile, "[px] tile")->capture_default_str();
  app.add_option("--overlap", po.overlap, "[px] tile overlap")->capture_default_str();
  app.add_option("--downscale", po.downscale, "image downscale before prediction")->capture_default_str();
  app.add_option("--threads", threads, "LibTorch threads")->capture_default_str();
  app.add_option("--repeats", repeats, "runs (best of)")->capture_default_str();
  app.add_option("--train-crop", train_crop, "[px] time training steps on crops of this size instead (0: off)")
      ->capture_default_str();
  app.add_option("--batch", batch, "training batch")->capture_default_str();
  app.add_flag("--channels-last", po.channels_last, "NHWC weights and inputs");
  CLI11_PARSE(app, argc, argv);
  if (std::sscanf(size.c_str(), "%dx%d", &w, &h) != 2) throw std::invalid_argument("--size must be WxH, got " + size);
  torch::set_num_threads(threads);
  DeepLabV3Plus net{nullptr};
  Normalization norm;
  if (!model_path.empty()) {
    auto m = loadModel(model_path);
    net = m.net;
    norm = m.norm;
  } else {
    net = DeepLabV3Plus(cfg);
  }
  std::printf("model %s width %d OS %d, %lld parameters, %d threads\n",
              net->config().backbone.c_str(), net->config().width, net->config().output_stride,
              static_cast<long long>(parameterCount(*net)), threads);
  if (train_crop > 0) {
    net->train();
    torch::optim::AdamW opt(net->parameters(), torch::optim::AdamWOptions(1e-3));
    auto x = torch::randn({batch, 3, train_crop, train_crop});
    auto y = (torch::rand({batch, 1, train_crop, train_crop}) > 0.97).to(torch::kFloat32);
    for (int r = 0; r < repeats + 1; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      opt.zero_grad();
      auto l = bceDiceLoss(net->forward(x), y);
      l.backward();
      opt.step();
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (r > 0) std::printf("train step batch %d crop %d: %.2f s (%.1f crops/s)\n", batch, train_crop, s, batch / s);
    }
    return 0;
  }
  net->eval();
  if (po.channels_last) toChannelsLast(net);
  cv::Mat img(h, w, CV_8UC3);
  cv::randu(img, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 2.0);
  predictProbability(net, norm, img(cv::Rect(0, 0, std::min(w, 256), std::min(h, 256))).clone(), po);
  double best = 1e30;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat p = predictProbability(net, norm, img, po);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best = std::min(best, s);
  }
  const double mp = static_cast<double>(w) * h / 1e6;
  std::printf("predict %dx%d (%.1f MP), tile %d overlap %d downscale %.2f: %.2f s, %.2f MP/s\n", w, h,
              mp, po.tile, po.overlap, po.downscale, best, mp / best);
  return 0;
}

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "segment_bench: %s\n", e.what());
    return 1;
  }
}
