// 3D crack width measurement per station and view, the crack inventory -> measurement.json,
// cracks.csv (+ cracks.json, cracks.csv in --out).
#include "pipeline/stages/measurement.h"

#include <fmt/format.h>

#include <filesystem>

#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/progress.h"
#include "io/ply.h"
#include "measure/inventory.h"
#include "measure/measure3d.h"
#include "pipeline/stage_context.h"

namespace crackscan::pipeline {
namespace {
namespace fs = std::filesystem;

void run(StageContext& ctx) {
  const PipelineOptions& o = ctx.options;
  const Calibration calib = loadCalibration(ctx.file("keyframes/calibration.yaml"));
  const io::PointCloud cloud = io::readCloud(ctx.file("fusion/fused.ply"));
  measure::MeasureOptions mo;
  mo.images = ctx.file("keyframes/images");
  mo.masks_dir = ctx.file("refinement/masks");
  if (fs::is_directory(ctx.file("segmentation/prob"))) mo.probs_dir = ctx.file("segmentation/prob");
  mo.keyframes = o.keyframes;
  mo.keyframes.enabled = false;
  mo.stations = o.measurement.stations;
  // The fusion stage wrote outward normals when it culled back faces: the depth buffer of the
  // measurement can then leave the member's far side out.
  if (const StageRecord* f = ctx.manifest.find("fusion"))
    mo.stations.normals_outward = f->summary.value("back_face_culling", false);
  mo.inventory = o.measurement.inventory;
  mo.cloud_crop_m = o.measurement.cloud_crop_m;
  ProgressBar bar("measurement");
  mo.progress = bar.callback();
  const measure::MeasureRun run = measure::measureRecording(cloud, ctx.trajectory(), calib, mo);
  bar.finish();
  for (const auto& w : run.warnings) ctx.warn("measurement: " + w);
  measure::writeInventoryJson(run.inventory, ctx.own("measurement.json"));
  measure::writeInventoryCsv(run.inventory, ctx.own("cracks.csv"));
  writeFileAtomically(ctx.own("summary.json"), measure::measureSummaryJson(run) + "\n");
  fs::copy_file(ctx.own("measurement.json"), ctx.path("cracks.json"), fs::copy_options::overwrite_existing);
  fs::copy_file(ctx.own("cracks.csv"), ctx.path("cracks.csv"), fs::copy_options::overwrite_existing);
  const auto& inv = run.inventory;
  ctx.record.summary = {{"cracks", inv.cracks.size()}, {"stations", inv.stations()}, {"measured", inv.stationsMeasured()},
                        {"detail", fmt::format("{} cracks, {} of {} stations measured ({} keyframes)", inv.cracks.size(),
                                               inv.stationsMeasured(), inv.stations(), run.keyframes)}};
}

}  // namespace

StageDef measurementStage() {
  return {"measurement", "07-measurement",
          {"keyframes/keyframes.json", "keyframes/images", "refinement/masks", "fusion/fused.ply",
           "keyframes/calibration.yaml"},
          {"measurement.json", "cracks.csv"}, {"cracks.json", "cracks.csv"}, {"measurement", "inventory"}, run};
}

}  // namespace crackscan::pipeline
