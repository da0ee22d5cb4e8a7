// report.html (pipeline/report.h renders it): cloud overviews, the interactive 3D view
// (report_viewer.h), the crack maps of the measurement stage when it wrote them, the crack
// inventory with image crops per station, and with --gt the evaluation against the simulator's
// ground truth (08-report/eval.json): widths (table 6), odometry, 2D masks and 3D crack points.
#include "pipeline/stages/report.h"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <unordered_map>

#include "core/atomic_file.h"
#include "core/calibration.h"
#include "fusion/driver.h"
#include "fusion/normals.h"
#include "fusion/semantic_eval.h"
#include "io/ply.h"
#include "io/tum.h"
#include "lio/trajectory_eval.h"
#include "measure/evaluate.h"
#include "measure/inventory.h"
#include "measure/measure3d.h"
#include "measure/stations.h"
#include "pipeline/report.h"
#include "pipeline/stage_context.h"
#include "pipeline/stages/keyframes.h"
#include "seg/mask_eval.h"
#include "sim/scene.h"

namespace crackscan::pipeline {
namespace {
namespace fs = std::filesystem;

// " (near J1 (joint) 90, elsewhere 311, ...)": where the false stations lie, most frequent first.
std::string offCrackCauses(const measure::EvaluationResult& ev) {
  if (ev.off_crack_causes.empty()) return "";
  std::string s = " (near: ";
  for (std::size_t i = 0; i < ev.off_crack_causes.size(); ++i)
    s += fmt::format("{}{} {}", i ? ", " : "", ev.off_crack_causes[i].first, ev.off_crack_causes[i].second);
  return s + ")";
}

std::string nowText() {
  const std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&t));
  return buf;
}

/// Which reference stations some keyframe images (measure::stationsInView) at the TRUE camera
/// poses of the ground truth (gt_camera.tum at the keyframe stamps), with the keyframes' scaled
/// intrinsics, the measurement's angle and footprint limits and occlusion by the simulated scene
/// (scene.yaml). Empty (every station counts) when the ground truth lacks the poses.
std::vector<bool> referenceStationsInView(const StageContext& ctx, const measure::GroundTruth& gt,
                                       const std::vector<Keyframe>& kfs) {
  const std::string gt_camera = (fs::path(ctx.inputs.gt_dir) / "gt_camera.tum").string();
  if (!fs::exists(gt_camera)) {
    ctx.warn("report: " + gt_camera + " missing: every reference station counts as in view");
    return {};
  }
  const Trajectory T_world_camera = io::readTum(gt_camera);
  std::vector<Pose> poses;
  for (const auto& k : kfs)
    if (const auto T = T_world_camera.tryAt(k.stamp)) poses.push_back(*T);
  if (poses.size() < kfs.size())
    ctx.warn(fmt::format("report: {} of {} keyframes lie outside {}", kfs.size() - poses.size(), kfs.size(), gt_camera));
  measure::InViewOptions vo;
  vo.max_incidence_deg = ctx.options.measurement.stations.max_view_angle_deg;
  vo.max_footprint_mm_per_px = ctx.options.measurement.stations.max_footprint_mm_per_px;
  measure::RaycastFn raycast;
  try {
    const std::shared_ptr<const sim::Scene> scene = loadGroundTruthScene(ctx.inputs.gt_dir);
    raycast = [scene](const Vec3& o, const Vec3& d, double max_t) -> std::optional<double> {
      const auto hit = scene->raycast({o, d}, 1e-6, max_t);
      return hit ? std::optional<double>(hit->t) : std::nullopt;
    };
  } catch (const std::exception& e) {
    ctx.warn(std::string("report: in-view reference stations are not tested for occlusion: ") + e.what());
  }
  const Calibration calib = loadCalibration(ctx.file("keyframes/calibration.yaml"));
  const measure::InViewResult r = measure::stationsInView(gt.stations, poses, calib.camera, vo, raycast);
  std::map<std::string, std::size_t> why;
  for (const auto& w : r.reason) ++why[w];
  std::string text;
  for (const auto& [w, n] : why) text += fmt::format("{}{} {}", text.empty() ? "" : ", ", w, n);
  spdlog::info("report: {} of {} reference stations in view of {} keyframes ({})", r.stations_in_view,
               gt.stations.size(), poses.size(), text);
  return r.in_view;
}


/// Crop around a measured pixel with the mask overlaid (red), the edges (green) and the centre (blue).
cv::Mat stationCrop(const cv::Mat& image, const cv::Mat& mask, const measure::StationView& v, int out_px) {
  const double half_w = (v.edge_right_px - v.edge_left_px).norm() / 2;
  const int half = static_cast<int>(std::clamp(6.0 * half_w + 12.0, 16.0, 60.0));
  const cv::Rect roi = cv::Rect(static_cast<int>(v.pixel.x()) - half, static_cast<int>(v.pixel.y()) - half, 2 * half + 1,
                                2 * half + 1) &
                       cv::Rect(0, 0, image.cols, image.rows);
  if (roi.area() <= 0) return {};
  cv::Mat c = image(roi).clone();
  if (c.channels() == 1) cv::cvtColor(c, c, cv::COLOR_GRAY2BGR);
  const double s = static_cast<double>(out_px) / std::max(roi.width, roi.height);
  cv::resize(c, c, {}, s, s, cv::INTER_NEAREST);
  cv::Mat m;
  if (!mask.empty()) {
    cv::resize(mask(roi), m, c.size(), 0, 0, cv::INTER_NEAREST);
    cv::Mat red(c.size(), CV_8UC3, cv::Scalar(0, 0, 255)), blend;
    cv::addWeighted(c, 0.65, red, 0.35, 0, blend);
    blend.copyTo(c, m > 0);
  }
  auto P = [&](const Vec2& p) {
    return cv::Point2d((p.x() - roi.x + 0.5) * s, (p.y() - roi.y + 0.5) * s);
  };
  cv::line(c, P(v.edge_left_px), P(v.edge_right_px), {0, 200, 0}, 1, cv::LINE_AA);
  cv::circle(c, P(v.edge_left_px), 3, {0, 220, 0}, -1, cv::LINE_AA);
  cv::circle(c, P(v.edge_right_px), 3, {0, 220, 0}, -1, cv::LINE_AA);
  cv::circle(c, P(v.pixel), 2, {255, 80, 0}, -1, cv::LINE_AA);
  return c;
}

/// World direction drawn upwards in the 3D view. The odometry's world is the first IMU frame,
/// not levelled: take the cameras' mean "up" (-y of each keyframe camera; a handheld camera is
/// mostly held level), snapped to a world axis within 30 deg (the simulator's and most rigs' frames
/// are axis-aligned); world z without keyframes.
Eigen::Vector3f viewerUp(const std::vector<Keyframe>& kfs) {
  Eigen::Vector3d u = Eigen::Vector3d::Zero();
  for (const auto& k : kfs) u += -k.T_world_camera.linear().col(1);
  if (kfs.empty() || u.norm() < 0.3 * kfs.size()) return Eigen::Vector3f::UnitZ();
  u.normalize();
  Eigen::Index axis = 0;
  u.cwiseAbs().maxCoeff(&axis);
  if (std::abs(u[axis]) > std::cos(30.0 * M_PI / 180)) {
    const double sign = u[axis] > 0 ? 1 : -1;
    u.setZero();
    u[axis] = sign;
  }
  return u.cast<float>();
}

/// The 3D view's data: the whole fused cloud (points no camera saw in grey), the crack centre
/// lines with the width of the nearest measured station along them and the normal of the nearest
/// station turned towards its camera, the device path and the keyframe cameras.
ViewerData viewerData(const StageContext& ctx, const io::PointCloud& cloud, const measure::CrackInventory& inv,
                      const std::vector<Keyframe>& kfs) {
  ViewerData v;
  v.options.max_points = static_cast<std::size_t>(ctx.options.report.viewer_max_points);
  v.options.initial_points = static_cast<std::size_t>(ctx.options.report.viewer_initial_points);
  v.source = "06-fusion/fused.ply";
  v.source_points = cloud.size();
  v.cloud.xyz = cloud.xyz;
  const bool has_rgb = cloud.has("red") && cloud.has("green") && cloud.has("blue");
  const bool has_vc = cloud.has("view_count");
  if (has_rgb) {
    const auto &r = cloud.field("red"), &g = cloud.field("green"), &b = cloud.field("blue");
    v.cloud.rgb.resize(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      if (has_vc && cloud.field("view_count")[i] <= 0) {
        v.cloud.rgb[i] = {150, 150, 150};
        continue;
      }
      auto u8 = [](double x) { return static_cast<std::uint8_t>(std::clamp(x, 0.0, 255.0)); };
      v.cloud.rgb[i] = {u8(r[i]), u8(g[i]), u8(b[i])};
    }
  }
  if (cloud.has("crack_prob")) {
    const auto& p = cloud.field("crack_prob");
    v.cloud.crack_prob.assign(p.begin(), p.end());
  }
  if (cloud.has("crack_label")) {
    const auto& l = cloud.field("crack_label");
    v.cloud.crack_label.resize(l.size());
    for (std::size_t i = 0; i < l.size(); ++i) v.cloud.crack_label[i] = l[i] > 0;
  }
  auto cameraOf = [&](int view) -> std::optional<Vec3> {
    if (view < 0 || view >= static_cast<int>(inv.views.size())) return std::nullopt;
    return inv.views[view].T_world_camera.translation();
  };
  for (const auto& c : inv.cracks) {
    ViewerCrack vc;
    vc.id = c.id;
    vc.length_mm = c.length_mm;
    vc.max_width_mm = c.max_width_mm;
    vc.mean_width_mm = c.mean_width_mm;
    vc.stations_measured = c.stations_measured;
    vc.stations = c.stations.size();
    // Station normals turned towards a camera that saw them (the best used view, else any).
    std::vector<Vec3> normals;
    for (const auto& s : c.stations) {
      Vec3 n = s.n_world.norm() > 1e-9 ? s.n_world.normalized() : Vec3::Zero();
      std::optional<Vec3> cam;
      double best = -1;
      for (const auto& sv : s.views)
        if (sv.weight > best && cameraOf(sv.view)) {
          best = sv.weight;
          cam = cameraOf(sv.view);
        }
      if (!cam && !c.views.empty()) cam = cameraOf(c.views.front());
      if (cam && n.dot(*cam - s.p_world) < 0) n = -n;
      normals.push_back(n);
    }
    const double reach_m = 1.5e-3 * std::max(inv.spacing_mm, 1.0);
    for (const Vec3& p : c.polyline) {
      vc.polyline.push_back(p.cast<float>());
      double best_any = std::numeric_limits<double>::infinity(), best_meas = best_any;
      std::size_t any = 0, meas = c.stations.size();
      for (std::size_t k = 0; k < c.stations.size(); ++k) {
        const double d = (c.stations[k].p_world - p).squaredNorm();
        if (d < best_any) best_any = d, any = k;
        if (c.stations[k].measured() && d < best_meas) best_meas = d, meas = k;
      }
      vc.width_mm.push_back(meas < c.stations.size() && std::sqrt(best_meas) <= reach_m
                                ? static_cast<float>(c.stations[meas].width_mm)
                                : std::numeric_limits<float>::quiet_NaN());
      vc.normal.push_back(c.stations.empty() ? Eigen::Vector3f(Eigen::Vector3f::Zero()) : Eigen::Vector3f(normals[any].cast<float>()));
    }
    v.cracks.push_back(std::move(vc));
  }
  // Keep the trajectory alive: a range-for over a member of a temporary reads freed memory.
  const Trajectory trajectory = ctx.trajectory();
  for (const auto& p : trajectory.poses()) v.path.push_back(p.T.translation().cast<float>());
  for (const auto& k : kfs)
    v.keyframes.push_back({k.T_world_camera.translation().cast<float>(), k.T_world_camera.linear().col(2).cast<float>()});
  v.up = viewerUp(kfs);
  v.frame = "world (the odometry's first IMU frame)";
  return v;
}

/// The measurement stage's crack maps (07-measurement/crackmaps.json: {"faces": [{"name", "svg",
/// ...}]}), when it wrote them; a face whose SVG is missing or unsafe is left out with a warning.
std::vector<ReportCrackMap> crackMaps(const StageContext& ctx) {
  std::vector<ReportCrackMap> maps;
  const fs::path index = ctx.file("measurement/crackmaps.json");
  if (!fs::exists(index)) return maps;
  try {
    const nlohmann::json j = readJson(index.string());
    if (!j.contains("faces") || !j["faces"].is_array()) throw std::runtime_error("no \"faces\" list");
    for (const auto& f : j["faces"]) {
      if (!f.is_object() || !f.contains("svg") || !f["svg"].is_string()) {
        ctx.warn("report: " + index.string() + ": a face without an \"svg\" file name is left out");
        continue;
      }
      const fs::path svg = index.parent_path() / fs::path(f["svg"].get<std::string>()).filename();
      ReportCrackMap m;
      m.name = f.contains("name") && f["name"].is_string() ? f["name"].get<std::string>() : svg.stem().string();
      std::vector<std::string> notes;
      for (const char* key : {"kind", "cracks", "width_mm", "height_mm", "unrolled"})
        if (f.contains(key) && (f[key].is_primitive()) && !f[key].is_null())
          notes.push_back(std::string(key) + " " + (f[key].is_string() ? f[key].get<std::string>() : f[key].dump()));
      for (std::size_t k = 0; k < notes.size(); ++k) m.caption += (k ? ", " : "") + notes[k];
      try {
        std::ifstream in(svg, std::ios::binary);
        if (!in) throw std::runtime_error("cannot be read");
        const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        m.svg = inlineSvg(text, svg.string());
        maps.push_back(std::move(m));
      } catch (const std::exception& e) {
        ctx.warn(std::string("report: crack map left out: ") + svg.string() + ": " + e.what());
      }
    }
  } catch (const std::exception& e) {
    ctx.warn("report: crack maps left out: " + index.string() + ": " + e.what());
  }
  return maps;
}

void run(StageContext& ctx) {
  const PipelineOptions& o = ctx.options;
  const RunInputs& in = ctx.inputs;
  const std::string& out = ctx.outDir();
  ReportData d;
  d.title = "crackscan report: " + fs::path(in.recording).filename().string();
  d.created = "generated " + nowText();
  d.inputs = {{"recording", in.recording}, {"calibration", in.calibration}, {"output folder", out}};
  if (!in.trajectory.empty()) d.inputs.push_back({"trajectory (handed in)", in.trajectory});
  if (!in.gt_dir.empty()) d.inputs.push_back({"ground truth", in.gt_dir});
  d.settings_yaml = toYaml(o);

  // Cloud overview.
  const io::PointCloud cloud = io::readCloud(ctx.file("fusion/fused.ply"));
  {
    std::vector<Eigen::Vector3f> xyz;
    std::vector<std::array<std::uint8_t, 3>> rgb;
    std::vector<std::uint8_t> label;
    const bool has_rgb = cloud.has("red"), has_vc = cloud.has("view_count"), has_l = cloud.has("crack_label");
    std::size_t cracks = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      if (has_vc && cloud.field("view_count")[i] <= 0) continue;  // only what the cameras saw
      xyz.push_back(cloud.xyz[i]);
      if (has_rgb)
        rgb.push_back({static_cast<std::uint8_t>(cloud.field("red")[i]), static_cast<std::uint8_t>(cloud.field("green")[i]),
                       static_cast<std::uint8_t>(cloud.field("blue")[i])});
      label.push_back(has_l && cloud.field("crack_label")[i] > 0);
      cracks += label.back();
    }
    const int px = o.report.overview_px;
    d.overview.push_back({"top view", renderCloudOrtho(xyz, rgb, label, OrthoView::kTop, px),
                          fmt::format("{} observed points of {}, {} crack points (red); orthographic, looking down",
                                      xyz.size(), cloud.size(), cracks)});
    d.overview.push_back({"side view", renderCloudOrtho(xyz, rgb, label, OrthoView::kFront, px),
                          "orthographic, looking along +y"});
    d.overview.push_back({"bottom view", renderCloudOrtho(xyz, rgb, label, OrthoView::kBottom, px),
                          "orthographic, looking up"});
  }

  // Inventory.
  const measure::CrackInventory inv = measure::readInventoryJson(ctx.file("measurement/measurement.json"));
  const auto kfs = readKeyframes(ctx.file("keyframes/keyframes.json"));
  std::unordered_map<std::string, cv::Mat> image_cache;
  auto viewImage = [&](int view, bool mask) -> cv::Mat {
    if (view < 0 || view >= static_cast<int>(inv.views.size())) return {};
    const auto& vi = inv.views[view];
    const std::string file = mask ? vi.mask : vi.image;
    if (file.empty()) return {};
    auto it = image_cache.find(file);
    if (it != image_cache.end()) return it->second;
    if (image_cache.size() > 64) image_cache.clear();
    cv::Mat m = cv::imread(file, mask ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
    image_cache[file] = m;
    return m;
  };
  std::optional<measure::EvaluationResult> ev;
  // The run's world is the odometry's (the first IMU frame); the simulator's is its own. Relate
  // them by the SE(3) fit of the trajectory (report.gt_align = se3, the aligned ATE's frame), or
  // at the first pose without fitting (first): T_gt_est = T_gt(t0) * T_est(t0)^-1. At the first
  // pose a 0.3 deg error of the initial gravity tilts the far end of a 1.6 m slab by ~8 mm, more
  // than the station match radius.
  Pose T_gt_est = Pose::Identity(), T_gt_est_first = Pose::Identity();
  std::string frame_note = "run and ground truth share the world frame (no gt_body.tum)";
  if (!in.gt_dir.empty()) {
    const std::string gt_body = (fs::path(in.gt_dir) / "gt_body.tum").string();
    if (fs::exists(gt_body)) {
      const Trajectory est = ctx.trajectory(), gt = io::readTum(gt_body);
      if (!est.empty() && gt.contains(est.startTime())) {
        T_gt_est = T_gt_est_first = lio::relateFrames(est, gt, "first");
        frame_note = "run frame related to the ground truth's at the first trajectory pose (no fit)";
      }
      if (!est.empty() && o.report.gt_align == "se3") {
        T_gt_est = lio::relateFrames(est, gt, "se3");
        frame_note = "run frame related to the ground truth's by the SE(3) fit of the trajectory (as the aligned ATE)";
      }
    }
    measure::CrackInventory inv_gt = inv;
    for (auto& c : inv_gt.cracks) {
      for (auto& p : c.polyline) p = T_gt_est * p;
      for (auto& s : c.stations) {
        s.p_world = T_gt_est * s.p_world;
        s.n_world = T_gt_est.linear() * s.n_world;
        s.tangent = T_gt_est.linear() * s.tangent;
      }
    }
    measure::EvaluationOptions eo;
    eo.match_radius_mm = o.report.gt_match_radius_mm;
    const measure::GroundTruth gt = measure::readGroundTruth(in.gt_dir);
    eo.in_view = referenceStationsInView(ctx, gt, kfs);
    ev = measure::evaluateInventory(inv_gt, gt, eo);
  }
  std::size_t measured = 0, stations = 0;
  double max_w = 0;
  for (const auto& c : inv.cracks) {
    ReportCrack rc;
    rc.id = c.id;
    rc.length_mm = c.length_mm;
    rc.max_width_mm = c.max_width_mm;
    rc.mean_width_mm = c.mean_width_mm;
    rc.stations_measured = c.stations_measured;
    rc.views = c.views.size();
    max_w = std::max(max_w, c.max_width_mm);
    measured += c.stations_measured;
    stations += c.stations.size();
    std::vector<const measure::Station*> ok;
    for (const auto& s : c.stations) {
      ReportStation st;
      st.id = s.id;
      st.s_mm = s.s_mm;
      st.width_mm = s.measured() ? s.width_mm : std::numeric_limits<double>::quiet_NaN();
      st.uncertainty_mm = s.uncertainty_mm;
      st.views_used = s.views_used;
      st.views_seen = s.views_seen;
      st.footprint_mm_per_px = s.best_footprint_mm_per_px;
      st.p_world = {s.p_world.x(), s.p_world.y(), s.p_world.z()};
      st.status = s.status;
      rc.stations.push_back(st);
      if (s.measured()) ok.push_back(&s);
    }
    if (ev)
      for (const auto& row : ev->rows)
        if (row.crack_id == c.id && row.matched)
          for (const auto& s : c.stations)
            if (s.id == row.station_id) rc.reference.emplace_back(s.s_mm, row.reference_mm);
    // Crops: stations spread along the crack, each in its best used view; the finest of them is
    // the one the 3D view's crack panel shows.
    const int n = std::min<int>(o.report.crops_per_crack, static_cast<int>(ok.size()));
    double finest = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n; ++k) {
      const measure::Station& s = *ok[(2 * k + 1) * ok.size() / (2 * n)];
      const measure::StationView* best = nullptr;
      for (const auto& v : s.views)
        if (v.used && (!best || v.weight > best->weight)) best = &v;
      if (!best) continue;
      const cv::Mat img = viewImage(best->view, false);
      if (img.empty()) continue;
      const cv::Mat crop = stationCrop(img, viewImage(best->view, true), *best, o.report.crop_px);
      if (crop.empty()) continue;
      if (best->footprint_mm_per_px < finest) {
        finest = best->footprint_mm_per_px;
        rc.best_crop = static_cast<int>(rc.crops.size());
      }
      const std::string vname = best->view < static_cast<int>(inv.views.size())
                                    ? formatStampSeconds6(inv.views[best->view].stamp)
                                    : std::to_string(best->view);
      rc.crops.push_back({fmt::format("station {} (s = {:.0f} mm)", s.id, s.s_mm), crop,
                          fmt::format("width {:.3f} mm (this view {:.3f}), {:.3f} mm/px, {:.0f} deg, image {}; red: mask, green: edges",
                                      s.width_mm, best->width_mm, best->footprint_mm_per_px, best->view_angle_deg, vname)});
    }
    d.cracks.push_back(std::move(rc));
  }
  d.summary = {{"cracks", std::to_string(inv.cracks.size())},
               {"stations measured", fmt::format("{} of {} (every {:.0f} mm)", measured, stations, inv.spacing_mm)},
               {"largest width", fmt::format("{:.3f} mm", max_w)},
               {"keyframes", std::to_string(kfs.size())},
               {"cloud points", std::to_string(cloud.size())},
               {"width method", inv.width_method},
               {"refinement", ctx.manifest.find("refinement") ? ctx.manifest.find("refinement")->status : "-"}};
  ctx.result.summary = {{"cracks", inv.cracks.size()}, {"stations", stations}, {"measured", measured}, {"max_width_mm", max_w}};

  // Ground truth.
  if (ev) {
    ReportGt g;
    double pos_sum = 0;
    for (const auto& row : ev->rows) {
      if (row.reference_mm < o.report.gt_width_threshold_mm) continue;
      GtRow gr;
      gr.id = fmt::format("{} #{}", row.crack, row.gt_id);
      gr.reference_mm = row.reference_mm;
      gr.calculated_mm = row.measured ? row.calculated_mm : std::numeric_limits<double>::quiet_NaN();
      gr.ae_mm = row.ae_mm;
      gr.re_percent = 100 * row.re;
      gr.distance_mm = row.matched ? row.distance_mm : std::numeric_limits<double>::quiet_NaN();
      gr.status = row.status;
      g.rows.push_back(gr);
      pos_sum += row.distance_mm;
    }
    (void)pos_sum;
    g.measurement = {
        {"reference stations", std::to_string(ev->reference_stations)},
        {"in view of a keyframe", fmt::format("{} (true poses, occlusion, angle and footprint limits)", ev->reference_in_view)},
        {"measured (share of those in view / of all)", fmt::format("{} ({:.1f} % / {:.1f} %)", ev->measured_in_view,
                                                                   100 * ev->share_measured, 100 * ev->share_measured_all)},
        {"mean absolute error (MAE)", fmt::format("{:.3f} mm (paper 0.09 mm)", ev->mean_abs_error_mm)},
        {"mean relative error", fmt::format("{:.1f} % (paper 14.4 %)", 100 * ev->mean_rel_error)},
        {"median absolute error", fmt::format("{:.3f} mm", ev->median_abs_error_mm)},
        {"max absolute error", fmt::format("{:.3f} mm", ev->max_error_mm)},
        {"MAE mask edges / grey-level profile", fmt::format("{:.3f} / {:.3f} mm", ev->mean_abs_error_mask_mm, ev->mean_abs_error_profile_mm)},
        {"station position error (cross-track) mean / median / max",
         fmt::format("{:.2f} / {:.2f} / {:.2f} mm", ev->mean_position_error_mm, ev->median_position_error_mm,
                     ev->max_position_error_mm)},
        {"measured stations off any true crack", fmt::format("{} of {}{}", ev->stations_off_crack, ev->stations_total,
                                                              offCrackCauses(*ev))},
        {"reference cracks found", fmt::format("{} of {}", ev->cracks_found, ev->cracks_reference)}};
    measure::writeEvaluationJson(*ev, ctx.own("eval.json"));
    ctx.result.summary["gt"] = {{"mae_mm", ev->mean_abs_error_mm}, {"mre", ev->mean_rel_error},
                          {"share_measured", ev->share_measured}, {"share_measured_all", ev->share_measured_all},
                          {"position_error_mm", ev->mean_position_error_mm}};
    // Odometry.
    const std::string gt_body = (fs::path(in.gt_dir) / "gt_body.tum").string();
    if (fs::exists(gt_body)) {
      try {
        // "raw" = the estimate put into the ground truth's frame at the first pose.
        Trajectory est_gt;
        const Trajectory est = io::readTum(ctx.file("odometry/trajectory_lidar.tum"));
        for (const auto& p : est.poses())
          est_gt.push_back({p.t, T_gt_est_first * p.T});
        const auto te = lio::evaluateTrajectory(est_gt, io::readTum(gt_body));
        g.odometry = {{"ATE RMSE (frames related at the first pose)", fmt::format("{:.2f} mm", 1e3 * te.ate_raw.rmse_m)},
                      {"ATE RMSE (SE(3)-aligned)", fmt::format("{:.2f} mm", 1e3 * te.ate_aligned.rmse_m)},
                      {"rotation RMSE (first-pose frames)", fmt::format("{:.3f} deg", te.ate_raw.rot_rmse_deg)},
                      {"RPE", fmt::format("{:.3f} % over {:.2f} m", te.rpe.trans_percent, te.rpe.delta_m)},
                      {"poses / path length", fmt::format("{} / {:.2f} m", te.matched, te.gt_length_m)}};
        ctx.result.summary["gt"]["ate_rmse_mm"] = 1e3 * te.ate_raw.rmse_m;
      } catch (const std::exception& e) {
        ctx.warn(std::string("report: trajectory evaluation failed: ") + e.what());
      }
    }
    // Segmentation: 2D masks of the keyframes against the simulator's masks; 3D crack points.
    const std::string gt_masks = (fs::path(in.gt_dir) / "masks").string();
    if (fs::is_directory(gt_masks)) {
      seg::PixelCounts base_s, base_t, fin_s, fin_t;
      std::size_t n = 0;
      for (const auto& k : kfs) {
        const std::string gm = fusion::findMask(gt_masks, k.stamp, k.index);
        if (gm.empty()) continue;
        const cv::Mat g8 = cv::imread(gm, cv::IMREAD_GRAYSCALE);
        const cv::Mat b = cv::imread(ctx.file("segmentation/masks") + "/" + k.name + ".png", cv::IMREAD_GRAYSCALE);
        const cv::Mat f = cv::imread(ctx.file("refinement/masks") + "/" + k.name + ".png", cv::IMREAD_GRAYSCALE);
        if (g8.empty() || b.empty() || f.empty() || b.size() != g8.size() || f.size() != g8.size()) continue;
        seg::countMasks(b, g8, 2, &base_s, &base_t);
        seg::countMasks(f, g8, 2, &fin_s, &fin_t);
        ++n;
      }
      auto row = [](const seg::PixelCounts& c) {
        return fmt::format("IoU {:.3f}, precision {:.3f}, recall {:.3f}", c.iou(), c.precision(), c.recall());
      };
      g.segmentation.push_back({"keyframes compared with the true masks", std::to_string(n)});
      g.segmentation.push_back({"2D base masks, strict", row(base_s)});
      g.segmentation.push_back({"2D base masks, 2 px tolerance", row(base_t)});
      g.segmentation.push_back({"2D final masks, strict", row(fin_s)});
      g.segmentation.push_back({"2D final masks, 2 px tolerance", row(fin_t)});
      ctx.result.summary["gt"]["mask_iou_2px"] = fin_t.iou();
    }
    const std::string gt_cracks = (fs::path(in.gt_dir) / "cracks.json").string();
    if (fs::exists(gt_cracks)) {
      try {
        std::vector<std::uint8_t> pred;
        std::vector<std::uint16_t> vc;
        fusion::labelsFromCloud(cloud, &pred, &vc);
        fusion::SemanticEvalOptions so;
        const double spacing = fusion::medianPointSpacing(cloud.xyz);
        so.tolerance_m = spacing;
        std::vector<Eigen::Vector3f> xyz_gt(cloud.xyz.size());
        for (std::size_t i = 0; i < xyz_gt.size(); ++i) xyz_gt[i] = (T_gt_est * cloud.xyz[i].cast<double>()).cast<float>();
        const auto truth = fusion::crackGroundTruth(xyz_gt, fusion::readGtCracks(gt_cracks), so);
        const auto sm = fusion::evaluateSemantic(pred, vc, truth, so);
        g.segmentation.push_back(
            {fmt::format("3D crack points (tolerance = point spacing {:.2f} mm)", spacing * 1e3),
             fmt::format("IoU {:.3f}, precision {:.3f}, recall {:.3f} ({} true, {} predicted)", sm.all.iou,
                         sm.all.precision, sm.all.recall, sm.gt_crack_points, sm.predicted_crack_points)});
        g.segmentation.push_back({"points observed", fmt::format("{:.1f} %", 100 * sm.observed_fraction)});
      } catch (const std::exception& e) {
        ctx.warn(std::string("report: semantic evaluation failed: ") + e.what());
      }
    }
    g.note = "Reference: the simulator's stations every 10 mm with their true widths, matched to the nearest "
             "measured station within " + fmt::format("{:.1f}", o.report.gt_match_radius_mm) + " mm; " + frame_note + ".";
    d.gt = std::move(g);
  }

  d.viewer = viewerData(ctx, cloud, inv, kfs);
  d.crack_maps = crackMaps(ctx);

  // Timings: the stages so far plus this one (its time is not known yet; shown as the sum so far).
  d.timings = ctx.timings();
  d.warnings = ctx.result.warnings;
  writeFileAtomically(ctx.path("report.html"), renderReportHtml(d));
  ctx.record.summary = {{"detail", fmt::format("{} cracks{}", inv.cracks.size(), ev ? ", with ground truth" : "")}};
}


}  // namespace

StageDef reportStage() {
  return {"report", "08-report",
          {"odometry/trajectory_imu.tum", "keyframes/keyframes.json", "keyframes/images", "refinement/masks",
           "fusion/fused.ply", "measurement/measurement.json", "keyframes/calibration.yaml"},
          {}, {"report.html", "timings.json"}, {"report"}, run};
}

}  // namespace crackscan::pipeline
