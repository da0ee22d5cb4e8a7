// compare end to end on synthetic runs: A's member cloud and inventory; B the same member from
// another start pose with one crack widened and grown, one unchanged, a new one and one gone.
// Checks the verdicts, changes.json / .csv and that compare.html is one page with its plots.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

#include "monitor/compare.h"
#include "monitor/test_member.h"

namespace crackscan::monitor {
namespace {

/// A straight crack on the slab top (z = 0.12) from x0 to x1 at y, stations every 10 mm.
measure::Crack crack(int id, double x0, double x1, double y, double add_mm, const Pose& T) {
  measure::Crack c;
  c.id = id;
  for (double x = x0; x <= x1 + 1e-9; x += 0.002) c.polyline.push_back(T * Vec3(x, y, 0.12));
  c.length_mm = 1e3 * (x1 - x0);
  int k = 0;
  for (double x = x0 + 0.005; x <= x1 - 0.005 + 1e-9; x += 0.01, ++k) {
    measure::Station s;
    s.id = 1000 * id + k;
    s.crack_id = id;
    s.s_mm = 1e3 * (x - x0);
    s.p_world = T * Vec3(x, y, 0.12);
    s.width_mm = 0.25 + 0.2 * (x - x0) + add_mm + 0.005 * ((k % 3) - 1);
    s.uncertainty_mm = 0.015;
    s.views_used = 3;
    c.stations.push_back(s);
    c.max_width_mm = std::max(c.max_width_mm, s.width_mm);
  }
  c.stations_measured = c.stations.size();
  return c;
}

TEST(Compare, SyntheticEpochs) {
  Pose T_b_a = Pose::Identity();  // B's world seen from A's
  T_b_a.linear() = Eigen::AngleAxisd(-0.4, Vec3::UnitZ()).toRotationMatrix();
  T_b_a.translation() = Vec3(-0.25, 0.3, 0.02);
  RunData a, b;
  a.dir = "A";
  b.dir = "B";
  a.cloud = memberCloud(0.012, 0.0005, 1, 0.0);
  for (const Vec3& p : memberCloud(0.012, 0.0005, 2, 0.5)) b.cloud.push_back(T_b_a * p);
  const Pose I = Pose::Identity();
  a.inventory.cracks = {crack(1, -0.3, 0.0, 0.0, 0.0, I), crack(2, 0.1, 0.4, 0.1, 0.0, I),
                        crack(3, 0.1, 0.3, -0.15, 0.0, I)};
  b.inventory.cracks = {crack(7, -0.32, 0.03, 0.0005, 0.15, T_b_a),  // widened, grown 20 / 30 mm
                        crack(8, 0.1, 0.4, 0.1005, 0.0, T_b_a),      // unchanged
                        crack(9, -0.3, -0.1, -0.1, 0.0, T_b_a)};     // new (3 is gone)
  CompareOptions o;
  o.registration.ransac_iterations = 3000;
  o.registration.fine_voxel_m = 0.012;
  const CompareResult r = compareRuns(a, b, o);
  EXPECT_LT((r.registration.T_a_b * T_b_a).translation().norm(), 1e-3);

  ASSERT_EQ(r.changes.size(), 4u);
  std::map<std::string, const CrackChange*> by;
  for (const auto& c : r.changes) by[c.status + (c.match.a.empty() ? "" : std::to_string(c.match.a[0]))] = &c;
  ASSERT_TRUE(by.count("grown1"));
  const CrackChange& g = *by["grown1"];
  EXPECT_NEAR(g.growth.median_change_mm, 0.15, 0.01);
  ASSERT_EQ(g.growth.ends.size(), 2u);
  EXPECT_NEAR(g.growth.ends[0].change_mm, 20.0, 2.0);
  EXPECT_NEAR(g.growth.ends[1].change_mm, 30.0, 2.0);
  EXPECT_TRUE(by.count("unchanged2"));
  EXPECT_TRUE(by.count("vanished3"));
  EXPECT_TRUE(by.count("new"));
  EXPECT_EQ(r.grown, 1u);
  EXPECT_EQ(r.new_cracks, 1u);
  EXPECT_EQ(r.vanished, 1u);

  const auto dir = std::filesystem::temp_directory_path() / ("monitor_compare_test_" + std::to_string(::getpid()));
  writeCompareOutputs(r, a, b, o, dir.string());
  std::ifstream in(dir / "changes.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["format"], "crackscan-changes/1");
  EXPECT_EQ(j["summary"]["grown"], 1);
  EXPECT_EQ(j["changes"].size(), 4u);
  std::ifstream h(dir / "compare.html");
  const std::string html((std::istreambuf_iterator<char>(h)), std::istreambuf_iterator<char>());
  EXPECT_NE(html.find("Change map"), std::string::npos);
  EXPECT_GE(std::count(html.begin(), html.end(), '<') , 100);
  EXPECT_EQ(html.find("<script"), std::string::npos);  // self-contained, no script
  EXPECT_NE(html.find("Width along each matched crack"), std::string::npos);
  std::ifstream csv(dir / "changes.csv");
  std::string line;
  std::size_t rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_GT(rows, 50u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace crackscan::monitor
