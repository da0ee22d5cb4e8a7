// `crackscan fuse` (multi-view colour and crack-label fusion) and `crackscan eval semantic`.
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <fstream>
#include <memory>
#include <set>

#include "app/commands.h"
#include "app/gt_frame.h"
#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/progress.h"
#include "fusion/driver.h"
#include "fusion/normals.h"
#include "fusion/projection_check.h"
#include "fusion/semantic_eval.h"
#include "io/pcd.h"
#include "io/ply.h"
#include "io/tum.h"
#include "sim/scene.h"
#include "sim/scene_spec.h"

namespace crackscan::app {
namespace {

namespace fs = std::filesystem;

/// "eval" may already have been created by another command (odometry adds "eval trajectory").
CLI::App* evalCommand(CLI::App& app) {
  try {
    return app.get_subcommand("eval");
  } catch (const CLI::OptionNotFound&) {
    auto* e = app.add_subcommand("eval", "Evaluate results against ground truth");
    e->require_subcommand(1);
    return e;
  }
}

nlohmann::json metricsJson(const fusion::BinaryMetrics& m) {
  return {{"tp", m.tp}, {"fp", m.fp}, {"fn", m.fn}, {"tn", m.tn},
          {"precision", m.precision}, {"recall", m.recall}, {"iou", m.iou}};
}

/// sRGB encoding of a linear [0, 1] value, as 0-255.
double srgb255(double x) {
  x = std::clamp(x, 0.0, 1.0);
  const double s = x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
  return 255.0 * s;
}

/// True albedo (sRGB 0-255) at each point from the simulator's scene: ray along -normal from
/// 1 cm above the point (NaN where nothing is hit within 2 cm).
std::vector<Eigen::Vector3f> sceneAlbedo(const std::string& scene_arg, const io::PointCloud& cloud) {
  std::error_code ec;
  sim::SceneSpec spec = fs::is_regular_file(scene_arg, ec) ? sim::loadSceneSpec(scene_arg) : sim::presetScene(scene_arg);
  const sim::Scene scene(std::make_shared<sim::SceneSpec>(spec));
  std::vector<Eigen::Vector3f> out(cloud.size(), Eigen::Vector3f::Constant(NAN));
  if (!cloud.has("nx")) return out;
  const auto &nx = cloud.field("nx"), &ny = cloud.field("ny"), &nz = cloud.field("nz");
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Vec3 n(nx[i], ny[i], nz[i]);
    if (!(n.norm() > 0.5)) continue;
    const Vec3 p = cloud.xyz[i].cast<double>();
    const sim::Ray ray{p + 0.01 * n.normalized(), -n.normalized()};
    const auto hit = scene.raycast(ray, 0.0, 0.02);
    if (!hit) continue;
    const Vec3 a = scene.appearance(*hit).albedo_rgb;
    out[i] = Eigen::Vector3f(srgb255(a.x()), srgb255(a.y()), srgb255(a.z()));
  }
  return out;
}

}  // namespace

void addFuseCommand(CLI::App& app) {
  // ---------------------------------------------------------------- fuse
  auto* fuse = app.add_subcommand("fuse", "Project colours and crack maps from the images onto the cloud");
  static std::string cloud_path, traj_path, calib_path, images, masks, out_dir, visibility = "zbuffer";
  static std::string traj_frame = "imu", tum_order = "xyzw";
  static bool json_out = false, no_keyframes = false, no_back_face = false;
  static fusion::FusionOptions fo;
  static fusion::KeyframeOptions ko;
  fuse->add_option("--cloud", cloud_path, "cleaned cloud (.ply or .pcd)")->required()->check(CLI::ExistingFile);
  fuse->add_option("--trajectory", traj_path, "TUM trajectory (odometry T_world_imu, or camera poses)")
      ->required()->check(CLI::ExistingFile);
  fuse->add_option("--trajectory-frame", traj_frame, "imu: T_world_imu in the IMU clock; camera: T_world_camera at image stamps")
      ->check(CLI::IsMember({"imu", "camera"}))->capture_default_str();
  fuse->add_option("--tum-order", tum_order, "quaternion order of the trajectory file")
      ->check(CLI::IsMember({"xyzw", "wxyz"}))->capture_default_str();
  fuse->add_option("--calib", calib_path, "calibration YAML")->required()->check(CLI::ExistingFile);
  fuse->add_option("--images", images, "recording (.bag or extractor folder) or folder of <stamp>.jpg|png")
      ->required()->check(CLI::ExistingPath);
  fuse->add_option("--masks", masks, "crack maps <stamp s, 6 decimals>.png or <index %06d>.png")->check(CLI::ExistingDirectory);
  fuse->add_option("--out", out_dir, "output folder (fused.ply, fused.pcd, images.json, summary.json)")->required();
  fuse->add_option("--visibility", visibility, "hpr or zbuffer")->check(CLI::IsMember({"hpr", "zbuffer"}))->capture_default_str();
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
  fuse->add_flag("--no-keyframes", no_keyframes, "fuse every image");
  fuse->add_flag("--normals-outward", fo.normals_outward,
                 "the cloud's normals point out of the surface (e.g. fusion_gt_cloud surface): back-face culling");
  fuse->add_flag("--no-back-face", no_back_face, "keep views that see a surface from behind");
  fuse->add_option("--back-face-tolerance", fo.back_face_tolerance, "cosine: a view is back-facing when n.ray exceeds this")
      ->capture_default_str();
  fuse->add_option("--kf-translation", ko.min_translation_m, "[m] keyframe translation")->capture_default_str();
  fuse->add_option("--kf-rotation", ko.min_rotation_deg, "[deg] keyframe rotation")->capture_default_str();
  fuse->add_option("--kf-overlap", ko.min_overlap, "keyframe when the frustum overlap drops below this")->capture_default_str();
  fuse->add_flag("--json", json_out, "print the summary as JSON on stdout");
  fuse->callback([] {
    fusion::DriverOptions o;
    o.images = images;
    o.masks_dir = masks;
    o.trajectory_frame = fusion::trajectoryFrameFromString(traj_frame);
    o.fusion = fo;
    o.fusion.visibility = fusion::visibilityMethodFromString(visibility);
    o.keyframes = ko;
    o.keyframes.enabled = !no_keyframes;
    o.fusion.back_face_culling = !no_back_face;
    o.fusion.check();
    o.keyframes.check();
    const Calibration calib = loadCalibration(calib_path);
    o.read.imu_acc_in_g = calib.imu_acc_in_g;
    const Trajectory traj = io::readTum(traj_path, tum_order == "wxyz" ? io::TumOrder::kWxyz : io::TumOrder::kXyzw);
    const io::PointCloud cloud = io::readCloud(cloud_path);
    spdlog::info("fuse: {} points, trajectory {} poses [{}, {}], visibility {}", cloud.size(), traj.size(),
                 formatStampSeconds6(traj.startTime()), formatStampSeconds6(traj.endTime()), visibility);
    ProgressBar bar("fuse");
    o.progress = bar.callback();
    const fusion::FusionRun run = fusion::fuseRecording(cloud, traj, calib, o);
    bar.finish();
    for (const auto& w : run.warnings) spdlog::warn("{}", w);

    ensureDirectory(out_dir);
    const io::PointCloud out = fusion::toPointCloud(cloud.xyz, run.result);
    const std::string ply = (fs::path(out_dir) / "fused.ply").string();
    const std::string pcd = (fs::path(out_dir) / "fused.pcd").string();
    io::writePly(ply, out);
    io::writePcd(pcd, out);
    fusion::writeImagesJson(run, (fs::path(out_dir) / "images.json").string());
    const auto& r = run.result;
    double seconds = 0;
    for (const auto& im : run.images) seconds += im.seconds;
    nlohmann::json s{{"cloud", cloud_path},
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
                     {"visibility", visibility},
                     {"visibility_tests", r.visibility_tests},
                     {"normals_estimated", r.normals_estimated},
                     {"back_face_culling", r.back_face_culling},
                     {"back_facing_rejected", r.back_facing},
                     {"normals_towards_sensor", run.normals_towards_sensor},
                     {"median_spacing_mm", r.median_spacing_m * 1e3},
                     {"seconds_in_images", seconds},
                     {"outputs", {ply, pcd, (fs::path(out_dir) / "images.json").string()}},
                     {"warnings", run.warnings.size()}};
    writeFileAtomically((fs::path(out_dir) / "summary.json").string(), s.dump(1) + "\n");
    if (!r.back_face_culling)
      spdlog::warn("no back-face culling: the cloud has no per-point time to orient its normals by (pass --normals-outward "
                   "if they already point out of the surface)");
    spdlog::info("fused {} of {} images ({} out of range, {} not keyframes, {} without cloud points); {} of {} points "
                 "observed, {} crack points -> {}",
                 run.fused, run.images.size(), run.out_of_range, run.not_keyframe, run.no_points, r.observed_points,
                 r.points, r.crack_points, ply);
    if (json_out) std::cout << s.dump(2) << "\n";
  });

  // ---------------------------------------------------------------- eval semantic
  auto* eval = evalCommand(app);
  auto* sem = eval->add_subcommand("semantic", "Crack-point precision/recall/IoU of a fused cloud against the simulator's GT");
  static std::string sem_cloud, gt_dir, scene_arg, sem_est, sem_align = "first";
  static bool sem_json = false, sem_observed_only = false;
  static double tol_mm = 0.0, ntol_mm = 10.0, class_radius_mm = 20.0, tolerant_mm = -1.0, resolvable_factor = 2.0;
  static std::vector<double> edges{0.2, 0.5, 1.0};
  sem->add_option("--cloud", sem_cloud, "fused cloud (.ply/.pcd with crack_label, view_count)")->required()->check(CLI::ExistingFile);
  sem->add_option("--gt-dir", gt_dir, "simulator output folder (cracks.json)")->required()->check(CLI::ExistingDirectory);
  sem->add_option("--tolerance-mm", tol_mm, "[mm] widen the true footprint by this")->capture_default_str();
  sem->add_option("--tolerant-mm", tolerant_mm, "[mm] also report metrics at this tolerance (default: the median point spacing)");
  sem->add_option("--normal-tolerance-mm", ntol_mm, "[mm] max offset along the surface normal")->capture_default_str();
  sem->add_option("--class-radius-mm", class_radius_mm, "[mm] assign predicted points to the nearest crack within this")
      ->capture_default_str();
  sem->add_option("--width-edges", edges, "[mm] width class edges")->capture_default_str();
  sem->add_option("--resolvable-factor", resolvable_factor,
                  "'resolvable' crack points: width >= this x the local point spacing")
      ->capture_default_str();
  sem->add_option("--scene", scene_arg, "scene preset or YAML: colour error against the true albedo");
  sem->add_option("--align", sem_align, "frame relation for --est-trajectory: first (first pose) or se3 (Umeyama fit)")
      ->check(CLI::IsMember({"first", "se3"}))
      ->capture_default_str();
  sem->add_option("--est-trajectory", sem_est, "trajectory of an odometry-frame cloud: moves it into the GT frame")
      ->check(CLI::ExistingFile);
  sem->add_flag("--observed-only", sem_observed_only,
                "leave unobserved points out of every figure (recordings that see part of the object)");
  sem->add_flag("--json", sem_json, "JSON on stdout");
  sem->callback([] {
    io::PointCloud cloud = io::readCloud(sem_cloud);
    if (!sem_est.empty()) {
      const Pose T_gt_est = gtFromEstFrame(sem_est, gt_dir, sem_align);
      for (auto& p : cloud.xyz) p = (T_gt_est * p.cast<double>()).cast<float>();
    }
    const auto cracks = fusion::readGtCracks((fs::path(gt_dir) / "cracks.json").string());
    std::vector<std::uint8_t> pred;
    std::vector<std::uint16_t> vc;
    fusion::labelsFromCloud(cloud, &pred, &vc);
    const double spacing = fusion::medianPointSpacing(cloud.xyz);
    std::vector<float> local_spacing;  // at points near a crack, computed once
    auto run = [&](double tolerance_m) {
      fusion::SemanticEvalOptions o;
      o.tolerance_m = tolerance_m;
      o.normal_tolerance_m = ntol_mm * 1e-3;
      o.class_radius_m = class_radius_mm * 1e-3;
      o.width_edges_mm = edges;
      o.resolvable_factor = resolvable_factor;
      o.observed_only = sem_observed_only;
      const auto gt = fusion::crackGroundTruth(cloud.xyz, cracks, o);
      if (local_spacing.empty()) {
        std::vector<std::uint8_t> near(cloud.size());
        for (std::size_t i = 0; i < cloud.size(); ++i) near[i] = std::isfinite(gt.nearest_width_mm[i]) ? 1 : 0;
        local_spacing = fusion::localPointSpacing(cloud.xyz, near);
      }
      return fusion::evaluateSemantic(pred, vc, gt, o, local_spacing);
    };
    auto toJson = [](const fusion::SemanticMetrics& m, double tolerance_m) {
      nlohmann::json j{{"tolerance_mm", tolerance_m * 1e3}, {"points", m.points}, {"observed", m.observed},
                       {"observed_fraction", m.observed_fraction}, {"gt_crack_points", m.gt_crack_points},
                       {"predicted_crack_points", m.predicted_crack_points}, {"all", metricsJson(m.all)},
                       {"observed_only", metricsJson(m.observed_only)}};
      nlohmann::json w = nlohmann::json::array();
      for (const auto& c : m.by_width)
        w.push_back({{"class", c.name}, {"gt_points", c.gt_points}, {"median_spacing_mm", c.median_spacing_mm},
                     {"resolvable_gt_points", c.resolvable_gt_points}, {"metrics", metricsJson(c.m)}});
      j["by_width"] = std::move(w);
      j["resolvable"] = {{"rule", "local crack width >= factor x local point spacing"},
                         {"factor", resolvable_factor},
                         {"gt_points", m.resolvable_gt_points},
                         {"metrics", metricsJson(m.resolvable)}};
      j["median_spacing_near_cracks_mm"] = m.median_spacing_near_cracks_mm;
      return j;
    };
    const fusion::SemanticMetrics strict = run(tol_mm * 1e-3);
    const double tol2 = tolerant_mm >= 0 ? tolerant_mm * 1e-3 : spacing;
    const fusion::SemanticMetrics tolerant = run(tol2);
    nlohmann::json j{{"cloud", sem_cloud}, {"gt_dir", gt_dir}, {"cracks", cracks.size()},
                     {"median_point_spacing_mm", spacing * 1e3}, {"observed_only", sem_observed_only},
                     {"strict", toJson(strict, tol_mm * 1e-3)},
                     {"tolerant", toJson(tolerant, tol2)}};
    if (!scene_arg.empty()) {
      std::vector<std::array<std::uint8_t, 3>> rgb(cloud.size(), {0, 0, 0});
      if (cloud.has("red")) {
        const auto &r = cloud.field("red"), &g = cloud.field("green"), &b = cloud.field("blue");
        for (std::size_t i = 0; i < cloud.size(); ++i)
          rgb[i] = {static_cast<std::uint8_t>(r[i]), static_cast<std::uint8_t>(g[i]), static_cast<std::uint8_t>(b[i])};
      }
      const auto e = fusion::colourError(rgb, sceneAlbedo(scene_arg, cloud), vc);
      j["colour"] = {{"points", e.points}, {"mae_255", e.mae}, {"mae_after_gain_255", e.mae_after_gain},
                     {"gain_rgb", {e.gain[0], e.gain[1], e.gain[2]}},
                     {"note", "reference = scene albedo in sRGB; rendered images add shading, hence the gain"}};
    }
    if (sem_json) {
      std::cout << j.dump(2) << "\n";
      return;
    }
    auto print = [](const char* label, const fusion::SemanticMetrics& m, double tol) {
      std::cout << label << " (tolerance " << tol * 1e3 << " mm): crack IoU " << m.all.iou << ", precision "
                << m.all.precision << ", recall " << m.all.recall << " (GT " << m.gt_crack_points << ", predicted "
                << m.predicted_crack_points << " of " << m.points << " points; observed " << m.observed_fraction * 100
                << " %)\n";
      for (const auto& c : m.by_width)
        std::cout << "  " << c.name << ": GT " << c.gt_points << ", IoU " << c.m.iou << ", P " << c.m.precision
                  << ", R " << c.m.recall << ", local spacing " << c.median_spacing_mm << " mm, resolvable GT "
                  << c.resolvable_gt_points << "\n";
      std::cout << "  resolvable (width >= " << resolvable_factor << " x local spacing): GT " << m.resolvable_gt_points
                << ", IoU " << m.resolvable.iou << ", P " << m.resolvable.precision << ", R " << m.resolvable.recall
                << " (spacing near cracks " << m.median_spacing_near_cracks_mm << " mm)\n";
    };
    std::cout << "median point spacing " << spacing * 1e3 << " mm\n";
    print("strict", strict, tol_mm * 1e-3);
    print("tolerant", tolerant, tol2);
    if (j.contains("colour"))
      std::cout << "colour MAE " << j["colour"]["mae_255"].get<double>() << " (after gain "
                << j["colour"]["mae_after_gain_255"].get<double>() << ") over " << j["colour"]["points"].get<std::size_t>()
                << " points\n";
  });

  // ---------------------------------------------------------------- eval projection
  auto* proj = eval->add_subcommand(
      "projection", "Projection consistency: reference stations projected with the fused keyframes' poses vs the true crack centre line");
  static std::string pj_images, pj_gt, pj_calib, pj_est, pj_scene, pj_align = "first";
  static bool pj_json = false;
  static double pj_half_mm = 20.0;
  proj->add_option("--images-json", pj_images, "images.json of `crackscan fuse` (keyframe poses)")->required()->check(CLI::ExistingFile);
  proj->add_option("--gt-dir", pj_gt, "simulator output (stations.csv, cracks.json, gt_camera.tum, calibration.yaml)")
      ->required()->check(CLI::ExistingDirectory);
  proj->add_option("--calib", pj_calib, "calibration of the fused images (default: GT_DIR/calibration.yaml)")->check(CLI::ExistingFile);
  proj->add_option("--align", pj_align, "frame relation for --est-trajectory: first (first pose) or se3 (Umeyama fit)")
      ->check(CLI::IsMember({"first", "se3"}))
      ->capture_default_str();
  proj->add_option("--est-trajectory", pj_est, "the trajectory fusion used, if in the odometry frame (moves poses into the GT frame)")
      ->check(CLI::ExistingFile);
  proj->add_option("--scene", pj_scene, "scene preset or YAML: stations hidden behind other surfaces are not counted");
  proj->add_option("--line-half-length-mm", pj_half_mm, "[mm] centre-line piece around the station")->capture_default_str();
  proj->add_flag("--json", pj_json, "JSON on stdout");
  proj->callback([] {
    const fs::path gt(pj_gt);
    const Calibration calib = loadCalibration(pj_calib.empty() ? (gt / "calibration.yaml").string() : pj_calib);
    const auto stations = fusion::readStations((gt / "stations.csv").string());
    const auto cracks = fusion::readGtCracks((gt / "cracks.json").string());
    const Trajectory truth = io::readTum((gt / "gt_camera.tum").string());
    const Pose T_gt_est = pj_est.empty() ? Pose::Identity() : gtFromEstFrame(pj_est, pj_gt, pj_align);
    nlohmann::json ij;
    {
      std::ifstream f(pj_images);
      try {
        f >> ij;
      } catch (const std::exception& e) {
        throw std::runtime_error(pj_images + ": not JSON (" + e.what() + ")");
      }
    }
    std::vector<fusion::CheckView> views;
    std::size_t no_truth = 0;
    for (const auto& e : ij.at("images")) {
      if (e.value("status", "") != "fused" || !e.contains("T_world_camera")) continue;
      const std::string stamp = e.at("stamp").get<std::string>();
      // "<s>.<6 decimals>": whole microseconds (a double round trip can land 1 ns before the pose).
      const auto dot = stamp.find('.');
      const TimeNs t = std::stoll(stamp.substr(0, dot)) * kNsPerSecond +
                       (dot == std::string::npos ? 0 : std::stoll((stamp.substr(dot + 1) + "000000").substr(0, 6)) * 1000);
      const auto T_true = truth.tryAt(t);
      if (!T_true) {
        ++no_truth;
        continue;
      }
      const auto& jt = e["T_world_camera"]["t"];
      const auto& jq = e["T_world_camera"]["q_xyzw"];
      const Pose T_est = makePose(Quat(jq[3].get<double>(), jq[0].get<double>(), jq[1].get<double>(), jq[2].get<double>()),
                                  Vec3(jt[0].get<double>(), jt[1].get<double>(), jt[2].get<double>()));
      views.push_back({stamp, T_gt_est * T_est, *T_true});
    }
    fusion::StationVisibility visible;
    std::shared_ptr<sim::Scene> scene;
    if (!pj_scene.empty()) {
      std::error_code ec;
      sim::SceneSpec spec = fs::is_regular_file(pj_scene, ec) ? sim::loadSceneSpec(pj_scene) : sim::presetScene(pj_scene);
      scene = std::make_shared<sim::Scene>(std::make_shared<sim::SceneSpec>(spec));
      visible = [scene](const fusion::Station& st, const Pose& T) {
        const Vec3 o = T.translation(), d = st.p_world - o;
        const double dist = d.norm();
        const auto hit = scene->raycast({o, d / dist}, 1e-6, dist + 0.01);
        return hit && hit->t > dist - 0.002;  // the first surface hit is the station's
      };
    }
    fusion::ProjectionCheckOptions po;
    po.line_half_length_m = pj_half_mm * 1e-3;
    const auto obs = fusion::checkProjections(stations, cracks, views, calib.camera, po, visible);
    std::vector<double> line, point;
    std::size_t within1 = 0;
    for (const auto& o : obs) {
      line.push_back(o.line_px);
      point.push_back(o.point_px);
      within1 += o.line_px <= 1.0;
    }
    auto dist = [](std::vector<double> v) {
      nlohmann::json j{{"n", v.size()}};
      if (v.empty()) return j;
      std::sort(v.begin(), v.end());
      j["median"] = v[v.size() / 2];
      j["p95"] = v[std::min(v.size() - 1, static_cast<std::size_t>(0.95 * v.size()))];
      j["max"] = v.back();
      return j;
    };
    std::set<int> seen;
    for (const auto& o : obs) seen.insert(o.station);
    const nlohmann::json j{{"images_json", pj_images},
                           {"keyframes", views.size()},
                           {"keyframes_without_truth", no_truth},
                           {"stations", stations.size()},
                           {"stations_seen", seen.size()},
                           {"observations", obs.size()},
                           {"occlusion_test", !pj_scene.empty()},
                           {"line_px", dist(line)},
                           {"point_px", dist(point)},
                           {"within_1px_fraction", obs.empty() ? 0.0 : static_cast<double>(within1) / obs.size()}};
    if (pj_json) {
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::cout << fmt::format("{} keyframes, {} of {} stations seen, {} station-keyframe pairs\n", views.size(),
                             seen.size(), stations.size(), obs.size());
    if (!obs.empty())
      std::cout << fmt::format("distance to the true centre line [px]: median {:.3f}, 95 % {:.3f}, max {:.3f}; "
                               "{:.1f} % within 1 px\n",
                               j["line_px"]["median"].get<double>(), j["line_px"]["p95"].get<double>(),
                               j["line_px"]["max"].get<double>(), 100.0 * j["within_1px_fraction"].get<double>());
  });
}

}  // namespace crackscan::app
