#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>

#include "bench_scenes/results.h"
#include "core/json_file.h"
#include "core/calibration.h"
#include "io/tum.h"
#include "lio/trajectory_eval.h"
#include "measure/evaluate.h"
#include "pipeline/pipeline.h"
#include "pipeline/stages.h"
#include "sim/scene.h"
#include "sim/scene_spec.h"

namespace crackscan::bench {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr double kMeasuredWidthMm = 0.2;  // stations at least this wide count for "share measured"
constexpr double kWideCrackMm = 0.3;      // cracks whose max width reaches this must be found
constexpr double kHairlineMm = 0.2;       // cracks whose max width stays below this are hairlines

json readJson(const fs::path& p) { return readJsonFile(p.string()); }

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The member type: written by the random-scene generator ("member" in summary.json or scene.yaml)
// or else read from the scene name ("random-pier-1003", "walkway-slab") or the names of its
// `object: true` primitives.
std::string memberType(const fs::path& sim) {
  const fs::path summary = sim / "summary.json", scene = sim / "scene.yaml";
  std::vector<std::string> names;  // scene name first, then the member primitives
  if (fs::exists(summary)) {
    const json j = readJson(summary);
    if (j.contains("member") && j["member"].is_string()) return j["member"].get<std::string>();
    if (j.contains("scene") && j["scene"].is_string()) names.push_back(j["scene"].get<std::string>());
  }
  if (fs::exists(scene)) {
    try {
      const YAML::Node y = YAML::LoadFile(scene.string());
      for (const char* key : {"member", "member_type"})
        if (y[key] && y[key].IsScalar()) return y[key].as<std::string>();
      if (names.empty() && y["name"]) names.push_back(y["name"].as<std::string>());
      if (y["primitives"] && y["primitives"].IsSequence())
        for (const auto& p : y["primitives"])
          if (p["object"] && p["object"].as<bool>(false) && p["name"]) names.push_back(p["name"].as<std::string>());
    } catch (const YAML::Exception&) {
    }
  }
  for (const auto& name : names) {
    const std::string n = lower(name);
    for (const char* m : {"girder-web", "girder_web", "girder", "abutment", "tunnel", "pier", "wall", "slab"})
      if (n.find(m) != std::string::npos) return std::string(m).rfind("girder", 0) == 0 ? "girder-web" : m;
  }
  return "unknown";
}

// Mean speed of the camera while moving (the static start and stops left out) [m/s].
double movingSpeed(const Trajectory& cam) {
  double len = 0, dur = 0;
  const auto& p = cam.poses();
  for (std::size_t i = 1; i < p.size(); ++i) {
    const double dt = toSeconds(p[i].t - p[i - 1].t);
    const double d = (p[i].T.translation() - p[i - 1].T.translation()).norm();
    if (dt <= 0 || d / dt < 0.01) continue;  // < 1 cm/s: at rest (tremor only)
    len += d;
    dur += dt;
  }
  return dur > 0 ? len / dur : kNaN;
}

// Median distance from the camera to the inspected member along the optical axis, over the
// images; without the scene, the median distance to the nearest reference station.
double standoff(const fs::path& sim, const Trajectory& cam) {
  std::vector<double> d;
  if (fs::exists(sim / "scene.yaml")) {
    try {
      const auto scene = pipeline::loadGroundTruthScene(sim.string());
      const auto& prims = scene->spec().primitives;
      bool any_object = false;
      for (const auto& pr : prims) any_object = any_object || pr.is_object;
      for (const auto& p : cam.poses()) {
        const Vec3 axis = p.T.linear().col(2);  // camera z: forward
        const auto hit = scene->raycast({p.T.translation(), axis.normalized()}, 1e-3, 50.0);
        if (!hit || hit->primitive < 0) continue;
        if (any_object && !prims[static_cast<std::size_t>(hit->primitive)].is_object) continue;
        d.push_back(hit->t);
      }
      if (!d.empty()) return median(d);
    } catch (const std::exception&) {
      // A scene this build cannot read: fall back to the stations.
    }
  }
  const measure::GroundTruth gt = measure::readGroundTruth(sim.string());
  if (gt.stations.empty()) return kNaN;
  for (const auto& p : cam.poses()) {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& s : gt.stations) best = std::min(best, (s.p_world - p.T.translation()).norm());
    d.push_back(best);
  }
  return median(d);
}

// The keyframe with the most final crack-mask pixels, as a small JPEG.
std::string thumbnail(const fs::path& run) {
  const fs::path images = run / pipeline::StageFiles::kKeyframeImages, masks = run / pipeline::StageFiles::kMasks;
  std::error_code ec;
  if (!fs::is_directory(images, ec)) return {};
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(images, ec))
    if (e.path().extension() == ".tif" || e.path().extension() == ".png" || e.path().extension() == ".jpg")
      files.push_back(e.path());
  if (files.empty()) return {};
  std::sort(files.begin(), files.end());
  fs::path best = files[files.size() / 2];
  int best_px = -1;
  for (const auto& f : files) {
    const cv::Mat m = cv::imread((masks / (f.stem().string() + ".png")).string(), cv::IMREAD_GRAYSCALE);
    if (m.empty()) continue;
    const int n = cv::countNonZero(m);
    if (n > best_px) best_px = n, best = f;
  }
  cv::Mat img = cv::imread(best.string(), cv::IMREAD_COLOR);
  if (img.empty()) return {};
  const double s = 320.0 / std::max(img.cols, 1);
  if (s < 1) cv::resize(img, img, {}, s, s, cv::INTER_AREA);
  std::vector<unsigned char> buf;
  cv::imencode(".jpg", img, buf, {cv::IMWRITE_JPEG_QUALITY, 80});
  return std::string(buf.begin(), buf.end());
}

double numOr(const json& j, const char* key, double fallback) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

}  // namespace

void collectFigures(const std::string& sim_dir, const std::string& run_dir, SceneResult& r) {
  const fs::path sim(sim_dir), run(run_dir);
  r.member = memberType(sim);
  const json summary = readJson(sim / "summary.json");
  r.duration_s = numOr(summary, "duration_s", kNaN);
  const Trajectory cam = io::readTum((sim / "gt_camera.tum").string());
  r.speed_m_s = movingSpeed(cam);
  r.standoff_m = standoff(sim, cam);
  // ATE as `crackscan eval trajectory --est run/01-odometry/trajectory_lidar.tum --gt sim/gt_body.tum`.
  const fs::path est = run / pipeline::StageFiles::kTrajectoryLidar;
  if (fs::exists(est)) {
    const auto te = lio::evaluateTrajectory(io::readTum(est.string()), io::readTum((sim / "gt_body.tum").string()));
    r.ate_mm = 1e3 * te.ate_aligned.rmse_m;
  }
  const fs::path eval_path = run / "08-report" / "eval.json";
  const json ev = readJson(eval_path);
  try {
    const json& s = ev.at("summary");
    r.reference_stations = s.at("reference_stations").get<std::size_t>();
    r.share_measured_all = numOr(s, "share_measured_all", numOr(s, "share_measured", kNaN));
    r.stations_measured = s.at("stations_measured_total").get<std::size_t>();
    r.stations_off_crack = s.at("stations_off_crack").get<std::size_t>();
    double sum_ae = 0, sum_re = 0;
    r.in_view = r.measured_in_view = r.matched_measured = 0;
    for (const auto& row : ev.at("table6")) {
      const bool measured = !row.at("ae_mm").is_null();
      if (measured) {
        ++r.matched_measured;
        sum_ae += row["ae_mm"].get<double>();
        sum_re += row.at("re").get<double>();
      }
      if (row.at("reference_mm").get<double>() < kMeasuredWidthMm || !row.value("in_view", true)) continue;
      ++r.in_view;
      r.measured_in_view += measured;
    }
    r.share_measured = r.in_view ? static_cast<double>(r.measured_in_view) / r.in_view : kNaN;
    r.mae_mm = r.matched_measured ? sum_ae / r.matched_measured : kNaN;
    r.mean_re = r.matched_measured ? sum_re / r.matched_measured : kNaN;
    for (const auto& c : ev.value("cracks", json::array())) {
      if (c.at("in_view").get<std::size_t>() == 0) continue;  // never imaged: cannot be found
      const double w = c.at("max_width_mm").get<double>();
      const bool found = c.at("found").get<bool>();
      if (w >= kWideCrackMm) ++r.wide_cracks, r.wide_found += found;
      if (w < kHairlineMm) ++r.hairline_cracks, r.hairline_found += found;
    }
    r.classes.clear();
    for (const auto& c : ev.value("width_classes", json::array())) {
      WidthClassFigures f;
      f.lo_mm = c.at("lo_mm").get<double>();
      f.hi_mm = c.at("hi_mm").is_null() ? std::numeric_limits<double>::infinity() : c["hi_mm"].get<double>();
      f.in_view = c.at("in_view").get<std::size_t>();
      f.measured_in_view = c.at("measured_in_view").get<std::size_t>();
      f.measured = c.at("measured").get<std::size_t>();
      if (f.measured) f.mae_mm = c.at("mean_abs_error_mm").get<double>(), f.mean_re = c.at("mean_rel_error").get<double>();
      r.classes.push_back(f);
    }
  } catch (const json::exception& e) {
    throw std::runtime_error(eval_path.string() + ": " + e.what());
  }
  r.stage_seconds.erase(std::remove_if(r.stage_seconds.begin(), r.stage_seconds.end(),
                                       [](const auto& p) { return p.first != "simulate"; }),
                        r.stage_seconds.end());
  if (r.stage_seconds.empty() && summary.contains("total_seconds"))
    r.stage_seconds.emplace_back("simulate", summary["total_seconds"].get<double>());
  const fs::path timings = run / "timings.json";
  if (fs::exists(timings)) {
    const json t = readJson(timings);
    for (const auto& s : t.value("stages", json::array()))
      r.stage_seconds.emplace_back(s.at("stage").get<std::string>(), s.at("seconds").get<double>());
    if (t.contains("odometry_quality")) {
      const json& q = t["odometry_quality"];
      r.odometry_ok = q.value("ok", true);
      if (q.contains("scans")) {
        r.odometry_suspect_scans = q["scans"].value("suspect", std::size_t{0});
        r.odometry_lost_scans = q["scans"].value("lost", std::size_t{0});
      }
    }
  }
  r.total_seconds = 0;
  for (const auto& [stage, sec] : r.stage_seconds) r.total_seconds += sec;
  r.thumbnail_jpeg = thumbnail(run);
}

std::pair<std::string, std::string> failureFromRun(const std::string& run_dir, const std::string& log_text) {
  std::string stage;
  std::set<std::string> done;
  try {
    const fs::path timings = fs::path(run_dir) / "timings.json";
    if (fs::exists(timings))
      for (const auto& s : readJson(timings).value("stages", json::array())) done.insert(s.at("stage").get<std::string>());
  } catch (const std::exception&) {
  }
  stage = "after report";  // every stage recorded: it failed while printing its tables
  // Nothing recorded and no stage started ("[1/N] odometry" in the log): the run failed reading its
  // options or inputs.
  if (done.empty() && log_text.find("] [1/") == std::string::npos) return {"setup", lastErrorLine(log_text)};
  for (pipeline::Stage s : pipeline::allStages())
    if (!done.count(pipeline::toString(s))) {
      stage = pipeline::toString(s);
      break;
    }
  return {stage, lastErrorLine(log_text)};
}

std::string lastErrorLine(const std::string& log_text) {
  // spdlog: "[...] [error] message"; an uncaught exception or CLI11: "...what(): ...", "...Error...".
  std::string reason;
  std::istringstream in(log_text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("$ ", 0) == 0) continue;  // the bench's own command lines
    const auto at = line.find("[error] ");
    if (at != std::string::npos)
      reason = line.substr(at + 8);
    else if (line.find("terminate called") != std::string::npos || line.find("what():") != std::string::npos ||
             line.find("Error") != std::string::npos)
      reason = line;
  }
  return reason;
}

}  // namespace crackscan::bench
