// Mask agreement (mask_eval.h), the probability cache (prob_cache.h) and the refined-evaluation
// accumulator (refine_eval.h), on hand-made masks.
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>

#include "seg/mask_eval.h"
#include "seg/prob_cache.h"
#include "seg/refine_eval.h"

namespace crackscan::seg {
namespace {

namespace fs = std::filesystem;

TEST(MaskEval, StrictAndTolerantCounts) {
  cv::Mat gt = cv::Mat::zeros(20, 20, CV_8U), pred = cv::Mat::zeros(20, 20, CV_8U);
  gt.col(10).setTo(255);    // 20 true pixels
  pred.col(11).setTo(255);  // one px beside: strictly all wrong, right within 1 px
  pred.at<std::uint8_t>(0, 0) = 255;  // far off
  PixelCounts s, t;
  countMasks(pred, gt, 1, &s, &t);
  EXPECT_EQ(s.tp, 0u);
  EXPECT_EQ(s.fp, 21u);
  EXPECT_EQ(s.fn, 20u);
  EXPECT_EQ(t.tp, 20u);
  EXPECT_EQ(t.fp, 1u);
  EXPECT_EQ(t.fn, 0u);
  EXPECT_DOUBLE_EQ(t.iou(), 20.0 / 21.0);
  EXPECT_DOUBLE_EQ(t.recall(), 1.0);
  EXPECT_DOUBLE_EQ(PixelCounts{}.iou(), 0.0);
  EXPECT_DOUBLE_EQ(PixelCounts{}.precision(), 0.0);
}

TEST(ProbCache, WritesThenReads) {
  const fs::path dir = fs::temp_directory_path() / "crackscan_prob_cache_test";
  fs::remove_all(dir);
  EXPECT_EQ(probCachePath("", "a/b.png"), "");
  EXPECT_EQ(probCachePath(dir.string(), "x/img.jpg"), (dir / "img_prob16.png").string());
  cv::Mat p(8, 10, CV_32F, cv::Scalar(0.25f));
  int calls = 0;
  auto predict = [&] { ++calls; return p; };
  cv::Mat a = cachedProbability(dir.string(), "img.jpg", p.size(), predict);
  cv::Mat b = cachedProbability(dir.string(), "img.jpg", p.size(), predict);
  EXPECT_EQ(calls, 1);
  EXPECT_NEAR(b.at<float>(3, 4), 0.25f, 1e-4);
  EXPECT_THROW(cachedProbability(dir.string(), "img.jpg", cv::Size(5, 5), predict), std::runtime_error);
  cachedProbability("", "img.jpg", p.size(), predict);  // no cache: always predicts
  EXPECT_EQ(calls, 2);
  fs::remove_all(dir);
}

TEST(RefineEval, AccumulatesWithoutSegmenter) {
  const fs::path dir = fs::temp_directory_path() / "crackscan_refine_eval_test";
  fs::remove_all(dir);
  Sample s;
  s.name = "s1.png";
  s.image = cv::Mat(32, 32, CV_8UC3, cv::Scalar(128, 128, 128));
  s.mask = cv::Mat::zeros(32, 32, CV_8U);
  cv::line(s.mask, {4, 16}, {28, 16}, cv::Scalar(1), 2);
  cv::Mat prob = cv::Mat::zeros(32, 32, CV_32F);
  cv::line(prob, {4, 16}, {28, 16}, cv::Scalar(0.9), 2);
  // Cached probability: the network is never asked (the model has none).
  cachedProbability(dir.string(), s.name, prob.size(), [&] { return prob; });
  LoadedModel m;
  refine::RefineOptions ro;
  std::size_t done = 0;
  const RefineEvalAcc acc = evaluateRefined(m, {s, s}, {}, nullptr, ro, {"", dir.string()},
                                            [&](std::size_t d, std::size_t) { done = d; });
  EXPECT_EQ(done, 2u);
  EXPECT_EQ(acc.final_mask.image_iou.size(), 2u);
  EXPECT_NEAR(acc.final_mask.iou(), 1.0, 0.02);
  EXPECT_DOUBLE_EQ(acc.base.iou(), acc.final_mask.iou());
  EXPECT_EQ(acc.variants.size(), 4u);
  RefineEvalAcc all;
  all.add(acc);
  all.add(acc);
  EXPECT_EQ(all.base.image_iou.size(), 4u);
  EXPECT_EQ(all.frag.at("final").truth_cracks, 2 * acc.frag.at("final").truth_cracks);
  const nlohmann::json j = all.json();
  EXPECT_EQ(j["images"].get<std::size_t>(), 4u);
  for (const char* k : {"base", "variants", "crops", "fragments_per_crack", "refine_seconds"}) EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_TRUE(j["variants"].contains("replace_noqa"));
  SegMetrics a = acc.base;
  mergeMetrics(a, acc.base);
  EXPECT_EQ(a.total.tp, 2 * acc.base.total.tp);
  EXPECT_EQ(metricsJson(a)["images"].get<std::size_t>(), 4u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace crackscan::seg
