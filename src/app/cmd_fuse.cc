// `crackscan fuse`: multi-view colour and crack-label fusion (src/fusion). Parse, call, write.
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/trajectory_args.h"
#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/progress.h"
#include "fusion/driver.h"
#include "io/pcd.h"
#include "io/ply.h"
#include "io/tum.h"

namespace crackscan::app {
namespace {

namespace fs = std::filesystem;

struct FuseArgs {
  std::string cloud_path, traj_path, calib_path, images, masks, out_dir, visibility = "zbuffer";
  std::string traj_frame = "imu", tum_order = "xyzw";
  bool json_out = false, no_keyframes = false, no_back_face = false;
  fusion::FusionOptions fo;
  fusion::KeyframeOptions ko;
};

}  // namespace

void addFuseCommand(CLI::App& app) {
  auto* fuse = app.add_subcommand("fuse", "Project colours and crack maps from the images onto the cloud");
  auto a = std::make_shared<FuseArgs>();
  auto& fo = a->fo;
  auto& ko = a->ko;
  fuse->add_option("--cloud", a->cloud_path, "cleaned cloud (.ply or .pcd)")->required()->check(CLI::ExistingFile);
  fuse->add_option("--trajectory", a->traj_path, "TUM trajectory (odometry T_world_imu, or camera poses)")
      ->required()->check(CLI::ExistingFile);
  addTrajectoryFrameOptions(fuse, &a->traj_frame, &a->tum_order,
                            "imu: T_world_imu in the IMU clock; camera: T_world_camera at image stamps");
  fuse->add_option("--calib", a->calib_path, "calibration YAML")->required()->check(CLI::ExistingFile);
  fuse->add_option("--images", a->images, "recording (.bag or extractor folder) or folder of <stamp>.jpg|png")
      ->required()->check(CLI::ExistingPath);
  fuse->add_option("--masks", a->masks, "crack maps <stamp s, 6 decimals>.png or <index %06d>.png")->check(CLI::ExistingDirectory);
  fuse->add_option("--out", a->out_dir, "output folder (fused.ply, fused.pcd, images.json, summary.json)")->required();
  fuse->add_option("--visibility", a->visibility, "hpr or zbuffer")->check(CLI::IsMember({"hpr", "zbuffer"}))->capture_default_str();
  fuse->add_option("--hpr-gamma", fo.hpr_gamma, "HPR radius R = max_dist * 10^gamma")->capture_default_str();
  fuse->add_option("--zbuffer-scale", fo.zbuffer_scale, "z-buffer resolution / image resolution")->capture_default_str();
  fuse->add_option("--zbuffer-splat", fo.zbuffer_splat_px, "[buffer px] splat radius")->capture_default_str();
  fuse->add_option("--zbuffer-tolerance", fo.zbuffer_tolerance_m, "[m] absolute depth tolerance")->capture_default_str();
  fuse->add_option("--top-views", fo.top_views, "views kept per point")->capture_default_str();
  fuse->add_option("--incidence-power", fo.incidence_weight_power, "weight x cos(incidence)^p (0 = the paper's weights)")
      ->capture_default_str();
  fuse->add_option("--ideal-distance", fo.ideal_distance_m, "[m] d0 of the range weight S2")->capture_default_str();
  fuse->add_option("--distance-sigma", fo.distance_sigma_m, "[m] sigma of the range weight S2")->capture_default_str();
  fuse->add_option("--max-depth", fo.max_depth_m, "[m] frustum far limit")->capture_default_str();
  fuse->add_option("--max-incidence", fo.max_incidence_deg, "[deg] ignore views more oblique than this (90 = off)")
      ->capture_default_str();
  fuse->add_flag("--no-keyframes", a->no_keyframes, "fuse every image");
  fuse->add_flag("--normals-outward", fo.normals_outward,
                 "the cloud's normals point out of the surface (e.g. fusion_gt_cloud surface): back-face culling");
  fuse->add_flag("--no-back-face", a->no_back_face, "keep views that see a surface from behind");
  fuse->add_option("--back-face-tolerance", fo.back_face_tolerance, "cosine: a view is back-facing when n.ray exceeds this")
      ->capture_default_str();
  addKeyframeOptions(fuse, &ko);
  fuse->add_flag("--json", a->json_out, "print the summary as JSON on stdout");
  fuse->callback([a] {
    fusion::DriverOptions o;
    o.images = a->images;
    o.masks_dir = a->masks;
    o.trajectory_frame = fusion::trajectoryFrameFromString(a->traj_frame);
    o.fusion = a->fo;
    o.fusion.visibility = fusion::visibilityMethodFromString(a->visibility);
    o.keyframes = a->ko;
    o.keyframes.enabled = !a->no_keyframes;
    o.fusion.back_face_culling = !a->no_back_face;
    o.fusion.check();
    o.keyframes.check();
    const Calibration calib = loadCalibration(a->calib_path);
    o.read.imu_acc_in_g = calib.imu_acc_in_g;
    const Trajectory traj = io::readTum(a->traj_path, a->tum_order == "wxyz" ? io::TumOrder::kWxyz : io::TumOrder::kXyzw);
    const io::PointCloud cloud = io::readCloud(a->cloud_path);
    spdlog::info("fuse: {} points, trajectory {} poses [{}, {}], visibility {}", cloud.size(), traj.size(),
                 formatStampSeconds6(traj.startTime()), formatStampSeconds6(traj.endTime()), a->visibility);
    ProgressBar bar("fuse");
    o.progress = bar.callback();
    const fusion::FusionRun run = fusion::fuseRecording(cloud, traj, calib, o);
    bar.finish();
    for (const auto& w : run.warnings) spdlog::warn("{}", w);

    ensureDirectory(a->out_dir);
    const io::PointCloud out = fusion::toPointCloud(cloud.xyz, run.result);
    const std::string ply = (fs::path(a->out_dir) / "fused.ply").string();
    const std::string pcd = (fs::path(a->out_dir) / "fused.pcd").string();
    io::writePly(ply, out);
    io::writePcd(pcd, out);
    fusion::writeImagesJson(run, (fs::path(a->out_dir) / "images.json").string());
    const auto& r = run.result;
    double seconds = 0;
    for (const auto& im : run.images) seconds += im.seconds;
    nlohmann::json s{{"cloud", a->cloud_path},
                     {"points", r.points},
                     {"observed_points", r.observed_points},
                     {"observed_fraction", r.points ? static_cast<double>(r.observed_points) / r.points : 0.0},
                     {"crack_points", r.crack_points},
                     {"images", run.images.size()},
                     {"fused", run.fused},
                     {"out_of_range", run.out_of_range},
                     {"not_keyframe", run.not_keyframe},
                     {"no_points", run.no_points},
                     {"without_mask", run.without_mask},
                     {"visibility", a->visibility},
                     {"visibility_tests", r.visibility_tests},
                     {"normals_estimated", r.normals_estimated},
                     {"back_face_culling", r.back_face_culling},
                     {"back_facing_rejected", r.back_facing},
                     {"normals_towards_sensor", run.normals_towards_sensor},
                     {"median_spacing_mm", r.median_spacing_m * 1e3},
                     {"seconds_in_images", seconds},
                     {"outputs", {ply, pcd, (fs::path(a->out_dir) / "images.json").string()}},
                     {"warnings", run.warnings.size()}};
    writeFileAtomically((fs::path(a->out_dir) / "summary.json").string(), s.dump(1) + "\n");
    if (!r.back_face_culling)
      spdlog::warn("no back-face culling: the cloud has no per-point time to orient its normals by (pass --normals-outward "
                   "if they already point out of the surface)");
    spdlog::info("fused {} of {} images ({} out of range, {} not keyframes, {} without cloud points); {} of {} points "
                 "observed, {} crack points -> {}",
                 run.fused, run.images.size(), run.out_of_range, run.not_keyframe, run.no_points, r.observed_points,
                 r.points, r.crack_points, ply);
    if (a->json_out) std::cout << s.dump(2) << "\n";
  });
}

}  // namespace crackscan::app
