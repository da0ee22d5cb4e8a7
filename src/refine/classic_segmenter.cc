#include "refine/classic_segmenter.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <numeric>
#include <queue>
#include <stdexcept>

#include "refine/mask_ops.h"

namespace crackscan::refine {

namespace {

constexpr float kCostFloor = 0.05f;  // per-pixel cost on a perfect ridge, keeps paths short

struct Bridge {
  int a, b;
  float cost;
  double mean_crackness;
  std::vector<int> path;  // pixel indices between the two fragments
};

int findRoot(std::vector<int>& p, int i) {
  while (p[i] != i) i = p[i] = p[p[i]];
  return i;
}

}  // namespace

void ClassicOptions::check() const {
  auto bad = [](const char* f, double v) {
    throw std::invalid_argument(std::string("ClassicOptions.") + f + " = " + std::to_string(v) + " is invalid");
  };
  if (scales_px.empty()) bad("scales_px (empty)", 0);
  for (double s : scales_px)
    if (!(s > 0)) bad("scales_px", s);
  if (!(frangi_beta > 0)) bad("frangi_beta", frangi_beta);
  if (!(frangi_c > 0)) bad("frangi_c", frangi_c);
  if (!(prior_weight >= 0 && prior_weight <= 1)) bad("prior_weight", prior_weight);
  if (!(grow_threshold >= 0 && grow_threshold <= 1)) bad("grow_threshold", grow_threshold);
  if (!(grow_band_px >= 0)) bad("grow_band_px", grow_band_px);
  if (max_gap_px < 0) bad("max_gap_px", max_gap_px);
  if (!(bridge_min_crackness >= 0 && bridge_min_crackness <= 1)) bad("bridge_min_crackness", bridge_min_crackness);
  if (min_fragment_px < 1) bad("min_fragment_px", min_fragment_px);
  if (!(min_contrast >= -1 && min_contrast <= 1)) bad("min_contrast", min_contrast);
  if (background_px < 3 || background_px % 2 == 0) bad("background_px", background_px);
  if (!(fill_holes_px >= 0)) bad("fill_holes_px", fill_holes_px);
  if (!(negative_radius_px >= 0)) bad("negative_radius_px", negative_radius_px);
}

cv::Mat vesselness(const cv::Mat& grey, const ClassicOptions& opt) {
  if (grey.empty() || grey.channels() != 1) throw std::invalid_argument("vesselness: one-channel image expected");
  cv::Mat g;
  grey.convertTo(g, CV_32F);
  cv::Mat best = cv::Mat::zeros(g.size(), CV_32F);
  const float b2 = static_cast<float>(2 * opt.frangi_beta * opt.frangi_beta);
  const float c2 = static_cast<float>(2 * opt.frangi_c * opt.frangi_c);
  for (double s : opt.scales_px) {
    cv::Mat sm, dxx, dyy, dxy;
    cv::GaussianBlur(g, sm, cv::Size(), s, s, cv::BORDER_REFLECT);
    // 3x3 Sobel second derivatives carry a factor 4 (the [1 2 1] smoothing); s^2 normalises scale.
    const double k = s * s / 4.0;
    cv::Sobel(sm, dxx, CV_32F, 2, 0, 3, k, 0, cv::BORDER_REFLECT);
    cv::Sobel(sm, dyy, CV_32F, 0, 2, 3, k, 0, cv::BORDER_REFLECT);
    cv::Sobel(sm, dxy, CV_32F, 1, 1, 3, k, 0, cv::BORDER_REFLECT);
    for (int y = 0; y < g.rows; ++y) {
      const float* xx = dxx.ptr<float>(y);
      const float* yy = dyy.ptr<float>(y);
      const float* xy = dxy.ptr<float>(y);
      float* o = best.ptr<float>(y);
      for (int x = 0; x < g.cols; ++x) {
        const float h = 0.5f * (xx[x] + yy[x]);
        const float d = std::sqrt(0.25f * (xx[x] - yy[x]) * (xx[x] - yy[x]) + xy[x] * xy[x]);
        float l1 = h + d, l2 = h - d;
        if (std::abs(l2) > std::abs(l1)) std::swap(l1, l2);  // |l1| >= |l2|
        // A dark line is a valley: positive curvature across it.
        if (opt.dark_cracks ? l1 <= 0 : l1 >= 0) continue;
        const float rb = l2 / l1;
        const float s2 = l1 * l1 + l2 * l2;
        const float v = std::exp(-rb * rb / b2) * (1 - std::exp(-s2 / c2));
        o[x] = std::max(o[x], v);
      }
    }
  }
  return best;
}

cv::Mat bridgeFragments(const cv::Mat& mask, const cv::Mat& crackness, const ClassicOptions& opt,
                        double width_px, int* n_bridges) {
  const cv::Mat bin = toBinary(mask);
  cv::Mat out = cv::Mat::zeros(bin.size(), CV_8U);
  if (n_bridges) *n_bridges = 0;
  if (bin.empty() || opt.max_gap_px == 0) return out;
  cv::Mat labels, stats, cent;
  const int n = cv::connectedComponentsWithStats(bin, labels, stats, cent, 8, CV_32S);
  std::vector<char> part(n, 0);
  int parts = 0;
  for (int l = 1; l < n; ++l)
    if (stats.at<int>(l, cv::CC_STAT_AREA) >= opt.min_fragment_px) part[l] = 1, ++parts;
  if (parts < 2) return out;

  const int W = bin.cols, H = bin.rows, N = W * H;
  const int* lab = labels.ptr<int>(0);
  cv::Mat f;
  crackness.convertTo(f, CV_32F);
  const float* fp = f.ptr<float>(0);
  std::vector<float> dist(N, std::numeric_limits<float>::infinity());
  std::vector<int> steps(N, 0), parent(N, -1), touched;
  std::vector<std::vector<int>> members(n);
  for (int i = 0; i < N; ++i)
    if (part[lab[i]]) members[lab[i]].push_back(i);

  std::vector<Bridge> cands;
  using Item = std::pair<float, int>;
  const int dx[8] = {1, -1, 0, 0, 1, 1, -1, -1}, dy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  const float len[8] = {1, 1, 1, 1, 1.41421f, 1.41421f, 1.41421f, 1.41421f};
  for (int a = 1; a < n; ++a) {
    if (!part[a]) continue;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
    for (int p : members[a]) {
      dist[p] = 0;
      steps[p] = 0;
      parent[p] = -1;
      touched.push_back(p);
      pq.push({0.f, p});
    }
    std::vector<char> reached(n, 0);
    while (!pq.empty()) {
      const auto [d, p] = pq.top();
      pq.pop();
      if (d > dist[p]) continue;
      const int lp = lab[p];
      if (lp != a && part[lp]) {
        if (!reached[lp] && lp > a) {  // each pair once, from its lower label
          reached[lp] = 1;
          Bridge b{a, lp, d, 0, {}};
          double sum = 0;
          for (int q = parent[p]; q >= 0 && lab[q] != a; q = parent[q]) {
            b.path.push_back(q);
            sum += fp[q];
          }
          b.mean_crackness = b.path.empty() ? 1.0 : sum / b.path.size();
          cands.push_back(std::move(b));
        }
        continue;  // do not walk through another fragment
      }
      const int x = p % W, y = p / W;
      for (int k = 0; k < 8; ++k) {
        const int xx = x + dx[k], yy = y + dy[k];
        if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
        const int q = yy * W + xx;
        if (lab[q] == a) continue;
        const int s = steps[p] + 1;
        if (s > opt.max_gap_px + 1) continue;
        const float nd = d + len[k] * (1.f - std::clamp(fp[q], 0.f, 1.f) + kCostFloor);
        if (nd < dist[q]) {
          if (std::isinf(dist[q])) touched.push_back(q);
          dist[q] = nd;
          steps[q] = s;
          parent[q] = p;
          pq.push({nd, q});
        }
      }
    }
    for (int p : touched) dist[p] = std::numeric_limits<float>::infinity(), parent[p] = -1;
    touched.clear();
  }

  std::sort(cands.begin(), cands.end(), [](const Bridge& x, const Bridge& y) { return x.cost < y.cost; });
  std::vector<int> root(n);
  std::iota(root.begin(), root.end(), 0);
  const int r = std::max(0, static_cast<int>(std::lround((width_px - 1) / 2)));
  int count = 0;
  for (const auto& b : cands) {
    if (b.mean_crackness < opt.bridge_min_crackness) continue;
    const int ra = findRoot(root, b.a), rb = findRoot(root, b.b);
    if (ra == rb) continue;
    root[ra] = rb;
    ++count;
    for (int p : b.path) {
      if (r == 0) out.at<uchar>(p / W, p % W) = 255;
      else cv::circle(out, cv::Point(p % W, p / W), r, cv::Scalar(255), cv::FILLED);
    }
  }
  if (n_bridges) *n_bridges = count;
  return out;
}

ClassicSegmenter::ClassicSegmenter(ClassicOptions opt) : opt_(std::move(opt)) { opt_.check(); }

void ClassicSegmenter::setImage(const cv::Mat& bgr_crop) {
  if (bgr_crop.empty()) throw std::invalid_argument("ClassicSegmenter::setImage: empty crop");
  cv::Mat grey;
  if (bgr_crop.channels() == 3) cv::cvtColor(bgr_crop, grey, cv::COLOR_BGR2GRAY);
  else grey = bgr_crop;
  vessel_ = vesselness(grey, opt_);
  cv::Mat g8, bg;
  grey.convertTo(g8, CV_8U);
  cv::medianBlur(g8, bg, opt_.background_px);
  cv::Mat gf, bf;
  g8.convertTo(gf, CV_32F);
  bg.convertTo(bf, CV_32F);
  contrast_ = (opt_.dark_cracks ? bf - gf : gf - bf) / cv::max(bf, 1.0);
  prior_.release();
  updateCrackness();
}

void ClassicSegmenter::setBasePrior(const cv::Mat& prob_crop) {
  if (prob_crop.size() != vessel_.size() || prob_crop.type() != CV_32FC1)
    throw std::invalid_argument("ClassicSegmenter::setBasePrior: CV_32FC1 of the crop's size expected");
  prior_ = prob_crop.clone();
  updateCrackness();
}

void ClassicSegmenter::updateCrackness() {
  if (prior_.empty()) {
    crackness_ = vessel_.clone();
    return;
  }
  const double w = opt_.prior_weight;
  cv::addWeighted(prior_, w, vessel_, 1 - w, 0, crackness_);
}

std::vector<PromptMask> ClassicSegmenter::segment(const std::vector<PromptPoint>& points, bool /*multimask*/) {
  if (crackness_.empty()) throw std::logic_error("ClassicSegmenter::segment before setImage");
  const int W = crackness_.cols, H = crackness_.rows;
  cv::Mat f = crackness_.clone();
  for (const auto& p : points)
    if (p.label == 0) cv::circle(f, cv::Point(cvRound(p.xy.x), cvRound(p.xy.y)),
                                 static_cast<int>(std::lround(opt_.negative_radius_px)), cv::Scalar(0), cv::FILLED);
  const cv::Mat base = prior_.empty() ? cv::Mat() : cv::Mat(prior_ >= 0.5f);
  cv::Mat band;  // where growth may go
  if (!base.empty() && cv::countNonZero(base) > 0) {
    cv::Mat d;
    cv::distanceTransform(base == 0, d, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    band = d <= opt_.grow_band_px;
  } else {
    band = cv::Mat(crackness_.size(), CV_8U, cv::Scalar(255));
  }

  // Geodesic growth (hysteresis) from the positive prompts.
  cv::Mat grown = cv::Mat::zeros(crackness_.size(), CV_8U);
  std::deque<cv::Point> q;
  for (const auto& p : points) {
    if (p.label != 1) continue;
    const cv::Point s(std::clamp(cvRound(p.xy.x), 0, W - 1), std::clamp(cvRound(p.xy.y), 0, H - 1));
    if (!grown.at<uchar>(s)) grown.at<uchar>(s) = 255, q.push_back(s);
  }
  const float t = static_cast<float>(opt_.grow_threshold);
  const float c = static_cast<float>(opt_.min_contrast);
  const bool has_base = !base.empty();
  while (!q.empty()) {
    const cv::Point p = q.front();
    q.pop_front();
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const cv::Point n(p.x + dx, p.y + dy);
        if (n.x < 0 || n.y < 0 || n.x >= W || n.y >= H || grown.at<uchar>(n)) continue;
        const bool in_base = has_base && base.at<uchar>(n);
        if (in_base && !opt_.gate_base) {
          // base crack pixels connected to a prompt always join
        } else if (f.at<float>(n) < t || !band.at<uchar>(n) || (!in_base && contrast_.at<float>(n) < c)) {
          continue;
        }
        grown.at<uchar>(n) = 255;
        q.push_back(n);
      }
  }

  // Minimal paths between the grown pieces and the base fragments of the crop.
  double width = 1;
  const cv::Mat ref = base.empty() ? grown : base;
  if (cv::countNonZero(ref) > 0) {
    const cv::Mat e = crackEdt(ref), sk = thin(ref);
    std::vector<float> v;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        if (sk.at<uchar>(y, x)) v.push_back(e.at<float>(y, x));
    if (!v.empty()) {
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      width = std::max(1.0, 2.0 * v[v.size() / 2] - 1);
    }
  }
  cv::Mat fragments = grown.clone();
  if (!base.empty()) fragments |= base;
  cv::Mat out = fillSmallHoles(grown | bridgeFragments(fragments, f, opt_, width), opt_.fill_holes_px);

  PromptMask m;
  m.mask = out;
  m.predicted_iou = cv::countNonZero(out) > 0 ? static_cast<float>(cv::mean(crackness_, out)[0]) : 0.f;
  return {m};
}

}  // namespace crackscan::refine
