// Benchmark: SAM / MobileSAM image-encoder time per 1024 x 1024 crop on this machine (random
// weights in the official layout, or a checkpoint), plus one prompt decode.
// Usage: sam_bench [--model vit_b|vit_l|vit_h|vit_t]... [--checkpoint FILE] [--repeats 3]
//                  [--threads T] [--cuda] [--channels-last]
#include <CLI/CLI.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sam/model.h"
#include "sam/predictor.h"
#include "sam/sam_segmenter.h"

using namespace crackscan::sam;

namespace {

// Process CPU seconds (all threads): less sensitive than wall time to other jobs on a shared machine.
double cpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int run(int argc, char** argv) {
  std::vector<std::string> models;
  std::string checkpoint;
  int repeats = 3, threads = 0;
  bool cuda = false, channels_last = false;
  CLI::App app{"SAM / MobileSAM image-encoder time per 1024 x 1024 crop, setImage and one prompt decode"};
  app.add_option("--model", models, "vit_b, vit_l, vit_h or vit_t; repeatable (default: vit_b and vit_t)")
      ->check(CLI::IsMember({"vit_b", "vit_l", "vit_h", "vit_t"}));
  app.add_option("--checkpoint", checkpoint, "official checkpoint (default: random weights)");
  app.add_option("--repeats", repeats, "encoder runs (median)")->capture_default_str();
  app.add_option("--threads", threads, "LibTorch threads (0: its default)")->capture_default_str();
  app.add_flag("--cuda", cuda, "run on the GPU");
  app.add_flag("--channels-last", channels_last, "NHWC convolutions for the encoder (experiment)");
  CLI11_PARSE(app, argc, argv);
  if (models.empty()) models = {"vit_b", "vit_t"};
  if (threads > 0) torch::set_num_threads(threads);
  const torch::Device dev = samDevice(cuda);
  std::printf("sam_bench: %d LibTorch threads, device %s, median of %d\n", torch::get_num_threads(),
              dev.str().c_str(), repeats);
  for (const auto& m : models) {
    const SamConfig cfg = samConfigFor(m);
    Sam net = checkpoint.empty() ? randomSam(cfg, 0) : loadSam(cfg, checkpoint, dev);
    net->to(dev);
    net->eval();
    torch::NoGradGuard ng;
    auto x = torch::randn({1, 3, cfg.imageSize(), cfg.imageSize()}).to(dev);
    if (channels_last) {  // experiment: NHWC convolutions (oneDNN) for the encoder
      for (auto& p : net->parameters())
        if (p.dim() == 4) p.set_data(p.contiguous(at::MemoryFormat::ChannelsLast));
      x = x.contiguous(at::MemoryFormat::ChannelsLast);
    }
    std::vector<double> t, tc;
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = cpuSeconds();
      const auto e = net->encodeImage(x);
      if (dev.is_cuda()) torch::cuda::synchronize();
      t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      tc.push_back(cpuSeconds() - c0);
    }
    // Whole predictor path on a 1024 x 1024 crop: preprocessing + encoder, then one decode.
    SamPredictor pred(net, dev);
    cv::Mat img(1024, 1024, CV_8UC3);
    cv::randu(img, 0, 255);
    auto t0 = std::chrono::steady_clock::now();
    pred.setImage(img);
    const double t_set = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<double> td;
    for (int r = 0; r < 5; ++r) {
      t0 = std::chrono::steady_clock::now();
      pred.predict({{{500.f, 400.f}, 1}, {{520.f, 420.f}, 1}, {{100.f, 100.f}, 0}}, true);
      td.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    std::printf("%s: %.1f M parameters; encoder per 1024x1024 crop: median %.2f s (runs:", m.c_str(),
                parameterCount(*net) / 1e6, median(t));
    for (double s : t) std::printf(" %.2f", s);
    std::printf("), CPU time median %.2f s; setImage %.2f s; predict (3 points, multimask) median %.3f s\n",
                median(tc), t_set, median(td));
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sam_bench: %s\n", e.what());
    return 1;
  }
}
