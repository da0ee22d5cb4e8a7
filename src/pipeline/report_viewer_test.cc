#include "pipeline/report_viewer.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <random>
#include <set>
#include <string>
#include <vector>

namespace crackscan::pipeline {
namespace {

/// A 0.6 x 0.3 m plane at z = 0 every 2 mm (about 45 000 points), jittered by 0.3 mm.
ViewerCloud plane() {
  ViewerCloud c;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> j(-3e-4f, 3e-4f);
  for (int x = 0; x <= 300; ++x)
    for (int y = 0; y <= 150; ++y) {
      c.xyz.emplace_back(x * 0.002f + j(rng), y * 0.002f + j(rng), j(rng));
      c.rgb.push_back({static_cast<std::uint8_t>(x % 256), static_cast<std::uint8_t>(y), 77});
      c.crack_prob.push_back(static_cast<float>(y) / 150);
      c.crack_label.push_back(y == 75);
    }
  return c;
}

std::vector<std::uint8_t> base64Decode(const std::string& s) {
  std::vector<std::uint8_t> out;
  unsigned v = 0;
  int bits = 0;
  for (char ch : s) {
    int d = -1;
    if (ch >= 'A' && ch <= 'Z') d = ch - 'A';
    else if (ch >= 'a' && ch <= 'z') d = ch - 'a' + 26;
    else if (ch >= '0' && ch <= '9') d = ch - '0' + 52;
    else if (ch == '+') d = 62;
    else if (ch == '/') d = 63;
    if (d < 0) continue;
    v = (v << 6) | static_cast<unsigned>(d);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<std::uint8_t>((v >> bits) & 0xff));
    }
  }
  return out;
}

std::string between(const std::string& s, const std::string& open, const std::string& close) {
  const std::size_t b = s.find(open);
  if (b == std::string::npos) return "";
  const std::size_t e = s.find(close, b + open.size());
  return e == std::string::npos ? "" : s.substr(b + open.size(), e - b - open.size());
}

TEST(ReportViewer, LodOrderRespectsTheBudgetAndCoversTheMemberAtEveryLevel) {
  const ViewerCloud c = plane();
  ViewerOptions o;
  o.max_points = 20000;
  const LodOrder lod = lodOrder(c.xyz, o);
  ASSERT_EQ(lod.index.size(), 20000u);
  EXPECT_EQ(std::set<std::uint32_t>(lod.index.begin(), lod.index.end()).size(), lod.index.size());  // no repeats
  ASSERT_GE(lod.levels.size(), 4u);
  EXPECT_EQ(lod.levels.back().first, lod.index.size());
  EXPECT_NEAR(lod.levels.front().second, 0.6 / 8, 1e-3);  // longest side / 8
  for (std::size_t k = 1; k < lod.levels.size(); ++k) {
    EXPECT_GT(lod.levels[k].first, lod.levels[k - 1].first);
    EXPECT_DOUBLE_EQ(lod.levels[k].second, lod.levels[k - 1].second / 2);
  }
  // Every full level covers the whole plane: each point lies within a voxel diagonal of the
  // prefix (brute force over a sample), and the prefix holds one point per voxel.
  for (std::size_t k = 0; k + 1 < lod.levels.size(); ++k) {
    const auto [end, h] = lod.levels[k];
    double worst = 0;
    for (std::size_t i = 0; i < c.xyz.size(); i += 97) {
      double best = 1e9;
      for (std::size_t j = 0; j < end; ++j) best = std::min(best, static_cast<double>((c.xyz[i] - c.xyz[lod.index[j]]).norm()));
      worst = std::max(worst, best);
    }
    EXPECT_LE(worst, std::sqrt(3.0) * h) << "level " << k;
    const double area = 0.6 * 0.3, cells = area / (h * h);
    EXPECT_LE(static_cast<double>(end), 2.5 * cells + 16) << "level " << k << ": not one point per voxel";
  }
  // Same seed, same order; non-finite points are left out; everything kept under a large budget.
  EXPECT_EQ(lodOrder(c.xyz, o).index, lod.index);
  std::vector<Eigen::Vector3f> bad = c.xyz;
  bad[5].x() = NAN;
  bad[9].z() = INFINITY;
  o.max_points = 10000000;
  const LodOrder all = lodOrder(bad, o);
  EXPECT_EQ(all.index.size(), c.xyz.size() - 2);
  for (const auto i : all.index) EXPECT_TRUE(i != 5 && i != 9);
  EXPECT_TRUE(lodOrder({}, o).index.empty());
}

TEST(ReportViewer, PayloadDecodesToTheInputWithinHalfAStep) {
  const ViewerCloud c = plane();
  ViewerOptions o;
  o.max_points = 30000;
  const ViewerPayload p = encodeViewerCloud(c, o);
  ASSERT_EQ(p.points, 30000u);
  EXPECT_EQ(p.bytes.size(), 10 * p.points + (p.points + 7) / 8);
  // Steps: the box over 65534 steps (0.6 m -> 9.2 um).
  EXPECT_NEAR(p.step.x(), 0.6 / 65534, 2e-7);
  EXPECT_NEAR(p.step.y(), 0.3 / 65534, 2e-7);
  const ViewerCloud d = decodeViewerCloud(p);
  ASSERT_EQ(d.xyz.size(), p.points);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::size_t cracks = 0;
  for (std::size_t j = 0; j < p.points; ++j) {
    const std::uint32_t i = p.lod.index[j];
    for (int k = 0; k < 3; ++k) EXPECT_LE(std::abs(d.xyz[j][k] - c.xyz[i][k]), p.step[k] / 2 + 1e-7) << j;
    EXPECT_EQ(d.rgb[j], c.rgb[i]);
    EXPECT_NEAR(d.crack_prob[j], c.crack_prob[i], 0.5 / 255 + 1e-6);
    EXPECT_EQ(d.crack_label[j], c.crack_label[i]);
    cracks += d.crack_label[j];
    sum += d.xyz[j].cast<double>() - p.centre;
  }
  EXPECT_EQ(cracks, p.crack_points);
  EXPECT_GT(cracks, 50u);
  EXPECT_NEAR((sum - p.sum).norm(), 0, 1e-3);  // float decode here; the page compares in double
  // Empty and missing fields.
  EXPECT_EQ(encodeViewerCloud({}, o).points, 0u);
  ViewerCloud bare;
  bare.xyz = {{0, 0, 0}, {1, 2, 3}};
  const ViewerCloud b = decodeViewerCloud(encodeViewerCloud(bare, o));
  ASSERT_EQ(b.xyz.size(), 2u);
  EXPECT_EQ(b.rgb[0][0], 170);  // grey without colour
  EXPECT_EQ(b.crack_label[1], 0);
  ViewerCloud wrong = bare;
  wrong.rgb.resize(1);
  try {
    encodeViewerCloud(wrong, o);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rgb has 1 values for 2 points"), std::string::npos) << e.what();
  }
  o.max_points = 0;
  EXPECT_THROW(encodeViewerCloud(bare, o), std::invalid_argument);
}

TEST(ReportViewer, WidthClasses) {
  EXPECT_EQ(widthClass(0.05), 0);
  EXPECT_EQ(widthClass(0.1), 1);
  EXPECT_EQ(widthClass(0.19), 1);
  EXPECT_EQ(widthClass(0.25), 2);
  EXPECT_EQ(widthClass(0.3), 3);
  EXPECT_EQ(widthClass(0.49), 3);
  EXPECT_EQ(widthClass(0.7), 4);
  EXPECT_EQ(widthClass(1.0), 5);
  EXPECT_EQ(widthClass(3.0), 5);
  EXPECT_EQ(widthClass(NAN), -1);
  EXPECT_EQ(widthClassLabel(0), "< 0.1 mm");
  EXPECT_EQ(widthClassLabel(3), "0.3-0.5 mm");
  EXPECT_EQ(widthClassLabel(5), "> 1 mm");
  EXPECT_EQ(widthClassLabel(-1), "not measured");
  std::set<std::string> colours;
  for (int k = -1; k <= 5; ++k) colours.insert(widthClassColour(k));
  EXPECT_EQ(colours.size(), 7u);
}

TEST(ReportViewer, OverviewLooksAtTheLongSideFromTheCameras) {
  std::vector<Eigen::Vector3f> slab;  // long in x, up z
  for (int i = 0; i <= 100; ++i)
    for (int j = 0; j <= 20; ++j) slab.emplace_back(i * 0.02f, j * 0.02f, 0.0f);
  const Eigen::Vector3f up = Eigen::Vector3f::UnitZ();
  const Eigen::Vector3f d = overviewDirection(slab, up, {{1.0f, -2.0f, 1.0f}});
  EXPECT_NEAR(d.norm(), 1, 1e-5);
  EXPECT_NEAR(d.z(), std::sin(30 * M_PI / 180), 1e-4);                            // raised 30 deg
  EXPECT_NEAR(d.y(), -std::cos(30 * M_PI / 180) * std::cos(25 * M_PI / 180), 1e-3);  // from the cameras' side
  EXPECT_NEAR(std::abs(d.x()), std::cos(30 * M_PI / 180) * std::sin(25 * M_PI / 180), 1e-3);
  // Cameras below the slab: looked at from below.
  EXPECT_LT(overviewDirection(slab, up, {{1.0f, 0.2f, -1.0f}}).z(), -0.4f);
  // Up along y: the long horizontal side is still x.
  const Eigen::Vector3f dy = overviewDirection(slab, Eigen::Vector3f::UnitY());
  EXPECT_NEAR(dy.y(), std::sin(30 * M_PI / 180), 1e-4);
}

TEST(ReportViewer, PageHoldsTheLibraryTheDataAndTheCracks) {
  if (!viewerAvailable()) GTEST_SKIP() << "built without three.js (CRACKSCAN_REPORT_VIEWER=OFF)";
  EXPECT_EQ(viewerLibraryVersion(), "three.js r111");
  ViewerData v;
  v.cloud = plane();
  v.source_points = v.cloud.xyz.size();
  v.options.max_points = 25000;
  v.options.initial_points = 5000;
  ViewerCrack c;
  c.id = 7;
  c.polyline = {{0.1f, 0.15f, 0}, {0.2f, 0.151f, 0}, {0.3f, 0.152f, 0}};
  c.width_mm = {0.12f, NAN, 0.6f};
  c.length_mm = 200;
  c.max_width_mm = 0.6;
  v.cracks.push_back(c);
  v.path = {{0, 0, 1}, {0.6f, 0, 1}};
  v.keyframes = {{{0.3f, 0.1f, 1}, {0, 0, -1}}};
  const ViewerHtml h = renderViewerHtml(v);
  EXPECT_NE(h.section.find("id=\"viewer-box\""), std::string::npos);
  EXPECT_NE(h.section.find("data-status=\"loading\""), std::string::npos);
  EXPECT_NE(h.section.find("0.3-0.5 mm"), std::string::npos);  // legend
  EXPECT_NE(h.scripts.find("REVISION=\"111\""), std::string::npos);
  EXPECT_NE(h.scripts.find("THREE.OrbitControls"), std::string::npos);
  EXPECT_NE(h.scripts.find("viewer-ready"), std::string::npos);
  // Nothing closes a script early: every "</script" is one of the five closings.
  std::size_t closings = 0;
  for (std::size_t p = h.scripts.find("</script"); p != std::string::npos; p = h.scripts.find("</script", p + 1)) ++closings;
  EXPECT_EQ(closings, 5u);
  EXPECT_EQ(h.scripts.find(" src="), std::string::npos);
  // The meta data and the payload as the page reads them.
  const auto meta = nlohmann::json::parse(between(h.scripts, "id=\"viewer-meta\">", "</script>"));
  EXPECT_EQ(meta["points"], 25000);
  EXPECT_EQ(meta["source_points"], v.cloud.xyz.size());
  EXPECT_EQ(meta["initial_points"], 5000);
  ASSERT_EQ(meta["cracks"].size(), 1u);
  EXPECT_EQ(meta["cracks"][0]["id"], 7);
  EXPECT_TRUE(meta["cracks"][0]["width"][1].is_null());
  EXPECT_NEAR(meta["cracks"][0]["width"][2].get<double>(), 0.6, 1e-4);
  // Crack points relative to the box centre (0.3, 0.15, 0).
  EXPECT_NEAR(meta["cracks"][0]["points"][0][0].get<double>(), 0.1 - meta["centre"][0].get<double>(), 1e-5);
  EXPECT_EQ(meta["path"].size(), 2u);
  EXPECT_EQ(meta["keyframes"].size(), 1u);
  const std::vector<std::uint8_t> bytes = base64Decode(between(h.scripts, "id=\"viewer-cloud\">", "</script>"));
  ViewerPayload p = encodeViewerCloud(v.cloud, v.options);
  EXPECT_EQ(bytes, p.bytes);
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(meta["sum"][k].get<double>(), p.sum[k]);
}

TEST(ReportViewer, BadOptionsAreNamed) {
  ViewerOptions o;
  o.height_px = 10;
  try {
    o.check();
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("viewer.height_px"), std::string::npos);
  }
}

}  // namespace
}  // namespace crackscan::pipeline
