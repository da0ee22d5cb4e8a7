#include "lio/sim_scenes.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "sim/motion.h"
#include "sim/render.h"
#include "sim/scene.h"

namespace crackscan::lio::simcases {
namespace {

const char* kMaterials = R"(
materials:
  - {name: concrete, type: concrete, albedo: [0.56, 0.55, 0.52], lidar_reflectivity: 0.35}
  - {name: asphalt, type: concrete, albedo: [0.16, 0.16, 0.17], lidar_reflectivity: 0.12, concrete: false}
  - {name: steel, type: plain, albedo: [0.35, 0.36, 0.38], lidar_reflectivity: 0.5, concrete: false}
)";

std::string trajectoryYaml(const std::string& center, double rx, double ry, double height, double amp,
                           const std::string& look_at, double duration_s, double static_s, double loops) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "trajectory: {center: %s, radius_x: %.3f, radius_y: %.3f, height: %.3f, height_amplitude: %.3f,"
                " duration_s: %.3f, static_start_s: %.3f, loops: %.4f, look_at: %s}\n",
                center.c_str(), rx, ry, height, amp, duration_s, static_s, loops, look_at.c_str());
  return buf;
}

// A horizontal cylinder (axis along x, r 2.5 m) with a floor at z = 0, 1 m above its bottom.
const char* kTunnelLining =
    "  - {name: lining, type: cylinder, center: [0, 0, 1.5], rotation_deg: [0, 90, 0], radius: 2.5, height: 80.0, material: concrete, object: true}\n"
    "  - {name: floor, type: plane, center: [0, 0, 0], material: asphalt}\n";

double loopsOr(double loops, double fallback) { return loops > 0 ? loops : fallback; }

// The issue's pier: one loop takes about 40 s (9.9 deg/s, 0.15 m/s at 0.9 m radius); a shorter
// clip keeps the same speed (loops scaled with the moving time).
double pierLoops(double duration_s, double static_s) { return std::max(0.05, (duration_s - static_s) / 38.0); }

}  // namespace

std::vector<std::string> sceneNames() { return {"pier", "column", "wall", "tunnel", "tunnel-close", "tunnel-side", "yard"}; }

std::string sceneYaml(const std::string& name, double duration_s, double static_s, double loops) {
  std::string y = "name: lio-" + name + "\n" + kMaterials + "primitives:\n";
  if (name == "pier" || name == "column") {
    y += "  - {name: pier, type: cylinder, center: [0, 0, 2.0], radius: 0.3, height: 4.0, material: concrete, object: true}\n"
         "  - {name: ground, type: plane, center: [0, 0, 0], material: asphalt}\n";
    if (name == "pier")
      y += "  - {name: deck, type: box, center: [0, 0, 4.3], size: [30.0, 8.0, 0.6], material: concrete}\n"
           "  - {name: post-a, type: cylinder, center: [2.6, 1.2, 1.0], radius: 0.08, height: 2.0, material: steel}\n"
           "  - {name: post-b, type: cylinder, center: [-2.2, 3.1, 1.0], radius: 0.08, height: 2.0, material: steel}\n"
           "  - {name: post-c, type: cylinder, center: [0.8, -4.4, 1.0], radius: 0.08, height: 2.0, material: steel}\n"
           "  - {name: post-d, type: cylinder, center: [-3.9, -1.5, 1.0], radius: 0.08, height: 2.0, material: steel}\n";
    y += trajectoryYaml("[0, 0, 0]", 0.9, 0.9, 0.9, 0.15, "[0, 0, 0.9]", duration_s, static_s,
                        loopsOr(loops, pierLoops(duration_s, static_s)));
  } else if (name == "wall") {
    y += "  - {name: wall, type: box, center: [0, 2.1, 1.5], size: [40.0, 0.2, 3.0], material: concrete, object: true}\n"
         "  - {name: ground, type: plane, center: [0, 0, 0], material: asphalt}\n";
    y += trajectoryYaml("[0, 1.2, 0]", 1.0, 0.2, 0.9, 0.1, "[0, 2.0, 1.0]", duration_s, static_s,
                        loopsOr(loops, std::max(0.05, (duration_s - static_s) / 30.0)));
  } else if (name == "tunnel") {
    // Axis along x (local z rotated by 90 deg about y); the floor at z = 0 cuts the circle 1 m
    // above its bottom. The caps are 40 m away, beyond the odometry's range.
    y += kTunnelLining;
    y += trajectoryYaml("[0, 0.8, 0]", 1.5, 0.3, 1.2, 0.1, "[0, -2.3, 1.6]", duration_s, static_s,
                        loopsOr(loops, std::max(0.05, (duration_s - static_s) / 40.0)));
  } else if (name == "tunnel-close" || name == "tunnel-side") {
    // The same lining, walked along its side wall: "tunnel-close" with the camera 0.35 m from it,
    // looking into the LiDAR's blind zone (0.5 m), which it has never mapped from farther away;
    // "tunnel-side" 0.9 m from it and twice as fast (0.2 m/s on average).
    y += kTunnelLining;
    const bool close = name == "tunnel-close";
    const double move_s = std::max(1.0, duration_s - static_s);
    const double half = (close ? 0.05 : 0.1) * move_s, wall_y = close ? -2.15 : -1.6;
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "trajectory:\n  static_start_s: %.3f\n  duration_s: %.3f\n  waypoints:\n"
                  "    - {time_s: 0, position: [%.3f, %.3f, 1.45], look_at: [%.3f, -3.0, 1.45]}\n"
                  "    - {time_s: %.3f, position: [%.3f, %.3f, 1.5], look_at: [%.3f, -3.0, 1.5]}\n",
                  static_s, duration_s, -half, wall_y, -half, move_s, half, wall_y, half);
    y += buf;
  } else if (name == "yard") {
    y += "  - {name: post, type: cylinder, center: [0, 0, 1.0], radius: 0.1, height: 2.0, material: concrete, object: true}\n"
         "  - {name: ground, type: plane, center: [0, 0, 0], material: asphalt}\n"
         "  - {name: block-a, type: box, center: [2.5, 1.0, 0.5], size: [1.0, 0.6, 1.0], material: concrete, rotation_deg: [0, 0, 20]}\n"
         "  - {name: block-b, type: box, center: [-1.5, 2.8, 0.75], size: [2.0, 0.4, 1.5], material: concrete}\n"
         "  - {name: block-c, type: box, center: [-2.4, -2.0, 0.4], size: [0.8, 0.8, 0.8], material: concrete, rotation_deg: [0, 0, -35]}\n"
         "  - {name: wall, type: box, center: [1.0, -4.5, 1.5], size: [8.0, 0.3, 3.0], material: concrete}\n"
         "  - {name: pole, type: cylinder, center: [3.5, -1.8, 1.5], radius: 0.15, height: 3.0, material: steel}\n";
    y += trajectoryYaml("[0, 0, 0]", 0.7, 0.7, 0.9, 0.1, "[0, 0, 0.9]", duration_s, static_s,
                        loopsOr(loops, std::max(0.05, (duration_s - static_s) / 20.0)));
  } else {
    throw std::invalid_argument("simcases::sceneYaml: unknown scene '" + name + "'");
  }
  return y;
}

SimCase makeCase(const std::string& scene, double duration_s, double static_s, double loops) {
  SimCase c;
  c.name = scene;
  c.duration_s = duration_s;
  if (scene == "walkway") {  // the preset as it is (120 s loop); the first duration_s are simulated
    c.spec = std::make_shared<sim::SceneSpec>(sim::presetScene("walkway-slab"));
    return c;
  }
  c.spec = std::make_shared<sim::SceneSpec>(
      sim::parseSceneSpec(sceneYaml(scene, duration_s, static_s, loops), "lio-" + scene + ".yaml"));
  return c;
}

SimCaseResult runCase(const SimCase& c, const LioOptions& options) {
  if (!c.spec) throw std::invalid_argument("simcases::runCase: case '" + c.name + "' has no scene");
  const sim::Scene scene(c.spec);
  const sim::RigSpec& rig = c.spec->rig;
  const sim::BodyTrajectory traj(c.spec->trajectory, 3, rig.calibration.T_imu_camera());
  const TimeNs t0 = 1'700'000'000LL * kNsPerSecond;
  std::mt19937_64 rng(c.seed);
  sim::ImuSimOptions io;
  io.t_end_s = c.duration_s;
  const std::vector<ImuSample> imu = sim::simulateImu(traj, rig, t0, rng, io);
  const Pose& T_il = rig.calibration.T_imu_lidar;

  LidarInertialOdometry lio(options, T_il);
  for (const auto& s : imu) lio.addImu(s);
  // Images as the simulator writes them: at (i + 0.5) / rate on the IMU clock, stamped on the
  // camera clock.
  std::unique_ptr<sim::Renderer> renderer;
  const CameraModel cam = rig.calibration.camera.scaled(c.image_scale);
  if (c.camera_rate_hz > 0) {
    renderer = std::make_unique<sim::Renderer>(scene, cam, rig, c.spec->light);
    lio.setCamera(cam, rig.calibration.T_imu_camera(), rig.calibration.camera_time_offset);
  }
  int next_image = 0;
  SimCaseResult r;
  std::vector<StampedPose> est;
  const double period = 1.0 / rig.lidar_rate_hz;
  for (int k = 0; (k + 1) * period <= c.duration_s + 1e-9; ++k) {
    while (renderer && (next_image + 0.5) / c.camera_rate_hz < (k + 1) * period + 1e-9) {
      const double t = (next_image + 0.5) / c.camera_rate_hz;
      ImageFrame f;
      f.stamp = t0 + fromSeconds(t - rig.calibration.camera_time_offset);
      f.image = renderer->render({traj.T_world_camera(t)}, 300000 + static_cast<std::uint64_t>(next_image)).bgr;
      lio.addImage(f);
      ++r.images;
      ++next_image;
    }
    LidarScan scan = sim::simulateLidarSweep(scene, traj, rig, k * period, t0, rng);
    if (std::find(c.drop_sweeps.begin(), c.drop_sweeps.end(), k) != c.drop_sweeps.end()) continue;
    if (k == c.dominant_plane_sweep) {
      // Ground points by the true pose; the others thinned so they make up 1 - fraction.
      std::vector<LidarPoint> ground, other;
      for (const auto& p : scan.points) {
        const Pose T = traj.T_world_imu(k * period + p.time_offset) * T_il;
        const Vec3 pw = T * Vec3(p.x, p.y, p.z);
        (std::abs(pw.z()) < 0.03 ? ground : other).push_back(p);
      }
      const double want = ground.size() * (1.0 - c.dominant_fraction) / c.dominant_fraction;
      const double stride = other.empty() ? 1.0 : std::max(1.0, other.size() / std::max(1.0, want));
      std::vector<LidarPoint> kept = ground;
      for (double i = 0; i < static_cast<double>(other.size()); i += stride)
        kept.push_back(other[static_cast<std::size_t>(i)]);
      std::sort(kept.begin(), kept.end(),
                [](const LidarPoint& a, const LidarPoint& b) { return a.time_offset < b.time_offset; });
      scan.points = std::move(kept);
    }
    scan.stamp += fromSeconds(c.lidar_clock_offset_s);
    ScanOutput out = lio.processScan(scan, static_cast<std::size_t>(k));
    r.res.scans.push_back(out.stats);
    if (out.has_pose && (est.empty() || out.T_world_imu.t > est.back().t)) est.push_back(out.T_world_imu);
  }
  r.res.lidar_trajectory = Trajectory(est);
  r.res.report = lio.report();
  if (options.smooth && !lio.steps().empty()) applySmoothing(lio.steps(), lio.timeOrigin(), r.res);
  est = r.res.lidar_trajectory.poses();
  addRunWarnings(r.res.report);

  // Truth in the estimator's world (the first IMU frame).
  const Pose T0 = traj.T_world_imu(0.0), T0_inv = T0.inverse();
  std::vector<StampedPose> gt;
  for (int i = 0; i <= static_cast<int>(c.duration_s * 200); ++i) {
    const double t = i / 200.0;
    gt.push_back({t0 + fromSeconds(t), T0_inv * traj.T_world_imu(t)});
  }
  const Trajectory gt_traj(std::move(gt));
  if (est.size() >= 2) r.eval = evaluateTrajectory(r.res.lidar_trajectory, gt_traj, {true, 0.5});
  const double t_static = c.spec->trajectory.static_start_s;
  Vec3 prev_e = Vec3::Zero();
  for (std::size_t i = 0; i < est.size(); ++i) {
    const double t = toSeconds(est[i].t - t0);
    if (t < 0 || t > c.duration_s) continue;
    const Pose G = gt_traj.at(est[i].t);
    const Vec3 e = est[i].T.translation() - G.translation();
    r.t_s.push_back(t);
    r.err_m.push_back(e.norm());
    r.rot_err_deg.push_back(logSO3(G.linear().transpose() * est[i].T.linear()).norm() * 180.0 / M_PI);
    if (e.norm() > r.max_err_m) {
      r.max_err_m = e.norm();
      r.max_err_t_s = t;
    }
    if (t <= t_static) r.static_max_err_m = std::max(r.static_max_err_m, e.norm());
    if (i > 0 && (e - prev_e).norm() > r.max_jump_m) {
      r.max_jump_m = (e - prev_e).norm();
      r.max_jump_t_s = t;
    }
    prev_e = e;
  }
  // Ghosts: map points away from every true surface.
  const std::vector<Vec3> pts = lio.map().points();
  r.map_points = pts.size();
  std::size_t far = 0, n = 0;
  for (std::size_t i = 0; i < pts.size(); i += 7, ++n) {
    const Vec3 p = T0 * pts[i];
    double best = 1e9;
    for (int k = 0; k < static_cast<int>(c.spec->primitives.size()); ++k)
      best = std::min(best, (scene.closestSurfacePoint(k, p) - p).norm());
    if (best > 0.03) ++far;
  }
  r.map_ghost_fraction = n ? static_cast<double>(far) / static_cast<double>(n) : 0.0;
  return r;
}

std::string summary(const SimCaseResult& r) {
  std::size_t deg = 0, susp = 0, lost = 0, noupd = 0;
  for (const auto& s : r.res.scans) {
    deg += s.degenerate;
    noupd += s.status == ScanStatus::kNoUpdate;
    susp += s.quality == ScanQuality::kSuspect;
    lost += s.quality == ScanQuality::kLost;
  }
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "scans %zu: ATE raw %.2f mm / aligned %.2f mm, rot %.3f deg; max err %.1f mm at %.1f s; static max "
                "%.2f mm; max jump %.1f mm at %.1f s; degenerate %zu, suspect %zu, lost %zu, no-update %zu; map %zu "
                "pts, ghosts %.2f %%",
                r.res.scans.size(), 1e3 * r.eval.ate_raw.rmse_m, 1e3 * r.eval.ate_aligned.rmse_m,
                r.eval.ate_raw.rot_rmse_deg, 1e3 * r.max_err_m, r.max_err_t_s, 1e3 * r.static_max_err_m,
                1e3 * r.max_jump_m, r.max_jump_t_s, deg, susp, lost, noupd, r.map_points,
                100.0 * r.map_ghost_fraction);
  return buf;
}

}  // namespace crackscan::lio::simcases
