// Projection consistency: station projections against the true crack centre line.
#include "fusion/projection_check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace crackscan::fusion {
namespace {

CameraModel camera() {
  CameraModel c;
  c.width = 800;
  c.height = 600;
  c.fx = c.fy = 1000;
  c.cx = 400;
  c.cy = 300;
  c.dist = {-0.1, 0.02, 0.001, -0.001, 0.0};
  return c;
}

// A crack along x on the plane z = 0; a camera 0.5 m above looking down (-z).
struct CrackRig {
  GtCrack crack;
  std::vector<Station> stations;
  Pose T_down;
};

CrackRig makeRig() {
  CrackRig s;
  s.crack.id = 3;
  for (int i = -50; i <= 50; ++i) {
    s.crack.points.emplace_back(0.001 * i, 0.0, 0.0);
    s.crack.normals.emplace_back(0, 0, 1);
    s.crack.width_mm.push_back(1.0);
  }
  for (int k = -4; k <= 4; ++k) {
    Station st;
    st.id = k + 4;
    st.crack_id = 3;
    st.p_world = Vec3(0.01 * k, 0, 0);
    st.n_world = Vec3::UnitZ();
    s.stations.push_back(st);
  }
  Mat3 R;  // camera x = world x, camera y = -world y, camera z = -world z
  R << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  s.T_down = makePose(R, Vec3(0.003, 0.002, 0.5));
  return s;
}

TEST(ProjectionCheck, TruePoseGivesZeroAndAnOffsetAcrossTheCrackIsMeasured) {
  const CrackRig s = makeRig();
  const CameraModel cam = camera();
  ProjectionCheckOptions o;
  // Same pose: every station lies on the line.
  auto obs = checkProjections(s.stations, {s.crack}, {{"v", s.T_down, s.T_down}}, cam, o);
  ASSERT_EQ(obs.size(), s.stations.size());
  for (const auto& ob : obs) {
    EXPECT_LT(ob.line_px, 1e-6);
    EXPECT_LT(ob.point_px, 1e-6);
  }
  // Estimated camera 0.5 mm off across the crack (world y): ~ f * 0.5 mm / 0.5 m = 1 px; along the
  // crack (world x) the station slides along its own line, so the line distance stays ~0.
  Pose across = s.T_down, along = s.T_down;
  across.translation().y() += 0.0005;
  along.translation().x() += 0.002;
  obs = checkProjections(s.stations, {s.crack}, {{"across", across, s.T_down}, {"along", along, s.T_down}}, cam, o);
  ASSERT_EQ(obs.size(), 2 * s.stations.size());
  for (const auto& ob : obs) {
    if (ob.view == 0) {
      EXPECT_NEAR(ob.line_px, 1.0, 0.12) << ob.station;  // distortion changes the local scale slightly
    } else {
      EXPECT_LT(ob.line_px, 0.05) << ob.station;
      EXPECT_NEAR(ob.point_px, 4.0, 0.5) << ob.station;
    }
  }
}

TEST(ProjectionCheck, BackFacesOutsideAndOccludedStationsAreNotCounted) {
  const CrackRig s = makeRig();
  const CameraModel cam = camera();
  ProjectionCheckOptions o;
  Pose below = s.T_down;
  below.translation().z() = -0.5;  // behind the surface (and looking away)
  EXPECT_TRUE(checkProjections(s.stations, {s.crack}, {{"b", below, below}}, cam, o).empty());
  Pose far_side = s.T_down;
  far_side.translation().x() = 2.0;  // stations outside the image
  EXPECT_TRUE(checkProjections(s.stations, {s.crack}, {{"f", far_side, far_side}}, cam, o).empty());
  const auto vis = [](const Station& st, const Pose&) { return st.id % 2 == 0; };
  EXPECT_EQ(checkProjections(s.stations, {s.crack}, {{"v", s.T_down, s.T_down}}, cam, o, vis).size(), 5u);
  Station orphan = s.stations[0];
  orphan.crack_id = 99;
  const std::vector<Station> orphans{orphan};
  const std::vector<GtCrack> cracks{s.crack};
  EXPECT_THROW(checkProjections(orphans, cracks, std::vector<CheckView>{}, cam, o), std::invalid_argument);
}

TEST(ProjectionCheck, PolylineDistanceAndStationsCsv) {
  EXPECT_DOUBLE_EQ(distanceToPolyline(Vec2(1, 1), {Vec2(0, 0), Vec2(2, 0)}), 1.0);
  EXPECT_DOUBLE_EQ(distanceToPolyline(Vec2(3, 0), {Vec2(0, 0), Vec2(2, 0)}), 1.0);
  const auto path = (std::filesystem::temp_directory_path() / "stations_test.csv").string();
  {
    std::ofstream f(path);
    f << "id,crack_id,crack,s_mm,x,y,z,nx,ny,nz,width_mm,depth_mm\n0,1,C2,0.000,-0.12,-0.15,0.6,0,0,1,0.3,5\n";
  }
  const auto st = readStations(path);
  ASSERT_EQ(st.size(), 1u);
  EXPECT_EQ(st[0].crack, "C2");
  EXPECT_DOUBLE_EQ(st[0].p_world.y(), -0.15);
  {
    std::ofstream f(path);
    f << "id,crack_id,crack,s_mm,x,y,z,nx,ny,nz,width_mm,depth_mm\n0,1,C2,0.000,abc,-0.15,0.6,0,0,1,0.3,5\n";
  }
  EXPECT_THROW(readStations(path), std::runtime_error);
}

TEST(ProjectionCheck, SummaryAndFusedKeyframes) {
  const DistanceSummary none = summarizeDistances({});
  EXPECT_EQ(none.n, 0u);
  EXPECT_EQ(toJson(none), nlohmann::json({{"n", 0}}));
  std::vector<double> v;
  for (int i = 20; i >= 1; --i) v.push_back(0.1 * i);
  const DistanceSummary d = summarizeDistances(v);
  EXPECT_EQ(d.n, 20u);
  EXPECT_DOUBLE_EQ(d.median, 1.1);  // sorted[10]
  EXPECT_DOUBLE_EQ(d.p95, 2.0);     // sorted[min(19, 19)]
  EXPECT_DOUBLE_EQ(d.max, 2.0);
  std::vector<StationObservation> obs{{1, 0, 0.5, 0.7, 0.5}, {1, 1, 1.5, 1.0, 0.5}, {2, 0, 1.0, 0.2, 0.5}};
  const ProjectionSummary s = summarizeProjections(obs);
  EXPECT_EQ(s.stations_seen, 2u);
  EXPECT_DOUBLE_EQ(s.within_1px_fraction, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(s.line_px.max, 1.5);
  EXPECT_DOUBLE_EQ(s.point_px.median, 0.7);

  const auto p = std::filesystem::temp_directory_path() / "crackscan_images_test.json";
  std::ofstream(p) << R"({"images": [
    {"stamp": "1.000000", "status": "fused", "T_world_camera": {"t": [1, 2, 3], "q_xyzw": [0, 0, 0, 1]}},
    {"stamp": "1.500000", "status": "skipped"},
    {"stamp": "9.000000", "status": "fused", "T_world_camera": {"t": [0, 0, 0], "q_xyzw": [0, 0, 0, 1]}}]})";
  const Trajectory truth({{kNsPerSecond / 2, Pose::Identity()}, {2 * kNsPerSecond, Pose::Identity()}});
  const Pose T_gt_est = makePose(Quat::Identity(), Vec3(0, 0, 1));
  const FusedKeyframes kf = readFusedKeyframes(p.string(), truth, T_gt_est);
  ASSERT_EQ(kf.views.size(), 1u);
  EXPECT_EQ(kf.without_truth, 1u);  // 9 s lies outside the true trajectory
  EXPECT_EQ(kf.views[0].name, "1.000000");
  EXPECT_NEAR((kf.views[0].T_world_camera_est.translation() - Vec3(1, 2, 4)).norm(), 0.0, 1e-12);
  std::ofstream(p) << "not json";
  EXPECT_THROW(readFusedKeyframes(p.string(), truth, T_gt_est), std::runtime_error);
  std::filesystem::remove(p);
}

}  // namespace
}  // namespace crackscan::fusion
