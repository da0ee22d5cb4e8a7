#include "measure/evaluate.h"

#include <gtest/gtest.h>

#include <cmath>

namespace crackscan::measure {
namespace {

CameraModel pinhole() {
  CameraModel c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500;
  c.cx = 320;
  c.cy = 240;
  return c;
}

GtStation station(int id, const std::string& crack, double s_mm, const Vec3& p, const Vec3& n, double width_mm) {
  GtStation g;
  g.id = id;
  g.crack_id = crack == "C1" ? 0 : 1;
  g.crack = crack;
  g.s_mm = s_mm;
  g.p_world = p;
  g.n_world = n;
  g.width_mm = width_mm;
  return g;
}

// One camera at the origin looking along +z (camera = world frame) at a wall z = 1 m whose normal
// faces the camera; an occluder (a plate at z = 0.5 m) covers x in [0.05, 0.15] m.
struct WallScene {
  std::vector<GtStation> stations;
  std::vector<Pose> views = {Pose::Identity()};
  RaycastFn raycast = [](const Vec3& o, const Vec3& d, double max_t) -> std::optional<double> {
    if (std::abs(d.z()) < 1e-9) return std::nullopt;
    const double t = (0.5 - o.z()) / d.z();
    const Vec3 p = o + t * d;
    if (t > 0 && t <= max_t && p.x() >= 0.05 && p.x() <= 0.15) return t;
    const double tw = (1.0 - o.z()) / d.z();
    if (tw > 0 && tw <= max_t) return tw;
    return std::nullopt;
  };
  WallScene() {
    const Vec3 facing(0, 0, -1);
    stations.push_back(station(0, "C1", 0, {0.0, 0.0, 1.0}, facing, 0.5));     // seen
    stations.push_back(station(1, "C1", 10, {0.0, 0.01, 1.0}, facing, 0.5));   // seen
    stations.push_back(station(2, "C2", 0, {0.2, 0.0, 1.0}, facing, 0.3));     // behind the occluder
    stations.push_back(station(3, "C2", 10, {3.0, 0.0, 1.0}, facing, 0.3));    // out of frame
    stations.push_back(station(4, "C2", 20, {-0.1, 0.0, 1.0}, -facing, 0.1));  // facing away
    stations.push_back(station(5, "C2", 30, {0.0, 0.0, 9.0}, facing, 0.1));    // 18 mm/px: too coarse
  }
};

TEST(StationsInView, OccludedOutOfFrameFacingAwayAndTooCoarse) {
  const WallScene w;
  InViewOptions o;
  o.max_footprint_mm_per_px = 5.0;
  const InViewResult r = stationsInView(w.stations, w.views, pinhole(), o, w.raycast);
  ASSERT_EQ(r.in_view.size(), 6u);
  EXPECT_EQ(r.reason[0], "in-view");
  EXPECT_EQ(r.reason[1], "in-view");
  EXPECT_EQ(r.reason[2], "occluded");
  EXPECT_EQ(r.reason[3], "out-of-frame");
  EXPECT_EQ(r.reason[4], "facing-away");
  EXPECT_EQ(r.reason[5], "too-coarse");
  EXPECT_EQ(r.stations_in_view, 2u);
  EXPECT_EQ(r.views[0], 1);
  EXPECT_EQ(r.views[2], 0);
  // Without a ray-caster the occluded one counts as seen.
  const InViewResult free = stationsInView(w.stations, w.views, pinhole(), o);
  EXPECT_TRUE(free.in_view[2]);
  EXPECT_EQ(free.stations_in_view, 3u);
}

TEST(StationsInView, OblongFootprintIsTakenAcrossTheCrack) {
  // A wall tilted 60 deg about the y axis, 1 m away, f = 500 px: a pixel covers 2 mm along y and
  // 4 mm (2 / cos 60) along the tilt. A crack along y is measured across the tilt, one along it
  // across y.
  const double a = 60 * M_PI / 180;
  const Vec3 n(-std::sin(a), 0, -std::cos(a));
  std::vector<GtStation> along_y = {station(0, "C1", 0, {0, -0.005, 1}, n, 1), station(1, "C1", 10, {0, 0.005, 1}, n, 1)};
  const Vec3 tx(std::cos(a), 0, -std::sin(a));  // in the tilted plane, along x
  std::vector<GtStation> along_x = {station(0, "C1", 0, Vec3(0, 0, 1) - 0.005 * tx, n, 1),
                                    station(1, "C1", 10, Vec3(0, 0, 1) + 0.005 * tx, n, 1)};
  InViewOptions o;
  o.max_footprint_mm_per_px = 3.0;
  const CameraModel cam = pinhole();
  // Crack along y: measured across x, which is foreshortened: 4 mm/px > 3.
  EXPECT_EQ(stationsInView(along_y, {Pose::Identity()}, cam, o).reason[0], "too-coarse");
  // Crack along x: measured across y, 2 mm/px.
  EXPECT_EQ(stationsInView(along_x, {Pose::Identity()}, cam, o).reason[0], "in-view");
}

TEST(StationsInView, RejectsBadOptionsAndCameraWithoutSize) {
  InViewOptions o;
  o.max_incidence_deg = 0;
  EXPECT_THROW(stationsInView({}, {}, pinhole(), o), std::invalid_argument);
  EXPECT_THROW(stationsInView({}, {}, CameraModel{}, InViewOptions{}), std::invalid_argument);
  const InViewResult none = stationsInView({station(0, "C1", 0, {0, 0, 1}, {0, 0, -1}, 1)}, {}, pinhole());
  EXPECT_EQ(none.reason[0], "no-views");
}

TEST(Evaluate, ShareMeasuredCountsInViewStationsAndKeepsAllStationsFigure) {
  const WallScene w;
  GroundTruth gt;
  gt.stations = w.stations;
  GtCrack c1, c2;
  c1.name = "C1";
  c1.polyline = {{0, 0, 1}, {0, 0.01, 1}};
  c1.width_mm = {0.5, 0.5};
  c2.id = 1;
  c2.name = "C2";
  c2.polyline = {{0.2, 0, 1}, {3.0, 0, 1}};
  c2.width_mm = {0.3, 0.1};
  gt.cracks = {c1, c2};
  // The inventory measured the first station only (0.55 mm for 0.5), and one station off every crack.
  CrackInventory inv;
  Crack c;
  c.id = 7;
  Station s;
  s.id = 0;
  s.crack_id = 7;
  s.p_world = Vec3(0, 0.001, 1);
  s.width_mm = s.width_mask_mm = s.width_profile_mm = 0.55;
  c.stations.push_back(s);
  s.id = 1;
  s.p_world = Vec3(-0.5, 0.3, 1);
  c.stations.push_back(s);
  inv.cracks.push_back(c);
  EvaluationOptions eo;
  InViewOptions io;
  io.max_footprint_mm_per_px = 5.0;
  eo.in_view = stationsInView(w.stations, w.views, pinhole(), io, w.raycast).in_view;
  const EvaluationResult r = evaluateInventory(inv, gt, eo);
  EXPECT_EQ(r.reference_stations, 6u);
  EXPECT_EQ(r.reference_in_view, 2u);
  EXPECT_EQ(r.measured, 1u);
  EXPECT_DOUBLE_EQ(r.share_measured, 0.5);
  EXPECT_DOUBLE_EQ(r.share_measured_all, 1.0 / 6);
  EXPECT_NEAR(r.mean_abs_error_mm, 0.05, 1e-9);
  EXPECT_EQ(r.stations_off_crack, 1u);
  // Width classes: < 0.2 (stations 4, 5), 0.2-0.5 (2, 3), 0.5-1 (0, 1), >= 1.
  ASSERT_EQ(r.width_classes.size(), 4u);
  EXPECT_EQ(r.width_classes[0].reference, 2u);
  EXPECT_EQ(r.width_classes[0].in_view, 0u);
  EXPECT_EQ(r.width_classes[2].in_view, 2u);
  EXPECT_EQ(r.width_classes[2].measured_in_view, 1u);
  EXPECT_DOUBLE_EQ(r.width_classes[2].share_measured, 0.5);
  ASSERT_EQ(r.cracks.size(), 2u);
  EXPECT_TRUE(r.cracks[0].found);
  EXPECT_DOUBLE_EQ(r.cracks[0].max_width_mm, 0.5);
  EXPECT_FALSE(r.cracks[1].found);
  EXPECT_EQ(r.cracks[1].in_view, 0u);
  // A flag list of the wrong size is refused.
  eo.in_view.pop_back();
  EXPECT_THROW(evaluateInventory(inv, gt, eo), std::invalid_argument);
  // Without in-view information every station counts: both shares agree.
  const EvaluationResult all = evaluateInventory(inv, gt);
  EXPECT_DOUBLE_EQ(all.share_measured, all.share_measured_all);
}

TEST(Evaluate, HeadlineJson) {
  EvaluationResult r;
  r.reference_stations = 7;
  r.measured = 5;
  r.mean_abs_error_mm = 0.04;
  const nlohmann::json j = evaluationHeadlineJson(r);
  EXPECT_EQ(j["reference_stations"].get<std::size_t>(), 7u);
  EXPECT_EQ(j["measured"].get<std::size_t>(), 5u);
  EXPECT_DOUBLE_EQ(j["mean_abs_error_mm"].get<double>(), 0.04);
  EXPECT_EQ(j.size(), 17u);
}

}  // namespace
}  // namespace crackscan::measure
