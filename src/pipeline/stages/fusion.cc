// Colour and crack-label fusion of the keyframes onto the cleaned cloud -> fused.ply (+ cloud.ply,
// cloud.las in the export frame).
#include "pipeline/stages/fusion.h"

#include <fmt/format.h>

#include "core/calibration.h"
#include "core/progress.h"
#include "fusion/driver.h"
#include "io/las.h"
#include "io/ply.h"
#include "core/profile.h"
#include "pipeline/stage_context.h"

namespace crackscan::pipeline {
namespace {

void run(StageContext& ctx) {
  const Calibration calib = loadCalibration(ctx.file("keyframes/calibration.yaml"));
  const io::PointCloud cloud = io::readCloud(ctx.file("cleaning/cloud_clean.ply"));
  fusion::DriverOptions d;
  d.images = ctx.file("keyframes/images");
  d.masks_dir = ctx.file("refinement/masks");
  d.fusion = ctx.options.fusion;
  d.keyframes = ctx.options.keyframes;
  d.keyframes.enabled = false;  // the keyframe stage chose them
  ProgressBar bar("fusion");
  d.progress = bar.callback();
  fusion::FusionRun run;
  {
    ScopedStep step("fusion/fuse");
    run = fusion::fuseRecording(cloud, ctx.trajectory(), calib, d);
  }
  bar.finish();
  for (const auto& w : run.warnings) ctx.warn("fusion: " + w);
  const io::PointCloud outc = fusion::toPointCloud(cloud.xyz, run.result);
  io::writePly(ctx.own("fused.ply"), outc);
  fusion::writeImagesJson(run, ctx.own("images.json"));
  const RunFrames frames = ctx.frames();
  io::writePly(ctx.path("cloud.ply"), outc, io::PlyFormat::kBinaryLittleEndian,
               {"frame " + frameStatementJson(frames, false).dump()});
  const io::LasExport las = io::lasExport(outc, frames);
  const io::LasWriteResult lw = io::writeLas(ctx.path("cloud.las"), las.cloud, las.options);
  if (lw.skipped_non_finite)
    ctx.warn(fmt::format("fusion: cloud.las: {} points with non-finite positions left out", lw.skipped_non_finite));
  const auto& fr = run.result;
  ctx.record.summary = {{"points", fr.points}, {"observed", fr.observed_points}, {"crack_points", fr.crack_points},
                        {"views", run.fused}, {"back_face_culling", fr.back_face_culling},
                        {"las_points", lw.points}, {"export_frame", frames.exports.name},
                        {"back_facing_rejected", fr.back_facing}, {"normals_towards_sensor", run.normals_towards_sensor},
                        {"detail", fmt::format("{} views onto {} points: {:.1f} % observed, {} crack points{}", run.fused,
                                               fr.points, fr.points ? 100.0 * fr.observed_points / fr.points : 0.0,
                                               fr.crack_points,
                                               fr.back_face_culling ? ", back-face culling" : ", no back-face culling")}};
}

}  // namespace

StageDef fusionStage() {
  return {"fusion", "06-fusion",
          {"odometry/trajectory_imu.tum", "cleaning/cloud_clean.ply", "keyframes/keyframes.json", "keyframes/images",
           "refinement/masks", "keyframes/calibration.yaml"},
          {"fused.ply", "images.json"}, {"cloud.ply", "cloud.las"}, {"fusion"}, run};
}

}  // namespace crackscan::pipeline
