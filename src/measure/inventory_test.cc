#include "measure/inventory.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "measure/evaluate.h"

namespace crackscan::measure {
namespace {

namespace fs = std::filesystem;

/// A view piece of samples along the segment a -> b, every step_m, all good.
void addPiece(ViewMeasurement& vm, int view, const Vec3& a, const Vec3& b, double width_mm, double footprint,
              double step_m = 0.0005, const std::string& status = "ok") {
  std::vector<int> idx;
  const int n = std::max(2, static_cast<int>(std::ceil((b - a).norm() / step_m)));
  for (int k = 0; k <= n; ++k) {
    ViewSample s;
    s.view = view;
    s.piece = static_cast<int>(vm.pieces.size());
    s.p_world = a + (b - a) * (static_cast<double>(k) / n);
    s.pixel = Vec2(k, 0);
    s.width_mm = s.width_mask_mm = s.width_profile_mm = width_mm;
    s.footprint_mm_per_px = footprint;
    s.view_angle_deg = 10;
    s.status = status;
    idx.push_back(static_cast<int>(vm.samples.size()));
    vm.samples.push_back(s);
  }
  vm.pieces.push_back(idx);
}

TEST(Inventory, CrackWrappingAroundAnEdgeStaysOneCrack) {
  // View 0 sees the top face (z = 0.6) up to the edge y = 0.15, view 1 the side face (y = 0.15)
  // down from the edge; a second crack 0.3 m away is seen by view 0 only.
  std::vector<ViewMeasurement> views(2);
  addPiece(views[0], 0, Vec3(0, -0.15, 0.6), Vec3(0, 0.149, 0.6), 0.5, 0.1);
  addPiece(views[1], 1, Vec3(0, 0.15, 0.599), Vec3(0, 0.15, 0.52), 0.8, 0.1);
  addPiece(views[0], 0, Vec3(0.3, -0.1, 0.6), Vec3(0.3, 0.1, 0.6), 0.3, 0.1);
  StationOptions so;
  InventoryOptions io;
  const CrackInventory inv = buildInventory(views, so, io);
  ASSERT_EQ(inv.cracks.size(), 2u);
  const Crack& a = inv.cracks[0].length_mm > inv.cracks[1].length_mm ? inv.cracks[0] : inv.cracks[1];
  const Crack& b = &a == &inv.cracks[0] ? inv.cracks[1] : inv.cracks[0];
  EXPECT_NEAR(a.length_mm, 380.0, 6.0);
  EXPECT_NEAR(b.length_mm, 200.0, 4.0);
  EXPECT_EQ(a.views.size(), 2u);
  // Stations every 10 mm, widths from the view that sees each part.
  EXPECT_GE(a.stations.size(), 37u);
  for (std::size_t k = 1; k < a.stations.size(); ++k)
    EXPECT_NEAR(a.stations[k].s_mm - a.stations[k - 1].s_mm, 10.0, 1e-9);
  for (const auto& s : a.stations) {
    if (!s.measured()) continue;
    if (s.p_world.z() > 0.595 && s.p_world.y() < 0.14) {
      EXPECT_DOUBLE_EQ(s.width_mm, 0.5);
    }
    if (s.p_world.z() < 0.59) {
      EXPECT_DOUBLE_EQ(s.width_mm, 0.8);
    }
  }
  EXPECT_GE(a.stations_measured, a.stations.size() - 2);
  EXPECT_NEAR(a.max_width_mm, 0.8, 1e-9);
}

TEST(Inventory, MultiViewWeightedMedianKeepsSpreadAndFlagsCoarseViews) {
  Station st;
  auto view = [](double w, double fp, const std::string& status) {
    StationView v;
    v.width_mm = v.width_mask_mm = v.width_profile_mm = w;
    v.footprint_mm_per_px = fp;
    v.view_angle_deg = 0;
    v.status = status;
    return v;
  };
  st.views = {view(0.50, 0.1, "ok"), view(0.52, 0.1, "ok"), view(0.48, 0.1, "ok"), view(2.0, 0.3, "ok"),
              view(5.0, 0.5, "coarse")};
  StationOptions o;
  combineStationViews(st, o);
  EXPECT_EQ(st.status, "measured");
  EXPECT_EQ(st.views_used, 4u);
  EXPECT_EQ(st.views_seen, 5u);
  EXPECT_DOUBLE_EQ(st.width_mm, 0.50);  // the coarse outliers do not move it
  EXPECT_GT(st.uncertainty_mm, 0.0);
  EXPECT_LT(st.uncertainty_mm, 0.05);
  EXPECT_NEAR(st.best_footprint_mm_per_px, 0.1, 1e-12);
  // Two views, one of them carrying most of the weight: the spread still shows their disagreement
  // (1.4826 x the median of 0 and 0.11 mm), where a weighted MAD would be 0.
  Station two;
  two.views = {view(0.30, 0.1, "ok"), view(0.41, 0.3, "ok")};
  combineStationViews(two, o);
  EXPECT_DOUBLE_EQ(two.width_mm, 0.30);
  EXPECT_NEAR(two.uncertainty_mm, 1.4826 * 0.055, 1e-9);
  // Only coarse views: flagged, no width guessed.
  Station c;
  c.views = {view(0.4, 0.5, "coarse"), view(0.6, 0.6, "oblique")};
  combineStationViews(c, o);
  EXPECT_EQ(c.status, "too-coarse");
  EXPECT_TRUE(std::isnan(c.width_mm));
  Station n;
  combineStationViews(n, o);
  EXPECT_EQ(n.status, "not-seen");
  Station nc;
  nc.views = {view(0.4, 0.1, "no-cloud")};
  combineStationViews(nc, o);
  EXPECT_EQ(nc.status, "no-cloud");
}

TEST(Inventory, NoCloudSamplesGiveNoCrack) {
  std::vector<ViewMeasurement> views(1);
  addPiece(views[0], 0, Vec3(0, 0, 0), Vec3(0.1, 0, 0), 0.5, 0.1, 0.0005, "no-cloud");
  const CrackInventory inv = buildInventory(views, StationOptions{}, InventoryOptions{});
  EXPECT_TRUE(inv.cracks.empty());
  EXPECT_TRUE(buildInventory({}, StationOptions{}, InventoryOptions{}).cracks.empty());
}

TEST(Inventory, JsonRoundTripAndCsv) {
  std::vector<ViewMeasurement> views(2);
  addPiece(views[0], 0, Vec3(0, 0, 0.6), Vec3(0.1, 0.01, 0.6), 0.4, 0.1);
  addPiece(views[1], 1, Vec3(0, 0, 0.6), Vec3(0.1, 0.01, 0.6), 0.6, 0.2);
  CrackInventory inv = buildInventory(views, StationOptions{}, InventoryOptions{});
  ViewInfo vi;
  vi.index = 7;
  vi.stamp = 1700000001123456789LL;
  vi.image = "a.png";
  vi.T_world_camera = makePose(Quat(Eigen::AngleAxisd(0.4, Vec3::UnitY())), Vec3(1, 2, 3));
  inv.views = {vi, vi};
  ASSERT_EQ(inv.cracks.size(), 1u);
  inv.cracks[0].stations.back().width_mm = NAN;  // unmeasured widths survive as null
  inv.cracks[0].stations.back().status = "too-coarse";
  const fs::path dir = fs::temp_directory_path() / "crackscan_inventory_test";
  fs::create_directories(dir);
  const std::string path = (dir / "cracks.json").string();
  writeInventoryJson(inv, path);
  const CrackInventory back = readInventoryJson(path);
  ASSERT_EQ(back.cracks.size(), 1u);
  ASSERT_EQ(back.views.size(), 2u);
  EXPECT_EQ(back.views[0].stamp, vi.stamp);
  EXPECT_NEAR((back.views[0].T_world_camera.matrix() - vi.T_world_camera.matrix()).norm(), 0.0, 1e-9);
  const Crack &a = inv.cracks[0], &b = back.cracks[0];
  EXPECT_NEAR(a.length_mm, b.length_mm, 1e-9);
  ASSERT_EQ(a.polyline.size(), b.polyline.size());
  ASSERT_EQ(a.stations.size(), b.stations.size());
  for (std::size_t k = 0; k < a.stations.size(); ++k) {
    EXPECT_EQ(a.stations[k].status, b.stations[k].status);
    EXPECT_EQ(a.stations[k].views.size(), b.stations[k].views.size());
    EXPECT_NEAR((a.stations[k].p_world - b.stations[k].p_world).norm(), 0.0, 1e-12);
    if (std::isnan(a.stations[k].width_mm))
      EXPECT_TRUE(std::isnan(b.stations[k].width_mm));
    else
      EXPECT_DOUBLE_EQ(a.stations[k].width_mm, b.stations[k].width_mm);
  }
  writeInventoryCsv(inv, (dir / "cracks.csv").string());
  std::ifstream csv(dir / "cracks.csv");
  std::string line;
  std::size_t rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, inv.stations() + 1);
  // Bad files name the file.
  {
    std::ofstream bad(dir / "bad.json");
    bad << "{\"cracks\": [{\"id\": 0}]}";
  }
  try {
    readInventoryJson((dir / "bad.json").string());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos);
  }
  fs::remove_all(dir);
}

TEST(Inventory, GeojsonLineStringsInTheExportFrame) {
  std::vector<ViewMeasurement> views(2);
  addPiece(views[0], 0, Vec3(0, 0, 0.6), Vec3(0.1, 0.01, 0.6), 0.4, 0.1);
  addPiece(views[1], 1, Vec3(0, 0, 0.6), Vec3(0.1, 0.01, 0.6), 0.6, 0.2);
  CrackInventory inv = buildInventory(views, StationOptions{}, InventoryOptions{});
  ASSERT_EQ(inv.cracks.size(), 1u);
  Crack dot;  // one centre-line point: a Point; none: geometry null
  dot.id = 5;
  dot.polyline = {Vec3(0.2, 0.3, 0.6)};
  Crack none;
  none.id = 6;
  inv.cracks.push_back(dot);
  inv.cracks.push_back(none);
  const fs::path dir = fs::temp_directory_path() / "crackscan_inventory_geojson_test";
  fs::create_directories(dir);
  auto read = [&](const std::string& name) {
    std::ifstream in(dir / name);
    return nlohmann::json::parse(in);
  };
  // World, metres.
  writeInventoryGeojson(inv, (dir / "w.geojson").string());
  const nlohmann::json w = read("w.geojson");
  EXPECT_EQ(w["type"], "FeatureCollection");
  EXPECT_EQ(w["frame"]["name"], "world");
  EXPECT_EQ(w["units"]["coordinates"], "m");
  ASSERT_EQ(w["features"].size(), 3u);
  const Crack& c = inv.cracks[0];
  const auto& f = w["features"][0];
  EXPECT_EQ(f["type"], "Feature");
  EXPECT_EQ(f["geometry"]["type"], "LineString");
  const auto& coords = f["geometry"]["coordinates"];
  ASSERT_EQ(coords.size(), c.polyline.size());
  ASSERT_GE(coords.size(), 2u);
  for (std::size_t k = 0; k < coords.size(); ++k) {
    ASSERT_EQ(coords[k].size(), 3u);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(coords[k][a].get<double>(), c.polyline[k][a], 0.5e-5);  // 0.01 mm grid
  }
  const auto& pr = f["properties"];
  EXPECT_EQ(pr["id"], c.id);
  EXPECT_DOUBLE_EQ(pr["length_mm"].get<double>(), c.length_mm);
  EXPECT_NEAR(pr["length_mm"].get<double>(), 100.5, 2.0);  // the 0.1 m x 0.01 m segment
  EXPECT_DOUBLE_EQ(pr["max_width_mm"].get<double>(), c.max_width_mm);
  EXPECT_DOUBLE_EQ(pr["mean_width_mm"].get<double>(), c.mean_width_mm);
  EXPECT_EQ(pr["stations"], c.stations.size());
  EXPECT_EQ(pr["stations_measured"], c.stations_measured);
  ASSERT_GE(c.max_width_mm, 0.4 - 1e-9);  // between the two views' widths
  ASSERT_LE(c.max_width_mm, 0.6 + 1e-9);
  EXPECT_EQ(pr["width_class"], c.max_width_mm < 0.5 ? "0.3-0.5" : "0.5-1.0");
  EXPECT_EQ(w["features"][1]["geometry"]["type"], "Point");
  EXPECT_EQ(w["features"][1]["properties"]["width_class"], "unmeasured");
  EXPECT_TRUE(w["features"][2]["geometry"].is_null());
  ASSERT_EQ(w["bbox"].size(), 6u);
  EXPECT_NEAR(w["bbox"][3].get<double>(), 0.2, 1e-12);  // max x: the Point
  // A user frame in millimetres: coordinates = 1000 (R p + t).
  RunFrames frames;
  frames.exports = parseOutputFrame("name: deck\nunits: mm\nT_user_world: [0, -1, 0, 5, 1, 0, 0, -2, 0, 0, 1, 0.25, "
                                    "0, 0, 0, 1]\n",
                                    "deck.yaml");
  frames.T_firstcamera_world = makePose(Quat::Identity(), Vec3(0, 0, -1));
  writeInventoryGeojson(inv, (dir / "u.geojson").string(), frames);
  const nlohmann::json u = read("u.geojson");
  EXPECT_EQ(u["frame"]["name"], "deck");
  EXPECT_EQ(u["frame"]["units"], "mm");
  EXPECT_EQ(u["units"]["coordinates"], "mm");
  EXPECT_EQ(u["frame"]["T_frame_world"]["t"], nlohmann::json({5.0, -2.0, 0.25}));
  const auto& uc = u["features"][0]["geometry"]["coordinates"];
  for (std::size_t k = 0; k < uc.size(); ++k) {
    const Vec3& p = c.polyline[k];
    const Vec3 expected = 1000.0 * Vec3(-p.y() + 5, p.x() - 2, p.z() + 0.25);
    for (int a = 0; a < 3; ++a) {
      const double v = uc[k][a].get<double>();
      EXPECT_NEAR(v, expected[a], 0.005 + 1e-9);
      EXPECT_NEAR(v * 100, std::round(v * 100), 1e-6);  // on the 0.01 mm grid
    }
  }
  EXPECT_DOUBLE_EQ(u["features"][0]["properties"]["length_mm"].get<double>(), c.length_mm);  // mm always
  fs::remove_all(dir);
}

TEST(Inventory, WidthClassesAndTheFrameInCracksJson) {
  EXPECT_EQ(widthClassLabel(0.05, 3), "<0.1");
  EXPECT_EQ(widthClassLabel(0.1, 3), "0.1-0.2");
  EXPECT_EQ(widthClassLabel(0.25, 3), "0.2-0.3");
  EXPECT_EQ(widthClassLabel(0.3, 3), "0.3-0.5");
  EXPECT_EQ(widthClassLabel(0.99, 3), "0.5-1.0");
  EXPECT_EQ(widthClassLabel(1.0, 3), ">1.0");
  EXPECT_EQ(widthClassLabel(0.4, 0), "unmeasured");
  // cracks.json states its frame (world) and names the export frame.
  CrackInventory inv;
  RunFrames frames;
  frames.exports = parseOutputFrame("name: deck\ntranslation: [1, 2, 3]\nquaternion_xyzw: [0, 0, 0, 1]\n", "deck.yaml");
  const fs::path dir = fs::temp_directory_path() / "crackscan_inventory_frame_test";
  fs::create_directories(dir);
  writeInventoryJson(inv, (dir / "cracks.json").string(), frames);
  std::ifstream in(dir / "cracks.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["frame"]["name"], "world");
  EXPECT_EQ(j["frame"]["exports"]["name"], "deck");
  EXPECT_EQ(j["units"]["positions"], "m (world)");  // the existing field is unchanged
  EXPECT_TRUE(readInventoryJson((dir / "cracks.json").string()).cracks.empty());
  fs::remove_all(dir);
}

TEST(Evaluate, TableSixMatchesStationsByPosition) {
  std::vector<ViewMeasurement> views(1);
  addPiece(views[0], 0, Vec3(-0.002, 0, 0.6), Vec3(0.103, 0, 0.6), 0.55, 0.1);
  const CrackInventory inv = buildInventory(views, StationOptions{}, InventoryOptions{});
  GroundTruth gt;
  GtCrack c;
  c.name = "C1";
  c.polyline = {Vec3(-0.01, 0.0005, 0.6), Vec3(0.11, 0.0005, 0.6)};
  c.width_mm = {0.5, 0.5};
  gt.cracks.push_back(c);
  for (int k = 0; k <= 10; ++k) {
    GtStation s;
    s.id = k;
    s.crack = "C1";
    s.p_world = Vec3(0.01 * k, 0.0005, 0.6);
    s.width_mm = 0.5;
    gt.stations.push_back(s);
  }
  GtStation far;  // a reference station nothing measured
  far.id = 11;
  far.crack = "C1";
  far.p_world = Vec3(0.5, 0, 0.6);
  far.width_mm = 0.5;
  gt.stations.push_back(far);
  const EvaluationResult r = evaluateInventory(inv, gt);
  EXPECT_EQ(r.reference_stations, 12u);
  EXPECT_EQ(r.measured, 11u);
  EXPECT_NEAR(r.share_measured, 11.0 / 12.0, 1e-12);
  EXPECT_NEAR(r.mean_abs_error_mm, 0.05, 1e-9);
  EXPECT_NEAR(r.mean_rel_error, 0.1, 1e-9);
  EXPECT_NEAR(r.mean_position_error_mm, 0.5, 1e-6);
  EXPECT_EQ(r.rows.back().status, "unmatched");
  EXPECT_EQ(r.cracks_found, 1u);
  const fs::path p = fs::temp_directory_path() / "crackscan_eval_test.json";
  writeEvaluationJson(r, p.string());
  EXPECT_TRUE(fs::exists(p));
  fs::remove(p);
}

TEST(Evaluate, OffCrackStationsAreAttributedToTheNearestLookAlike) {
  std::vector<ViewMeasurement> views(1);
  addPiece(views[0], 0, Vec3(0, 0, 0.6), Vec3(0.1, 0, 0.6), 0.55, 0.1);      // on a joint
  addPiece(views[0], 1, Vec3(0, 0.2, 0.6), Vec3(0.1, 0.2, 0.6), 0.55, 0.1);  // on nothing
  const CrackInventory inv = buildInventory(views, StationOptions{}, InventoryOptions{});
  GroundTruth gt;
  GtCrack c;
  c.name = "C1";
  c.polyline = {Vec3(0, -0.5, 0.6), Vec3(0.1, -0.5, 0.6)};
  c.width_mm = {0.5, 0.5};
  gt.cracks.push_back(c);
  // The joint's centre line is 3 mm off the stations, but 2 mm of it is its half width.
  gt.features.push_back({"J1", "joint", {Vec3(-0.1, 0.003, 0.6), Vec3(0.2, 0.003, 0.6)}, 4.0});
  gt.features.push_back({"M1", "marker", {Vec3(0.05, 0.3, 0.6)}, 25.0});
  EvaluationOptions o;
  o.match_radius_mm = 2.0;
  const EvaluationResult r = evaluateInventory(inv, gt, o);
  ASSERT_EQ(r.stations_off_crack, r.stations_total);
  ASSERT_EQ(r.off_crack_causes.size(), 2u);
  std::size_t joint = 0, elsewhere = 0;
  for (const auto& [name, n] : r.off_crack_causes) (name == "J1 (joint)" ? joint : elsewhere) += n;
  EXPECT_GT(joint, 5u);
  EXPECT_EQ(joint + elsewhere, r.stations_total);
  EXPECT_EQ(r.off_crack_causes[0].second, std::max(joint, elsewhere));
}

}  // namespace
}  // namespace crackscan::measure
