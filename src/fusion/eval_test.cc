#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "fusion/semantic_eval.h"

namespace crackscan::fusion {
namespace {

namespace fs = std::filesystem;

/// A straight crack along x on the plane z = 0, width growing from 0.1 to 1.5 mm.
GtCrack straightCrack() {
  GtCrack c;
  c.name = "C";
  for (int i = 0; i <= 200; ++i) {
    c.points.emplace_back(0.001 * i, 0.0, 0.0);
    c.normals.emplace_back(0, 0, 1);
    c.width_mm.push_back(0.1 + 1.4 * i / 200.0);
  }
  return c;
}

TEST(SemanticEval, FootprintGroundTruthAndPerfectPrediction) {
  const GtCrack c = straightCrack();
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i <= 400; ++i)
    for (int j = -20; j <= 20; ++j) pts.emplace_back(0.0005f * i, 0.0001f * j, 0.f);  // 0.1 mm across
  SemanticEvalOptions o;
  const PointGroundTruth gt = crackGroundTruth(pts, {c}, o);
  // Inside iff |y| < w(x)/2.
  std::size_t wrong = 0, pos = 0;
  for (std::size_t k = 0; k < pts.size(); ++k) {
    const double x = pts[k].x(), y = pts[k].y();
    // Distance to the centre line with a round cap at the end (as the simulator's footprint).
    const double xc = std::min(x, 0.2);
    const double w = 0.1 + 1.4 * xc / 0.2;
    const double dist = std::hypot(x - xc, y);
    const bool inside = dist < 0.5e-3 * w;
    const bool border = std::abs(dist - 0.5e-3 * w) < 2e-6;
    if (!border) wrong += inside != (gt.is_crack[k] != 0);
    pos += gt.is_crack[k];
  }
  EXPECT_EQ(wrong, 0u);
  EXPECT_GT(pos, 1000u);
  const SemanticMetrics m = evaluateSemantic(gt.is_crack, {}, gt, o);
  EXPECT_DOUBLE_EQ(m.all.iou, 1.0);
  EXPECT_DOUBLE_EQ(m.all.precision, 1.0);
  EXPECT_DOUBLE_EQ(m.all.recall, 1.0);
  EXPECT_EQ(m.by_width.size(), 5u);  // 4 classes + none
  std::size_t gt_sum = 0;
  for (const auto& w : m.by_width) gt_sum += w.gt_points;
  EXPECT_EQ(gt_sum, m.gt_crack_points);
  EXPECT_DOUBLE_EQ(m.observed_fraction, 1.0);
}

// A crack that runs along y on the bottom face z = 0 up to the edge y = 0, then up the side face
// y = 0, meandering 2 mm sideways in x within 8 mm. Side points just above the edge at the bottom
// crack's x lie within the normal tolerance of the bottom segment, but are not in the crack.
TEST(SemanticEval, CrackOverAnEdgeIsJudgedOnTheNearestFace) {
  GtCrack c;
  for (int i = 0; i <= 20; ++i) {  // bottom: (0, -0.02 .. 0, 0), normal -z
    c.points.emplace_back(0.0, -0.02 + 0.001 * i, 0.0);
    c.normals.emplace_back(0, 0, -1);
    c.width_mm.push_back(1.0);
  }
  for (int i = 1; i <= 20; ++i) {  // side: x = 2 mm * min(1, z / 8 mm), outward normal +y
    const double z = 0.001 * i;
    c.points.emplace_back(0.002 * std::min(1.0, z / 0.008), 0.0, z);
    c.normals.emplace_back(0, 1, 0);
    c.width_mm.push_back(1.0);
  }
  SemanticEvalOptions o;
  ASSERT_GE(o.normal_tolerance_m, 0.009);  // the case needs the bottom segment within reach
  // Side points at z = 9 mm: at x = 0 (under the bottom crack's end, 2 mm off the side crack) and
  // at x = 2 mm (on the side crack).
  const std::vector<Eigen::Vector3f> pts{{0.f, 0.f, 0.009f}, {0.002f, 0.f, 0.009f}, {0.f, -0.01f, 0.f}};
  const PointGroundTruth gt = crackGroundTruth(pts, {c}, o);
  EXPECT_EQ(gt.is_crack[0], 0);
  EXPECT_EQ(gt.is_crack[1], 1);
  EXPECT_EQ(gt.is_crack[2], 1);
}

TEST(SemanticEval, MetricsCountErrorsAndUnobservedPoints) {
  const GtCrack c = straightCrack();
  std::vector<Eigen::Vector3f> pts{{0.1f, 0, 0}, {0.1f, 0.01f, 0}, {0.15f, 0, 0}, {0.5f, 0.5f, 0}};
  SemanticEvalOptions o;
  const PointGroundTruth gt = crackGroundTruth(pts, {c}, o);
  ASSERT_EQ(gt.is_crack[0], 1);
  ASSERT_EQ(gt.is_crack[1], 0);
  ASSERT_EQ(gt.is_crack[2], 1);
  ASSERT_EQ(gt.is_crack[3], 0);
  EXPECT_TRUE(std::isnan(gt.nearest_width_mm[3]));
  // Predict: TP, FP, (observed=0 for point 2 -> FN), TN.
  const SemanticMetrics m = evaluateSemantic({1, 1, 1, 0}, {3, 2, 0, 1}, gt, o);
  EXPECT_EQ(m.all.tp, 1u);
  EXPECT_EQ(m.all.fp, 1u);
  EXPECT_EQ(m.all.fn, 1u);
  EXPECT_EQ(m.all.tn, 1u);
  EXPECT_DOUBLE_EQ(m.all.iou, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.observed_fraction, 0.75);
  EXPECT_EQ(m.observed_only.fn, 0u);
  // Tolerance widens the footprint.
  o.tolerance_m = 0.011;
  EXPECT_EQ(crackGroundTruth(pts, {c}, o).is_crack[1], 1);
  // Off the surface beyond the normal tolerance: not a crack point.
  SemanticEvalOptions o2;
  EXPECT_EQ(crackGroundTruth({{0.1f, 0, 0.02f}}, {c}, o2).is_crack[0], 0);
}

TEST(SemanticEval, ReadsTheSimulatorsCracksJson) {
  const fs::path p = fs::temp_directory_path() / ("crackscan_cracks_" + std::to_string(::getpid()) + ".json");
  {
    std::ofstream f(p);
    f << R"({"units": {}, "cracks": [{"id": 0, "name": "C1", "host": "slab", "length_mm": 1.0,
           "polyline": [{"p": [0, 0, 0.6], "n": [0, 0, 1], "width_mm": 0.3, "depth_mm": 5, "s_mm": 0},
                        {"p": [0.001, 0, 0.6], "n": [0, 0, 1], "width_mm": 0.4, "depth_mm": 5, "s_mm": 1}]}],
           "distractors": []})";
  }
  const auto cracks = readGtCracks(p.string());
  ASSERT_EQ(cracks.size(), 1u);
  EXPECT_EQ(cracks[0].name, "C1");
  ASSERT_EQ(cracks[0].points.size(), 2u);
  EXPECT_DOUBLE_EQ(cracks[0].width_mm[1], 0.4);
  {
    std::ofstream f(p);
    f << R"({"cracks": [{"polyline": [{"p": [0, 0], "width_mm": 1}]}]})";
  }
  try {
    readGtCracks(p.string());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cracks[0].polyline[0].p"), std::string::npos) << e.what();
  }
  fs::remove(p);
  EXPECT_THROW(readGtCracks("/nonexistent/cracks.json"), std::runtime_error);
}

TEST(SemanticEval, ColourError) {
  std::vector<std::array<std::uint8_t, 3>> fused{{100, 100, 100}, {50, 60, 70}, {0, 0, 0}};
  std::vector<Eigen::Vector3f> ref{{200, 200, 200}, {100, 120, 140}, {255, 255, 255}};
  const ColourError e = colourError(fused, ref, {1, 1, 0});
  EXPECT_EQ(e.points, 2u);
  EXPECT_NEAR(e.gain[0], 0.5, 1e-9);
  EXPECT_NEAR(e.mae_after_gain, 0.0, 1e-9);
  EXPECT_GT(e.mae, 50.0);
}

TEST(SemanticEval, ResolvableCracksAndLocalSpacingByWidthClass) {
  const GtCrack c = straightCrack();  // 0.1 -> 1.5 mm over 0.2 m
  std::vector<Eigen::Vector3f> pts;
  const float s = 0.00025f;  // 0.25 mm grid
  for (int i = 0; i <= 800; ++i)
    for (int j = -12; j <= 12; ++j) pts.emplace_back(s * i, s * j, 0.f);
  SemanticEvalOptions o;
  const PointGroundTruth gt = crackGroundTruth(pts, {c}, o);
  std::vector<std::uint8_t> near(pts.size());
  for (std::size_t k = 0; k < pts.size(); ++k) near[k] = std::isfinite(gt.nearest_width_mm[k]) ? 1 : 0;
  const std::vector<float> spacing = localPointSpacing(pts, near);
  // Predict only the cracks wider than 0.5 mm (= 2 x the spacing): perfect on the resolvable ones.
  std::vector<std::uint8_t> pred(pts.size());
  for (std::size_t k = 0; k < pts.size(); ++k) pred[k] = gt.is_crack[k] && gt.nearest_width_mm[k] >= 0.5f;
  const SemanticMetrics m = evaluateSemantic(pred, {}, gt, o, spacing);
  // A regular grid of spacing s: sqrt(pi r_16^2 / 16) with r_16 = 2 s (edges of the strip excepted).
  EXPECT_NEAR(m.median_spacing_near_cracks_mm, 1e3 * s * std::sqrt(3.14159265 * 4 / 16), 0.03);
  for (const auto& w : m.by_width)
    if (w.gt_points > 0) EXPECT_GT(w.median_spacing_mm, 0.15) << w.name;
  EXPECT_GT(m.resolvable_gt_points, 0u);
  EXPECT_LT(m.resolvable_gt_points, m.gt_crack_points);
  EXPECT_GT(m.resolvable.iou, 0.97);  // a few points between 0.44 and 0.5 mm count as resolvable
  EXPECT_LT(m.all.iou, 0.95);
  // Without spacing there is no resolvable figure.
  const SemanticMetrics none = evaluateSemantic(pred, {}, gt, o);
  EXPECT_EQ(none.resolvable_gt_points, 0u);
  EXPECT_THROW(evaluateSemantic(pred, {}, gt, o, std::vector<float>(3, 0.f)), std::invalid_argument);
  // Only the first half seen: observed_only leaves the rest out of every figure.
  std::vector<std::uint16_t> vc(pts.size());
  for (std::size_t k = 0; k < pts.size(); ++k) vc[k] = pts[k].x() < 0.1f ? 2 : 0;
  SemanticEvalOptions oo = o;
  oo.observed_only = true;
  const SemanticMetrics half = evaluateSemantic(pred, vc, gt, oo, spacing);
  EXPECT_LT(half.gt_crack_points, m.gt_crack_points);
  EXPECT_EQ(half.all.fn + half.all.tp, half.gt_crack_points);
  EXPECT_NEAR(half.observed_fraction, 0.5, 0.01);
  std::size_t gt_seen = 0;
  for (std::size_t k = 0; k < pts.size(); ++k) gt_seen += gt.is_crack[k] && vc[k] > 0;
  EXPECT_EQ(half.gt_crack_points, gt_seen);
}

TEST(SemanticEval, TwoTolerancesFromACloud) {
  const GtCrack c = straightCrack();
  io::PointCloud cloud;
  const float s = 0.00025f;
  for (int i = 0; i <= 800; ++i)
    for (int j = -12; j <= 12; ++j) cloud.xyz.emplace_back(s * i, s * j, 0.f);
  SemanticEvalOptions o;
  const PointGroundTruth gt = crackGroundTruth(cloud.xyz, {c}, o);
  cloud.setField("crack_label", std::vector<double>(gt.is_crack.begin(), gt.is_crack.end()), io::ScalarType::kUInt8);
  const SemanticEvalPair r = evaluateSemanticAtTwoTolerances(cloud, {c}, o, 0.0, -1.0);
  EXPECT_GT(r.median_spacing_m, 0.0);
  EXPECT_DOUBLE_EQ(r.tolerant_tolerance_m, r.median_spacing_m);  // < 0: the median spacing
  EXPECT_DOUBLE_EQ(r.strict.all.iou, 1.0);  // the prediction is the exact footprint
  EXPECT_GE(r.tolerant.gt_crack_points, r.strict.gt_crack_points);
  EXPECT_GT(r.strict.median_spacing_near_cracks_mm, 0.0);
  const SemanticEvalPair r2 = evaluateSemanticAtTwoTolerances(cloud, {c}, o, 0.0, 0.002);
  EXPECT_DOUBLE_EQ(r2.tolerant_tolerance_m, 0.002);
  const nlohmann::json j = toJson(r.strict, 0.0, o.resolvable_factor);
  EXPECT_EQ(j["all"]["iou"].get<double>(), 1.0);
  EXPECT_EQ(j["gt_crack_points"].get<std::size_t>(), r.strict.gt_crack_points);
  EXPECT_EQ(j["by_width"].size(), r.strict.by_width.size());
  EXPECT_EQ(j["resolvable"]["factor"].get<double>(), o.resolvable_factor);
  EXPECT_EQ(rgbFromCloud(cloud)[0], (std::array<std::uint8_t, 3>{0, 0, 0}));  // no colour fields
}

}  // namespace
}  // namespace crackscan::fusion
