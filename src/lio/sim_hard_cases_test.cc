// Hard cases for the odometry on the simulator (lio/sim_scenes.h, the pipeline's close-range
// options): each is either handled (small error against the ground truth) or detected and flagged
// (ScanQuality, RunReport::bad_intervals). Figures: `lio_scene_bench SCENE SECONDS` and
// docs/odometry.md ("Hard cases").
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "lio/sim_scenes.h"

namespace crackscan::lio {
namespace {

using simcases::SimCaseResult;

SimCaseResult run(simcases::SimCase c, const LioOptions& o = closeRangeOptions()) {
  SimCaseResult r = simcases::runCase(c, o);
  std::printf("[%s] %s\n", c.name.c_str(), simcases::summary(r).c_str());
  return r;
}

std::size_t countQuality(const SimCaseResult& r, ScanQuality q) {
  return static_cast<std::size_t>(std::count_if(r.res.scans.begin(), r.res.scans.end(),
                                                [q](const ScanStats& s) { return s.quality == q; }));
}

bool hasWarning(const SimCaseResult& r, const std::string& what) {
  for (const auto& w : r.res.report.warnings)
    if (w.find(what) != std::string::npos) return true;
  return false;
}

// The pier (0.6 m diameter, 0.6 m stand-off, ground, deck, posts), static start and the
// first 6 s of the walk. Old code: 8.7 mm off during the static start (curvature-biased planes,
// and the still rig's repeated rings collapsing the neighbourhoods), 10 % ghost map points.
TEST(SimHardCases, PierCloseCurvedMember) {
  const SimCaseResult r = run(simcases::makeCase("pier", 8.0));
  EXPECT_LT(r.static_max_err_m, 0.004);
  EXPECT_LT(r.eval.ate_raw.rmse_m, 0.006);
  EXPECT_LT(r.max_err_m, 0.010);
  EXPECT_LT(r.max_jump_m, 0.006);
  EXPECT_LT(r.map_ghost_fraction, 0.01);
  EXPECT_EQ(r.res.report.scans_lost, 0u);
  // The init found the 2 s still start (not only init_duration_s); the C2 ramp into motion looks
  // still for a few tenths of a second more.
  EXPECT_GT(r.res.report.init.still_s, 1.7);
  EXPECT_LT(r.res.report.init.still_s, 2.6);
  EXPECT_FALSE(r.res.report.init.moving);
}

// Pier and ground only: rotation about the axis (with the tangential translation) is not seen by
// the LiDAR. Old code: 1.7 m off after 10 s. Now: flagged degenerate, the IMU carries it.
TEST(SimHardCases, ColumnWithGroundIsFlaggedAndHeld) {
  const SimCaseResult r = run(simcases::makeCase("column", 8.0));
  EXPECT_GT(countQuality(r, ScanQuality::kDegenerate), r.res.scans.size() / 2);
  EXPECT_FALSE(r.res.report.bad_intervals.empty());
  EXPECT_LT(r.eval.ate_raw.rmse_m, 0.010);
  EXPECT_LT(r.max_jump_m, 0.006);
  EXPECT_EQ(r.res.report.scans_lost, 0u);
}

// One wall and the ground: the translation along the wall is unobservable; it must be flagged
// (every moving scan) and the IMU drift stay bounded (old code: 0.6 m RMS over 8 s).
TEST(SimHardCases, SingleWallWithGroundIsFlagged) {
  const SimCaseResult r = run(simcases::makeCase("wall", 6.0));
  std::size_t flagged = 0;
  for (const auto& s : r.res.scans)
    if (s.degenerate_dims >= 1 && (s.quality_reasons & kReasonDegenerate)) ++flagged;
  EXPECT_GE(flagged + 2, r.res.scans.size());
  ASSERT_FALSE(r.res.report.bad_intervals.empty());
  EXPECT_NE(qualityReasonsString(r.res.report.bad_intervals.front().reasons).find("degenerate"), std::string::npos);
  EXPECT_TRUE(hasWarning(r, "ill-conditioned"));
  EXPECT_LT(r.max_err_m, 0.10);
}

// The same wall with the camera (2 Hz, 819 px): the camera aid fills the direction along the
// wall (12 s, LiDAR and IMU alone: 98 mm raw ATE smoothed, 212 mm at the end; with the camera 0.5 mm).
TEST(SimHardCases, SingleWallWithGroundIsHeldByTheCamera) {
  simcases::SimCase c = simcases::makeCase("wall", 12.0);
  const SimCaseResult blind = run(c);
  c.camera_rate_hz = 2.0;
  const SimCaseResult r = run(c);
  const VisualAidStats& v = r.res.report.visual;
  std::printf("camera aid: %zu images, %zu matched (%.0f inliers), %zu updates\n", v.images, v.matched_images,
              v.mean_inliers, v.updates);
  EXPECT_GT(blind.eval.ate_raw.rmse_m, 0.05);
  EXPECT_GE(v.updates, 18u);
  EXPECT_LT(r.eval.ate_raw.rmse_m, 0.005);
  EXPECT_LT(r.max_err_m, 0.01);
  // The position stays nearly certain: a few scans between two matched images may pass the sigma
  // limit (flagged uncertain, nothing else), against 90 suspect scans without the camera.
  EXPECT_LE(countQuality(r, ScanQuality::kSuspect), 6u);
  for (const auto& s : r.res.scans)
    if (s.quality == ScanQuality::kSuspect)
      EXPECT_EQ(s.quality_reasons & ~(kReasonDegenerate | kReasonUncertain), 0u) << s.index << " reasons " << s.quality_reasons;
}

// Inside the tunnel lining with the camera: 12 s, 247 mm raw ATE without, 2.4 mm with it.
TEST(SimHardCases, TunnelLiningIsHeldByTheCamera) {
  simcases::SimCase c = simcases::makeCase("tunnel", 12.0);
  c.camera_rate_hz = 2.0;
  const SimCaseResult r = run(c);
  EXPECT_GE(r.res.report.visual.updates, 18u);
  EXPECT_LT(r.eval.ate_raw.rmse_m, 0.005);
  EXPECT_LT(r.max_err_m, 0.01);
}

// Along the tunnel's side wall with the camera 0.35 m from it, after a still start: the image lies
// inside the LiDAR's blind zone, which no scan has mapped, so neither the scan nor the map gives
// its corners a depth; only a surface fitted to the mapped band around the blind spot does.
TEST(SimHardCases, CloseTunnelWallStillStartIsHeldByTheCamera) {
  simcases::SimCase c = simcases::makeCase("tunnel-close", 8.0);
  c.camera_rate_hz = 2.0;
  LioOptions no_surface = closeRangeOptions();
  no_surface.visual_surface_depth = false;
  const SimCaseResult before = run(c, no_surface);
  const SimCaseResult r = run(c);
  const auto& v = r.res.report.visual;
  std::printf("surface depth: %zu images, %zu corners; without it %zu of %zu images anchored, %zu updates\n",
              v.surface_depth_images, v.surface_depth_points, before.res.report.visual.anchored_images,
              before.res.report.visual.images, before.res.report.visual.updates);
  EXPECT_EQ(before.res.report.visual.surface_depth_images, 0u);
  EXPECT_GT(v.surface_depth_images, 0u);
  EXPECT_GT(v.updates, before.res.report.visual.updates);
  EXPECT_LT(r.max_err_m, 0.5 * before.max_err_m);
}

// A moving start in the tunnel with the camera at 1 Hz: the velocity is unknown, the prediction
// of the next image is off by more than Lucas-Kanade reaches, and a few corners that slid onto
// look-alike grain can still agree on a wrong translation. Such a weak set is retried from the
// whole image's shift, and the set with more inliers wins.
TEST(SimHardCases, TunnelMovingStartWithASlowCamera) {
  simcases::SimCase c = simcases::makeCase("tunnel-side", 12.0, 0.0);
  c.camera_rate_hz = 1.0;
  LioOptions failed_only = closeRangeOptions();
  failed_only.visual_weak_inlier_share = 0.0;
  const SimCaseResult before = run(c, failed_only);
  const SimCaseResult r = run(c);
  std::printf("shift retries %zu (only failed sets: %zu); max error %.1f mm (%.1f mm)\n",
              r.res.report.visual.shift_fallbacks, before.res.report.visual.shift_fallbacks, 1e3 * r.max_err_m,
              1e3 * before.max_err_m);
  EXPECT_LT(r.max_err_m, 0.02);
  EXPECT_LT(r.eval.ate_raw.rmse_m, 0.01);
  EXPECT_LT(r.max_err_m, 0.5 * before.max_err_m);
}

// On the pier the LiDAR's weak direction is a rotation about the member's axis, which the gyro
// holds: the camera is not used there and the trajectory is the LiDAR-IMU one.
TEST(SimHardCases, PierRotationalDegeneracyIsLeftToTheGyro) {
  simcases::SimCase c = simcases::makeCase("pier", 6.0);
  const SimCaseResult blind = run(c);
  c.camera_rate_hz = 2.0;
  const SimCaseResult r = run(c);
  EXPECT_GT(r.res.report.visual.images, 10u);
  EXPECT_EQ(r.res.report.visual.updates, 0u);
  ASSERT_EQ(r.err_m.size(), blind.err_m.size());
  for (std::size_t i = 0; i < r.err_m.size(); ++i) EXPECT_EQ(r.err_m[i], blind.err_m[i]) << i;
}

// Inside a tunnel lining (a horizontal cylinder, r 2.5 m, with a floor): the translation along the
// axis is unobservable. The simulator's cylinder raycast returns hits from inside.
TEST(SimHardCases, TunnelLiningIsFlagged) {
  const SimCaseResult r = run(simcases::makeCase("tunnel", 6.0));
  // Degenerate at first; once the IMU has carried the axis too long the position sigma makes
  // the scans suspect (quality_max_position_sigma_m).
  const std::size_t flagged =
      countQuality(r, ScanQuality::kDegenerate) + countQuality(r, ScanQuality::kSuspect);
  EXPECT_GT(flagged, r.res.scans.size() * 9 / 10);
  EXPECT_GT(countQuality(r, ScanQuality::kSuspect), 0u);
  std::size_t uncertain = 0;
  for (const auto& s : r.res.scans) uncertain += (s.quality_reasons & kReasonUncertain) ? 1 : 0;
  EXPECT_GT(uncertain, 0u);
  EXPECT_LT(r.max_err_m, 0.10);
  EXPECT_EQ(r.res.report.scans_lost, 0u);
}

// Motion onset after the static start: no slide at the start of the walk (the issue: 0.3 m between
// 3.5 and 5 s), zero-velocity updates only while still.
TEST(SimHardCases, MotionOnsetAfterStaticStart) {
  const SimCaseResult r = run(simcases::makeCase("pier", 6.0));
  double onset_err = 0;
  for (std::size_t i = 0; i < r.t_s.size(); ++i)
    if (r.t_s[i] > 2.0) onset_err = std::max(onset_err, r.err_m[i]);
  EXPECT_LT(onset_err, 0.008);
  EXPECT_LT(r.max_jump_m, 0.006);
  std::size_t still = 0, still_late = 0;
  for (const auto& s : r.res.scans) {
    still += s.stationary;
    if (s.stationary && toSeconds(s.end_time) - 1.7e9 > 3.0) ++still_late;
  }
  EXPECT_GE(still, 15u);
  EXPECT_EQ(still_late, 0u);
}

// The first second of a walk after the static start accelerates gently (0.1-0.2 m/s^2,
// horizontal): the norm of the specific force hardly changes, and the still test once took it
// for rest, so the ZUPT removed the walk's velocity. In a tunnel nothing else sees the motion
// along the axis, and that lost velocity became metres of drift on the family's tunnels.
TEST(SimHardCases, SlowOnsetIsNotTakenForRest) {
  for (const char* scene : {"tunnel", "pier"}) {
    const SimCaseResult r = run(simcases::makeCase(scene, 6.0));
    std::size_t still = 0, still_moving = 0;
    for (const auto& s : r.res.scans) {
      still += s.stationary;
      if (s.stationary && toSeconds(s.end_time) - 1.7e9 > 2.2) ++still_moving;
    }
    EXPECT_GE(still, 15u) << scene;
    EXPECT_EQ(still_moving, 0u) << scene;
    // The tunnel's axis is IMU-only here: 76 mm largest error with the onset's velocity lost, 57 mm kept.
    if (std::string(scene) == "tunnel") EXPECT_LT(r.max_err_m, 0.065);
  }
}

// The first decimetre of the walk only refines the map (LioOptions::map_onset_motion_m): no
// new voxels until the rig has moved away from where it stood.
TEST(SimHardCases, MapWaitsForTheFirstDecimetreOfTheWalk) {
  const SimCaseResult r = run(simcases::makeCase("wall", 6.0));
  const auto& scans = r.res.scans;
  std::size_t last_still = 0;
  for (std::size_t i = 0; i < scans.size(); ++i)
    if (scans[i].stationary) last_still = i;
  ASSERT_GT(last_still, 0u);
  const Vec3 p_still = r.res.lidar_trajectory.at(scans[last_still].end_time).translation();
  std::size_t waited = 0, first_insert = 0;
  for (std::size_t i = last_still + 1; i < scans.size() && first_insert == 0; ++i) {
    if (scans[i].map_inserted) first_insert = i;
    else ++waited;
    if (!scans[i].map_inserted) EXPECT_EQ(scans[i].map_points, scans[last_still].map_points) << i;
  }
  ASSERT_GT(first_insert, 0u);
  EXPECT_GE(waited, 2u);
  const Pose T_still = r.res.lidar_trajectory.at(scans[last_still].end_time);
  const Pose T_first = r.res.lidar_trajectory.at(scans[first_insert].end_time);
  const double moved = (T_first.translation() - T_still.translation()).norm();
  const double turned_deg = logSO3(T_first.rotation() * T_still.rotation().transpose()).norm() * 180.0 / M_PI;
  // IMU poses; the gate measures the LiDAR's (a few cm of lever arm)
  EXPECT_TRUE(moved > 0.09 || turned_deg > 1.8) << moved << " m, " << turned_deg << " deg";
  EXPECT_LT(moved, 0.2);
}

// 45 deg/s about the vertical at 0.55 m/s (0.7 m radius, 0.56 loop in 6 s).
simcases::SimCase fastTurn() {
  simcases::SimCase c = simcases::makeCase("yard", 8.0, 2.0, 0.5625);
  c.name = "yard, 45 deg/s";
  return c;
}

TEST(SimHardCases, FastTurn45DegPerSecond) {
  const SimCaseResult r = run(fastTurn());
  EXPECT_LT(r.eval.ate_raw.rmse_m, 0.010);
  EXPECT_LT(r.max_jump_m, 0.010);
  EXPECT_EQ(r.res.report.scans_lost + r.res.report.scans_suspect, 0u);
}

// LiDAR clock 5 ms late against the IMU, during the fast turn: handled without the offset known
// (the poses are stamped 5 ms late: 2.8 mm at 0.55 m/s), and removed by lidar_time_offset_s.
TEST(SimHardCases, LidarImuTimeOffset5ms) {
  simcases::SimCase c = fastTurn();
  c.lidar_clock_offset_s = 0.005;
  c.name = "yard, 45 deg/s, LiDAR +5 ms";
  const SimCaseResult r = run(c);
  EXPECT_LT(r.eval.ate_raw.rmse_m, 0.015);
  EXPECT_EQ(r.res.report.scans_lost, 0u);
  LioOptions o = closeRangeOptions();
  o.lidar_time_offset_s = 0.005;
  c.name = "yard, 45 deg/s, LiDAR +5 ms, offset known";
  c.lidar_clock_offset_s = 0.005;
  const SimCaseResult k = run(c, o);
  // The estimate is in the IMU clock again; compare with the truth 5 ms earlier than the stamps:
  // same error level as without an offset.
  EXPECT_LT(k.eval.ate_raw.rmse_m, 0.010);
}

// Three sweeps lost in the middle of the walk (0.3 s of IMU only).
TEST(SimHardCases, ThreeDroppedSweeps) {
  simcases::SimCase c = simcases::makeCase("pier", 7.0);
  c.drop_sweeps = {40, 41, 42};
  c.name = "pier, sweeps 40-42 dropped";
  const SimCaseResult r = run(c);
  EXPECT_EQ(r.res.scans.size(), 67u);
  EXPECT_LT(r.eval.ate_raw.rmse_m, 0.008);
  EXPECT_LT(r.max_jump_m, 0.008);
  EXPECT_EQ(r.res.report.scans_lost, 0u);
}

// A sweep where 95 % of the raw points hit the ground, in the yard (well conditioned otherwise).
// After the 5 cm downsampling the other surfaces keep enough points that the update stays well
// conditioned (the weakest normalised eigenvalue drops but stays above degeneracy_min_eig):
// handled, no jump. (The old code gave 16 mm raw ATE on this clip without the special sweep.)
TEST(SimHardCases, SweepWith95PercentOnOnePlane) {
  simcases::SimCase c = simcases::makeCase("yard", 6.0);
  c.dominant_plane_sweep = 40;
  c.name = "yard, sweep 40 95 % ground";
  const SimCaseResult r = run(c);
  const auto it = std::find_if(r.res.scans.begin(), r.res.scans.end(),
                               [](const ScanStats& s) { return s.index == 40; });
  ASSERT_NE(it, r.res.scans.end());
  EXPECT_EQ(it->status, ScanStatus::kUpdated);
  EXPECT_NE(it->quality, ScanQuality::kLost);
  EXPECT_LT(r.eval.ate_raw.rmse_m, 0.006);
  EXPECT_LT(r.max_jump_m, 0.006);
  EXPECT_LT(r.map_ghost_fraction, 0.01);
}

// No static start: the fallback initialises from a short window with wide priors and says so.
TEST(SimHardCases, MovingStartFallsBackWithWarning) {
  simcases::SimCase c = simcases::makeCase("yard", 4.0, 0.0, 0.2);
  c.name = "yard, no static start";
  const SimCaseResult r = run(c);
  EXPECT_TRUE(r.res.report.init.moving);
  EXPECT_TRUE(hasWarning(r, "does not look static"));
  EXPECT_GE(r.res.lidar_trajectory.size(), 30u);
  EXPECT_LT(r.eval.ate_raw.rmse_m, 0.05);
}

}  // namespace
}  // namespace crackscan::lio

namespace crackscan::lio {
namespace {

// A walk that starts moving inside the tunnel lining, with the camera: nothing but the camera
// sees the motion along the axis. Its depth comes from the recent scans while the map still waits
// for the walk (map_onset_motion_m), and the backward pass (LioOptions::smooth) carries the
// camera's first corrections back to the first poses instead of leaving a jump.
TEST(SimHardCases, TunnelMovingStartHasNoJump) {
  simcases::SimCase c = simcases::makeCase("tunnel", 8.0, 0.0);
  c.name = "tunnel, moving start, camera";
  c.camera_rate_hz = 2.0;
  LioOptions causal = closeRangeOptions();
  causal.smooth = false;
  const SimCaseResult filter = run(c, causal);
  const SimCaseResult r = run(c);
  EXPECT_TRUE(r.res.report.smoothed);
  EXPECT_FALSE(filter.res.report.smoothed);
  EXPECT_GT(r.res.report.visual.updates, 10u);
  // The filter alone: 3.0 mm when the camera's first corrections land; smoothed 0.8 mm.
  EXPECT_LT(r.max_jump_m, 0.002);
  EXPECT_LE(r.max_jump_m, filter.max_jump_m);
  EXPECT_LT(r.eval.ate_raw.rmse_m, 0.01);
  EXPECT_LE(r.eval.ate_raw.rmse_m, filter.eval.ate_raw.rmse_m);
}

}  // namespace
}  // namespace crackscan::lio
