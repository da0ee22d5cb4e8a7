#include "seg/dataset.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace crackscan::seg {

namespace fs = std::filesystem;

namespace {
bool isImageFile(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), ::tolower);
  return e == ".jpg" || e == ".jpeg" || e == ".png" || e == ".bmp" || e == ".tif" || e == ".tiff";
}
}  // namespace

std::vector<SamplePath> listSamples(const std::string& root) {
  const fs::path img_dir = fs::path(root) / "images", mask_dir = fs::path(root) / "masks";
  if (!fs::is_directory(img_dir))
    throw std::runtime_error("segmentation data: no images/ folder in '" + root + "'");
  if (!fs::is_directory(mask_dir))
    throw std::runtime_error("segmentation data: no masks/ folder in '" + root + "'");
  std::vector<SamplePath> out;
  for (const auto& e : fs::directory_iterator(img_dir)) {
    if (!e.is_regular_file() || !isImageFile(e.path())) continue;
    const fs::path m = mask_dir / (e.path().stem().string() + ".png");
    if (!fs::exists(m))
      throw std::runtime_error("segmentation data: image '" + e.path().string() +
                               "' has no mask '" + m.string() + "'");
    out.push_back({e.path().string(), m.string()});
  }
  if (out.empty()) throw std::runtime_error("segmentation data: no images in '" + img_dir.string() + "'");
  std::sort(out.begin(), out.end(), [](auto& a, auto& b) { return a.image < b.image; });
  return out;
}

std::vector<SamplePath> listSamples(const std::vector<std::string>& roots) {
  std::vector<SamplePath> out;
  for (const auto& r : roots) {
    auto s = listSamples(r);
    out.insert(out.end(), s.begin(), s.end());
  }
  return out;
}

Sample loadSample(const SamplePath& p) {
  Sample s;
  s.name = p.image;
  s.image = cv::imread(p.image, cv::IMREAD_COLOR);
  if (s.image.empty()) throw std::runtime_error("segmentation data: cannot read image '" + p.image + "'");
  cv::Mat m = cv::imread(p.mask, cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw std::runtime_error("segmentation data: cannot read mask '" + p.mask + "'");
  if (m.size() != s.image.size())
    throw std::runtime_error("segmentation data: mask '" + p.mask + "' is " +
                             std::to_string(m.cols) + "x" + std::to_string(m.rows) + " but image '" +
                             p.image + "' is " + std::to_string(s.image.cols) + "x" +
                             std::to_string(s.image.rows));
  cv::threshold(m, s.mask, 127, 1, cv::THRESH_BINARY);
  return s;
}

std::vector<Sample> loadSamples(const std::vector<SamplePath>& paths) {
  std::vector<Sample> out;
  out.reserve(paths.size());
  for (const auto& p : paths) out.push_back(loadSample(p));
  return out;
}

std::vector<SamplePath> selectSubset(const std::vector<SamplePath>& all, std::size_t n,
                                     std::uint64_t seed) {
  if (n >= all.size()) return all;
  std::vector<std::size_t> idx(all.size());
  for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::mt19937_64 rng(seed);
  // Fisher-Yates with our own draws: std::shuffle's algorithm is implementation-defined.
  for (std::size_t i = idx.size() - 1; i > 0; --i) std::swap(idx[i], idx[rng() % (i + 1)]);
  idx.resize(n);
  std::sort(idx.begin(), idx.end());
  std::vector<SamplePath> out;
  for (auto i : idx) out.push_back(all[i]);
  return out;
}

void Normalization::check() const {
  for (int c = 0; c < 3; ++c)
    if (!(std[c] > 0) || !std::isfinite(mean[c]))
      throw std::invalid_argument("Normalization: std must be > 0 and mean finite (channel " + std::to_string(c) + ")");
  if (!(clahe_clip >= 0) || !std::isfinite(clahe_clip))
    throw std::invalid_argument("Normalization.clahe_clip must be >= 0 (0 = off), got " + std::to_string(clahe_clip));
  if (clahe_tile_px < 8)
    throw std::invalid_argument("Normalization.clahe_tile_px must be >= 8, got " + std::to_string(clahe_tile_px));
}

cv::Mat equalizeContrast(const cv::Mat& bgr, const Normalization& norm) {
  if (norm.clahe_clip <= 0) return bgr;
  const int gx = std::max(1, static_cast<int>(std::lround(static_cast<double>(bgr.cols) / norm.clahe_tile_px)));
  const int gy = std::max(1, static_cast<int>(std::lround(static_cast<double>(bgr.rows) / norm.clahe_tile_px)));
  cv::Mat lab;
  cv::cvtColor(bgr, lab, cv::COLOR_BGR2Lab);
  std::vector<cv::Mat> ch;
  cv::split(lab, ch);
  cv::createCLAHE(norm.clahe_clip, cv::Size(gx, gy))->apply(ch[0], ch[0]);
  cv::merge(ch, lab);
  cv::Mat out;
  cv::cvtColor(lab, out, cv::COLOR_Lab2BGR);
  return out;
}

HoldOutSplit holdOut(const std::vector<SamplePath>& all, double fraction, std::uint64_t seed) {
  if (!(fraction >= 0 && fraction < 1))
    throw std::invalid_argument("holdOut: fraction must be in [0, 1) (got " + std::to_string(fraction) + ")");
  HoldOutSplit s;
  s.val = selectSubset(all, static_cast<std::size_t>(std::lround(fraction * all.size())), seed);
  for (const auto& p : all) {
    bool in_val = false;
    for (const auto& v : s.val) in_val |= v.image == p.image;
    if (!in_val) s.train.push_back(p);
  }
  return s;
}

void AugmentOptions::check() const {
  if (crop < 32) throw std::invalid_argument("AugmentOptions.crop must be >= 32");
  if (!(scale_min > 0 && scale_max >= scale_min))
    throw std::invalid_argument("AugmentOptions.scale_min/scale_max invalid");
  if (!(mask_coverage > 0 && mask_coverage <= 1))
    throw std::invalid_argument("AugmentOptions.mask_coverage must be in (0, 1]");
  for (double p : {line_distractor_prob, fade_prob})
    if (!(p >= 0 && p <= 1))
      throw std::invalid_argument("AugmentOptions: line_distractor_prob and fade_prob must be in [0, 1]");
  if (!(fade_max >= 0 && fade_max <= 1))
    throw std::invalid_argument("AugmentOptions.fade_max must be in [0, 1]");
}

namespace {
double uni(std::mt19937_64& rng, double a, double b) {
  return a + (b - a) * (static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0));
}

/// Blend the crack pixels (and a 1 px rim) towards the background, taken as a grey closing
/// that removes dark structures narrower than 11 px: I' = I + k (B - I).
void fadeCracks(Sample& o, double k) {
  if (k <= 0 || cv::countNonZero(o.mask) == 0) return;
  cv::Mat background, region;
  cv::morphologyEx(o.image, background, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(11, 11)));
  cv::dilate(o.mask, region, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
  cv::Mat blended;
  cv::addWeighted(o.image, 1.0 - k, background, k, 0.0, blended);
  blended.copyTo(o.image, region);
}

/// 1-3 straight dark lines across the whole crop: width 1-4 px, 10-45 % darker, blurred
/// edges, the darkness varying slowly along the line; often axis-aligned, as joints are.
void drawLineDistractors(cv::Mat& image, std::mt19937_64& rng) {
  const int n = 1 + static_cast<int>(rng() % 3);
  const double c = image.cols;
  cv::Mat shade(image.size(), CV_32F, cv::Scalar(0));
  for (int i = 0; i < n; ++i) {
    double theta = uni(rng, 0, CV_PI);
    if (uni(rng, 0, 1) < 0.6) theta = (rng() % 2 ? 0.0 : CV_PI / 2) + uni(rng, -0.03, 0.03);
    const cv::Point2d p(uni(rng, 0.1, 0.9) * c, uni(rng, 0.1, 0.9) * image.rows);
    const cv::Point2d d(std::cos(theta), std::sin(theta));
    const double width = uni(rng, 1.0, 4.0), depth = uni(rng, 0.10, 0.45);
    const double wave = uni(rng, 0.0, 0.5), period = uni(rng, 0.3, 1.5) * c;
    const int segments = 16;
    for (int k = 0; k < segments; ++k) {
      const double t0 = (k / double(segments) - 0.5) * 3 * c, t1 = t0 + 3 * c / segments;
      const double level = depth * (1.0 - wave * 0.5 * (1 + std::sin(2 * CV_PI * t0 / period)));
      cv::line(shade, cv::Point2d(p + t0 * d) * 16, cv::Point2d(p + t1 * d) * 16, cv::Scalar(level),
               std::max(1, static_cast<int>(std::lround(width))), cv::LINE_AA, 4);
    }
  }
  cv::GaussianBlur(shade, shade, cv::Size(0, 0), uni(rng, 0.5, 1.0));
  cv::Mat f;
  image.convertTo(f, CV_32F);
  std::vector<cv::Mat> ch;
  cv::split(f, ch);
  for (auto& x : ch) x = x.mul(1.0 - shade);
  cv::merge(ch, f);
  f.convertTo(image, CV_8U);
}
}  // namespace

Sample augment(const Sample& s, const AugmentOptions& opt, std::mt19937_64& rng) {
  const int c = opt.crop;
  // Crop centre: a crack pixel (often) or anywhere.
  cv::Point2d centre(uni(rng, 0, s.image.cols), uni(rng, 0, s.image.rows));
  if (uni(rng, 0, 1) < opt.crack_centre_prob) {
    std::vector<cv::Point> pts;
    cv::findNonZero(s.mask, pts);
    if (!pts.empty()) {
      const auto& p = pts[rng() % pts.size()];
      centre = cv::Point2d(p.x + uni(rng, -0.3, 0.3) * c, p.y + uni(rng, -0.3, 0.3) * c);
    }
  }
  double scale = std::exp(uni(rng, std::log(opt.scale_min), std::log(opt.scale_max)));
  double angle = 0;
  if (opt.rot90) angle += 90.0 * static_cast<double>(rng() % 4);
  if (uni(rng, 0, 1) < opt.free_rotation_prob)
    angle += uni(rng, -opt.free_rotation_deg, opt.free_rotation_deg);
  const cv::Mat* image = &s.image;
  cv::Mat mask = s.mask * 255, small_image, small_mask;
  double threshold = 127;
  if (opt.area_zoom_out && scale < 1) {
    // Area-average first; the warp then only rotates (and maps the centre).
    const cv::Size sz(std::max(1, static_cast<int>(std::lround(s.image.cols * scale))),
                      std::max(1, static_cast<int>(std::lround(s.image.rows * scale))));
    cv::resize(s.image, small_image, sz, 0, 0, cv::INTER_AREA);
    cv::resize(mask, small_mask, sz, 0, 0, cv::INTER_AREA);
    centre = cv::Point2d(centre.x * sz.width / s.image.cols, centre.y * sz.height / s.image.rows);
    image = &small_image;
    mask = small_mask;
    scale = 1;
    threshold = 255 * opt.mask_coverage - 0.5;
  }
  // One affine warp: source centre -> crop centre, rotated and scaled.
  cv::Mat A = cv::getRotationMatrix2D(cv::Point2f(centre), angle, scale);
  A.at<double>(0, 2) += c / 2.0 - centre.x;
  A.at<double>(1, 2) += c / 2.0 - centre.y;
  Sample o;
  o.name = s.name;
  cv::warpAffine(*image, o.image, A, cv::Size(c, c), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  cv::Mat mw;
  cv::warpAffine(mask, mw, A, cv::Size(c, c), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  cv::threshold(mw, o.mask, threshold, 1, cv::THRESH_BINARY);
  // Draw only when enabled, so that older training commands reproduce their crops exactly.
  if (opt.fade_prob > 0 && uni(rng, 0, 1) < opt.fade_prob) fadeCracks(o, uni(rng, 0, opt.fade_max));
  if (opt.line_distractor_prob > 0 && uni(rng, 0, 1) < opt.line_distractor_prob)
    drawLineDistractors(o.image, rng);
  if (opt.flips) {
    if (rng() % 2) cv::flip(o.image, o.image, 1), cv::flip(o.mask, o.mask, 1);
    if (rng() % 2) cv::flip(o.image, o.image, 0), cv::flip(o.mask, o.mask, 0);
  }
  if (uni(rng, 0, 1) < opt.blur_prob) {
    const double sigma = uni(rng, 0.4, 1.5);
    cv::GaussianBlur(o.image, o.image, cv::Size(0, 0), sigma);
  }
  const double alpha = 1.0 + uni(rng, -opt.contrast, opt.contrast);
  const double beta = uni(rng, -opt.brightness, opt.brightness);
  const cv::Scalar mean = cv::mean(o.image);
  const double mu = (mean[0] + mean[1] + mean[2]) / 3.0;
  // Contrast about the crop's mean grey, then brightness shift.
  o.image.convertTo(o.image, CV_8U, alpha, beta + (1.0 - alpha) * mu);
  return o;
}

}  // namespace crackscan::seg
