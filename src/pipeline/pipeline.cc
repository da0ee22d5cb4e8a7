#include "pipeline/pipeline.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <unordered_map>

#include "cloud/clean.h"
#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/progress.h"
#include "fusion/driver.h"
#include "fusion/normals.h"
#include "fusion/poses.h"
#include "fusion/semantic_eval.h"
#include "io/pcd.h"
#include "io/ply.h"
#include "io/recording.h"
#include "io/tum.h"
#include "lio/odometry.h"
#include "lio/outputs.h"
#include "lio/trajectory_eval.h"
#include "measure/evaluate.h"
#include "measure/inventory.h"
#include "measure/measure3d.h"
#include "refine/classic_segmenter.h"
#include "refine/refine.h"
#include "sim/scene.h"
#include "sim/scene_spec.h"
#ifdef CRACKSCAN_PIPELINE_WITH_TORCH
#include <torch/torch.h>

#include "seg/infer.h"
#include "seg/model_io.h"
#endif
#ifdef CRACKSCAN_PIPELINE_WITH_SAM
#include "sam/sam_segmenter.h"
#endif

namespace crackscan::pipeline {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// " (near J1 (joint) 90, elsewhere 311, ...)": where the false stations lie, most frequent first.
std::string offCrackCauses(const measure::EvaluationResult& ev) {
  if (ev.off_crack_causes.empty()) return "";
  std::string s = " (near: ";
  for (std::size_t i = 0; i < ev.off_crack_causes.size(); ++i)
    s += fmt::format("{}{} {}", i ? ", " : "", ev.off_crack_causes[i].first, ev.off_crack_causes[i].second);
  return s + ")";
}

// Fast PNG (level 1): full-resolution images and maps at the default level took about a second each.
const std::vector<int> kFastPng = {cv::IMWRITE_PNG_COMPRESSION, 1};

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string path(const std::string& out, const std::string& rel) { return (fs::path(out) / rel).string(); }

std::string nowText() {
  const std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&t));
  return buf;
}

json readJson(const std::string& p) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error(p + ": cannot open");
  try {
    return json::parse(in);
  } catch (const std::exception& e) {
    throw std::runtime_error(p + ": not valid JSON (" + e.what() + ")");
  }
}

json poseJson(const Pose& T) {
  const Quat q(T.linear());
  const Vec3 t = T.translation();
  return {{"t", {t.x(), t.y(), t.z()}}, {"q_xyzw", {q.x(), q.y(), q.z(), q.w()}}};
}

/// Empties a stage folder (a rerun must not mix with old outputs).
std::string freshDir(const std::string& out, Stage s) {
  const fs::path d = fs::path(out) / stageDir(s);
  std::error_code ec;
  fs::remove_all(d, ec);
  ensureDirectory(d.string());
  return d.string();
}

/// Camera model for images of `w` x `h`: the calibration's, or a uniformly scaled copy; otherwise
/// an error naming both sizes.
CameraModel cameraForSize(const CameraModel& cam, int w, int h, const std::string& what, const std::string& calib) {
  if (w == cam.width && h == cam.height) return cam;
  const double fx = static_cast<double>(w) / cam.width, fy = static_cast<double>(h) / cam.height;
  if (std::abs(fx - fy) * std::max(cam.width, cam.height) < 1.0) {
    CameraModel c = cam.scaled(fx);
    c.width = w;
    c.height = h;
    return c;
  }
  throw std::runtime_error(what + " is " + std::to_string(w) + "x" + std::to_string(h) + " but the calibration " +
                           calib + " has camera.resolution " + std::to_string(cam.width) + "x" +
                           std::to_string(cam.height) + " (not a uniform scale): calibration mismatch");
}

struct Keyframe {
  std::size_t index = 0;  ///< in the recording
  TimeNs stamp = 0;
  std::string name;       ///< "<stamp s, 6 decimals>"
  Pose T_world_camera = Pose::Identity();
};

std::vector<Keyframe> readKeyframes(const std::string& out) {
  const std::string p = path(out, StageFiles::kKeyframes);
  const json j = readJson(p);
  std::vector<Keyframe> v;
  try {
    for (const auto& e : j.at("keyframes")) {
      Keyframe k;
      k.index = e.at("index").get<std::size_t>();
      k.stamp = e.at("stamp_ns").get<TimeNs>();
      k.name = e.at("name").get<std::string>();
      const auto t = e.at("T_world_camera").at("t");
      const auto q = e.at("T_world_camera").at("q_xyzw");
      k.T_world_camera = makePose(Quat(q[3].get<double>(), q[0].get<double>(), q[1].get<double>(), q[2].get<double>()),
                                  Vec3(t[0].get<double>(), t[1].get<double>(), t[2].get<double>()));
      v.push_back(k);
    }
  } catch (const json::exception& e) {
    throw std::runtime_error(p + ": bad keyframe entry (" + e.what() + ")");
  }
  return v;
}

cv::Mat readImageOrThrow(const std::string& p, int flags) {
  cv::Mat m = cv::imread(p, flags);
  if (m.empty()) throw std::runtime_error(p + ": cannot read image");
  return m;
}

/// Pixel-level agreement of binary masks.
struct PixelCounts {
  std::uint64_t tp = 0, fp = 0, fn = 0;
  double iou() const { return tp + fp + fn ? static_cast<double>(tp) / (tp + fp + fn) : 0.0; }
  double precision() const { return tp + fp ? static_cast<double>(tp) / (tp + fp) : 0.0; }
  double recall() const { return tp + fn ? static_cast<double>(tp) / (tp + fn) : 0.0; }
};
/// Strict counts, and with `tol` px of tolerance (a prediction within tol of the truth is right,
/// a true pixel within tol of a prediction is found).
void countMasks(const cv::Mat& pred, const cv::Mat& gt, int tol, PixelCounts* strict, PixelCounts* tolerant) {
  const cv::Mat p = pred > 0, g = gt > 0;
  strict->tp += cv::countNonZero(p & g);
  strict->fp += cv::countNonZero(p & ~g);
  strict->fn += cv::countNonZero(~p & g);
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * tol + 1, 2 * tol + 1});
  cv::Mat pd, gd;
  cv::dilate(p, pd, k);
  cv::dilate(g, gd, k);
  const std::uint64_t tp_p = cv::countNonZero(p & gd), tp_g = cv::countNonZero(g & pd);
  tolerant->tp += std::min(tp_p, tp_g);
  tolerant->fp += cv::countNonZero(p) - tp_p;
  tolerant->fn += cv::countNonZero(g) - tp_g;
}

class Runner {
 public:
  Runner(const RunInputs& in, const PipelineOptions& o) : in_(in), o_(o), out_(in.out_dir) {}

  RunResult run() {
    o_.check();
    ensureDirectory(out_);
    const Stage from = in_.from.value_or(Stage::kOdometry);
    const Stage to = in_.to.value_or(Stage::kReport);
    if (in_.from) validateResume(out_, from);
    manifest_ = in_.from ? Manifest::load(out_) : Manifest{};
    manifest_.clearFrom(from);
    manifest_.inputs = {{"recording", in_.recording}, {"calibration", in_.calibration}, {"gt", in_.gt_dir},
                        {"trajectory", in_.trajectory}, {"config", in_.config_file}, {"from", toString(from)}};
    writeFileAtomically(path(out_, "config.yaml"), toYaml(o_));
    calib_ = loadCalibration(in_.calibration);
    for (Stage s : allStages()) {
      if (s < from || s > to) continue;
      const auto t0 = Clock::now();
      spdlog::info("[{}/{}] {}", static_cast<int>(s) + 1, kStageCount, toString(s));
      StageRecord r;
      r.stage = s;
      r.status = "done";
      runStage(s, r);
      r.seconds = since(t0);
      spdlog::info("[{}/{}] {} {} in {:.1f} s", static_cast<int>(s) + 1, kStageCount, toString(s), r.status,
                   r.seconds);
      manifest_.set(r);
      manifest_.save(out_);
      writeTimings();
    }
    res_.timings = timings();
    res_.timings_json = path(out_, "timings.json");
    // Final products, also when they come from an earlier run (--from).
    auto existing = [&](const char* f) { return fs::exists(path(out_, f)) ? path(out_, f) : std::string(); };
    res_.cloud_ply = existing("cloud.ply");
    res_.cracks_json = existing("cracks.json");
    res_.cracks_csv = existing("cracks.csv");
    res_.report_html = existing("report.html");
    return res_;
  }

 private:
  std::vector<StageTiming> timings() const {
    std::vector<StageTiming> v;
    const Stage from = in_.from.value_or(Stage::kOdometry);
    for (const auto& r : manifest_.records) {
      StageTiming t;
      t.stage = toString(r.stage);
      t.status = r.stage < from ? "resumed (earlier run)" : r.status;
      t.seconds = r.seconds;
      if (r.summary.contains("detail")) t.detail = r.summary["detail"].get<std::string>();
      v.push_back(t);
    }
    return v;
  }

  void writeTimings() const {
    json stages = json::array();
    double total = 0;
    for (const auto& t : timings()) {
      stages.push_back({{"stage", t.stage}, {"status", t.status}, {"seconds", t.seconds}, {"detail", t.detail}});
      total += t.seconds;
    }
    // The warnings go with the timings so that a script reading timings.json sees a bad stretch
    // of odometry (or any other stage's warning) without parsing the log.
    json j{{"stages", stages}, {"total_seconds", total}, {"warnings", res_.warnings}};
    for (const auto& r : manifest_.records)
      if (r.stage == Stage::kOdometry && r.summary.contains("quality")) j["odometry_quality"] = r.summary["quality"];
    writeFileAtomically(path(out_, "timings.json"), j.dump(1) + "\n");
  }

  void warn(const std::string& w) {
    spdlog::warn("{}", w);
    res_.warnings.push_back(w);
  }

  void runStage(Stage s, StageRecord& r) {
    switch (s) {
      case Stage::kOdometry: return odometry(r);
      case Stage::kCleaning: return cleaning(r);
      case Stage::kKeyframes: return keyframes(r);
      case Stage::kSegmentation: return segmentation(r);
      case Stage::kRefinement: return refinement(r);
      case Stage::kFusion: return fusion(r);
      case Stage::kMeasurement: return measurement(r);
      case Stage::kReport: return report(r);
    }
  }

  Trajectory trajectory() const { return io::readTum(path(out_, StageFiles::kTrajectory)); }

  // ------------------------------------------------------------ 1 odometry
  void odometry(StageRecord& r) {
    const std::string dir = freshDir(out_, Stage::kOdometry);
    io::ReadOptions ro;
    ro.read_images = false;
    ro.imu_acc_in_g = calib_.imu_acc_in_g;
    spdlog::info("reading {}", in_.recording);
    const io::Recording rec = io::readRecording(in_.recording, ro);
    for (const auto& w : rec.report.warnings) warn(w);
    if (rec.scans.empty())
      throw std::runtime_error(in_.recording + ": no LiDAR scans (topic " + ro.topics.lidar + ")");
    if (in_.trajectory.empty() && rec.imu.empty())
      throw std::runtime_error(in_.recording + ": no IMU samples (topic " + ro.topics.imu + "); the odometry needs them");
    if (!in_.trajectory.empty()) {
      handInTrajectory(rec, dir, r);
      return;
    }
    ProgressBar bar("odometry");
    const lio::OdometryResult res = lio::runOdometry(rec.scans, rec.imu, calib_.T_imu_lidar, o_.odometry, bar.callback());
    bar.finish();
    for (const auto& w : res.report.warnings) warn("odometry: " + w);
    if (res.lidar_trajectory.size() < 2)
      throw std::runtime_error("odometry produced " + std::to_string(res.lidar_trajectory.size()) +
                               " poses (initialisation: " + res.report.init.error + ")");
    lio::writeOdometryOutputs(dir, res, "pcd");
    r.outputs = {StageFiles::kTrajectory, StageFiles::kTrajectoryLidar, StageFiles::kDenseMap};
    r.summary = {{"scans", res.scans.size()},
                 {"scans_updated", res.report.scans_updated},
                 {"scans_degenerate", res.report.scans_degenerate},
                 {"dense_points", res.dense.p_world.size()},
                 {"processing_s", res.report.total_time_s},
                 {"data_s", res.report.data_duration_s},
                 {"quality", lio::qualityJson(res.report)},
                 {"detail", fmt::format("{} scans ({} ill-conditioned, {} suspect, {} lost), {:.1f} ms/scan, {} dense points",
                                        res.scans.size(), res.report.scans_degenerate, res.report.scans_suspect,
                                        res.report.scans_lost,
                                        res.scans.empty() ? 0.0 : 1e3 * res.report.total_time_s / res.scans.size(),
                                        res.dense.p_world.size())}};
    // A bad stretch must not pass silently: everything downstream is placed with this trajectory.
    if (!r.summary["quality"]["ok"].get<bool>())
      warn(fmt::format("odometry: the trajectory is not trustworthy in {} stretch(es) ({} suspect, {} lost scans; "
                       "01-odometry/scans.csv, column quality): crack positions there may be wrong",
                       res.report.bad_intervals.size(), res.report.scans_suspect, res.report.scans_lost));
  }

  /// --trajectory: the map is built by placing every LiDAR point with the trajectory interpolated
  /// at the point's own time (this undistorts the sweep too).
  void handInTrajectory(const io::Recording& rec, const std::string& dir, StageRecord& r) {
    const Trajectory traj = io::readTum(in_.trajectory);
    if (traj.size() < 2) throw std::runtime_error(in_.trajectory + ": needs at least 2 poses");
    io::writeTum(path(out_, StageFiles::kTrajectory), traj);
    // Scan-end poses for the trajectory evaluation.
    Trajectory ends;
    io::PointCloud map;
    std::vector<double> intensity, time_s;
    const double blind2 = o_.odometry.blind_m * o_.odometry.blind_m, max2 = o_.odometry.max_range_m * o_.odometry.max_range_m;
    std::size_t outside = 0;
    ProgressBar bar("map from trajectory");
    for (std::size_t si = 0; si < rec.scans.size(); ++si) {
      const LidarScan& scan = rec.scans[si];
      TimeNs last_t = std::numeric_limits<TimeNs>::min();
      Pose T = Pose::Identity();
      bool have = false;
      TimeNs t_end = scan.stamp;
      for (std::size_t k = 0; k < scan.points.size(); k += o_.odometry.dense_stride) {
        const LidarPoint& p = scan.points[k];
        const double r2 = double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z;
        if (!(r2 >= blind2 && r2 <= max2)) continue;
        const TimeNs t = scan.stamp + static_cast<TimeNs>(std::llround(double(p.time_offset) * 1e9));
        t_end = std::max(t_end, t);
        if (!have || std::llabs(t - last_t) > 500000) {  // pose reused within 0.5 ms
          const auto Tw = traj.tryAt(t);
          if (!Tw) {
            ++outside;
            continue;
          }
          T = *Tw * calib_.T_imu_lidar;
          last_t = t;
          have = true;
        }
        map.xyz.push_back((T * Vec3(p.x, p.y, p.z)).cast<float>());
        intensity.push_back(p.intensity);
        time_s.push_back(toSeconds(t));
      }
      if (const auto Te = traj.tryAt(t_end)) ends.push_back({t_end, *Te});
      bar.update(si + 1, rec.scans.size());
    }
    bar.finish();
    if (map.xyz.empty())
      throw std::runtime_error(in_.trajectory + ": no LiDAR point lies inside the trajectory's time range [" +
                               formatStampSeconds6(traj.startTime()) + ", " + formatStampSeconds6(traj.endTime()) +
                               "] (wrong clock or wrong file?)");
    if (outside) warn(fmt::format("{} LiDAR points outside the handed-in trajectory's time range were dropped", outside));
    map.setField("intensity", std::move(intensity));
    map.setField("time", std::move(time_s), io::ScalarType::kFloat64);
    io::writePcd(path(out_, StageFiles::kDenseMap), map);
    io::writeTum(path(out_, StageFiles::kTrajectoryLidar), ends);
    r.status = "handed-in";
    r.outputs = {StageFiles::kTrajectory, StageFiles::kTrajectoryLidar, StageFiles::kDenseMap};
    r.summary = {{"trajectory", in_.trajectory},
                 {"dense_points", map.size()},
                 {"detail", fmt::format("trajectory {} ({} poses), {} map points", in_.trajectory, traj.size(), map.size())}};
    (void)dir;
  }

  // ------------------------------------------------------------ 2 cleaning
  void cleaning(StageRecord& r) {
    freshDir(out_, Stage::kCleaning);
    const auto& c = o_.cleaning;
    const io::PointCloud dense = io::readCloud(path(out_, StageFiles::kDenseMap));
    const auto t0 = Clock::now();
    // The view crop first (cheap per point), so the voxel thinning runs on what is kept.
    io::PointCloud thin = c.crop == "view" ? cropToView(dense, trajectory()) : dense;
    const std::size_t after_view = thin.size();
    if (c.pre_voxel_m > 0) thin = voxelThin(thin, c.pre_voxel_m);
    const double t_voxel = since(t0);
    const std::size_t after_voxel = thin.size();
    cloud::CleanOptions co;
    if (c.crop == "path") {
      const Trajectory traj = trajectory();
      // Camera path: IMU positions moved by the camera lever arm, every ~5 cm.
      Vec3 last(1e9, 1e9, 1e9);
      for (const auto& p : traj.poses()) {
        const Vec3 cam = (p.T * calib_.T_imu_camera()).translation();
        if ((cam - last).norm() < 0.05) continue;
        co.crop_path.push_back(cam);
        last = cam;
      }
      co.crop_path_radius = c.crop_path_radius_m;
    } else if (c.crop == "box") {
      co.crop_box = cloud::CropBox{Eigen::Vector3d(c.crop_box[0], c.crop_box[1], c.crop_box[2]),
                                   Eigen::Vector3d(c.crop_box[3], c.crop_box[4], c.crop_box[5])};
    }
    co.sor_k = c.sor_k;
    co.sor_std_ratio = c.sor_std_ratio;
    co.mls = c.mls;
    co.mls_radius = c.mls_radius_m;
    co.mls_order = c.mls_order;
    co.voxel_size = c.voxel_m;
    co.normal_k = c.normal_k;
    spdlog::info("cleaning: {} dense points -> {} after crop {} -> {} after {} mm voxels ({:.1f} s); SOR K={} N={}, MLS {} ({} m)",
                 dense.size(), after_view, c.crop, after_voxel, c.pre_voxel_m * 1e3, t_voxel, c.sor_k, c.sor_std_ratio,
                 c.mls ? "on" : "off", c.mls_radius_m);
    const cloud::CleanResult cr = cloud::cleanCloud(thin, co);
    if (cr.cloud.size() == 0)
      throw std::runtime_error("cleaning left no points (crop " + c.crop + "; check cleaning.crop_* options)");
    io::writePly(path(out_, StageFiles::kCleanCloud), cr.cloud);
    r.outputs = {StageFiles::kCleanCloud};
    r.summary = {{"dense_points", dense.size()}, {"after_view_crop", after_view}, {"after_crop", cr.after_crop},
                 {"after_sor", cr.after_sor},     {"after_mls", cr.after_mls},     {"points", cr.cloud.size()},
                 {"voxel_s", t_voxel},            {"clean_s", cr.seconds},
                 {"after_pre_voxel", after_voxel},
                 {"detail", fmt::format("{} -> crop {} -> voxel {} -> SOR {} -> MLS {} points", dense.size(),
                                        c.crop == "view" ? after_view : cr.after_crop, after_voxel, cr.after_sor,
                                        cr.cloud.size())}};
  }

  /// Points some camera position along the trajectory (every 5 cm or 10 deg) sees within
  /// view_max_depth_m, tested per 2 cm voxel centre (occlusion is ignored: fusion handles it).
  io::PointCloud cropToView(const io::PointCloud& cloud, const Trajectory& traj) const {
    const CameraModel& cam = calib_.camera;
    std::vector<Pose> T_camera_world;
    Pose last = Pose::Identity();
    for (const auto& p : traj.poses()) {
      const Pose T = p.T * calib_.T_imu_camera();
      if (!T_camera_world.empty()) {
        const double dt = (T.translation() - last.translation()).norm();
        const double dr = Eigen::AngleAxisd(last.linear().transpose() * T.linear()).angle() * 180 / M_PI;
        if (dt < 0.05 && dr < 10) continue;
      }
      last = T;
      T_camera_world.push_back(T.inverse());
    }
    // Normalised-coordinate bounds of the image (+20 %), so the distortion polynomial cannot fold
    // far off-axis points back in.
    const double bx = 1.2 * std::max(cam.cx + 1, cam.width - cam.cx) / cam.fx;
    const double by = 1.2 * std::max(cam.cy + 1, cam.height - cam.cy) / cam.fy;
    const double zmax = o_.cleaning.view_max_depth_m, cell = 0.02;
    std::unordered_map<std::int64_t, bool> seen;
    std::vector<int> keep;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const auto& p = cloud.xyz[i];
      const Eigen::Vector3i v = (p.cast<double>() / cell).array().floor().cast<int>();
      const std::int64_t key = ((std::int64_t(v.x()) & 0x1fffff) << 42) | ((std::int64_t(v.y()) & 0x1fffff) << 21) |
                               (std::int64_t(v.z()) & 0x1fffff);
      auto it = seen.find(key);
      if (it == seen.end()) {
        const Vec3 c = (v.cast<double>().array() + 0.5).matrix() * cell;
        bool vis = false;
        for (const Pose& T : T_camera_world) {
          const Vec3 q = T * c;
          if (q.z() < 0.05 || q.z() > zmax + cell || std::abs(q.x() / q.z()) > bx || std::abs(q.y() / q.z()) > by) continue;
          const auto px = cam.project(q);
          if (px && cam.inImage(*px, -0.05 * cam.width)) {
            vis = true;
            break;
          }
        }
        it = seen.emplace(key, vis).first;
      }
      if (it->second) keep.push_back(static_cast<int>(i));
    }
    return cloud::selectPoints(cloud, keep);
  }

  // ------------------------------------------------------------ 3 keyframes
  void keyframes(StageRecord& r) {
    const std::string dir = freshDir(out_, Stage::kKeyframes);
    ensureDirectory(path(out_, StageFiles::kKeyframeImages));
    const Trajectory traj = trajectory();
    const io::PointCloud cloud = io::readCloud(path(out_, StageFiles::kCleanCloud));
    io::ReadOptions ro;
    ro.imu_acc_in_g = calib_.imu_acc_in_g;
    std::optional<fusion::KeyframeSelector> selector;
    Calibration calib = calib_;
    json list = json::array();
    std::size_t index = 0, out_of_range = 0, not_kf = 0;
    ProgressBar bar("keyframes");
    io::RecordingHandlers h;
    h.on_image = [&](const ImageFrame& f) {
      const std::size_t i = index++;
      if (!selector) {
        calib.camera = cameraForSize(calib_.camera, f.image.cols, f.image.rows, "image " + formatStampSeconds6(f.stamp),
                                     in_.calibration);
        if (calib.camera.width != calib_.camera.width)
          warn(fmt::format("images are {}x{}, the calibration {}x{}: intrinsics scaled", f.image.cols, f.image.rows,
                           calib_.camera.width, calib_.camera.height));
        selector.emplace(cloud.xyz, calib.camera, o_.keyframes, o_.fusion);
      } else if (f.image.cols != calib.camera.width || f.image.rows != calib.camera.height) {
        throw std::runtime_error(fmt::format("{}: image {} is {}x{}, earlier images {}x{}", in_.recording,
                                             formatStampSeconds6(f.stamp), f.image.cols, f.image.rows,
                                             calib.camera.width, calib.camera.height));
      }
      const auto T = fusion::cameraPoseAtImage(traj, fusion::TrajectoryFrame::kImu, calib, f.stamp);
      if (!T) {
        ++out_of_range;
        return;
      }
      const fusion::KeyframeDecision d = o_.keyframes.enabled ? selector->consider(*T)
                                                              : fusion::KeyframeDecision{true, "all", 0, 0, 0};
      if (!d.keyframe) {
        ++not_kf;
        return;
      }
      const std::string name = formatStampSeconds6(f.stamp);
      cv::Mat img = f.image;
      if (img.depth() != CV_8U) img.convertTo(img, CV_8U, 1.0 / 257);
      if (!cv::imwrite(path(out_, std::string(StageFiles::kKeyframeImages) + "/" + name + ".png"), img, kFastPng))
        throw std::runtime_error(dir + ": cannot write keyframe image " + name + ".png");
      list.push_back({{"index", i}, {"stamp_ns", f.stamp}, {"name", name}, {"reason", d.reason},
                      {"translation_m", d.translation_m}, {"rotation_deg", d.rotation_deg}, {"overlap", d.overlap},
                      {"T_world_camera", poseJson(*T)}});
      bar.update(i + 1, 0);
    };
    const io::ReadReport rep = io::streamRecording(in_.recording, h, ro);
    bar.finish();
    for (const auto& w : rep.warnings) warn(w);
    if (index == 0)
      throw std::runtime_error(in_.recording + ": no camera images (topic " + ro.topics.image + ")");
    if (out_of_range) warn(fmt::format("{} of {} images lie outside the trajectory's time range and are skipped", out_of_range, index));
    if (list.empty()) throw std::runtime_error("no keyframe: no image has a pose and sees the cleaned cloud");
    saveCalibration(calib, path(out_, StageFiles::kCalibration));
    writeFileAtomically(path(out_, StageFiles::kKeyframes),
                        json{{"images", index}, {"out_of_range", out_of_range}, {"not_keyframe", not_kf},
                             {"keyframes", list}}.dump(1) + "\n");
    r.outputs = {StageFiles::kKeyframes, StageFiles::kKeyframeImages, StageFiles::kCalibration};
    r.summary = {{"images", index}, {"keyframes", list.size()}, {"out_of_range", out_of_range},
                 {"detail", fmt::format("{} keyframes of {} images", list.size(), index)}};
  }

  // ------------------------------------------------------------ 4 segmentation
  void segmentation(StageRecord& r) {
    freshDir(out_, Stage::kSegmentation);
    ensureDirectory(path(out_, StageFiles::kBaseMasks));
    const auto kfs = readKeyframes(out_);
    const auto& so = o_.segmentation;
    ProgressBar bar("segmentation");
    if (!so.masks_dir.empty()) {
      if (!fs::is_directory(so.masks_dir)) throw std::runtime_error("segmentation.masks_dir " + so.masks_dir + ": not a folder");
      std::size_t n = 0;
      for (std::size_t i = 0; i < kfs.size(); ++i) {
        const std::string m = fusion::findMask(so.masks_dir, kfs[i].stamp, kfs[i].index);
        if (m.empty()) throw std::runtime_error(so.masks_dir + ": no crack map for keyframe " + kfs[i].name + ".png");
        cv::Mat mk = fusion::readCrackMap(m);
        cv::imwrite(path(out_, std::string(StageFiles::kBaseMasks) + "/" + kfs[i].name + ".png"), cv::Mat(mk > 0));
        ++n;
        bar.update(i + 1, kfs.size());
      }
      r.status = "done";
      r.outputs = {StageFiles::kBaseMasks};
      r.summary = {{"source", so.masks_dir}, {"masks", n}, {"detail", "masks from " + so.masks_dir}};
      return;
    }
#ifdef CRACKSCAN_PIPELINE_WITH_TORCH
    ensureDirectory(path(out_, StageFiles::kBaseProb));
    torch::set_num_threads(so.threads);
    const std::string model_path = so.model.empty() ? defaultModelPath() : so.model;
    if (!fs::exists(model_path)) throw std::runtime_error("segmentation.model " + model_path + ": file not found");
    auto m = seg::loadModel(model_path);
    const float thr = so.threshold >= 0 ? static_cast<float>(so.threshold) : m.threshold;
    seg::PredictOptions po;
    po.tile = so.tile;
    po.overlap = so.overlap;
    po.tile_batch = so.tile_batch;
    po.shape_filter = so.shape_filter;
    std::uint64_t crack_px = 0;
    double used_downscale = so.downscale;
    for (std::size_t i = 0; i < kfs.size(); ++i) {
      const std::string img_path = path(out_, std::string(StageFiles::kKeyframeImages) + "/" + kfs[i].name + ".png");
      cv::Mat img = readImageOrThrow(img_path, cv::IMREAD_COLOR);
      po.downscale = so.downscale > 0 ? so.downscale : std::max(1.0, static_cast<double>(img.cols) / so.auto_width_px);
      used_downscale = po.downscale;
      // The filter's sizes are in pixels of the network's input; the mask here is full resolution.
      po.shape_filter_options = seg::scaledShapeFilterOptions(seg::ShapeFilterOptions{}, po.downscale);
      cv::Mat prob = seg::predictProbability(m.net, m.norm, img, po);
      const cv::Mat mask = seg::binaryMask(prob, thr, po);
      // Filtered-out pixels lose their probability too, so refinement and fusion agree.
      if (po.shape_filter) prob.setTo(0, (prob > thr) & ~mask);
      cv::Mat p8;
      prob.convertTo(p8, CV_8U, 255.0);
      crack_px += cv::countNonZero(mask);
      cv::imwrite(path(out_, std::string(StageFiles::kBaseProb) + "/" + kfs[i].name + ".png"), p8, kFastPng);
      cv::imwrite(path(out_, std::string(StageFiles::kBaseMasks) + "/" + kfs[i].name + ".png"), mask, kFastPng);
      bar.update(i + 1, kfs.size());
    }
    r.outputs = {StageFiles::kBaseMasks, StageFiles::kBaseProb};
    r.summary = {{"model", model_path}, {"threshold", thr}, {"downscale", used_downscale}, {"masks", kfs.size()},
                 {"crack_pixels", crack_px},
                 {"detail", fmt::format("{} on {} keyframes (downscale {}), {} crack pixels", fs::path(model_path).filename().string(),
                                        kfs.size(), used_downscale, crack_px)}};
#else
    throw std::runtime_error(
        "segmentation: this build has no LibTorch (CRACKSCAN_WITH_TORCH=OFF); set segmentation.masks_dir to a "
        "folder of crack maps");
#endif
  }

  // ------------------------------------------------------------ 5 refinement
  void refinement(StageRecord& r) {
    freshDir(out_, Stage::kRefinement);
    ensureDirectory(path(out_, StageFiles::kMasks));
    const std::string log_dir = path(out_, "05-refinement/logs");
    ensureDirectory(log_dir);
    const auto kfs = readKeyframes(out_);
    const RefinementOptions& ro = o_.refinement;
    auto maskPath = [&](const char* dir, const std::string& name) {
      return path(out_, std::string(dir) + "/" + name + ".png");
    };
#ifdef CRACKSCAN_PIPELINE_WITH_SAM
    const bool sam_available = true;
#else
    const bool sam_available = false;  // src/sam needs LibTorch
#endif
    if (ro.method == "none" || (ro.method == "sam" && !sam_available)) {
      for (const auto& k : kfs) {
        const std::string src = maskPath(StageFiles::kBaseMasks, k.name);
        if (!fs::exists(src)) throw std::runtime_error(src + ": base mask missing (rerun --from segmentation)");
        fs::copy_file(src, maskPath(StageFiles::kMasks, k.name), fs::copy_options::overwrite_existing);
      }
      r.outputs = {StageFiles::kMasks};
      if (ro.method == "none") {
        r.status = "skipped";
        r.summary = {{"method", "none"}, {"detail", "refinement.method none: base masks used"}};
      } else {
        r.status = "not available";
        r.summary = {{"method", "sam"}, {"detail", "SAM is not available in this build: base masks used"}};
        warn("refinement: SAM is not available in this build (no LibTorch); the base masks are used unchanged");
      }
      return;
    }
    refine::RefineOptions opt = ro.refine;
    opt.merge = refine::mergeRuleFromString(ro.merge);
    std::unique_ptr<refine::PromptSegmenter> segmenter;
#ifdef CRACKSCAN_PIPELINE_WITH_SAM
    if (ro.method == "sam") segmenter = sam::makeSamPromptSegmenter(ro.sam_checkpoint, ro.sam_model);
#endif
    if (!segmenter) segmenter = std::make_unique<refine::ClassicSegmenter>(ro.classic);
    ProgressBar bar("refinement");
    int accepted = 0, rejected = 0, skipped = 0, ridge_ends = 0, ridge_extended = 0;
    std::uint64_t base_px = 0, final_px = 0;
    double ridge_px = 0;
    json logs = json::array();
    for (std::size_t i = 0; i < kfs.size(); ++i) {
      const auto& k = kfs[i];
      const cv::Mat img = readImageOrThrow(maskPath(StageFiles::kKeyframeImages, k.name), cv::IMREAD_COLOR);
      const std::string base_path = maskPath(StageFiles::kBaseMasks, k.name);
      const cv::Mat base = readImageOrThrow(base_path, cv::IMREAD_GRAYSCALE);
      cv::Mat prob;
      const std::string prob_path = maskPath(StageFiles::kBaseProb, k.name);
      if (fs::exists(prob_path)) {
        readImageOrThrow(prob_path, cv::IMREAD_GRAYSCALE).convertTo(prob, CV_32F, 1.0 / 255);
        // Keep refine's base mask (prob > threshold) identical to the segmentation's mask.
        const cv::Mat on = base > 0;
        cv::Mat hi, lo;
        cv::max(prob, opt.threshold + 0.01, hi);
        cv::min(prob, opt.threshold - 0.01, lo);
        hi.copyTo(prob, on);
        lo.copyTo(prob, ~on);
      } else {
        cv::Mat(base > 0).convertTo(prob, CV_32F, 1.0 / 255);  // masks without probabilities
      }
      refine::RefineResult rr = refine::refineImage(img, prob, segmenter.get(), opt);
      accepted += rr.accepted();
      rejected += rr.rejected();
      skipped += rr.skipped();
      base_px += cv::countNonZero(rr.base_mask);
      if (ro.ridge_tracking) {
        const refine::RidgeTrackResult t = refine::extendAlongRidges(rr.mask, img, ro.ridge);
        rr.mask.setTo(255, t.added);
        ridge_ends += t.ends;
        ridge_extended += t.extended;
        ridge_px += t.length_px;
      }
      final_px += cv::countNonZero(rr.mask);
      cv::imwrite(maskPath(StageFiles::kMasks, k.name), rr.mask, kFastPng);
      writeFileAtomically((fs::path(log_dir) / (k.name + ".json")).string(), refine::refineLog(rr).dump(1) + "\n");
      logs.push_back({{"image", k.name}, {"crops", rr.crops.size()}, {"accepted", rr.accepted()},
                      {"rejected", rr.rejected()}, {"skipped", rr.skipped()}});
      bar.update(i + 1, kfs.size());
    }
    bar.finish();
    writeFileAtomically(path(out_, "05-refinement/summary.json"), json{{"images", logs}}.dump(1) + "\n");
    r.outputs = {StageFiles::kMasks, "05-refinement/logs"};
    r.summary = {{"method", ro.method}, {"accepted", accepted}, {"rejected", rejected}, {"skipped", skipped},
                 {"base_pixels", base_px}, {"final_pixels", final_px}, {"ridge_ends", ridge_ends},
                 {"ridge_extended", ridge_extended}, {"ridge_length_px", ridge_px},
                 {"detail", fmt::format("{}: {} crops accepted, {} rejected (base kept), {} skipped; ridge tracking "
                                        "extended {} of {} ends by {:.0f} px; crack pixels {} -> {}",
                                        ro.method, accepted, rejected, skipped, ridge_extended, ridge_ends, ridge_px,
                                        base_px, final_px)}};
  }

  // ------------------------------------------------------------ 6 fusion
  void fusion(StageRecord& r) {
    const std::string dir = freshDir(out_, Stage::kFusion);
    const Calibration calib = loadCalibration(path(out_, StageFiles::kCalibration));
    const io::PointCloud cloud = io::readCloud(path(out_, StageFiles::kCleanCloud));
    fusion::DriverOptions d;
    d.images = path(out_, StageFiles::kKeyframeImages);
    d.masks_dir = path(out_, StageFiles::kMasks);
    d.fusion = o_.fusion;
    d.keyframes = o_.keyframes;
    d.keyframes.enabled = false;  // the keyframe stage chose them
    ProgressBar bar("fusion");
    d.progress = bar.callback();
    const fusion::FusionRun run = fusion::fuseRecording(cloud, trajectory(), calib, d);
    bar.finish();
    for (const auto& w : run.warnings) warn("fusion: " + w);
    const io::PointCloud outc = fusion::toPointCloud(cloud.xyz, run.result);
    io::writePly(path(out_, StageFiles::kFusedCloud), outc);
    fusion::writeImagesJson(run, path(out_, StageFiles::kFusionImages));
    res_.cloud_ply = path(out_, "cloud.ply");
    io::writePly(res_.cloud_ply, outc);
    const auto& fr = run.result;
    r.outputs = {StageFiles::kFusedCloud, StageFiles::kFusionImages, "cloud.ply"};
    r.summary = {{"points", fr.points}, {"observed", fr.observed_points}, {"crack_points", fr.crack_points},
                 {"views", run.fused}, {"back_face_culling", fr.back_face_culling},
                 {"back_facing_rejected", fr.back_facing}, {"normals_towards_sensor", run.normals_towards_sensor},
                 {"detail", fmt::format("{} views onto {} points: {:.1f} % observed, {} crack points{}", run.fused,
                                        fr.points, fr.points ? 100.0 * fr.observed_points / fr.points : 0.0,
                                        fr.crack_points,
                                        fr.back_face_culling ? ", back-face culling" : ", no back-face culling")}};
    (void)dir;
  }

  // ------------------------------------------------------------ 7 measurement
  void measurement(StageRecord& r) {
    freshDir(out_, Stage::kMeasurement);
    const Calibration calib = loadCalibration(path(out_, StageFiles::kCalibration));
    const io::PointCloud cloud = io::readCloud(path(out_, StageFiles::kFusedCloud));
    measure::MeasureOptions mo;
    mo.images = path(out_, StageFiles::kKeyframeImages);
    mo.masks_dir = path(out_, StageFiles::kMasks);
    if (fs::is_directory(path(out_, StageFiles::kBaseProb))) mo.probs_dir = path(out_, StageFiles::kBaseProb);
    mo.keyframes = o_.keyframes;
    mo.keyframes.enabled = false;
    mo.stations = o_.measurement.stations;
    // The fusion stage wrote outward normals when it culled back faces: the depth buffer of the
    // measurement can then leave the member's far side out.
    if (const StageRecord* f = manifest_.find(Stage::kFusion))
      mo.stations.normals_outward = f->summary.value("back_face_culling", false);
    mo.inventory = o_.measurement.inventory;
    mo.cloud_crop_m = o_.measurement.cloud_crop_m;
    ProgressBar bar("measurement");
    mo.progress = bar.callback();
    const measure::MeasureRun run = measure::measureRecording(cloud, trajectory(), calib, mo);
    bar.finish();
    for (const auto& w : run.warnings) warn("measurement: " + w);
    measure::writeInventoryJson(run.inventory, path(out_, StageFiles::kMeasurement));
    measure::writeInventoryCsv(run.inventory, path(out_, "07-measurement/cracks.csv"));
    writeFileAtomically(path(out_, "07-measurement/summary.json"), measure::measureSummaryJson(run) + "\n");
    res_.cracks_json = path(out_, "cracks.json");
    res_.cracks_csv = path(out_, "cracks.csv");
    fs::copy_file(path(out_, StageFiles::kMeasurement), res_.cracks_json, fs::copy_options::overwrite_existing);
    fs::copy_file(path(out_, "07-measurement/cracks.csv"), res_.cracks_csv, fs::copy_options::overwrite_existing);
    const auto& inv = run.inventory;
    r.outputs = {StageFiles::kMeasurement, "07-measurement/cracks.csv", "cracks.json", "cracks.csv"};
    r.summary = {{"cracks", inv.cracks.size()}, {"stations", inv.stations()}, {"measured", inv.stationsMeasured()},
                 {"detail", fmt::format("{} cracks, {} of {} stations measured ({} keyframes)", inv.cracks.size(),
                                        inv.stationsMeasured(), inv.stations(), run.keyframes)}};
  }

  // ------------------------------------------------------------ 8 report
  void report(StageRecord& r);

  /// Which reference stations some keyframe images (measure::stationsInView) at the TRUE camera
  /// poses of the ground truth (gt_camera.tum at the keyframe stamps), with the keyframes' scaled
  /// intrinsics, the measurement's angle and footprint limits and occlusion by the simulated scene
  /// (scene.yaml). Empty (every station counts) when the ground truth lacks the poses.
  std::vector<bool> referenceStationsInView(const measure::GroundTruth& gt, const std::vector<Keyframe>& kfs) {
    const std::string gt_camera = path(in_.gt_dir, "gt_camera.tum");
    if (!fs::exists(gt_camera)) {
      warn("report: " + gt_camera + " missing: every reference station counts as in view");
      return {};
    }
    const Trajectory T_world_camera = io::readTum(gt_camera);
    std::vector<Pose> poses;
    for (const auto& k : kfs)
      if (const auto T = T_world_camera.tryAt(k.stamp)) poses.push_back(*T);
    if (poses.size() < kfs.size())
      warn(fmt::format("report: {} of {} keyframes lie outside {}", kfs.size() - poses.size(), kfs.size(), gt_camera));
    measure::InViewOptions vo;
    vo.max_incidence_deg = o_.measurement.stations.max_view_angle_deg;
    vo.max_footprint_mm_per_px = o_.measurement.stations.max_footprint_mm_per_px;
    measure::RaycastFn raycast;
    try {
      const std::shared_ptr<const sim::Scene> scene = loadGroundTruthScene(in_.gt_dir);
      raycast = [scene](const Vec3& o, const Vec3& d, double max_t) -> std::optional<double> {
        const auto hit = scene->raycast({o, d}, 1e-6, max_t);
        return hit ? std::optional<double>(hit->t) : std::nullopt;
      };
    } catch (const std::exception& e) {
      warn(std::string("report: in-view reference stations are not tested for occlusion: ") + e.what());
    }
    const Calibration calib = loadCalibration(path(out_, StageFiles::kCalibration));
    const measure::InViewResult r = measure::stationsInView(gt.stations, poses, calib.camera, vo, raycast);
    std::map<std::string, std::size_t> why;
    for (const auto& w : r.reason) ++why[w];
    std::string text;
    for (const auto& [w, n] : why) text += fmt::format("{}{} {}", text.empty() ? "" : ", ", w, n);
    spdlog::info("report: {} of {} reference stations in view of {} keyframes ({})", r.stations_in_view,
                 gt.stations.size(), poses.size(), text);
    return r.in_view;
  }

  RunInputs in_;
  PipelineOptions o_;
  std::string out_;
  Calibration calib_;
  Manifest manifest_;
  RunResult res_;
};

// ---------------------------------------------------------------- report stage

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

void Runner::report(StageRecord& r) {
  freshDir(out_, Stage::kReport);
  ReportData d;
  d.title = "crackscan report: " + fs::path(in_.recording).filename().string();
  d.created = "generated " + nowText();
  d.inputs = {{"recording", in_.recording}, {"calibration", in_.calibration}, {"output folder", out_}};
  if (!in_.trajectory.empty()) d.inputs.push_back({"trajectory (handed in)", in_.trajectory});
  if (!in_.gt_dir.empty()) d.inputs.push_back({"ground truth", in_.gt_dir});
  d.settings_yaml = toYaml(o_);

  // Cloud overview.
  const io::PointCloud cloud = io::readCloud(path(out_, StageFiles::kFusedCloud));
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
    const int px = o_.report.overview_px;
    d.overview.push_back({"top view", renderCloudOrtho(xyz, rgb, label, OrthoView::kTop, px),
                          fmt::format("{} observed points of {}, {} crack points (red); orthographic, looking down",
                                      xyz.size(), cloud.size(), cracks)});
    d.overview.push_back({"side view", renderCloudOrtho(xyz, rgb, label, OrthoView::kFront, px),
                          "orthographic, looking along +y"});
    d.overview.push_back({"bottom view", renderCloudOrtho(xyz, rgb, label, OrthoView::kBottom, px),
                          "orthographic, looking up"});
  }

  // Inventory.
  const measure::CrackInventory inv = measure::readInventoryJson(path(out_, StageFiles::kMeasurement));
  const auto kfs = readKeyframes(out_);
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
  if (!in_.gt_dir.empty()) {
    const std::string gt_body = path(in_.gt_dir, "gt_body.tum");
    if (fs::exists(gt_body)) {
      const Trajectory est = trajectory(), gt = io::readTum(gt_body);
      if (!est.empty() && gt.contains(est.startTime())) {
        T_gt_est = T_gt_est_first = lio::relateFrames(est, gt, "first");
        frame_note = "run frame related to the ground truth's at the first trajectory pose (no fit)";
      }
      if (!est.empty() && o_.report.gt_align == "se3") {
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
    eo.match_radius_mm = o_.report.gt_match_radius_mm;
    const measure::GroundTruth gt = measure::readGroundTruth(in_.gt_dir);
    eo.in_view = referenceStationsInView(gt, kfs);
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
    // Crops: stations spread along the crack, each in its best used view.
    const int n = std::min<int>(o_.report.crops_per_crack, static_cast<int>(ok.size()));
    for (int k = 0; k < n; ++k) {
      const measure::Station& s = *ok[(2 * k + 1) * ok.size() / (2 * n)];
      const measure::StationView* best = nullptr;
      for (const auto& v : s.views)
        if (v.used && (!best || v.weight > best->weight)) best = &v;
      if (!best) continue;
      const cv::Mat img = viewImage(best->view, false);
      if (img.empty()) continue;
      const cv::Mat crop = stationCrop(img, viewImage(best->view, true), *best, o_.report.crop_px);
      if (crop.empty()) continue;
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
               {"refinement", manifest_.find(Stage::kRefinement) ? manifest_.find(Stage::kRefinement)->status : "-"}};
  res_.summary = {{"cracks", inv.cracks.size()}, {"stations", stations}, {"measured", measured}, {"max_width_mm", max_w}};

  // Ground truth.
  if (ev) {
    ReportGt g;
    double pos_sum = 0;
    for (const auto& row : ev->rows) {
      if (row.reference_mm < o_.report.gt_width_threshold_mm) continue;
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
    measure::writeEvaluationJson(*ev, path(out_, "08-report/eval.json"));
    res_.summary["gt"] = {{"mae_mm", ev->mean_abs_error_mm}, {"mre", ev->mean_rel_error},
                          {"share_measured", ev->share_measured}, {"share_measured_all", ev->share_measured_all},
                          {"position_error_mm", ev->mean_position_error_mm}};
    // Odometry.
    const std::string gt_body = path(in_.gt_dir, "gt_body.tum");
    if (fs::exists(gt_body)) {
      try {
        // "raw" = the estimate put into the ground truth's frame at the first pose.
        Trajectory est_gt;
        for (const auto& p : io::readTum(path(out_, StageFiles::kTrajectoryLidar)).poses())
          est_gt.push_back({p.t, T_gt_est_first * p.T});
        const auto te = lio::evaluateTrajectory(est_gt, io::readTum(gt_body));
        g.odometry = {{"ATE RMSE (frames related at the first pose)", fmt::format("{:.2f} mm", 1e3 * te.ate_raw.rmse_m)},
                      {"ATE RMSE (SE(3)-aligned)", fmt::format("{:.2f} mm", 1e3 * te.ate_aligned.rmse_m)},
                      {"rotation RMSE (first-pose frames)", fmt::format("{:.3f} deg", te.ate_raw.rot_rmse_deg)},
                      {"RPE", fmt::format("{:.3f} % over {:.2f} m", te.rpe.trans_percent, te.rpe.delta_m)},
                      {"poses / path length", fmt::format("{} / {:.2f} m", te.matched, te.gt_length_m)}};
        res_.summary["gt"]["ate_rmse_mm"] = 1e3 * te.ate_raw.rmse_m;
      } catch (const std::exception& e) {
        warn(std::string("report: trajectory evaluation failed: ") + e.what());
      }
    }
    // Segmentation: 2D masks of the keyframes against the simulator's masks; 3D crack points.
    const std::string gt_masks = path(in_.gt_dir, "masks");
    if (fs::is_directory(gt_masks)) {
      PixelCounts base_s, base_t, fin_s, fin_t;
      std::size_t n = 0;
      for (const auto& k : kfs) {
        const std::string gm = fusion::findMask(gt_masks, k.stamp, k.index);
        if (gm.empty()) continue;
        const cv::Mat g8 = cv::imread(gm, cv::IMREAD_GRAYSCALE);
        const cv::Mat b = cv::imread(path(out_, std::string(StageFiles::kBaseMasks) + "/" + k.name + ".png"), cv::IMREAD_GRAYSCALE);
        const cv::Mat f = cv::imread(path(out_, std::string(StageFiles::kMasks) + "/" + k.name + ".png"), cv::IMREAD_GRAYSCALE);
        if (g8.empty() || b.empty() || f.empty() || b.size() != g8.size() || f.size() != g8.size()) continue;
        countMasks(b, g8, 2, &base_s, &base_t);
        countMasks(f, g8, 2, &fin_s, &fin_t);
        ++n;
      }
      auto row = [](const PixelCounts& c) {
        return fmt::format("IoU {:.3f}, precision {:.3f}, recall {:.3f}", c.iou(), c.precision(), c.recall());
      };
      g.segmentation.push_back({"keyframes compared with the true masks", std::to_string(n)});
      g.segmentation.push_back({"2D base masks, strict", row(base_s)});
      g.segmentation.push_back({"2D base masks, 2 px tolerance", row(base_t)});
      g.segmentation.push_back({"2D final masks, strict", row(fin_s)});
      g.segmentation.push_back({"2D final masks, 2 px tolerance", row(fin_t)});
      res_.summary["gt"]["mask_iou_2px"] = fin_t.iou();
    }
    const std::string gt_cracks = path(in_.gt_dir, "cracks.json");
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
        warn(std::string("report: semantic evaluation failed: ") + e.what());
      }
    }
    g.note = "Reference: the simulator's stations every 10 mm with their true widths, matched to the nearest "
             "measured station within " + fmt::format("{:.1f}", o_.report.gt_match_radius_mm) + " mm; " + frame_note + ".";
    d.gt = std::move(g);
  }

  // Timings: the stages so far plus this one (its time is not known yet; shown as the sum so far).
  d.timings = timings();
  d.warnings = res_.warnings;
  res_.report_html = path(out_, "report.html");
  writeFileAtomically(res_.report_html, renderReportHtml(d));
  r.outputs = {"report.html", "timings.json"};
  r.summary = {{"detail", fmt::format("{} cracks{}", inv.cracks.size(), ev ? ", with ground truth" : "")}};
}

}  // namespace

io::PointCloud voxelThin(const io::PointCloud& cloud, double leaf_m) {
  if (!(leaf_m > 0)) throw std::invalid_argument("voxelThin: leaf must be > 0 [m], got " + std::to_string(leaf_m));
  struct Acc {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::uint32_t n = 0;
  };
  std::unordered_map<std::int64_t, std::uint32_t> index;
  index.reserve(cloud.size() / 4 + 16);
  std::vector<Acc> acc;
  std::vector<std::uint32_t> of(cloud.size(), std::numeric_limits<std::uint32_t>::max());
  const double inv = 1.0 / leaf_m;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.xyz[i];
    if (!p.allFinite()) continue;
    const std::int64_t x = static_cast<std::int64_t>(std::floor(p.x() * inv)) & 0x1fffff;
    const std::int64_t y = static_cast<std::int64_t>(std::floor(p.y() * inv)) & 0x1fffff;
    const std::int64_t z = static_cast<std::int64_t>(std::floor(p.z() * inv)) & 0x1fffff;
    const std::int64_t key = (x << 42) | (y << 21) | z;
    auto [it, inserted] = index.emplace(key, static_cast<std::uint32_t>(acc.size()));
    if (inserted) acc.emplace_back();
    Acc& a = acc[it->second];
    a.sum += p.cast<double>();
    ++a.n;
    of[i] = it->second;
  }
  io::PointCloud out;
  out.types = cloud.types;
  out.xyz.resize(acc.size());
  for (std::size_t k = 0; k < acc.size(); ++k) out.xyz[k] = (acc[k].sum / acc[k].n).cast<float>();
  for (const auto& [name, values] : cloud.fields) {
    std::vector<double> sum(acc.size(), 0.0);
    if (name == "time") {
      // A real observation time, not the mean: points seen at the start and at the end of a loop
      // would average to a moment when the LiDAR was on the other side, and the normals oriented
      // towards the LiDAR at that time (fusion, measurement) would point into the member.
      std::vector<char> seen(acc.size(), 0);
      for (std::size_t i = 0; i < cloud.size(); ++i)
        if (of[i] != std::numeric_limits<std::uint32_t>::max() && !seen[of[i]]) sum[of[i]] = values[i], seen[of[i]] = 1;
      out.setField(name, std::move(sum), cloud.typeOf(name));
      continue;
    }
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (of[i] != std::numeric_limits<std::uint32_t>::max()) sum[of[i]] += values[i];
    for (std::size_t k = 0; k < acc.size(); ++k) sum[k] /= acc[k].n;
    out.setField(name, std::move(sum), cloud.typeOf(name));
  }
  return out;
}

std::shared_ptr<const sim::Scene> loadGroundTruthScene(const std::string& gt_dir) {
  const std::string file = path(gt_dir, "scene.yaml");
  if (!fs::exists(file)) throw std::runtime_error(file + ": not found (no scene geometry in the ground truth)");
  sim::SceneSpec spec;
  try {
    spec = sim::loadSceneSpec(file);
  } catch (const std::exception& first) {
    try {
      YAML::Node y = YAML::LoadFile(file);
      y.remove("rig");
      YAML::Emitter e;
      e << y;
      spec = sim::parseSceneSpec(e.c_str(), file, gt_dir);
    } catch (const std::exception&) {
      throw std::runtime_error(first.what());
    }
  }
  return std::make_shared<const sim::Scene>(std::make_shared<const sim::SceneSpec>(std::move(spec)));
}

std::string defaultModelPath() {
#ifdef CRACKSCAN_SOURCE_DIR
  return seg::defaultModelPath(CRACKSCAN_SOURCE_DIR);
#else
  return seg::defaultModelPath();
#endif
}

RunResult runPipeline(const RunInputs& inputs, const PipelineOptions& options) {
  if (inputs.out_dir.empty()) throw std::invalid_argument("runPipeline: --out is empty");
  auto need = [](const std::string& p, const char* what) {
    if (p.empty()) throw std::invalid_argument(std::string("runPipeline: ") + what + " is empty");
    if (!fs::exists(p)) throw std::runtime_error(std::string(what) + " " + p + ": not found");
  };
  need(inputs.calibration, "--calib");
  // The recording is needed by odometry and keyframes only.
  if (!inputs.from || *inputs.from <= Stage::kKeyframes) need(inputs.recording, "--recording");
  if (!inputs.trajectory.empty()) need(inputs.trajectory, "--trajectory");
  if (!inputs.gt_dir.empty() && !fs::is_directory(inputs.gt_dir))
    throw std::runtime_error("--gt " + inputs.gt_dir + ": not a folder");
  return Runner(inputs, options).run();
}

}  // namespace crackscan::pipeline
