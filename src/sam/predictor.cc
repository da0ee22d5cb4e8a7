#include "sam/predictor.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace crackscan::sam {

namespace F = torch::nn::functional;
using torch::Tensor;

namespace {

// PIL's 8-bit resampling precision: 32 bits - 8 (value) - 2 (headroom).
constexpr int kPrecisionBits = 32 - 8 - 2;

// Per output index: first input index, tap count, fixed-point taps (PIL precompute_coeffs with
// the bilinear triangle filter, support 1 scaled by max(in/out, 1)).
struct Taps {
  int ksize = 0;
  std::vector<int> first, count;
  std::vector<int32_t> k;
};

Taps bilinearTaps(int in_size, int out_size) {
  const double scale = static_cast<double>(in_size) / out_size;
  const double filterscale = std::max(scale, 1.0);
  const double support = 1.0 * filterscale;
  Taps t;
  t.ksize = static_cast<int>(std::ceil(support)) * 2 + 1;
  t.first.resize(out_size);
  t.count.resize(out_size);
  t.k.assign(static_cast<size_t>(out_size) * t.ksize, 0);
  std::vector<double> w(t.ksize);
  for (int xx = 0; xx < out_size; ++xx) {
    const double center = (xx + 0.5) * scale;
    const double ss = 1.0 / filterscale;
    int xmin = static_cast<int>(center - support + 0.5);
    if (xmin < 0) xmin = 0;
    int xmax = static_cast<int>(center + support + 0.5);
    if (xmax > in_size) xmax = in_size;
    xmax -= xmin;
    double ww = 0.0;
    for (int x = 0; x < xmax; ++x) {
      double d = std::abs((x + xmin - center + 0.5) * ss);
      w[x] = d < 1.0 ? 1.0 - d : 0.0;
      ww += w[x];
    }
    for (int x = 0; x < xmax; ++x) {
      const double v = ww != 0.0 ? w[x] / ww : w[x];
      t.k[static_cast<size_t>(xx) * t.ksize + x] =
          static_cast<int32_t>(v < 0 ? -0.5 + v * (1 << kPrecisionBits) : 0.5 + v * (1 << kPrecisionBits));
    }
    t.first[xx] = xmin;
    t.count[xx] = xmax;
  }
  return t;
}

inline uint8_t clip8(int32_t v) {
  const int32_t s = v >> kPrecisionBits;
  return static_cast<uint8_t>(s < 0 ? 0 : (s > 255 ? 255 : s));
}

cv::Mat resampleHorizontal(const cv::Mat& src, int out_w) {
  const int ch = src.channels();
  const Taps t = bilinearTaps(src.cols, out_w);
  cv::Mat dst(src.rows, out_w, src.type());
  for (int y = 0; y < src.rows; ++y) {
    const uint8_t* in = src.ptr<uint8_t>(y);
    uint8_t* out = dst.ptr<uint8_t>(y);
    for (int xx = 0; xx < out_w; ++xx) {
      const int32_t* k = &t.k[static_cast<size_t>(xx) * t.ksize];
      for (int c = 0; c < ch; ++c) {
        int32_t ss = 1 << (kPrecisionBits - 1);
        for (int x = 0; x < t.count[xx]; ++x) ss += in[(x + t.first[xx]) * ch + c] * k[x];
        out[xx * ch + c] = clip8(ss);
      }
    }
  }
  return dst;
}

cv::Mat resampleVertical(const cv::Mat& src, int out_h) {
  const int ch = src.channels();
  const Taps t = bilinearTaps(src.rows, out_h);
  cv::Mat dst(out_h, src.cols, src.type());
  const int n = src.cols * ch;
  for (int yy = 0; yy < out_h; ++yy) {
    const int32_t* k = &t.k[static_cast<size_t>(yy) * t.ksize];
    uint8_t* out = dst.ptr<uint8_t>(yy);
    for (int i = 0; i < n; ++i) {
      int32_t ss = 1 << (kPrecisionBits - 1);
      for (int y = 0; y < t.count[yy]; ++y) ss += src.ptr<uint8_t>(y + t.first[yy])[i] * k[y];
      out[i] = clip8(ss);
    }
  }
  return dst;
}

}  // namespace

int SamPrediction::best() const {
  if (!iou_predictions.defined() || iou_predictions.numel() == 0) return 0;
  return static_cast<int>(iou_predictions.argmax().item<int64_t>());
}

cv::Size preprocessSize(int h, int w, int long_side) {
  const double scale = long_side * 1.0 / std::max(h, w);
  const int nh = static_cast<int>(h * scale + 0.5), nw = static_cast<int>(w * scale + 0.5);
  return {nw, nh};
}

cv::Mat resizeBilinearPil(const cv::Mat& src, cv::Size size) {
  if (src.depth() != CV_8U || (src.channels() != 1 && src.channels() != 3))
    throw std::invalid_argument("resizeBilinearPil: expected CV_8UC1 or CV_8UC3");
  if (size.width <= 0 || size.height <= 0) throw std::invalid_argument("resizeBilinearPil: empty target size");
  cv::Mat out = src.isContinuous() ? src : src.clone();
  if (out.cols != size.width) out = resampleHorizontal(out, size.width);
  if (out.rows != size.height) out = resampleVertical(out, size.height);
  return out.data == src.data ? src.clone() : out;
}

std::vector<cv::Point2f> transformCoords(const std::vector<cv::Point2f>& xy, cv::Size original, int long_side) {
  const cv::Size n = preprocessSize(original.height, original.width, long_side);
  // In double, as the reference does (numpy float64), then float.
  const double sx = static_cast<double>(n.width) / original.width;
  const double sy = static_cast<double>(n.height) / original.height;
  std::vector<cv::Point2f> out;
  out.reserve(xy.size());
  for (const auto& p : xy) out.emplace_back(static_cast<float>(p.x * sx), static_cast<float>(p.y * sy));
  return out;
}

Tensor preprocessImage(const cv::Mat& bgr, int long_side, cv::Size* input_size) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("sam: expected a BGR CV_8UC3 image, got type " + std::to_string(bgr.type()) +
                                (bgr.empty() ? " (empty)" : ""));
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  const cv::Size target = preprocessSize(rgb.rows, rgb.cols, long_side);
  const cv::Mat resized = resizeBilinearPil(rgb, target);
  if (input_size) *input_size = target;
  Tensor x = torch::from_blob(const_cast<uint8_t*>(resized.ptr<uint8_t>()), {resized.rows, resized.cols, 3},
                              torch::kUInt8)
                 .permute({2, 0, 1})
                 .to(torch::kFloat32)
                 .unsqueeze(0);
  // Pixel mean/std of the official models (ImageNet statistics on 0..255).
  const Tensor mean = torch::tensor({123.675f, 116.28f, 103.53f}).view({1, 3, 1, 1});
  const Tensor std = torch::tensor({58.395f, 57.12f, 57.375f}).view({1, 3, 1, 1});
  x = (x - mean) / std;
  return F::pad(x, F::PadFuncOptions({0, long_side - target.width, 0, long_side - target.height}));
}

Tensor postprocessMasks(const Tensor& low_res, cv::Size input_size, cv::Size original_size, int long_side) {
  auto bilinear = [](const Tensor& t, int64_t h, int64_t w) {
    return F::interpolate(t, F::InterpolateFuncOptions()
                                 .size(std::vector<int64_t>{h, w})
                                 .mode(torch::kBilinear)
                                 .align_corners(false));
  };
  Tensor m = bilinear(low_res, long_side, long_side);
  m = m.slice(2, 0, input_size.height).slice(3, 0, input_size.width);
  return bilinear(m, original_size.height, original_size.width);
}

SamPredictor::SamPredictor(Sam model, torch::Device device) : model_(std::move(model)), device_(device) {
  model_->to(device_);
  model_->eval();
  // On the CPU, NHWC convolutions (oneDNN) run TinyViT's conv stages ~25 % faster (sam_bench
  // --channels-last); only the memory layout changes, state dicts are written contiguous.
  if (device_.is_cpu()) {
    torch::NoGradGuard ng;
    for (auto& p : model_->parameters())
      if (p.dim() == 4) p.set_data(p.contiguous(at::MemoryFormat::ChannelsLast));
  }
}

void SamPredictor::setImage(const cv::Mat& bgr) {
  torch::NoGradGuard ng;
  const int S = model_->config().imageSize();
  Tensor x = preprocessImage(bgr, S, &input_size_).to(device_);
  if (device_.is_cpu()) x = x.contiguous(at::MemoryFormat::ChannelsLast);
  original_size_ = bgr.size();
  embedding_ = model_->encodeImage(x);
}

SamPrediction SamPredictor::predict(const std::vector<SamPoint>& points, bool multimask, const cv::Rect2f* box) {
  if (!hasImage()) throw std::logic_error("SamPredictor::predict before setImage");
  if (points.empty() && !box) throw std::invalid_argument("sam predict: no point and no box prompt");
  torch::NoGradGuard ng;
  const int S = model_->config().imageSize();
  PromptTensors p;
  if (!points.empty()) {
    std::vector<cv::Point2f> xy;
    std::vector<int32_t> labels;
    for (const auto& q : points) {
      if (q.label != 0 && q.label != 1)
        throw std::invalid_argument("sam predict: point label " + std::to_string(q.label) + " (0 or 1)");
      xy.push_back(q.xy);
      labels.push_back(q.label);
    }
    xy = transformCoords(xy, original_size_, S);
    std::vector<float> flat;
    for (const auto& q : xy) flat.insert(flat.end(), {q.x, q.y});
    const int64_t n = static_cast<int64_t>(xy.size());
    p.points = torch::tensor(flat).view({1, n, 2}).to(device_);
    p.labels = torch::tensor(labels).view({1, n}).to(device_);
  }
  if (box) {
    const auto c = transformCoords({box->tl(), box->br()}, original_size_, S);
    p.boxes = torch::tensor({c[0].x, c[0].y, c[1].x, c[1].y}).view({1, 4}).to(device_);
  }
  const PromptEmbeddings e = model_->encodePrompts(p);
  const DecoderOutput d = model_->decode(embedding_, e, multimask);
  const Tensor logits = postprocessMasks(d.low_res_masks, input_size_, original_size_, S);

  SamPrediction out;
  out.low_res_logits = d.low_res_masks[0].to(torch::kCPU).contiguous();
  out.iou_predictions = d.iou_predictions[0].to(torch::kCPU).contiguous();
  out.mask_logits = logits[0].to(torch::kCPU).contiguous();
  const Tensor bin = (out.mask_logits > 0.0).to(torch::kUInt8).mul_(255).contiguous();
  for (int64_t m = 0; m < bin.size(0); ++m) {
    const Tensor b = bin[m].contiguous();
    cv::Mat mask(original_size_, CV_8U);
    std::memcpy(mask.data, b.data_ptr(), static_cast<size_t>(b.numel()));
    out.masks.push_back(mask);
  }
  return out;
}

}  // namespace crackscan::sam
