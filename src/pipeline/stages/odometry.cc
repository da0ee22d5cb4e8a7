// Odometry (lio::runRecordingOdometry, as `crackscan odometry`), or the map built with a handed-in
// trajectory (--trajectory): trajectory_imu.tum, trajectory_lidar.tum, map.pcd. The recording is
// streamed and the map is built as the scans come: voxel centroids at cleaning.pre_voxel_m (what
// the cleaning would thin it to anyway), or every point streamed to disk when that is 0.
#include "pipeline/stages/odometry.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <future>
#include <memory>
#include <optional>

#include "cloud/voxel.h"
#include "core/profile.h"
#include "core/progress.h"
#include "core/time.h"
#include "io/pcd.h"
#include "io/tum.h"
#include "lio/outputs.h"
#include "lio/recording_odometry.h"
#include "pipeline/stage_context.h"

namespace crackscan::pipeline {
namespace {

/// The map as the scans come (lio::DenseSink): voxel centroids (cloud::voxelThin's rule) or,
/// with leaf 0, every point through lio::DenseMapWriter.
class MapBuilder {
 public:
  MapBuilder(double leaf_m, bool with_scan, std::string path) : path_(std::move(path)), with_scan_(with_scan) {
    if (leaf_m > 0) {
      std::vector<std::string> f = {"intensity", "time"};
      std::vector<io::ScalarType> t = {io::ScalarType::kFloat32, io::ScalarType::kFloat64};
      if (with_scan) f.insert(f.begin() + 1, "scan"), t.insert(t.begin() + 1, io::ScalarType::kUInt32);
      voxels_.emplace(leaf_m, f, t);
    } else {
      writer_ = std::make_unique<lio::DenseMapWriter>(path_, "pcd");
    }
  }
  ~MapBuilder() {
    if (pending_.valid()) pending_.wait();
  }
  /// Scan k goes into the map on a worker thread while the filter works on scan k + 1 (in scan
  /// order: one insertion at a time, so the map does not depend on the thread timing).
  lio::DenseSink sink() {
    return [this](const lio::DensePoints& d, std::uint32_t scan) {
      points_ += d.size();
      if (pending_.valid()) {
        ScopedStep step("odometry/map insert (wait)");
        pending_.get();
      }
      pending_ = std::async(std::launch::async, [this, d, scan] {
        ScopedStep step("odometry/map insert");
        insert(d, scan);
      });
    };
  }
  std::size_t densePoints() const { return points_; }
  /// Writes map.pcd; returns its point count.
  std::size_t write() {
    if (pending_.valid()) pending_.get();
    ScopedStep step("odometry/write map");
    if (writer_) return writer_->close();
    voxels_->releaseIndex();
    // In chunks: the voxel sums and a whole cloud of them would double the stage's peak.
    io::writePcdChunked(path_, voxels_->layout(), voxels_->voxels(),
                        [this](std::size_t first, std::size_t n, io::PointCloud& chunk) {
                          voxels_->cloudRange(first, n, chunk);
                        });
    return voxels_->voxels();
  }

 private:
  void insert(const lio::DensePoints& d, std::uint32_t scan) {
    if (writer_) return writer_->add(d, scan);
    double v[3];
    for (std::size_t i = 0; i < d.size(); ++i) {
      v[0] = d.intensity[i];
      if (with_scan_) v[1] = scan, v[2] = d.time_s[i];
      else v[1] = d.time_s[i];
      voxels_->add(d.p_world[i], v);
    }
  }

  std::string path_;
  bool with_scan_;
  std::future<void> pending_;
  std::optional<cloud::VoxelAccumulator> voxels_;
  std::unique_ptr<lio::DenseMapWriter> writer_;
  std::size_t points_ = 0;
};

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
  // A handed-in map has no filter scans to point at: no "scan" field.
  MapBuilder map(ctx.options.cleaning.pre_voxel_m, /*with_scan=*/false, ctx.own("map.pcd"));
  ro.dense_sink = map.sink();
  const lio::RecordingOdometry r = runOnRecording(ctx, ro, "map from trajectory");
  const lio::OdometryResult& res = r.odometry;
  if (map.densePoints() == 0)
    throw std::runtime_error(file + ": no LiDAR point lies inside the trajectory's time range [" +
                             formatStampSeconds6(traj.startTime()) + ", " + formatStampSeconds6(traj.endTime()) +
                             "] (wrong clock or wrong file?)");
  if (const std::size_t outside = res.report.points_outside_trajectory)
    ctx.warn(fmt::format("{} LiDAR points outside the handed-in trajectory's time range were dropped", outside));
  io::writeTum(ctx.own("trajectory_imu.tum"), traj);
  const std::size_t map_points = map.write();
  io::writeTum(ctx.own("trajectory_lidar.tum"), res.lidar_trajectory);
  ctx.record.status = "handed-in";
  ctx.record.summary = {{"trajectory", file},
                        {"dense_points", map.densePoints()},
                        {"map_points", map_points},
                        {"detail", fmt::format("trajectory {} ({} poses), {} points -> {} map points", file,
                                               traj.size(), map.densePoints(), map_points)}};
}

void run(StageContext& ctx) {
  lio::RecordingOdometryOptions ro;
  ro.lio = ctx.options.odometry;
  ro.imu_acc_in_g = ctx.calibration.imu_acc_in_g;
  if (!ctx.inputs.trajectory.empty()) return handIn(ctx, ro);
  ro.camera = ctx.calibration;  // the camera aid (odometry.visual_aid) reads the images
  MapBuilder map(ctx.options.cleaning.pre_voxel_m, /*with_scan=*/true, ctx.own("map.pcd"));
  ro.dense_sink = map.sink();
  const lio::RecordingOdometry r = runOnRecording(ctx, ro, "odometry");
  const lio::OdometryResult& res = r.odometry;
  for (const auto& w : res.report.warnings) ctx.warn("odometry: " + w);
  if (res.lidar_trajectory.size() < 2)
    throw std::runtime_error("odometry produced " + std::to_string(res.lidar_trajectory.size()) +
                             " poses (initialisation: " + res.report.init.error + ")");
  const std::size_t map_points = map.write();
  {
    ScopedStep step("odometry/write trajectories");
    lio::writeOdometryOutputs(ctx.path(ctx.stage.folder), res, "pcd", ctx.own("map.pcd"));
  }
  const auto& rep = res.report;
  ctx.record.summary = {
      {"scans", res.scans.size()},
      {"scans_updated", rep.scans_updated},
      {"scans_degenerate", rep.scans_degenerate},
      {"dense_points", map.densePoints()},
      {"map_points", map_points},
      {"processing_s", rep.total_time_s},
      {"data_s", rep.data_duration_s},
      {"quality", lio::qualityJson(rep)},
      {"camera_aid", lio::visualJson(rep)},
      {"detail", fmt::format("{} scans ({} ill-conditioned, {} suspect, {} lost), {:.1f} ms/scan, {} dense points "
                             "-> {} map points",
                             res.scans.size(), rep.scans_degenerate, rep.scans_suspect, rep.scans_lost,
                             res.scans.empty() ? 0.0 : 1e3 * rep.total_time_s / res.scans.size(), map.densePoints(),
                             map_points)}};
  // A bad stretch must not pass silently: everything downstream is placed with this trajectory.
  if (!ctx.record.summary["quality"]["ok"].get<bool>())
    ctx.warn(fmt::format("odometry: the trajectory is not trustworthy in {} stretch(es) ({} suspect, {} lost scans; "
                         "{}/scans.csv, column quality): crack positions there may be wrong",
                         rep.bad_intervals.size(), rep.scans_suspect, rep.scans_lost, ctx.stage.folder));
}

}  // namespace

StageDef odometryStage() {
  return {"odometry", "01-odometry", {}, {"trajectory_imu.tum", "trajectory_lidar.tum", "map.pcd"}, {},
          {"odometry"}, run, /*reads_recording=*/true};
}

}  // namespace crackscan::pipeline
