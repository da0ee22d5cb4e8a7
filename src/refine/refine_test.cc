#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>

#include "refine/classic_segmenter.h"
#include "refine/mask_ops.h"
#include "refine/prompts.h"
#include "refine/quality.h"
#include "refine/refine.h"

namespace crackscan::refine {
namespace {

cv::Mat blank(int w = 256, int h = 256) { return cv::Mat::zeros(h, w, CV_8U); }

double minPairDistance(const std::vector<PromptPoint>& p) {
  double m = 1e9;
  for (size_t i = 0; i < p.size(); ++i)
    for (size_t j = i + 1; j < p.size(); ++j) m = std::min(m, cv::norm(p[i].xy - p[j].xy));
  return m;
}

double iou(const cv::Mat& a, const cv::Mat& b) {
  const double i = cv::countNonZero(a & b), u = cv::countNonZero(a | b);
  return u > 0 ? i / u : 1;
}

// ---- mask operations

TEST(MaskOps, EdtThinHolesComponents) {
  cv::Mat m = blank();
  cv::rectangle(m, cv::Rect(50, 100, 120, 7), 255, cv::FILLED);  // 7 px thick bar
  EXPECT_NEAR(maxEdt(m), 4.0, 0.01);
  const cv::Mat sk = thin(m);
  EXPECT_GT(cv::countNonZero(sk), 100);
  EXPECT_LT(cv::countNonZero(sk), 125);  // one pixel wide
  EXPECT_EQ(countComponents(sk), 1);
  EXPECT_EQ(countHoles(m), 0);

  cv::Mat ring = blank();
  cv::circle(ring, {128, 128}, 40, 255, 5);
  EXPECT_EQ(countHoles(ring), 1);
  cv::Mat two = blank();
  cv::rectangle(two, cv::Rect(20, 20, 100, 60), 255, cv::FILLED);
  two(cv::Rect(30, 30, 10, 10)) = 0;
  two(cv::Rect(60, 30, 1, 1)) = 0;  // one-pixel hole
  EXPECT_EQ(countHoles(two), 2);
  EXPECT_EQ(countHoles(two, 4), 1);  // the one-pixel hole is below 4 px
  EXPECT_EQ(countComponents(blank()), 0);
  const cv::Mat filled = fillSmallHoles(two, 4);  // fills the one-pixel hole only
  EXPECT_EQ(countHoles(filled), 1);
  EXPECT_TRUE(filled.at<uchar>(30, 60));
  EXPECT_FALSE(filled.at<uchar>(35, 35));
  EXPECT_EQ(maxEdt(blank()), 0);
}

TEST(MaskOps, FragmentationCountsPiecesPerTrueCrack) {
  cv::Mat truth = blank(), pred = blank();
  cv::line(truth, {20, 50}, {230, 50}, 255, 3);
  cv::line(truth, {20, 150}, {230, 150}, 255, 3);
  cv::line(truth, {20, 220}, {230, 220}, 255, 3);  // missed entirely
  cv::line(pred, {20, 50}, {100, 50}, 255, 3);
  cv::line(pred, {110, 50}, {150, 50}, 255, 3);
  cv::line(pred, {160, 50}, {230, 50}, 255, 3);     // 3 pieces
  cv::line(pred, {20, 150}, {230, 150}, 255, 3);    // 1 piece
  const auto f = fragmentation(pred, truth);
  EXPECT_EQ(f.truth_cracks, 3);
  EXPECT_EQ(f.cracks_hit, 2);
  EXPECT_EQ(f.fragments, 4);
  EXPECT_DOUBLE_EQ(f.perCrack(), 2.0);
}

// ---- prompts

TEST(Prompts, EmptyMaskGivesEmptyPlan) {
  PromptOptions o;
  const auto plan = planPrompts(blank(), cv::Mat(), o);
  EXPECT_TRUE(plan.areas.empty());
  EXPECT_TRUE(plan.crops.empty());
  EXPECT_EQ(plan.area_labels.size(), cv::Size(256, 256));
  EXPECT_TRUE(positivePrompts(blank(), o).empty());
}

TEST(Prompts, SpacingAndCountsAlongALine) {
  cv::Mat m = blank(512, 256);
  cv::line(m, {40, 128}, {440, 128}, 255, 3);
  PromptOptions o;
  o.min_spacing_px = 30;
  o.max_positive = 100;
  o.top_k = 0;
  o.max_crop_px = 1024;  // one crop
  const auto plan = planPrompts(m, cv::Mat(), o);
  ASSERT_EQ(plan.areas.size(), 1u);
  ASSERT_EQ(plan.crops.size(), 1u);
  const auto& p = plan.crops[0].prompts;
  EXPECT_GE(minPairDistance(p), 30 - 1e-6);
  // 400 px of skeleton at >= 30 px spacing: 12 to 14 points.
  EXPECT_GE(p.size(), 12u);
  EXPECT_LE(p.size(), 14u);
  for (const auto& q : p) {
    EXPECT_EQ(q.label, 1);
    const cv::Point g(cvRound(q.xy.x) + plan.crops[0].roi.x, cvRound(q.xy.y) + plan.crops[0].roi.y);
    EXPECT_TRUE(m.at<uchar>(g)) << g;
    EXPECT_NEAR(g.y, 128, 1);  // on the centre line
  }
  o.max_positive = 5;
  EXPECT_EQ(planPrompts(m, cv::Mat(), o).crops[0].prompts.size(), 5u);
  // top-k by EDT: the widest part of the crack gets the first prompt.
  cv::Mat w = m.clone();
  cv::line(w, {300, 128}, {320, 128}, 255, 9);
  o.top_k = 1;
  const auto p1 = planPrompts(w, cv::Mat(), o).crops[0];
  ASSERT_EQ(p1.prompts.size(), 1u);
  EXPECT_NEAR(p1.prompts[0].xy.x + p1.roi.x, 310, 7);
}

TEST(Prompts, KeyAreasClustersAndTinyOnesDropped) {
  cv::Mat m = blank(512, 512);
  cv::line(m, {20, 50}, {120, 50}, 255, 2);
  cv::line(m, {128, 50}, {220, 50}, 255, 2);  // 8 px gap: same key area (dilation 10)
  cv::line(m, {20, 400}, {200, 400}, 255, 2); // far away: another area
  m(cv::Rect(400, 200, 3, 3)) = 255;          // 9 px speck: dropped
  PromptOptions o;
  const auto plan = planPrompts(m, cv::Mat(), o);
  EXPECT_EQ(plan.areas.size(), 2u);
  EXPECT_EQ(plan.area_labels.at<int>(202, 401), 0);
  EXPECT_EQ(plan.area_labels.at<int>(50, 124), plan.area_labels.at<int>(50, 60));
  EXPECT_NE(plan.area_labels.at<int>(50, 60), plan.area_labels.at<int>(400, 60));
}

TEST(Prompts, CropsClampedAtBordersAndSizedForWidth) {
  cv::Mat m = blank(300, 200);
  cv::line(m, {0, 0}, {40, 30}, 255, 2);  // in the corner
  PromptOptions o;
  const auto plan = planPrompts(m, cv::Mat(), o);
  ASSERT_EQ(plan.crops.size(), 1u);
  const cv::Rect r = plan.crops[0].roi;
  EXPECT_EQ(r & cv::Rect(0, 0, 300, 200), r);
  EXPECT_EQ(r.x, 0);
  EXPECT_EQ(r.y, 0);
  EXPECT_GE(r.width, o.min_crop_px);
  EXPECT_GE(r.height, o.min_crop_px);
  for (const auto& p : plan.crops[0].prompts) {
    EXPECT_GE(p.xy.x, 0);
    EXPECT_LT(p.xy.x, r.width);
  }
  // Smaller image than min_crop: the crop is the whole image.
  cv::Mat s = blank(90, 60);
  cv::line(s, {10, 30}, {80, 30}, 255, 2);
  const auto ps = planPrompts(s, cv::Mat(), o);
  ASSERT_EQ(ps.crops.size(), 1u);
  EXPECT_EQ(ps.crops[0].roi, cv::Rect(0, 0, 90, 60));

  // A long thin crack is tiled into crops of at most 1024 * width / target_width.
  cv::Mat l = blank(1200, 300);
  cv::line(l, {10, 150}, {1190, 150}, 255, 1);
  const auto pl = planPrompts(l, cv::Mat(), o);
  ASSERT_EQ(pl.areas.size(), 1u);
  EXPECT_NEAR(pl.areas[0].width_px, 1.0, 0.01);
  ASSERT_GT(pl.crops.size(), 1u);
  int covered_left = 1200, covered_right = 0;
  for (const auto& c : pl.crops) {
    EXPECT_LE(c.roi.width, 128);  // 1024 * 1 / 8
    EXPECT_EQ(c.roi & cv::Rect(0, 0, 1200, 300), c.roi);
    EXPECT_GE(c.positives(), 1);
    covered_left = std::min(covered_left, c.roi.x);
    covered_right = std::max(covered_right, c.roi.x + c.roi.width);
  }
  EXPECT_EQ(covered_left, 0);
  EXPECT_EQ(covered_right, 1200);
}

TEST(Prompts, NegativesOnConfidentBackgroundAwayFromCrack) {
  cv::Mat m = blank();
  cv::line(m, {30, 128}, {220, 128}, 255, 3);
  cv::Mat prob(m.size(), CV_32F, cv::Scalar(0.01));
  prob.setTo(0.9, m);
  prob(cv::Rect(0, 0, 256, 100)) = 0.3f;  // uncertain upper part: no negatives there
  PromptOptions o;
  o.max_negative = 4;
  const auto plan = planPrompts(m, prob, o);
  ASSERT_EQ(plan.crops.size(), 1u);
  int neg = 0;
  for (const auto& p : plan.crops[0].prompts) {
    if (p.label) continue;
    ++neg;
    const cv::Point g(cvRound(p.xy.x) + plan.crops[0].roi.x, cvRound(p.xy.y) + plan.crops[0].roi.y);
    EXPECT_GE(g.y, 100);
    EXPECT_GE(std::abs(g.y - 128), o.negative_min_dist_px - 2);
  }
  EXPECT_EQ(neg, 4);
}

TEST(Prompts, OptionsChecked) {
  PromptOptions o;
  o.max_crop_px = 10;
  try {
    o.check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_crop_px"), std::string::npos);
  }
  EXPECT_EQ(tileStarts(0, 100, 200, 0.25), std::vector<int>{0});
  const auto t = tileStarts(0, 1000, 400, 0.25);
  EXPECT_EQ(t.front(), 0);
  EXPECT_EQ(t.back(), 600);
}

// ---- quality assessment

TEST(Quality, ThickBlobRejectedSameMaskAccepted) {
  cv::Mat base = blank();
  cv::line(base, {20, 128}, {230, 128}, 255, 3);
  QaOptions o;
  const auto same = assessCrop(base, base, o);
  EXPECT_TRUE(same.accepted) << same.reason;
  cv::Mat blob = base.clone();
  cv::circle(blob, {128, 128}, 12, 255, cv::FILLED);
  const auto q = assessCrop(base, blob, o);
  EXPECT_FALSE(q.accepted);
  EXPECT_NE(q.reason.find("width ratio"), std::string::npos) << q.reason;
  // Slightly thicker (ratio below tau_w = 2) passes.
  cv::Mat thicker = blank();
  cv::line(thicker, {20, 128}, {230, 128}, 255, 5);
  EXPECT_TRUE(assessCrop(base, thicker, o).accepted);
  EXPECT_FALSE(assessCrop(base, blank(), o).accepted);
}

TEST(Quality, HolesAndTopology) {
  cv::Mat base = blank();
  cv::line(base, {20, 100}, {230, 100}, 255, 3);
  cv::line(base, {20, 106}, {230, 106}, 255, 3);  // two parallel cracks 3 px apart
  cv::Mat closed = base.clone();
  cv::line(closed, {40, 100}, {40, 106}, 255, 2);
  cv::line(closed, {200, 100}, {200, 106}, 255, 2);  // closes a loop -> a hole
  QaOptions o;
  o.max_new_components = 5;
  const auto q = assessCrop(base, closed, o);
  EXPECT_EQ(q.holes_base, 0);
  EXPECT_EQ(q.holes_refined, 1);
  EXPECT_FALSE(q.accepted);
  EXPECT_NE(q.reason.find("holes"), std::string::npos);
  o.max_new_holes = 1;
  EXPECT_TRUE(assessCrop(base, closed, o).accepted);

  cv::Mat broken = base.clone();
  broken(cv::Rect(60, 90, 4, 30)) = 0;
  broken(cv::Rect(120, 90, 4, 30)) = 0;  // 2 -> 6 components
  QaOptions t;
  const auto b = assessCrop(base, broken, t);
  EXPECT_EQ(b.components_base, 2);
  EXPECT_EQ(b.components_refined, 6);
  EXPECT_FALSE(b.accepted);
  EXPECT_NE(b.reason.find("components"), std::string::npos);
}

// ---- refineImage with a fake segmenter, merge rules

class FakeSegmenter : public PromptSegmenter {
 public:
  explicit FakeSegmenter(std::function<cv::Mat(const cv::Mat&)> f) : f_(std::move(f)) {}
  std::string name() const override { return "fake"; }
  void setImage(const cv::Mat& crop) override { size_ = crop.size(); }
  void setBasePrior(const cv::Mat& p) override { prior_ = p; }
  std::vector<PromptMask> segment(const std::vector<PromptPoint>&, bool) override {
    ++calls;
    return {PromptMask{f_(prior_ >= 0.5f), cv::Mat(), 0.9f}};
  }
  int calls = 0;

 private:
  std::function<cv::Mat(const cv::Mat&)> f_;
  cv::Size size_;
  cv::Mat prior_;
};

TEST(Refine, RejectedCropFallsBackToBaseNoQaKeepsIt) {
  cv::Mat prob(256, 256, CV_32F, cv::Scalar(0));
  cv::line(prob, {30, 128}, {220, 128}, 0.9, 3);
  const cv::Mat img(256, 256, CV_8UC3, cv::Scalar(150, 150, 150));
  FakeSegmenter blob([](const cv::Mat& base) {
    cv::Mat m = base.clone();
    cv::circle(m, {m.cols / 2, m.rows / 2}, 15, 255, cv::FILLED);
    return m;
  });
  RefineOptions o;
  const auto r = refineImage(img, prob, &blob, o);
  ASSERT_EQ(r.crops.size(), 1u);
  EXPECT_EQ(blob.calls, 1);
  EXPECT_EQ(r.rejected(), 1);
  EXPECT_EQ(cv::countNonZero(r.mask != r.base_mask), 0);
  EXPECT_EQ(r.mask.size(), img.size());
  const cv::Mat noqa = composeMask(r, MergeRule::kUnion, false);
  EXPECT_GT(cv::countNonZero(noqa), cv::countNonZero(r.base_mask) + 400);
  const auto log = refineLog(r);
  EXPECT_EQ(log["crops"][0]["decision"], "rejected");
  EXPECT_NE(log["crops"][0]["reason"].get<std::string>().find("width"), std::string::npos);
  EXPECT_EQ(drawOverlay(img, r).size(), img.size());
  // No segmenter: the base mask.
  const auto none = refineImage(img, prob, nullptr, o);
  EXPECT_EQ(cv::countNonZero(none.mask != none.base_mask), 0);
  EXPECT_EQ(none.segmenter, "none");
}

TEST(Refine, MergeRulesUnionKeepsReplaceRemoves) {
  cv::Mat prob(256, 256, CV_32F, cv::Scalar(0));
  cv::line(prob, {30, 128}, {220, 128}, 0.9, 3);
  cv::line(prob, {120, 128}, {120, 145}, 0.9, 1);  // a spur the segmenter drops
  const cv::Mat img(256, 256, CV_8UC3, cv::Scalar(150, 150, 150));
  FakeSegmenter lineonly([](const cv::Mat& base) {
    cv::Mat m = cv::Mat::zeros(base.size(), CV_8U);
    cv::Mat rows = base.rowRange(0, base.rows);
    // Keep the main line (the rows where most crack pixels are), extend it by 10 px.
    cv::Mat red;
    cv::reduce(base / 255, red, 1, cv::REDUCE_SUM, CV_32S);
    for (int y = 0; y < base.rows; ++y)
      if (red.at<int>(y) > 50) m.row(y).setTo(255, rows.row(y));
    return m;
  });
  RefineOptions o;
  o.prompts.max_crop_px = 1024;
  const auto r = refineImage(img, prob, &lineonly, o);
  ASSERT_EQ(r.accepted(), 1);
  const cv::Mat u = composeMask(r, MergeRule::kUnion, true);
  const cv::Mat rp = composeMask(r, MergeRule::kReplace, true);
  EXPECT_TRUE(u.at<uchar>(140, 120));
  EXPECT_FALSE(rp.at<uchar>(140, 120));
  EXPECT_TRUE(rp.at<uchar>(128, 100));
  EXPECT_EQ(cv::countNonZero(u), cv::countNonZero(r.base_mask));
}

// ---- classic refiner

// Dark 2 px crack on a noisy light surface, gently curved.
void syntheticCrack(cv::Mat& img, cv::Mat& truth) {
  img = cv::Mat(256, 320, CV_8UC3);
  truth = cv::Mat::zeros(256, 320, CV_8U);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 6);
  cv::Mat grey(256, 320, CV_8U);
  for (int y = 0; y < grey.rows; ++y)
    for (int x = 0; x < grey.cols; ++x) grey.at<uchar>(y, x) = cv::saturate_cast<uchar>(170 + n(rng));
  std::vector<cv::Point> pts;
  for (int x = 20; x <= 300; x += 4) pts.emplace_back(x, cvRound(128 + 25 * std::sin(x / 60.0)));
  cv::polylines(truth, pts, false, 255, 2);
  grey.setTo(95, truth);
  cv::GaussianBlur(grey, grey, cv::Size(3, 3), 0.7);
  cv::cvtColor(grey, img, cv::COLOR_GRAY2BGR);
}

TEST(Classic, VesselnessPeaksOnTheCrack) {
  cv::Mat img, truth;
  syntheticCrack(img, truth);
  cv::Mat grey;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  const cv::Mat v = vesselness(grey, ClassicOptions{});
  const double on = cv::mean(v, truth)[0], off = cv::mean(v, truth == 0)[0];
  EXPECT_GT(on, 0.5);
  EXPECT_LT(off, 0.1);
}

TEST(Classic, ReconnectsABrokenLine) {
  cv::Mat img, truth;
  syntheticCrack(img, truth);
  // Base: the crack with two 14 px gaps (the base model missed a faint stretch).
  cv::Mat prob(truth.size(), CV_32F, cv::Scalar(0.02));
  prob.setTo(0.9, truth);
  prob(cv::Rect(100, 0, 14, 256)).setTo(0.02);
  prob(cv::Rect(210, 0, 14, 256)).setTo(0.02);
  ClassicSegmenter classic;
  RefineOptions o;
  const auto r = refineImage(img, prob, &classic, o);
  EXPECT_EQ(countComponents(r.base_mask), 3);
  EXPECT_EQ(r.rejected(), 0) << refineLog(r).dump();
  EXPECT_GE(r.accepted(), 1);
  EXPECT_EQ(countComponents(r.mask), 1);
  EXPECT_EQ(fragmentation(r.base_mask, truth).fragments, 3);
  EXPECT_EQ(fragmentation(r.mask, truth).fragments, 1);
  // Most of the missing stretches come back; the added halo stays small.
  const cv::Mat gaps = truth & ~r.base_mask;
  EXPECT_GT(cv::countNonZero(gaps & r.mask), 0.6 * cv::countNonZero(gaps));
  EXPECT_LT(cv::countNonZero(r.mask & ~truth), 0.3 * cv::countNonZero(truth));
  EXPECT_GT(iou(r.mask, truth), 0.75);
}

TEST(Classic, DoesNotBridgeAcrossPlainBackground) {
  cv::Mat grey(200, 300, CV_8U, cv::Scalar(170));
  cv::Mat truth = cv::Mat::zeros(grey.size(), CV_8U);
  cv::line(truth, {20, 100}, {130, 100}, 255, 2);
  cv::line(truth, {160, 100}, {280, 100}, 255, 2);  // a real 30 px gap: no dark line there
  grey.setTo(95, truth);
  cv::Mat img;
  cv::cvtColor(grey, img, cv::COLOR_GRAY2BGR);
  cv::Mat prob(truth.size(), CV_32F, cv::Scalar(0.02));
  prob.setTo(0.9, truth);
  ClassicSegmenter classic;
  const auto r = refineImage(img, prob, &classic, RefineOptions{});
  EXPECT_EQ(countComponents(r.mask), 2);
}

TEST(Classic, OptionsChecked) {
  ClassicOptions o;
  o.prior_weight = 2;
  EXPECT_THROW(ClassicSegmenter{o}, std::invalid_argument);
}

}  // namespace
}  // namespace crackscan::refine
