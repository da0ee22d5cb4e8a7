// Heavy checks of src/calib that do not belong in the unit tests; prints figures.
//   calib_eval intrinsics [OUT_DIR]          rendered chessboard sequence (radtan and equidistant)
//   calib_eval pjlab DIR [TRIALS] [OUT_DIR]  real-data agreement from perturbed guesses (1 deg / 5 cm)
//   calib_eval render-board DIR              12 rendered chessboard views (6 x 9 inner, 25 mm) for the CLI
//   calib_eval shrink IN OUT WIDTH [X Y W H]  crop + downscale a PNG (documentation figures)
//   calib_eval sim DIR [TRIALS] [PRESET]     simulated recording (written to DIR unless it exists),
//                                            map mode with the GT trajectory, 2 deg / 5 cm perturbations
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <random>
#include <string>

#include "calib/intrinsics.h"
#include "calib/lidar_camera.h"
#include "calib/pjlab.h"
#include "calib/lidar_map.h"
#include "calib/test_scene.h"
#include "core/calibration.h"
#include "io/recording.h"
#include "io/tum.h"
#include "sim/scene_spec.h"
#include "sim/simulator.h"

#include <algorithm>
#include <filesystem>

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
  const io::PointCloud cloud = readPcdAnyFormat(s.pcd);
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

int simEval(const std::string& dir, int trials, const std::string& preset) {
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
  const io::Recording rec = io::readRecording(dir + "/recording.bag");
  const Trajectory traj = io::readTum(dir + "/gt_body.tum");
  MapFrameOptions mo;
  mo.frames = std::getenv("CALIB_FRAMES") ? std::atoi(std::getenv("CALIB_FRAMES")) : 3;
  mo.voxel_m = 0.005;
  MapFramesReport rep;
  auto frames = buildMapFrames(rec, traj, truth, mo, &rep);
  std::printf("map frames: %zu (points:", frames.size());
  for (auto n : rep.points_per_frame) std::printf(" %zu", n);
  std::printf(")\n");
  LidarCameraOptions o;
  o.starts = 2;
  o.max_points_per_frame = 15000;
  o.blur_sigmas_px = {4.0, 2.0, 0.5};  // 0.5 px at 1/5 scale: tz within 1 mm (session 6; 1 px: 6 mm off)
  if (const char* e = std::getenv("CALIB_BLUR")) {  // e.g. "16,8,4,2,1"
    o.blur_sigmas_px.clear();
    for (std::string t, s = e; !s.empty();) {
      const auto comma = s.find(',');
      t = s.substr(0, comma);
      o.blur_sigmas_px.push_back(std::stod(t));
      s = comma == std::string::npos ? "" : s.substr(comma + 1);
    }
  }
  if (const char* e = std::getenv("CALIB_STARTS")) o.starts = std::atoi(e);
  if (const char* e = std::getenv("CALIB_CARRY")) o.carry = std::atoi(e);
  // CALIB_OCCLUSION: 0 = none, 1 = at every pose, 2 = also once at the reference pose (default).
  if (const char* e = std::getenv("CALIB_OCCLUSION")) {
    const int m = std::atoi(e);
    if (m < 0 || m > 2) throw std::invalid_argument(std::string("CALIB_OCCLUSION must be 0, 1 or 2, got ") + e);
    o.occlusion = static_cast<LidarCameraOptions::Occlusion>(m);
  }
  if (const char* e = std::getenv("CALIB_BINS")) o.nid.bins = std::atoi(e);
  NidCalibrator c(frames, truth.camera, truth.T_lidar_camera, o);
  std::printf("NID at the truth %.5f\n", c.evaluate(truth.T_lidar_camera).nid);
  if (const char* e = std::getenv("CALIB_PROBE")) {
    // Finest-level NID with up to CALIB_PROBE points per frame along each axis around the truth
    // (+-0.2 deg, +-8 mm): where the cost's own minimum lies, free of the search.
    LidarCameraOptions po = o;
    po.max_points_per_frame = static_cast<std::size_t>(std::atol(e));
    const NidCalibrator probe(frames, truth.camera, truth.T_lidar_camera, po);
    for (const auto& ax : probe.landscape(truth.T_lidar_camera, 0.2, 0.008, 17)) {
      std::printf("  probe %s:", ax.name.c_str());
      const auto m = std::min_element(ax.nid.begin(), ax.nid.end()) - ax.nid.begin();
      for (double v : ax.nid) std::printf(" %.5f", v);
      std::printf("  min at %+.4g %s\n", ax.name[0] == 'r' ? ax.offsets[m] : 1000 * ax.offsets[m],
                  ax.name[0] == 'r' ? "deg" : "mm");
    }
  }
  if (trials <= 0) return 0;  // probe only
  std::vector<double> er, et;
  std::vector<LidarCameraResult> results;
  // CALIB_TRIAL_OFFSET runs trials offset .. offset + trials - 1 (to split one set over processes).
  const int offset = std::getenv("CALIB_TRIAL_OFFSET") ? std::atoi(std::getenv("CALIB_TRIAL_OFFSET")) : 0;
  for (int k = offset; k < offset + trials; ++k) {
    // Each trial prepares its own frames at its (perturbed) guess: nothing is selected at the truth.
    const Pose start = randomPerturbation(truth.T_lidar_camera, 2.0, 0.05, 3 * 7919ULL + k);
    const NidCalibrator ck(frames, truth.camera, start, o);
    const LidarCameraResult t = ck.refine(start);
    results.push_back(t);
    er.push_back(rotationDifferenceDeg(t.T_lidar_camera, truth.T_lidar_camera));
    et.push_back(translationDifferenceM(t.T_lidar_camera, truth.T_lidar_camera));
    const NidEvaluation at_result = ck.evaluate(t.T_lidar_camera), at_truth = ck.evaluate(truth.T_lidar_camera);
    // Error in the truth's camera frame: rotation vector [deg], translation [mm].
    const Pose d = truth.T_lidar_camera.inverse() * t.T_lidar_camera;
    const Vec3 dw = logSO3(d.rotation()) * 180.0 / M_PI, dtm = 1000 * d.translation();
    std::printf("  trial: NID %.5f -> %.5f (truth %.5f), points %zu (truth %zu), %d evaluations, error %.4f deg %.2f mm"
                " (rot %+.3f %+.3f %+.3f, trans %+.2f %+.2f %+.2f)\n",
                t.nid_initial, t.nid_final, at_truth.nid, at_result.points, at_truth.points, t.evaluations, er.back(),
                1000 * et.back(), dw.x(), dw.y(), dw.z(), dtm.x(), dtm.y(), dtm.z());
  }
  struct {
    std::vector<LidarCameraResult> trials;
  } tr{results};
  auto med = [](std::vector<double> v) { std::sort(v.begin(), v.end()); return v[v.size() / 2]; };
  std::printf("sim recovery over %d trials (2 deg / 5 cm): rotation median %.4f worst %.4f deg; translation median "
              "%.2f worst %.2f mm (%.1f s)\n",
              trials, med(er), *std::max_element(er.begin(), er.end()), 1000 * med(et),
              1000 * *std::max_element(et.begin(), et.end()), seconds(t0));
  cv::imwrite(dir + "/calib_overlay_truth.png", c.overlay(0, truth.T_lidar_camera));
  cv::imwrite(dir + "/calib_overlay_start.png", c.overlay(0, randomPerturbation(truth.T_lidar_camera, 2.0, 0.05, 3 * 7919ULL)));
  cv::imwrite(dir + "/calib_overlay_result.png", c.overlay(0, tr.trials[0].T_lidar_camera));
  cv::imwrite(dir + "/calib_landscape.png", drawLandscape(c.landscape(truth.T_lidar_camera)));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress visible when redirected
  const std::string what = argc > 1 ? argv[1] : "";
  try {
    if (what == "intrinsics") return intrinsicsEval(argc > 2 ? argv[2] : "");
    if (what == "shrink" && argc > 4) {  // shrink IN OUT WIDTH [X Y W H]: crop, then resize (doc figures)
      cv::Mat img = cv::imread(argv[2], cv::IMREAD_COLOR);
      if (img.empty()) throw std::runtime_error(std::string(argv[2]) + ": cannot read");
      if (argc > 8) img = img(cv::Rect(std::stoi(argv[5]), std::stoi(argv[6]), std::stoi(argv[7]), std::stoi(argv[8]))).clone();
      const int w = std::stoi(argv[4]);
      cv::Mat out;
      cv::resize(img, out, cv::Size(w, img.rows * w / img.cols), 0, 0, cv::INTER_AREA);
      return cv::imwrite(argv[3], out) ? 0 : 1;
    }
    if (what == "render-board" && argc > 2) {  // render-board DIR: 12 rendered 640x480 chessboard views
      CameraModel cam;
      cam.width = 640, cam.height = 480, cam.fx = 520, cam.fy = 521, cam.cx = 321.2, cam.cy = 239.4;
      cam.dist = {-0.12, 0.04, 0.0005, -0.0003, 0};
      const auto poses = testing::boardPoses(12, 6, 9, 0.025, 0.35, 0.55, 30, 0.2, 21);
      const auto imgs = renderChessboardViews(cam, poses, 6, 9, 0.025, 3);
      for (std::size_t i = 0; i < imgs.size(); ++i) cv::imwrite(std::string(argv[2]) + "/view" + std::to_string(100 + i) + ".png", imgs[i]);
      std::printf("wrote %zu views (truth fx %.1f fy %.1f cx %.1f cy %.1f)\n", imgs.size(), cam.fx, cam.fy, cam.cx, cam.cy);
      return 0;
    }
    if (what == "sim" && argc > 2) return simEval(argv[2], argc > 3 ? std::stoi(argv[3]) : 10, argc > 4 ? argv[4] : "demo");
    if (what == "pjlab" && argc > 2) return pjlabEval(argv[2], argc > 3 ? std::stoi(argv[3]) : 10, argc > 4 ? argv[4] : "");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr, "usage: calib_eval intrinsics [OUT_DIR] | pjlab DIR [TRIALS] [OUT_DIR] | sim DIR [TRIALS] [PRESET] | shrink IN OUT WIDTH [X Y W H]\n");
  return 2;
}
