// 3D crack width measurement per station and view, the crack inventory -> measurement.json,
// cracks.csv, cracks.geojson (+ cracks.json, cracks.csv, cracks.geojson in --out), and the crack
// maps per face: crackmap_<face>.svg, crackmaps.dxf, crackmaps.json (docs/crack-maps.md).
#include "pipeline/stages/measurement.h"

#include <fmt/format.h>

#include <filesystem>

#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/progress.h"
#include "io/ply.h"
#include "measure/crack_map.h"
#include "measure/inventory.h"
#include "measure/measure3d.h"
#include "core/profile.h"
#include "pipeline/stage_context.h"
#include "pipeline/stage_table.h"

namespace crackscan::pipeline {
namespace {
namespace fs = std::filesystem;

// World up: against the gravity the odometry estimated in its world (the first IMU frame) at the
// still start (01-odometry/scans.json "summary.init.gravity"); +z when it is not there (a world that is
// the simulator's scene frame, or an older run).
Vec3 worldUp(const StageContext& ctx, bool& from_gravity) {
  from_gravity = false;
  const std::string scans = ctx.path(stageTable()[stageIndex("odometry")].folder + "/scans.json");
  if (!fs::exists(scans)) return Vec3::UnitZ();
  try {
    const nlohmann::json j = readJson(scans);
    const auto& g = j.at("summary").at("init").at("gravity");
    const Vec3 up = -Vec3(g.at(0).get<double>(), g.at(1).get<double>(), g.at(2).get<double>());
    if (!(up.norm() > 1.0)) return Vec3::UnitZ();
    from_gravity = true;
    return up.normalized();
  } catch (const std::exception&) {
    return Vec3::UnitZ();
  }
}

// The crack maps of the inventory on the faces of the fused cloud; a failure is a warning (the
// inventory is written already).
nlohmann::json crackMaps(StageContext& ctx, const io::PointCloud& cloud, const measure::CrackInventory& inv) {
  measure::CrackMapOptions co = ctx.options.measurement.crackmap;
  if (!co.enabled) return {{"enabled", false}};
  // Normals oriented towards the LiDAR (back-face culling in fusion) keep coplanar surfaces that
  // face each other apart (a support's top and the slab's bottom on it).
  if (const StageRecord* f = ctx.manifest.find("fusion"))
    co.faces.oriented_normals = f->summary.value("back_face_culling", false);
  bool from_gravity = false;
  const Vec3 up = worldUp(ctx, from_gravity);
  if (!from_gravity) ctx.warn("crack maps: no odometry gravity (01-odometry/scans.json); +z taken as up");
  try {
    ScopedStep step("measurement/crack maps");
    measure::CrackMaps maps = measure::buildCrackMaps(cloud, inv, co, up);
    for (const auto& w : maps.warnings) ctx.warn(w);
    measure::writeCrackMaps(maps, co, ctx.path(ctx.stage.folder));
    std::size_t drawn = 0;
    for (const auto& m : maps.maps) drawn += m.cracks.size();
    return {{"enabled", true},
            {"faces", maps.maps.size()},
            {"faces_found", maps.maps.size() + maps.other_faces.size()},
            {"cracks_not_drawn", maps.cracks_not_drawn.size()},
            {"crack_face_pairs", drawn},
            {"seconds", maps.seconds}};
  } catch (const std::exception& e) {
    ctx.warn(std::string("crack maps not written: ") + e.what());
    return {{"enabled", true}, {"error", e.what()}};
  }
}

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
  measure::MeasureRun run;
  {
    ScopedStep step("measurement/measure");
    run = measure::measureRecording(cloud, ctx.trajectory(), calib, mo);
  }
  bar.finish();
  for (const auto& w : run.warnings) ctx.warn("measurement: " + w);
  measure::writeInventoryJson(run.inventory, ctx.own("measurement.json"), ctx.frames());
  measure::writeInventoryCsv(run.inventory, ctx.own("cracks.csv"));
  measure::writeInventoryGeojson(run.inventory, ctx.own("cracks.geojson"), ctx.frames());
  writeFileAtomically(ctx.own("summary.json"), measure::measureSummaryJson(run) + "\n");
  copyFileAtomically(ctx.own("measurement.json"), ctx.path("cracks.json"));
  copyFileAtomically(ctx.own("cracks.csv"), ctx.path("cracks.csv"));
  copyFileAtomically(ctx.own("cracks.geojson"), ctx.path("cracks.geojson"));
  const auto& inv = run.inventory;
  const nlohmann::json maps = crackMaps(ctx, cloud, inv);
  std::string detail = fmt::format("{} cracks, {} of {} stations measured ({} keyframes)", inv.cracks.size(),
                                   inv.stationsMeasured(), inv.stations(), run.keyframes);
  if (maps.contains("faces")) detail += fmt::format("; crack maps of {} faces", maps["faces"].get<std::size_t>());
  ctx.record.summary = {{"cracks", inv.cracks.size()}, {"stations", inv.stations()}, {"measured", inv.stationsMeasured()},
                        {"crackmaps", maps}, {"detail", detail}};
}

}  // namespace

StageDef measurementStage() {
  return {"measurement", "07-measurement",
          {"keyframes/keyframes.json", "keyframes/images", "refinement/masks", "fusion/fused.ply",
           "keyframes/calibration.yaml"},
          {"measurement.json", "cracks.csv", "cracks.geojson", "crackmaps.json", "crackmaps.dxf"},
          {"cracks.json", "cracks.csv", "cracks.geojson"}, {"measurement", "inventory", "crackmap"}, run};
}

}  // namespace crackscan::pipeline
