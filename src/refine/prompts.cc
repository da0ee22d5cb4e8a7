#include "refine/prompts.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "refine/mask_ops.h"

namespace crackscan::refine {

namespace {

void require(bool ok, const std::string& field, double value) {
  if (!ok)
    throw std::invalid_argument("PromptOptions." + field + " = " + std::to_string(value) + " is invalid");
}

struct Candidate {
  float value;
  int x, y;
};

// Greedy distance-based sampling: candidates in the given order, each kept when it is at least
// `spacing` from every kept one.
std::vector<cv::Point> spreadOut(const std::vector<Candidate>& cands, double spacing, int max_n) {
  std::vector<cv::Point> kept;
  const double s2 = spacing * spacing;
  for (const auto& c : cands) {
    if (static_cast<int>(kept.size()) >= max_n) break;
    bool ok = true;
    for (const auto& k : kept) {
      const double dx = k.x - c.x, dy = k.y - c.y;
      if (dx * dx + dy * dy < s2) {
        ok = false;
        break;
      }
    }
    if (ok) kept.emplace_back(c.x, c.y);
  }
  return kept;
}

// Windows of length <= side covering [lo, hi), or one window of at least `min_side` (grown about
// the centre and shifted inside [0, n)).
std::vector<std::pair<int, int>> windows(int lo, int hi, int side, int min_side, double overlap, int n) {
  std::vector<std::pair<int, int>> out;
  if (hi - lo > side) {
    for (int s : tileStarts(lo, hi, side, overlap)) out.emplace_back(s, s + side);
    return out;
  }
  const int want = std::min(n, std::max(min_side, hi - lo));
  int a = (lo + hi) / 2 - want / 2;
  a = std::clamp(a, 0, n - want);
  out.emplace_back(a, a + want);
  return out;
}

}  // namespace

void PromptOptions::check() const {
  require(cluster_dilation_px >= 0, "cluster_dilation_px", cluster_dilation_px);
  require(min_cluster_pixels >= 1, "min_cluster_pixels", min_cluster_pixels);
  require(crop_margin_px >= 0, "crop_margin_px", crop_margin_px);
  require(min_crop_px >= 8, "min_crop_px", min_crop_px);
  require(max_crop_px >= min_crop_px, "max_crop_px", max_crop_px);
  require(segmenter_side_px >= 1, "segmenter_side_px", segmenter_side_px);
  require(target_width_px > 0, "target_width_px", target_width_px);
  require(tile_overlap >= 0 && tile_overlap < 0.9, "tile_overlap", tile_overlap);
  require(top_k >= 0, "top_k", top_k);
  require(min_spacing_px >= 0, "min_spacing_px", min_spacing_px);
  require(max_positive >= 1, "max_positive", max_positive);
  require(min_positive >= 0 && min_positive <= max_positive, "min_positive", min_positive);
  require(max_negative >= 0, "max_negative", max_negative);
  require(negative_max_prob >= 0 && negative_max_prob <= 1, "negative_max_prob", negative_max_prob);
  require(negative_min_dist_px >= 0, "negative_min_dist_px", negative_min_dist_px);
  require(negative_spacing_px >= 0, "negative_spacing_px", negative_spacing_px);
}

int Crop::positives() const {
  return static_cast<int>(std::count_if(prompts.begin(), prompts.end(),
                                        [](const PromptPoint& p) { return p.label == 1; }));
}

std::vector<int> tileStarts(int lo, int hi, int side, double overlap) {
  const int len = hi - lo;
  if (len <= side) return {lo};
  const double step = std::max(1.0, side * (1.0 - overlap));
  const int n = static_cast<int>(std::ceil((len - side) / step)) + 1;
  std::vector<int> s(n);
  for (int i = 0; i < n; ++i)
    s[i] = lo + static_cast<int>(std::lround(static_cast<double>(i) * (len - side) / (n - 1)));
  return s;
}

std::vector<PromptPoint> positivePrompts(const cv::Mat& mask_crop, const PromptOptions& opt) {
  const cv::Mat bin = toBinary(mask_crop);
  if (bin.empty() || cv::countNonZero(bin) == 0) return {};
  const cv::Mat edt = crackEdt(bin);
  cv::Mat ridge = thin(bin);
  if (cv::countNonZero(ridge) == 0) ridge = bin;
  std::vector<Candidate> c;
  for (int y = 0; y < ridge.rows; ++y) {
    const uchar* r = ridge.ptr<uchar>(y);
    const float* e = edt.ptr<float>(y);
    for (int x = 0; x < ridge.cols; ++x)
      if (r[x]) c.push_back({e[x], x, y});
  }
  // Top-k by EDT (the crack's centre line where it is widest first); ties in raster order.
  std::stable_sort(c.begin(), c.end(), [](const Candidate& a, const Candidate& b) { return a.value > b.value; });
  if (opt.top_k > 0 && static_cast<int>(c.size()) > opt.top_k) c.resize(opt.top_k);
  std::vector<PromptPoint> out;
  for (const auto& p : spreadOut(c, opt.min_spacing_px, opt.max_positive))
    out.push_back({cv::Point2f(static_cast<float>(p.x), static_cast<float>(p.y)), 1});
  return out;
}

std::vector<PromptPoint> negativePrompts(const cv::Mat& mask_crop, const cv::Mat& prob_crop,
                                         const PromptOptions& opt) {
  if (opt.max_negative == 0 || prob_crop.empty()) return {};
  const cv::Mat bin = toBinary(mask_crop);
  if (cv::countNonZero(bin) == 0) return {};
  cv::Mat dist;
  cv::distanceTransform(bin == 0, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  std::vector<Candidate> c;
  for (int y = 0; y < dist.rows; ++y) {
    const float* d = dist.ptr<float>(y);
    const float* p = prob_crop.ptr<float>(y);
    for (int x = 0; x < dist.cols; ++x)
      if (d[x] >= opt.negative_min_dist_px && p[x] < opt.negative_max_prob) c.push_back({d[x], x, y});
  }
  std::stable_sort(c.begin(), c.end(), [](const Candidate& a, const Candidate& b) { return a.value < b.value; });
  std::vector<PromptPoint> out;
  for (const auto& p : spreadOut(c, opt.negative_spacing_px, opt.max_negative))
    out.push_back({cv::Point2f(static_cast<float>(p.x), static_cast<float>(p.y)), 0});
  return out;
}

PromptPlan planPrompts(const cv::Mat& base_mask, const cv::Mat& base_prob, const PromptOptions& opt) {
  opt.check();
  if (base_mask.empty() || base_mask.type() != CV_8UC1)
    throw std::invalid_argument("planPrompts: base mask must be a non-empty CV_8UC1 image");
  if (!base_prob.empty() && (base_prob.size() != base_mask.size() || base_prob.type() != CV_32FC1))
    throw std::invalid_argument("planPrompts: base probability must be CV_32FC1 of the mask's size (" +
                                std::to_string(base_mask.cols) + "x" + std::to_string(base_mask.rows) + ")");
  PromptPlan plan;
  plan.area_labels = cv::Mat::zeros(base_mask.size(), CV_32S);
  const cv::Mat bin = toBinary(base_mask);
  if (cv::countNonZero(bin) == 0) return plan;

  cv::Mat dil;  // a separate buffer: dilate() into a shallow copy would change `bin`
  if (opt.cluster_dilation_px > 0) {
    const int k = 2 * opt.cluster_dilation_px + 1;
    cv::dilate(bin, dil, cv::getStructuringElement(cv::MORPH_ELLIPSE, {k, k}));
  } else {
    dil = bin.clone();
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(dil, labels, stats, centroids, 8, CV_32S);

  // Per-cluster crack pixels and skeleton EDT values (for the width estimate).
  const cv::Mat edt = crackEdt(bin);
  const cv::Mat skel = thin(bin);
  std::vector<int> pixels(n, 0);
  std::vector<std::vector<float>> skel_edt(n);
  for (int y = 0; y < bin.rows; ++y) {
    const uchar* b = bin.ptr<uchar>(y);
    const uchar* s = skel.ptr<uchar>(y);
    const int* l = labels.ptr<int>(y);
    const float* e = edt.ptr<float>(y);
    for (int x = 0; x < bin.cols; ++x) {
      if (!b[x]) continue;
      ++pixels[l[x]];
      if (s[x]) skel_edt[l[x]].push_back(e[x]);
    }
  }
  std::vector<int> remap(n, 0);
  for (int l = 1; l < n; ++l) {
    if (pixels[l] < opt.min_cluster_pixels) continue;
    KeyArea a;
    a.box = cv::Rect(stats.at<int>(l, cv::CC_STAT_LEFT), stats.at<int>(l, cv::CC_STAT_TOP),
                     stats.at<int>(l, cv::CC_STAT_WIDTH), stats.at<int>(l, cv::CC_STAT_HEIGHT));
    a.pixels = pixels[l];
    auto& v = skel_edt[l];
    double med = 1;
    if (!v.empty()) {
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      med = v[v.size() / 2];
    }
    a.width_px = std::max(1.0, 2 * med - 1);
    plan.areas.push_back(a);
    remap[l] = static_cast<int>(plan.areas.size());
  }
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    int* o = plan.area_labels.ptr<int>(y);
    for (int x = 0; x < labels.cols; ++x) o[x] = remap[l[x]];
  }

  const cv::Rect image(0, 0, bin.cols, bin.rows);
  for (int i = 0; i < static_cast<int>(plan.areas.size()); ++i) {
    const KeyArea& a = plan.areas[i];
    const double limit = opt.segmenter_side_px * a.width_px / opt.target_width_px;
    const int side = static_cast<int>(std::clamp(limit, static_cast<double>(opt.min_crop_px),
                                                 static_cast<double>(opt.max_crop_px)));
    cv::Rect box(a.box.x - opt.crop_margin_px, a.box.y - opt.crop_margin_px,
                 a.box.width + 2 * opt.crop_margin_px, a.box.height + 2 * opt.crop_margin_px);
    box &= image;
    for (const auto& [x0, x1] : windows(box.x, box.x + box.width, side, opt.min_crop_px, opt.tile_overlap, bin.cols))
      for (const auto& [y0, y1] : windows(box.y, box.y + box.height, side, opt.min_crop_px, opt.tile_overlap, bin.rows)) {
        Crop c;
        c.roi = cv::Rect(x0, y0, x1 - x0, y1 - y0) & image;
        c.key_area = i;
        const cv::Mat own = bin(c.roi) & (plan.area_labels(c.roi) == i + 1);
        if (cv::countNonZero(own) == 0) continue;  // a tile of a split area without its pixels
        c.prompts = positivePrompts(own, opt);
        if (opt.max_negative > 0 && !base_prob.empty()) {
          // Negatives keep away from every crack pixel in the crop, not only this area's.
          const auto neg = negativePrompts(bin(c.roi), base_prob(c.roi), opt);
          c.prompts.insert(c.prompts.end(), neg.begin(), neg.end());
        }
        plan.crops.push_back(std::move(c));
      }
  }
  return plan;
}

}  // namespace crackscan::refine
