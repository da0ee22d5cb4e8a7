// Heavy checks of src/calib that do not belong in the unit tests; prints figures.
//   calib_eval intrinsics [OUT_DIR]          rendered chessboard sequence (radtan and equidistant)
//   calib_eval pjlab DIR [TRIALS] [OUT_DIR]  real-data agreement from perturbed guesses (1 deg / 5 cm)
//   calib_eval render-board DIR              12 rendered chessboard views (6 x 9 inner, 25 mm) for the CLI
//   calib_eval shrink IN OUT WIDTH [X Y W H]  crop + downscale a PNG (documentation figures)
//   calib_eval sim DIR [TRIALS] [PRESET]     simulated recording (written to DIR unless it exists),
//                                            map mode with the GT trajectory, 2 deg / 5 cm perturbations,
//                                            per trial the errors per axis and the observability verdict;
//                                            --probe --assess-truth --line diagnostics (`calib_eval sim --help`)
//   calib_eval family OUT --seeds A-B        the same over random scenes (reduced, 1/5 scale, 2 Hz camera)
//   calib_eval family-summary OUT            the table and the figures of the family check
// Unset flags keep the library defaults, which are the CLI's (`crackscan calib lidar-camera`).
#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "calib/intrinsics.h"
#include "calib/lidar_camera.h"
#include "calib/pjlab.h"
#include "calib/lidar_map.h"
#include "calib/test_scene.h"
#include "core/calibration.h"
#include "io/pcd.h"
#include "io/recording.h"
#include "io/tum.h"
#include "sim/scene_spec.h"
#include "sim/simulator.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <set>

#include "core/atomic_file.h"
#include "core/json_file.h"
#include "sim/random_scene.h"

using namespace crackscan;
using namespace crackscan::calib;

namespace {

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int intrinsicsEval(const std::string& out_dir) {
  for (const DistortionModel model : {DistortionModel::kRadTan, DistortionModel::kEquidistant}) {
    const auto t0 = std::chrono::steady_clock::now();
    CameraModel cam;
    cam.width = 1280, cam.height = 960, cam.model = model;
    if (model == DistortionModel::kRadTan) {
      cam.fx = 1000, cam.fy = 1002, cam.cx = 641.7, cam.cy = 478.2;
      cam.dist = {-0.15, 0.06, 0.0006, -0.0004, 0};
    } else {
      cam.fx = 520, cam.fy = 521, cam.cx = 642.3, cam.cy = 481.1;
      cam.dist = {0.02, -0.01, 0.004, -0.001, 0};
    }
    BoardSpec board;
    board.rows = 7, board.cols = 10, board.square_m = 0.03;
    const double d0 = model == DistortionModel::kRadTan ? 0.45 : 0.25;
    const auto poses = testing::boardPoses(24, board.rows, board.cols, board.square_m, d0, 1.6 * d0, 35, 0.25, 11);
    auto images = renderChessboardViews(cam, poses, board.rows, board.cols, board.square_m, 4);
    std::mt19937_64 rng(5);
    std::vector<BoardView> views;
    for (std::size_t i = 0; i < images.size(); ++i) {
      cv::Mat noise(images[i].size(), CV_16S);
      cv::randn(noise, 0, 2.0);  // 2 grey levels of sensor noise
      cv::Mat noisy;
      images[i].convertTo(noisy, CV_16S);
      noisy += noise;
      noisy.convertTo(images[i], CV_8U);
      BoardView v;
      v.name = "view" + std::to_string(i);
      if (detectBoard(images[i], board, v)) views.push_back(v);
    }
    IntrinsicsOptions o;
    o.model = model;
    const IntrinsicsResult r = calibrateIntrinsics(views, cv::Size(cam.width, cam.height), board, o);
    const std::string name = toString(model);
    std::printf("intrinsics %s: %zu/%zu views detected, %d used; fx err %.4f %%, fy err %.4f %%, cx err %.3f px, "
                "cy err %.3f px, RMS %.4f px, coverage %.0f %% (%.1f s)\n",
                name.c_str(), views.size(), images.size(), r.views_used, 100 * (r.camera.fx / cam.fx - 1),
                100 * (r.camera.fy / cam.fy - 1), r.camera.cx - cam.cx, r.camera.cy - cam.cy, r.rms_px,
                100 * r.coverage, seconds(t0));
    if (!out_dir.empty()) {
      cv::imwrite(out_dir + "/calib-intrinsics-coverage-" + name + ".png", drawCoverage(views, r, cv::Size(cam.width, cam.height)));
      cv::Mat small;
      cv::resize(images[0], small, cv::Size(), 0.3, 0.3, cv::INTER_AREA);
      cv::imwrite(out_dir + "/calib-intrinsics-view-" + name + ".png", small);
    }
  }
  return 0;
}

int pjlabEval(const std::string& dir, int trials, const std::string& out_dir) {
  const auto t0 = std::chrono::steady_clock::now();
  const PjlabSample s = loadPjlabDir(dir);
  for (const auto& w : s.warnings) std::printf("warning: %s\n", w.c_str());
  CalibFrame f;
  f.name = s.image;
  const io::PointCloud cloud = io::readPcd(s.pcd);
  const auto& in = cloud.field("intensity");
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (cloud.xyz[i].allFinite()) f.points_lidar.push_back(cloud.xyz[i]), f.intensity.push_back(static_cast<float>(in[i]));
  f.image = cv::imread(s.image, cv::IMREAD_UNCHANGED);
  const Pose guess = s.calib.T_lidar_camera;
  NidCalibrator c({f}, s.calib.camera, guess);
  std::printf("%s: %zu points; NID at the guess %.5f (prepared in %.1f s)\n", dir.c_str(), f.points_lidar.size(),
              c.evaluate(guess).nid, seconds(t0));
  const auto t1 = std::chrono::steady_clock::now();
  const TrialsResult tr = runPerturbationTrials(c, guess, trials, 1.0, 0.05);
  for (const auto& t : tr.trials)
    std::printf("  trial: NID %.5f -> %.5f, %d evaluations, to medoid %.4f deg %.2f mm\n", t.nid_initial, t.nid_final,
                t.evaluations, rotationDifferenceDeg(t.T_lidar_camera, tr.T_median),
                1000 * translationDifferenceM(t.T_lidar_camera, tr.T_median));
  std::printf("agreement: max pairwise %.4f deg, %.2f mm; NID guess %.5f -> medoid %.5f; change %.3f deg %.1f mm (%.1f s)\n",
              tr.max_pairwise_rotation_deg, 1000 * tr.max_pairwise_translation_m, c.evaluate(guess).nid,
              c.evaluate(tr.T_median).nid, rotationDifferenceDeg(guess, tr.T_median),
              1000 * translationDifferenceM(guess, tr.T_median), seconds(t1));
  if (!out_dir.empty()) {
    cv::imwrite(out_dir + "/overlay_before.png", c.overlay(0, guess));
    cv::imwrite(out_dir + "/overlay_after.png", c.overlay(0, tr.T_median));
    cv::imwrite(out_dir + "/landscape.png", drawLandscape(c.landscape(tr.T_median)));
  }
  return 0;
}

/// What `calib_eval sim` and `calib_eval family` vary; unset optionals keep the library defaults
/// (LidarCameraOptions, MapFrameOptions), which are the CLI's.
struct SimEvalFlags {
  std::optional<int> frames, starts, carry, occlusion, bins;
  std::optional<double> window_s;
  std::optional<int> candidates;
  std::optional<std::size_t> max_points;
  std::vector<double> blur_sigmas_px;        ///< empty: the default
  std::size_t probe = 0;                     ///< points per frame of the NID probe around the truth (0: none)
  int trial_offset = 0;                      ///< first trial index (to split one set over processes)
  bool no_hold = false;
  bool assess_truth = false;                 ///< sim: the observability assessment at the truth
  bool line = false;                         ///< the cost from each start to the truth, no search
};

LidarCameraOptions evalOptions(const SimEvalFlags& fl) {
  LidarCameraOptions o;
  if (fl.starts) o.starts = *fl.starts;
  if (fl.carry) o.carry = *fl.carry;
  if (fl.max_points) o.max_points_per_frame = *fl.max_points;
  if (!fl.blur_sigmas_px.empty()) o.blur_sigmas_px = fl.blur_sigmas_px;
  if (fl.occlusion) o.occlusion = static_cast<LidarCameraOptions::Occlusion>(*fl.occlusion);
  if (fl.bins) o.nid.bins = *fl.bins;
  if (fl.no_hold) o.hold_unobserved = false;
  return o;
}

MapFrameOptions evalMapOptions(const SimEvalFlags& fl) {
  MapFrameOptions mo;
  if (fl.frames) mo.frames = *fl.frames;
  if (fl.window_s) mo.window_s = *fl.window_s;
  if (fl.candidates) mo.candidates = *fl.candidates;
  return mo;
}

/// One trial's figures against the truth: errors in the truth's camera frame, per axis.
nlohmann::json trialJson(const LidarCameraResult& t, const Pose& truth, const NidCalibrator& ck, double seconds_taken) {
  const Pose d = truth.inverse() * t.T_lidar_camera, dopt = truth.inverse() * t.T_optimum;
  const Vec3 dw = logSO3(d.rotation()) * 180.0 / M_PI, dtm = 1000 * d.translation();
  const Vec3 dwo = logSO3(dopt.rotation()) * 180.0 / M_PI, dto = 1000 * dopt.translation();
  nlohmann::json j{{"nid_start", t.nid_initial}, {"nid_final", t.nid_final},
                   {"nid_truth", ck.evaluate(truth).nid}, {"evaluations", t.evaluations}, {"seconds", seconds_taken},
                   {"rotation_error_deg", rotationDifferenceDeg(t.T_lidar_camera, truth)},
                   {"translation_error_mm", 1000 * translationDifferenceM(t.T_lidar_camera, truth)},
                   {"optimum_rotation_error_deg", rotationDifferenceDeg(t.T_optimum, truth)},
                   {"optimum_translation_error_mm", 1000 * translationDifferenceM(t.T_optimum, truth)},
                   {"starts_max_rotation_deg", t.starts_max_rotation_deg},
                   {"starts_max_translation_mm", 1000 * t.starts_max_translation_m},
                   {"fit_residual", t.observability.fit_residual}, {"warnings", t.warnings}};
  nlohmann::json axes = nlohmann::json::array();
  for (int a = 0; a < 6; ++a) {
    const auto& ax = t.observability.axes[static_cast<std::size_t>(a)];
    const bool rot = a < 3;
    const double err = rot ? dw(a) : dtm(a - 3), err_opt = rot ? dwo(a) : dto(a - 3);
    const double unit = rot ? 1.0 : 1000.0;
    axes.push_back({{"axis", ax.name}, {"observed", ax.observed}, {"passed", ax.passed},
                    {"resolution", std::isfinite(ax.resolution) ? nlohmann::json(unit * ax.resolution) : nlohmann::json("inf")},
                    {"start_spread", unit * ax.start_spread}, {"subset_spread", unit * ax.subset_spread}, {"error", err}, {"optimum_error", err_opt},
                    {"unit", rot ? "deg" : "mm"}});
  }
  j["axes"] = axes;
  j["all_observed"] = t.observability.allObserved();
  return j;
}

void printTrial(const nlohmann::json& j) {
  std::printf("  trial: NID %.5f -> %.5f (truth %.5f), %d evaluations, %.0f s; error %.4f deg %.2f mm (optimum %.4f deg "
              "%.2f mm); starts agree within %.3f deg %.1f mm; residual %.5f\n",
              j["nid_start"].get<double>(), j["nid_final"].get<double>(), j["nid_truth"].get<double>(),
              j["evaluations"].get<int>(), j["seconds"].get<double>(), j["rotation_error_deg"].get<double>(),
              j["translation_error_mm"].get<double>(), j["optimum_rotation_error_deg"].get<double>(),
              j["optimum_translation_error_mm"].get<double>(), j["starts_max_rotation_deg"].get<double>(),
              j["starts_max_translation_mm"].get<double>(), j["fit_residual"].get<double>());
  for (const auto& ax : j["axes"])
    std::printf("    %s %s: resolution %s, spread starts %.4g halves %.4g, error %+.4f (optimum %+.4f) %s\n",
                ax["axis"].get<std::string>().c_str(), ax["observed"].get<bool>() ? "observed    " : "NOT observed",
                ax["resolution"].is_string() ? "inf" : fmt::format("{:.4g}", ax["resolution"].get<double>()).c_str(),
                ax["start_spread"].get<double>(), ax["subset_spread"].get<double>(), ax["error"].get<double>(), ax["optimum_error"].get<double>(),
                ax["unit"].get<std::string>().c_str());
}

/// Trials of 2 deg / 5 cm starts on a simulated folder (recording.bag, calibration.yaml,
/// gt_body.tum), map mode with the true trajectory. Returns one JSON per trial.
nlohmann::json runSimTrials(const std::string& dir, int trials, const SimEvalFlags& fl) {
  const auto t0 = std::chrono::steady_clock::now();
  const Calibration truth = loadCalibration(dir + "/calibration.yaml");
  const io::Recording rec = io::readRecording(dir + "/recording.bag");
  const Trajectory traj = io::readTum(dir + "/gt_body.tum");
  const MapFrameOptions mo = evalMapOptions(fl);
  const LidarCameraOptions o = evalOptions(fl);
  nlohmann::json out = nlohmann::json::array();
  const int offset = fl.trial_offset;
  for (int k = offset; k < offset + trials; ++k) {
    // Each trial selects and prepares its frames at its (perturbed) guess: nothing is chosen at the truth.
    const auto tk = std::chrono::steady_clock::now();
    const Pose start = randomPerturbation(truth.T_lidar_camera, 2.0, 0.05, 3 * 7919ULL + k);
    Calibration guess = truth;
    guess.T_lidar_camera = start;
    MapFramesReport rep;
    auto frames = buildMapFrames(rec, traj, guess, mo, &rep);
    if (k == offset) {
      std::printf("map frames: %zu (points:", frames.size());
      for (auto n : rep.points_per_frame) std::printf(" %zu", n);
      std::printf("; coverage:");
      for (auto c : rep.coverage) std::printf(" %.2f", c);
      std::printf("; depth spread:");
      for (auto c : rep.depth_spread) std::printf(" %.2f", c);
      std::printf(") (%.1f s)\n", seconds(t0));
    }
    const NidCalibrator ck(std::move(frames), truth.camera, start, o);
    if (fl.line) {
      // The cost on every level along the straight line from the start to the truth.
      const Eigen::Matrix<double, 6, 1> x = axisCoordinates(start, truth.T_lidar_camera);
      for (int level = 0; level < ck.levels(); ++level) {
        std::printf("  line level %d:", level);
        for (int i = 0; i <= 10; ++i) {
          const NidEvaluation e = ck.evaluate(poseFromAxisCoordinates(start, x * (i / 10.0)), level);
          std::printf(" %.4f(%zu)", e.nid, e.points);
        }
        std::printf("\n");
      }
      continue;
    }
    const LidarCameraResult t = ck.refine(start);
    if (std::getenv("CALIB_DEBUG")) {
      for (const auto& sr : t.starts)
        std::printf("    coarse start: %.5f -> cost %.5f, error %.3f deg %.1f mm (truth level-0 NID %.5f)\n",
                    ck.evaluate(sr.T_start, 0).nid, sr.nid, rotationDifferenceDeg(sr.T_final, truth.T_lidar_camera),
                    1000 * translationDifferenceM(sr.T_final, truth.T_lidar_camera), ck.evaluate(truth.T_lidar_camera, 0).nid);
      for (const auto& f : t.finals)
        std::printf("    final: cost %.5f, error %.3f deg %.1f mm\n", f.second, rotationDifferenceDeg(f.first, truth.T_lidar_camera),
                    1000 * translationDifferenceM(f.first, truth.T_lidar_camera));
    }
    nlohmann::json j = trialJson(t, truth.T_lidar_camera, ck, seconds(tk));
    j["trial"] = k;
    printTrial(j);
    out.push_back(j);
  }
  return out;
}

int simEval(const std::string& dir, int trials, const std::string& preset, const SimEvalFlags& fl) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!std::filesystem::exists(dir + "/gt_body.tum")) {
    sim::SimulateOptions so;
    so.out_dir = dir;
    so.write_masks = false;
    const auto sum = sim::simulate(sim::presetScene(preset), so);
    std::printf("simulated %s: %zu images %dx%d, %zu scans (%.1f s)\n", preset.c_str(), sum.images, sum.image_width,
                sum.image_height, sum.scans, seconds(t0));
  }
  const Calibration truth = loadCalibration(dir + "/calibration.yaml");
  // The diagnostics at the truth share one set of map frames, chosen at the truth.
  std::vector<CalibFrame> truth_frames;
  if (fl.probe > 0 || fl.assess_truth)
    truth_frames = buildMapFrames(io::readRecording(dir + "/recording.bag"), io::readTum(dir + "/gt_body.tum"), truth,
                                  evalMapOptions(fl));
  if (fl.probe > 0) {
    // Finest-level NID with up to --probe points per frame along each axis around the truth
    // (+-0.2 deg, +-8 mm): where the cost's own minimum lies, free of the search.
    LidarCameraOptions po = evalOptions(fl);
    po.max_points_per_frame = fl.probe;
    const NidCalibrator probe(truth_frames, truth.camera, truth.T_lidar_camera, po);
    const NidEvaluation et0 = probe.evaluate(truth.T_lidar_camera);
    std::printf("NID at the truth %.5f (visible points per frame:", et0.nid);
    for (auto n : et0.points_per_frame) std::printf(" %zu", n);
    std::printf(")\n");
    for (const auto& ax : probe.landscape(truth.T_lidar_camera, 0.2, 0.008, 17)) {
      std::printf("  probe %s:", ax.name.c_str());
      const auto m = std::min_element(ax.nid.begin(), ax.nid.end()) - ax.nid.begin();
      for (double v : ax.nid) std::printf(" %.5f", v);
      std::printf("  min at %+.4g %s\n", ax.name[0] == 'r' ? ax.offsets[m] : 1000 * ax.offsets[m],
                  ax.name[0] == 'r' ? "deg" : "mm");
    }
  }
  if (fl.assess_truth) {
    // The observability assessment at the truth itself (no starts): what the cost can resolve.
    const LidarCameraOptions o = evalOptions(fl);
    const NidCalibrator c(truth_frames, truth.camera, truth.T_lidar_camera, o);
    const auto t1 = std::chrono::steady_clock::now();
    const Observability ob = assessObservability([&](const Pose& T) { return c.evaluate(T).nid; }, truth.T_lidar_camera,
                                                 {}, o.observability);
    std::printf("observability at the truth (%d evaluations, %.1f s), residual %.5f:", ob.evaluations, seconds(t1),
                ob.fit_residual);
    for (const auto& a : ob.axes) std::printf(" %s %.4g%s", a.name.c_str(), a.name[0] == 'r' ? a.resolution : 1000 * a.resolution, a.observed ? "" : "(not)");
    std::printf("\n");
  }
  if (trials <= 0) return 0;  // probe only
  const nlohmann::json js = runSimTrials(dir, trials, fl);
  std::vector<double> er, et;
  for (const auto& j : js) er.push_back(j["rotation_error_deg"]), et.push_back(j["translation_error_mm"]);
  auto med = [](std::vector<double> v) { std::sort(v.begin(), v.end()); return v[v.size() / 2]; };
  std::printf("sim recovery over %d trials (2 deg / 5 cm): rotation median %.4f worst %.4f deg; translation median "
              "%.2f worst %.2f mm (%.1f s)\n",
              trials, med(er), *std::max_element(er.begin(), er.end()), med(et),
              *std::max_element(et.begin(), et.end()), seconds(t0));
  writeFileAtomically(dir + "/calib_trials.json", js.dump(1) + "\n");
  return 0;
}

/// Seeds "A-B" or "A,B,C".
std::vector<std::uint64_t> parseSeeds(const std::string& s) {
  std::vector<std::uint64_t> out;
  std::size_t p = 0;
  while (p < s.size()) {
    const std::size_t q = std::min(s.find(',', p), s.size());
    const std::string part = s.substr(p, q - p);
    const std::size_t dash = part.find('-');
    if (dash == std::string::npos) out.push_back(std::stoull(part));
    else
      for (std::uint64_t v = std::stoull(part.substr(0, dash)); v <= std::stoull(part.substr(dash + 1)); ++v) out.push_back(v);
    p = q + 1;
  }
  return out;
}

/// The scene family: each seed simulated (reduced, images at 1/5 scale, camera 2 Hz, no masks)
/// into OUT/seed-N unless there, then `trials` trials; OUT/seed-N/calib_trials.json.
int familyEval(const std::string& out, const std::string& seeds, int trials, const SimEvalFlags& fl) {
  for (const std::uint64_t seed : parseSeeds(seeds)) {
    const std::string dir = out + "/seed-" + std::to_string(seed);
    const sim::SceneSpec spec = sim::randomScene(seed);
    if (!std::filesystem::exists(dir + "/gt_body.tum")) {
      sim::SimulateOptions so;
      so.out_dir = dir;
      so.write_masks = false;
      so.image_scale = 0.2;
      so.camera_rate_hz = 2.0;
      sim::simulate(spec, so);
    }
    std::printf("seed %llu (%s)%s\n", static_cast<unsigned long long>(seed), spec.name.c_str(),
                sim::isEvaluationSeed(seed) ? " [evaluation seed]" : "");
    nlohmann::json js = runSimTrials(dir, trials, fl);
    for (auto& j : js) j["seed"] = seed, j["scene"] = spec.name;
    writeFileAtomically(dir + "/calib_trials.json", js.dump(1) + "\n");
  }
  return 0;
}

/// Aggregates OUT/seed-*/calib_trials.json: results marked all-observed and their worst error,
/// per-axis errors where observed, the share not observed.
int familySummary(const std::string& out, const std::string& seeds_filter) {
  std::vector<nlohmann::json> all;
  std::set<std::uint64_t> keep;
  if (!seeds_filter.empty())
    for (auto s : parseSeeds(seeds_filter)) keep.insert(s);
  for (const auto& e : std::filesystem::directory_iterator(out)) {
    const auto f = e.path() / "calib_trials.json";
    if (!std::filesystem::exists(f)) continue;
    for (const auto& j : readJsonFile(f.string()))
      if (keep.empty() || keep.count(j["seed"].get<std::uint64_t>())) all.push_back(j);
  }
  std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) {
    return std::make_pair(a["seed"].template get<std::uint64_t>(), a["trial"].template get<int>()) <
           std::make_pair(b["seed"].template get<std::uint64_t>(), b["trial"].template get<int>());
  });
  std::printf("| seed | scene | trial | error deg / mm | optimum deg / mm | not observed | worst observed-axis error |\n"
              "|---|---|---|---|---|---|---|\n");
  int n_all = 0, n_axes_obs = 0, n_axes = 0, n_bad = 0;
  double worst_r = 0, worst_t = 0, worst_axis_r = 0, worst_axis_t = 0;
  std::set<std::uint64_t> scenes, scenes_all_observed;
  for (const auto& j : all) {
    std::string un;
    double wr = 0, wt = 0;
    for (const auto& ax : j["axes"]) {
      ++n_axes;
      if (!ax["observed"].get<bool>()) { un += (un.empty() ? "" : " ") + ax["axis"].get<std::string>(); continue; }
      ++n_axes_obs;
      const double e = std::abs(ax["error"].get<double>());
      if (ax["unit"] == "deg") wr = std::max(wr, e); else wt = std::max(wt, e);
    }
    worst_axis_r = std::max(worst_axis_r, wr), worst_axis_t = std::max(worst_axis_t, wt);
    const bool allobs = j["all_observed"].get<bool>();
    const double er = j["rotation_error_deg"], et = j["translation_error_mm"];
    scenes.insert(j["seed"].get<std::uint64_t>());
    if (allobs) {
      ++n_all, worst_r = std::max(worst_r, er), worst_t = std::max(worst_t, et);
      scenes_all_observed.insert(j["seed"].get<std::uint64_t>());
      if (er > 0.1 || et > 3.0) ++n_bad;
    }
    std::printf("| %llu | %s | %d | %.3f / %.2f | %.3f / %.2f | %s | %.3f deg / %.2f mm |\n",
                static_cast<unsigned long long>(j["seed"].get<std::uint64_t>()), j["scene"].get<std::string>().c_str(),
                j["trial"].get<int>(), er, et, j["optimum_rotation_error_deg"].get<double>(),
                j["optimum_translation_error_mm"].get<double>(), un.empty() ? "-" : un.c_str(), wr, wt);
  }
  std::printf("\n%zu trials on %zu scenes. All six axes observed: %d trials (%.0f %%), on %zu scenes; their worst error "
              "%.4f deg / %.2f mm; %d of them beyond 0.1 deg / 3 mm.\n",
              all.size(), scenes.size(), n_all, all.empty() ? 0.0 : 100.0 * n_all / all.size(),
              scenes_all_observed.size(), worst_r, worst_t, n_bad);
  std::printf("Axes observed: %d of %d (%.0f %%); the worst error on an observed axis: %.4f deg (rotation), %.2f mm "
              "(translation).\n",
              n_axes_obs, n_axes, n_axes ? 100.0 * n_axes_obs / n_axes : 0.0, worst_axis_r, worst_axis_t);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress visible when redirected
  CLI::App app{"Heavy checks of src/calib that do not belong in the unit tests; prints figures"};
  app.require_subcommand(1);
  std::string dir, out_dir, preset = "demo", in, out;
  int trials = 10, width = 0;
  std::vector<int> rect;
  SimEvalFlags fl;

  auto* intr = app.add_subcommand("intrinsics", "rendered chessboard sequence (radtan and equidistant)");
  intr->add_option("out_dir", out_dir, "folder for the coverage and view figures");

  auto* pj = app.add_subcommand("pjlab", "real-data agreement from perturbed guesses (1 deg / 5 cm)");
  pj->add_option("dir", dir, "PJLab sample folder")->required()->check(CLI::ExistingDirectory);
  pj->add_option("trials", trials, "perturbed starts")->capture_default_str();
  pj->add_option("out_dir", out_dir, "folder for the overlays and the landscape");

  auto* board = app.add_subcommand("render-board", "12 rendered chessboard views (6 x 9 inner, 25 mm) for the CLI");
  board->add_option("dir", dir, "output folder")->required()->check(CLI::ExistingDirectory);

  auto* shrink = app.add_subcommand("shrink", "crop, then downscale an image (documentation figures)");
  shrink->add_option("in", in, "input image")->required()->check(CLI::ExistingFile);
  shrink->add_option("out", out, "output image")->required();
  shrink->add_option("width", width, "[px] output width")->required()->check(CLI::PositiveNumber);
  shrink->add_option("rect", rect, "X Y W H [px] crop before resizing")->expected(4);

  auto addSimFlags = [&](CLI::App* c) {
    c->add_option("--frames", fl.frames, "map frames (default: MapFrameOptions.frames)");
    c->add_option("--candidates", fl.candidates, "map frame candidates (default: MapFrameOptions.candidates)");
    c->add_option("--window", fl.window_s, "map window [s] (default: MapFrameOptions.window_s)");
    c->add_option("--blur", fl.blur_sigmas_px, "[px] blur levels, coarse to fine, e.g. 4,2,0.5 (default: the library's)")
        ->delimiter(',');
    c->add_option("--starts", fl.starts, "LidarCameraOptions.starts");
    c->add_option("--carry", fl.carry, "LidarCameraOptions.carry");
    c->add_option("--max-points", fl.max_points, "LidarCameraOptions.max_points_per_frame");
    c->add_option("--occlusion", fl.occlusion, "0 = none, 1 = at every pose, 2 = also once at the reference pose")
        ->check(CLI::Range(0, 2));
    c->add_option("--bins", fl.bins, "NID histogram bins");
    c->add_option("--trial-offset", fl.trial_offset, "first trial index (to split one set over processes)")
        ->capture_default_str();
    c->add_flag("--line", fl.line, "print the cost per level on the line from each start to the truth; no search");
    c->add_flag("--no-hold", fl.no_hold, "keep every axis at the cost's minimum (hold_unobserved off)");
  };
  auto* sim = app.add_subcommand("sim", "simulated recording (written to DIR unless it exists), map mode with the GT "
                                        "trajectory, 2 deg / 5 cm perturbations");
  sim->add_option("dir", dir, "recording folder")->required();
  sim->add_option("trials", trials, "perturbed starts (0: --probe only)")->capture_default_str();
  sim->add_option("preset", preset, "scene preset to simulate")->capture_default_str();
  sim->add_option("--probe", fl.probe, "finest-level NID along each axis around the truth with this many points "
                                       "per frame (0: off)")->capture_default_str();
  sim->add_flag("--assess-truth", fl.assess_truth, "the observability assessment at the true pose");
  addSimFlags(sim);
  std::string seeds;
  auto* fam = app.add_subcommand("family", "random scenes (reduced, 1/5 scale, 2 Hz) into OUT/seed-N, trials of 2 deg / "
                                           "5 cm each; OUT/seed-N/calib_trials.json");
  fam->add_option("out", dir, "output folder")->required();
  fam->add_option("--seeds", seeds, "A-B or A,B,C (0-999 tuning, 1000+ evaluation)")->required();
  fam->add_option("--trials", trials, "trials per scene")->capture_default_str();
  addSimFlags(fam);
  auto* famsum = app.add_subcommand("family-summary", "table and summary of OUT/seed-*/calib_trials.json");
  famsum->add_option("out", dir, "folder of `calib_eval family`")->required()->check(CLI::ExistingDirectory);
  famsum->add_option("--seeds", seeds, "only these seeds");
  CLI11_PARSE(app, argc, argv);
  try {
    if (*intr) return intrinsicsEval(out_dir);
    if (*shrink) {
      cv::Mat img = cv::imread(in, cv::IMREAD_COLOR);
      if (img.empty()) throw std::runtime_error(in + ": cannot read");
      if (!rect.empty()) img = img(cv::Rect(rect[0], rect[1], rect[2], rect[3])).clone();
      cv::Mat small;
      cv::resize(img, small, cv::Size(width, img.rows * width / img.cols), 0, 0, cv::INTER_AREA);
      return cv::imwrite(out, small) ? 0 : 1;
    }
    if (*board) {
      CameraModel cam;
      cam.width = 640, cam.height = 480, cam.fx = 520, cam.fy = 521, cam.cx = 321.2, cam.cy = 239.4;
      cam.dist = {-0.12, 0.04, 0.0005, -0.0003, 0};
      const auto poses = testing::boardPoses(12, 6, 9, 0.025, 0.35, 0.55, 30, 0.2, 21);
      const auto imgs = renderChessboardViews(cam, poses, 6, 9, 0.025, 3);
      for (std::size_t i = 0; i < imgs.size(); ++i) cv::imwrite(dir + "/view" + std::to_string(100 + i) + ".png", imgs[i]);
      std::printf("wrote %zu views (truth fx %.1f fy %.1f cx %.1f cy %.1f)\n", imgs.size(), cam.fx, cam.fy, cam.cx, cam.cy);
      return 0;
    }
    if (*sim) return simEval(dir, trials, preset, fl);
    if (*fam) return familyEval(dir, seeds, trials, fl);
    if (*famsum) return familySummary(dir, seeds);
    return pjlabEval(dir, trials, out_dir);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
