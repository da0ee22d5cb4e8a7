// Heavy checks of src/calib that do not belong in the unit tests; prints figures.
//   calib_eval intrinsics [OUT_DIR]          rendered chessboard sequence (radtan and equidistant)
//   calib_eval pjlab DIR [TRIALS] [OUT_DIR]  real-data agreement from perturbed guesses (1 deg / 5 cm)
//   calib_eval render-board DIR              12 rendered chessboard views (6 x 9 inner, 25 mm) for the CLI
//   calib_eval shrink IN OUT WIDTH [X Y W H]  crop + downscale a PNG (documentation figures)
//   calib_eval sim DIR [TRIALS] [PRESET]     simulated recording (written to DIR unless it exists),
//                                            map mode with the GT trajectory, 2 deg / 5 cm perturbations;
//                                            --frames --blur --starts --carry --occlusion --bins --probe
//                                            --trial-offset (see `calib_eval sim --help`)
#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>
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

/// What `calib_eval sim` varies (the flags of that sub-command); unset optionals keep the
/// LidarCameraOptions defaults.
struct SimEvalFlags {
  int frames = 3;                            ///< map frames
  std::vector<double> blur_sigmas_px = {4.0, 2.0, 0.5};  ///< 0.5 px at 1/5 scale: tz within 1 mm (1 px: 6 mm off)
  int starts = 2;
  std::optional<int> carry, occlusion, bins;
  std::size_t probe = 0;                     ///< points per frame of the NID probe around the truth (0: none)
  int trial_offset = 0;                      ///< first trial index (to split one set over processes)
};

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
  const io::Recording rec = io::readRecording(dir + "/recording.bag");
  const Trajectory traj = io::readTum(dir + "/gt_body.tum");
  MapFrameOptions mo;
  mo.frames = fl.frames;
  mo.voxel_m = 0.005;
  MapFramesReport rep;
  auto frames = buildMapFrames(rec, traj, truth, mo, &rep);
  std::printf("map frames: %zu (points:", frames.size());
  for (auto n : rep.points_per_frame) std::printf(" %zu", n);
  std::printf(")\n");
  LidarCameraOptions o;
  o.starts = fl.starts;
  o.max_points_per_frame = 15000;
  o.blur_sigmas_px = fl.blur_sigmas_px;
  if (fl.carry) o.carry = *fl.carry;
  if (fl.occlusion) o.occlusion = static_cast<LidarCameraOptions::Occlusion>(*fl.occlusion);
  if (fl.bins) o.nid.bins = *fl.bins;
  NidCalibrator c(frames, truth.camera, truth.T_lidar_camera, o);
  std::printf("NID at the truth %.5f\n", c.evaluate(truth.T_lidar_camera).nid);
  if (fl.probe > 0) {
    // Finest-level NID with up to --probe points per frame along each axis around the truth
    // (+-0.2 deg, +-8 mm): where the cost's own minimum lies, free of the search.
    LidarCameraOptions po = o;
    po.max_points_per_frame = fl.probe;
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
  // Trials offset .. offset + trials - 1 (to split one set over processes).
  const int offset = fl.trial_offset;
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

  auto* sim = app.add_subcommand("sim", "simulated recording (written to DIR unless it exists), map mode with the GT "
                                        "trajectory, 2 deg / 5 cm perturbations");
  sim->add_option("dir", dir, "recording folder")->required();
  sim->add_option("trials", trials, "perturbed starts (0: NID at the truth and --probe only)")->capture_default_str();
  sim->add_option("preset", preset, "scene preset to simulate")->capture_default_str();
  sim->add_option("--frames", fl.frames, "map frames (MapFrameOptions.frames)")->capture_default_str();
  sim->add_option("--blur", fl.blur_sigmas_px, "[px] blur levels, coarse to fine, e.g. 16,8,4,2,1")
      ->delimiter(',')
      ->capture_default_str();
  sim->add_option("--starts", fl.starts, "LidarCameraOptions.starts")->capture_default_str();
  sim->add_option("--carry", fl.carry, "LidarCameraOptions.carry (default: its default)");
  sim->add_option("--occlusion", fl.occlusion,
                  "0 = none, 1 = at every pose, 2 = also once at the reference pose (default: its default)")
      ->check(CLI::Range(0, 2));
  sim->add_option("--bins", fl.bins, "NID histogram bins (default: its default)");
  sim->add_option("--probe", fl.probe, "finest-level NID along each axis around the truth with this many points "
                                       "per frame (0: off)")->capture_default_str();
  sim->add_option("--trial-offset", fl.trial_offset, "first trial index (to split one set over processes)")
      ->capture_default_str();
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
    return pjlabEval(dir, trials, out_dir);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
