#include "seg/infer.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>

namespace crackscan::seg {

void PredictOptions::check() const {
  if (tile < 64) throw std::invalid_argument("PredictOptions.tile must be >= 64");
  if (overlap < 0 || overlap >= tile / 2)
    throw std::invalid_argument("PredictOptions.overlap must be in [0, tile/2)");
  if (!(downscale > 0.0) || !std::isfinite(downscale))
    throw std::invalid_argument("PredictOptions.downscale must be > 0 (below 1 upsamples)");
  if (tile_batch < 1) throw std::invalid_argument("PredictOptions.tile_batch must be >= 1");
  if (tta != 1 && tta != 2 && tta != 4 && tta != 8)
    throw std::invalid_argument("PredictOptions.tta must be 1, 2, 4 or 8 (got " + std::to_string(tta) + ")");
  if (shape_filter) shape_filter_options.check();
}

torch::Tensor imageToTensor(const cv::Mat& bgr, const Normalization& norm) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("imageToTensor: expected a non-empty 8-bit BGR image");
  cv::Mat rgb;
  cv::cvtColor(equalizeContrast(bgr, norm), rgb, cv::COLOR_BGR2RGB);
  auto t = torch::from_blob(rgb.data, {rgb.rows, rgb.cols, 3}, torch::kUInt8)
               .permute({2, 0, 1})
               .to(torch::kFloat32)
               .div_(255.0f);
  auto mean = torch::tensor({norm.mean[0], norm.mean[1], norm.mean[2]}).view({3, 1, 1});
  auto sd = torch::tensor({norm.std[0], norm.std[1], norm.std[2]}).view({3, 1, 1});
  return ((t - mean) / sd).unsqueeze(0).contiguous();
}

std::vector<int> tileOrigins(int n, int t, int o) {
  if (n <= t) return {0};
  const int step = t - o;
  const int count = static_cast<int>(std::ceil(static_cast<double>(n - t) / step)) + 1;
  std::vector<int> v(count);
  for (int i = 0; i < count; ++i)
    v[i] = static_cast<int>(std::lround(static_cast<double>(i) * (n - t) / (count - 1)));
  return v;
}

namespace {

// Logits for a tensor whose sides need not be multiples of 16: reflect-pad, run, crop.
torch::Tensor forwardPadded(DeepLabV3Plus& net, const torch::Tensor& x) {
  const int64_t h = x.size(2), w = x.size(3);
  const int64_t ph = (16 - h % 16) % 16, pw = (16 - w % 16) % 16;
  torch::Tensor in = x;
  if (ph || pw) {
    namespace F = torch::nn::functional;
    // Reflection needs pad < size; fall back to replicate for tiny inputs.
    const bool refl = ph < h && pw < w;
    auto po = F::PadFuncOptions({0, pw, 0, ph});
    if (refl) po.mode(torch::kReflect);
    else po.mode(torch::kReplicate);
    in = F::pad(x, po);
  }
  // The net may live on a GPU (--device); tensors around it stay on the CPU.
  const torch::Device dev = net->parameters().front().device();
  if (!dev.is_cpu()) return net->forward(in.to(dev)).slice(2, 0, h).slice(3, 0, w).to(torch::kCPU);
  return net->forward(in).slice(2, 0, h).slice(3, 0, w);
}

// 1-D raised-cosine ramp: rises over `o` px at the start (if `lo`), falls at the end (if `hi`).
std::vector<float> ramp(int n, int o, bool lo, bool hi) {
  std::vector<float> w(n, 1.0f);
  for (int i = 0; i < o && i < n; ++i) {
    const float v = 0.5f - 0.5f * std::cos(static_cast<float>(M_PI) * (i + 0.5f) / o);
    if (lo) w[i] = std::min(w[i], v);
    if (hi) w[n - 1 - i] = std::min(w[n - 1 - i], v);
  }
  return w;
}

// Tiled probability of `src` at the network's resolution.
cv::Mat tiledProbability(DeepLabV3Plus& net, const Normalization& norm, const cv::Mat& src,
                         const PredictOptions& opt) {
  const torch::Tensor x = imageToTensor(src, norm);
  const int H = src.rows, W = src.cols;
  cv::Mat prob;
  if (H <= opt.tile && W <= opt.tile) {
    auto p = torch::sigmoid(forwardPadded(net, x))[0][0].contiguous();
    prob = cv::Mat(H, W, CV_32F, p.data_ptr<float>()).clone();
  } else {
    const int th = std::min(opt.tile, H), tw = std::min(opt.tile, W);
    const auto ys = tileOrigins(H, th, opt.overlap), xs = tileOrigins(W, tw, opt.overlap);
    cv::Mat acc = cv::Mat::zeros(H, W, CV_32F), wsum = cv::Mat::zeros(H, W, CV_32F);
    struct Job { int y, x; };
    std::vector<Job> jobs;
    for (size_t i = 0; i < ys.size(); ++i)
      for (size_t j = 0; j < xs.size(); ++j) jobs.push_back({static_cast<int>(i), static_cast<int>(j)});
    for (size_t b = 0; b < jobs.size(); b += opt.tile_batch) {
      const size_t e = std::min(jobs.size(), b + opt.tile_batch);
      std::vector<torch::Tensor> tiles;
      for (size_t k = b; k < e; ++k)
        tiles.push_back(x.slice(2, ys[jobs[k].y], ys[jobs[k].y] + th)
                            .slice(3, xs[jobs[k].x], xs[jobs[k].x] + tw));
      auto p = torch::sigmoid(forwardPadded(net, torch::cat(tiles, 0))).contiguous();
      for (size_t k = b; k < e; ++k) {
        const int iy = jobs[k].y, ix = jobs[k].x;
        const auto wy = ramp(th, opt.overlap, iy > 0, iy + 1 < static_cast<int>(ys.size()));
        const auto wx = ramp(tw, opt.overlap, ix > 0, ix + 1 < static_cast<int>(xs.size()));
        const float* pp = p[static_cast<int64_t>(k - b)][0].data_ptr<float>();
        for (int r = 0; r < th; ++r) {
          float* a = acc.ptr<float>(ys[iy] + r) + xs[ix];
          float* s = wsum.ptr<float>(ys[iy] + r) + xs[ix];
          const float* q = pp + static_cast<size_t>(r) * tw;
          for (int c = 0; c < tw; ++c) {
            const float w = wy[r] * wx[c];
            a[c] += w * q[c];
            s[c] += w;
          }
        }
      }
    }
    cv::divide(acc, wsum, prob);
  }
  return prob;
}

// View k of the dihedral group: bits 0/1 mirror columns/rows, bit 2 transposes (applied first).
// Always into new buffers: OpenCV transposes a square matrix in place when dst shares src's data.
int flipCode(int k) { return (k & 3) == 1 ? 1 : (k & 3) == 2 ? 0 : -1; }

cv::Mat dihedral(const cv::Mat& m, int k) {
  cv::Mat t;
  if (k & 4) cv::transpose(m, t);
  else t = m;
  if ((k & 3) == 0) return t;
  cv::Mat out;
  cv::flip(t, out, flipCode(k));
  return out;
}

cv::Mat dihedralInverse(const cv::Mat& m, int k) {
  cv::Mat t;
  if (k & 3) cv::flip(m, t, flipCode(k));
  else t = m;
  if (!(k & 4)) return t;
  cv::Mat out;
  cv::transpose(t, out);
  return out;
}

}  // namespace

cv::Mat predictProbability(DeepLabV3Plus& net, const Normalization& norm, const cv::Mat& bgr,
                           const PredictOptions& opt) {
  opt.check();
  torch::InferenceMode guard;
  cv::Mat src = bgr;
  if (opt.downscale != 1.0) {
    // Area averaging to shrink; bicubic to enlarge thin cracks for a network trained on wider ones.
    cv::resize(bgr, src,
               cv::Size(std::max(1, static_cast<int>(std::lround(bgr.cols / opt.downscale))),
                        std::max(1, static_cast<int>(std::lround(bgr.rows / opt.downscale)))),
               0, 0, opt.downscale > 1.0 ? cv::INTER_AREA : cv::INTER_CUBIC);
  }
  // Views 0, 1, 3, 2 first so that tta = 2 mirrors and tta = 4 covers all flips.
  static const int kOrder[8] = {0, 1, 3, 2, 4, 5, 7, 6};
  cv::Mat prob;
  for (int v = 0; v < opt.tta; ++v) {
    const int k = kOrder[v];
    cv::Mat p = dihedralInverse(tiledProbability(net, norm, dihedral(src, k), opt), k);
    if (prob.empty()) prob = p;
    else prob += p;
  }
  if (opt.tta > 1) prob /= static_cast<double>(opt.tta);
  if (prob.size() != bgr.size())
    cv::resize(prob, prob, bgr.size(), 0, 0, prob.cols > bgr.cols ? cv::INTER_AREA : cv::INTER_LINEAR);
  return prob;
}

cv::Mat binaryMask(const cv::Mat& prob, float threshold, const PredictOptions& opt) {
  cv::Mat mask = prob > threshold;
  if (opt.shape_filter) mask = filterCrackShapes(mask, opt.shape_filter_options).mask;
  return mask;
}

SegMetrics evaluate(DeepLabV3Plus& net, const Normalization& norm, const std::vector<Sample>& data,
                    float threshold, const PredictOptions& opt, const ProgressCallback& progress) {
  SegMetrics m;
  for (size_t i = 0; i < data.size(); ++i) {
    const cv::Mat prob = predictProbability(net, norm, data[i].image, opt);
    const cv::Mat pred = binaryMask(prob, threshold, opt);  // 0/255
    m.addImage(pred, data[i].mask);
    if (progress) progress(i + 1, data.size());
  }
  return m;
}

}  // namespace crackscan::seg
