// Odometry (lio::runRecordingOdometry, as `crackscan odometry`), or the map built with a handed-in
// trajectory (--trajectory): trajectory_imu.tum, trajectory_lidar.tum, map_dense.pcd.
#include "pipeline/stages/odometry.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "core/progress.h"
#include "core/time.h"
#include "io/pcd.h"
#include "io/tum.h"
#include "lio/outputs.h"
#include "lio/recording_odometry.h"
#include "pipeline/stage_context.h"

namespace crackscan::pipeline {
namespace {

/// lio::runRecordingOdometry on --recording with a progress bar `what`; the reader's warnings
/// become the stage's.
lio::RecordingOdometry runOnRecording(StageContext& ctx, const lio::RecordingOdometryOptions& ro, const char* what) {
  spdlog::info("reading {}", ctx.inputs.recording);
  ProgressBar bar(what);
  lio::RecordingOdometry r =
      lio::runRecordingOdometry(ctx.inputs.recording, ctx.calibration.T_imu_lidar, ro, bar.callback());
  bar.finish();
  for (const auto& w : r.read.warnings) ctx.warn(w);
  return r;
}

/// --trajectory: the map places every LiDAR point with the trajectory interpolated at the point's
/// own time (this undistorts the sweep too); the trajectory itself is copied.
void handIn(StageContext& ctx, lio::RecordingOdometryOptions ro) {
  const std::string& file = ctx.inputs.trajectory;
  ro.trajectory = io::readTum(file);
  const Trajectory& traj = ro.trajectory;
  if (traj.size() < 2) throw std::runtime_error(file + ": needs at least 2 poses");
  const lio::RecordingOdometry r = runOnRecording(ctx, ro, "map from trajectory");
  const lio::OdometryResult& res = r.odometry;
  if (res.dense.p_world.empty())
    throw std::runtime_error(file + ": no LiDAR point lies inside the trajectory's time range [" +
                             formatStampSeconds6(traj.startTime()) + ", " + formatStampSeconds6(traj.endTime()) +
                             "] (wrong clock or wrong file?)");
  if (const std::size_t outside = res.report.points_outside_trajectory)
    ctx.warn(fmt::format("{} LiDAR points outside the handed-in trajectory's time range were dropped", outside));
  io::writeTum(ctx.own("trajectory_imu.tum"), traj);
  io::PointCloud map = lio::denseCloud(res);
  map.fields.erase("scan");  // a handed-in map has no filter scans to point at
  map.types.erase("scan");
  io::writePcd(ctx.own("map_dense.pcd"), map);
  io::writeTum(ctx.own("trajectory_lidar.tum"), res.lidar_trajectory);
  ctx.record.status = "handed-in";
  ctx.record.summary = {{"trajectory", file},
                        {"dense_points", map.size()},
                        {"detail", fmt::format("trajectory {} ({} poses), {} map points", file, traj.size(), map.size())}};
}

void run(StageContext& ctx) {
  lio::RecordingOdometryOptions ro;
  ro.lio = ctx.options.odometry;
  ro.imu_acc_in_g = ctx.calibration.imu_acc_in_g;
  if (!ctx.inputs.trajectory.empty()) return handIn(ctx, ro);
  const lio::RecordingOdometry r = runOnRecording(ctx, ro, "odometry");
  const lio::OdometryResult& res = r.odometry;
  for (const auto& w : res.report.warnings) ctx.warn("odometry: " + w);
  if (res.lidar_trajectory.size() < 2)
    throw std::runtime_error("odometry produced " + std::to_string(res.lidar_trajectory.size()) +
                             " poses (initialisation: " + res.report.init.error + ")");
  lio::writeOdometryOutputs(ctx.path(ctx.stage.folder), res, "pcd");
  const auto& rep = res.report;
  ctx.record.summary = {
      {"scans", res.scans.size()},
      {"scans_updated", rep.scans_updated},
      {"scans_degenerate", rep.scans_degenerate},
      {"dense_points", res.dense.p_world.size()},
      {"processing_s", rep.total_time_s},
      {"data_s", rep.data_duration_s},
      {"quality", lio::qualityJson(rep)},
      {"detail", fmt::format("{} scans ({} ill-conditioned, {} suspect, {} lost), {:.1f} ms/scan, {} dense points",
                             res.scans.size(), rep.scans_degenerate, rep.scans_suspect, rep.scans_lost,
                             res.scans.empty() ? 0.0 : 1e3 * rep.total_time_s / res.scans.size(),
                             res.dense.p_world.size())}};
  // A bad stretch must not pass silently: everything downstream is placed with this trajectory.
  if (!ctx.record.summary["quality"]["ok"].get<bool>())
    ctx.warn(fmt::format("odometry: the trajectory is not trustworthy in {} stretch(es) ({} suspect, {} lost scans; "
                         "{}/scans.csv, column quality): crack positions there may be wrong",
                         rep.bad_intervals.size(), rep.scans_suspect, rep.scans_lost, ctx.stage.folder));
}

}  // namespace

StageDef odometryStage() {
  return {"odometry", "01-odometry", {}, {"trajectory_imu.tum", "trajectory_lidar.tum", "map_dense.pcd"}, {},
          {"odometry"}, run, /*reads_recording=*/true};
}

}  // namespace crackscan::pipeline
