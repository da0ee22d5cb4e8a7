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
  if (cascade_factor < 0 || cascade_factor == 1)
    throw std::invalid_argument("PredictOptions.cascade_factor must be 0 (off) or >= 2");
  if (cascade_factor > 0) {
    if (cascade_tile < 64 || cascade_tile % 16 != 0)
      throw std::invalid_argument("PredictOptions.cascade_tile must be a multiple of 16, >= 64");
    if (cascade_overlap < 0 || cascade_overlap >= cascade_tile / 2)
      throw std::invalid_argument("PredictOptions.cascade_overlap must be in [0, cascade_tile/2)");
    if (cascade_margin < 0) throw std::invalid_argument("PredictOptions.cascade_margin must be >= 0");
    if (cascade_batch < 1) throw std::invalid_argument("PredictOptions.cascade_batch must be >= 1");
    if (!(cascade_threshold >= 0.0 && cascade_threshold < 1.0))
      throw std::invalid_argument("PredictOptions.cascade_threshold must be in [0, 1)");
  }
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

void toChannelsLast(DeepLabV3Plus& net) {
  torch::NoGradGuard no_grad;
  for (auto& p : net->parameters())
    if (p.dim() == 4) p.set_data(p.contiguous(torch::MemoryFormat::ChannelsLast));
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
torch::Tensor forwardPadded(DeepLabV3Plus& net, const torch::Tensor& x, bool channels_last) {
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
  if (channels_last) in = in.contiguous(torch::MemoryFormat::ChannelsLast);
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

// A grid of tiles (origins ys x xs, side th x tw) over the normalised frame `x`; runs the tiles
// `jobs` (grid row, column) `batch` at a time and adds their probabilities, blended with
// raised-cosine weights, into acc and wsum.
struct TileGrid {
  std::vector<int> ys, xs;
  int th, tw, overlap;
};
struct TileJob {
  int y, x;
};

void addTiles(DeepLabV3Plus& net, const torch::Tensor& x, const TileGrid& g, const std::vector<TileJob>& jobs,
              size_t batch, bool channels_last, cv::Mat& acc, cv::Mat& wsum) {
  for (size_t b = 0; b < jobs.size(); b += batch) {
    const size_t e = std::min(jobs.size(), b + batch);
    std::vector<torch::Tensor> tiles;
    for (size_t k = b; k < e; ++k)
      tiles.push_back(x.slice(2, g.ys[jobs[k].y], g.ys[jobs[k].y] + g.th).slice(3, g.xs[jobs[k].x], g.xs[jobs[k].x] + g.tw));
    auto p = torch::sigmoid(forwardPadded(net, torch::cat(tiles, 0), channels_last)).contiguous();
    for (size_t k = b; k < e; ++k) {
      const int iy = jobs[k].y, ix = jobs[k].x;
      const auto wy = ramp(g.th, g.overlap, iy > 0, iy + 1 < static_cast<int>(g.ys.size()));
      const auto wx = ramp(g.tw, g.overlap, ix > 0, ix + 1 < static_cast<int>(g.xs.size()));
      const float* pp = p[static_cast<int64_t>(k - b)][0].data_ptr<float>();
      for (int r = 0; r < g.th; ++r) {
        float* a = acc.ptr<float>(g.ys[iy] + r) + g.xs[ix];
        float* s = wsum.ptr<float>(g.ys[iy] + r) + g.xs[ix];
        const float* q = pp + static_cast<size_t>(r) * g.tw;
        for (int c = 0; c < g.tw; ++c) {
          const float w = wy[r] * wx[c];
          a[c] += w * q[c];
          s[c] += w;
        }
      }
    }
  }
}

TileGrid tileGrid(int H, int W, int tile, int overlap) {
  TileGrid g;
  g.th = std::min(tile, H);
  g.tw = std::min(tile, W);
  g.overlap = overlap;
  g.ys = tileOrigins(H, g.th, overlap);
  g.xs = tileOrigins(W, g.tw, overlap);
  return g;
}

// Tiled probability of `src` at the network's resolution.
cv::Mat tiledProbability(DeepLabV3Plus& net, const Normalization& norm, const cv::Mat& src,
                         const PredictOptions& opt) {
  const torch::Tensor x = imageToTensor(src, norm);
  const int H = src.rows, W = src.cols;
  cv::Mat prob;
  if (H <= opt.tile && W <= opt.tile) {
    auto p = torch::sigmoid(forwardPadded(net, x, opt.channels_last))[0][0].contiguous();
    prob = cv::Mat(H, W, CV_32F, p.data_ptr<float>()).clone();
  } else {
    const TileGrid g = tileGrid(H, W, opt.tile, opt.overlap);
    cv::Mat acc = cv::Mat::zeros(H, W, CV_32F), wsum = cv::Mat::zeros(H, W, CV_32F);
    std::vector<TileJob> jobs;
    for (size_t i = 0; i < g.ys.size(); ++i)
      for (size_t j = 0; j < g.xs.size(); ++j) jobs.push_back({static_cast<int>(i), static_cast<int>(j)});
    addTiles(net, x, g, jobs, static_cast<size_t>(opt.tile_batch), opt.channels_last, acc, wsum);
    cv::divide(acc, wsum, prob);
  }
  return prob;
}

// Cascade at the network's resolution (`src`): coarse pass, then fine tiles where it may hold a crack.
cv::Mat cascadedProbability(DeepLabV3Plus& net, const Normalization& norm, const cv::Mat& src,
                            const PredictOptions& opt, CascadeStats* stats) {
  const int H = src.rows, W = src.cols, f = opt.cascade_factor;
  cv::Mat coarse_img;
  cv::resize(src, coarse_img, cv::Size(std::max(1, (W + f / 2) / f), std::max(1, (H + f / 2) / f)), 0, 0,
             cv::INTER_AREA);
  PredictOptions whole = opt;
  whole.tile = std::max({opt.tile, coarse_img.cols, coarse_img.rows});
  cv::Mat prob;
  cv::resize(tiledProbability(net, norm, coarse_img, whole), prob, src.size(), 0, 0, cv::INTER_LINEAR);
  cv::Mat cand = prob >= opt.cascade_threshold;
  if (opt.cascade_margin > 0)
    cv::dilate(cand, cand,
               cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * opt.cascade_margin + 1, 2 * opt.cascade_margin + 1)));
  const TileGrid g = tileGrid(H, W, opt.cascade_tile, opt.cascade_overlap);
  std::vector<TileJob> jobs;
  for (size_t i = 0; i < g.ys.size(); ++i)
    for (size_t j = 0; j < g.xs.size(); ++j)
      if (cv::countNonZero(cand(cv::Rect(g.xs[j], g.ys[i], g.tw, g.th))) > 0)
        jobs.push_back({static_cast<int>(i), static_cast<int>(j)});
  if (stats) {
    stats->tiles += static_cast<int>(g.ys.size() * g.xs.size());
    stats->fine_tiles += static_cast<int>(jobs.size());
  }
  if (jobs.empty()) return prob;
  // One normalised tensor of the whole frame, so that the fine tiles see the same contrast
  // equalisation as a single pass would.
  const torch::Tensor x = imageToTensor(src, norm);
  cv::Mat acc = cv::Mat::zeros(H, W, CV_32F), wsum = cv::Mat::zeros(H, W, CV_32F);
  addTiles(net, x, g, jobs, static_cast<size_t>(opt.cascade_batch), opt.channels_last, acc, wsum);
  for (int r = 0; r < H; ++r) {
    float* pr = prob.ptr<float>(r);
    const float* a = acc.ptr<float>(r);
    const float* s = wsum.ptr<float>(r);
    for (int c = 0; c < W; ++c)
      if (s[c] > 0) pr[c] = a[c] / s[c];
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
  return predictProbability(net, norm, bgr, opt, nullptr);
}

cv::Mat predictProbability(DeepLabV3Plus& net, const Normalization& norm, const cv::Mat& bgr,
                           const PredictOptions& opt, CascadeStats* stats) {
  opt.check();
  if (stats) *stats = {};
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
    const cv::Mat view = dihedral(src, k);
    const bool cascade = opt.cascade_factor > 0 && std::max(view.cols, view.rows) >= opt.cascade_min_px;
    cv::Mat p = dihedralInverse(cascade ? cascadedProbability(net, norm, view, opt, stats)
                                        : tiledProbability(net, norm, view, opt), k);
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
