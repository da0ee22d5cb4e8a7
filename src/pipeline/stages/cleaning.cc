// Map cleaning (cloud::cleanCloud, as `crackscan clean`): crop, SOR, MLS -> cloud_clean.ply. The
// pre-voxel thinning (cleaning.pre_voxel_m) was done by the odometry stage as it built map.pcd.
#include "pipeline/stages/cleaning.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "cloud/clean.h"
#include "io/ply.h"
#include "core/profile.h"
#include "pipeline/stage_context.h"

namespace crackscan::pipeline {
namespace {

void run(StageContext& ctx) {
  cloud::CleanOptions c = ctx.options.cleaning;
  io::PointCloud dense;
  {
    ScopedStep step("cleaning/read map");
    dense = io::readCloud(ctx.file("odometry/map.pcd"));
  }
  const StageRecord* odo = ctx.manifest.find("odometry");
  const std::size_t dense_points =
      odo && odo->summary.contains("dense_points") ? odo->summary["dense_points"].get<std::size_t>() : dense.size();
  c.pre_voxel_m = 0;  // map.pcd is thinned already
  cloud::CameraTrack track;
  if (c.needsTrajectory()) track = {ctx.trajectory(), ctx.calibration};
  const cloud::CleanResult cr = cloud::cleanCloud(dense, c, c.needsTrajectory() ? &track : nullptr);
  spdlog::info("cleaning: {} dense points -> {} in {} mm voxels (odometry stage) -> {} after crop {} ({:.1f} s); SOR "
               "K={} N={}, MLS {} ({} m)",
               dense_points, dense.size(), ctx.options.cleaning.pre_voxel_m * 1e3, cr.after_view_crop, c.crop,
               cr.crop_voxel_s, c.sor_k, c.sor_std_ratio, c.mls ? "on" : "off", c.mls_radius_m);
  // No map point in any camera view: the camera looks elsewhere than the LiDAR, i.e. the extrinsics
  // are not this rig's (or the view depth is too short for the stand-off).
  if (c.crop == "view" && dense.size() > 0 && cr.after_view_crop == 0)
    throw std::runtime_error(fmt::format(
        "cleaning: none of the {} map points lies in a camera view along the trajectory within "
        "cleaning.view_max_depth_m = {} m: check T_lidar_camera in {} (another rig's extrinsics?), or set "
        "cleaning.crop to path or none",
        dense.size(), c.view_max_depth_m, ctx.inputs.calibration));
  if (cr.cloud.size() == 0)
    throw std::runtime_error("cleaning left no points (crop " + c.crop + "; check cleaning.crop_* options)");
  {
    ScopedStep step("cleaning/write ply");
    io::writePly(ctx.own("cloud_clean.ply"), cr.cloud);
  }
  ctx.record.summary = {
      {"dense_points", dense_points}, {"after_pre_voxel", dense.size()}, {"after_view_crop", cr.after_view_crop},
      {"after_crop", cr.after_crop},  {"after_sor", cr.after_sor},       {"after_mls", cr.after_mls},
      {"points", cr.cloud.size()},    {"crop_s", cr.crop_voxel_s},       {"clean_s", cr.seconds},
      {"detail", fmt::format("{} -> voxel {} -> crop {} -> SOR {} -> MLS {} points", dense_points, dense.size(),
                             c.crop == "view" ? cr.after_view_crop : cr.after_crop, cr.after_sor, cr.cloud.size())}};
}

}  // namespace

StageDef cleaningStage() {
  return {"cleaning", "02-cleaning", {"odometry/trajectory_imu.tum", "odometry/map.pcd"}, {"cloud_clean.ply"}, {},
          {"cleaning"}, run};
}

}  // namespace crackscan::pipeline
