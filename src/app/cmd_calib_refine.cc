// `crackscan calib lidar-camera` (targetless NID refinement of T_lidar_camera) and
// `crackscan calib intrinsics` (chessboard / ChArUco). Parse, call src/calib, write reports.
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>

#include "app/commands.h"
#include "app/json_util.h"
#include "calib/intrinsics.h"
#include "calib/lidar_camera.h"
#include "calib/lidar_map.h"
#include "calib/pjlab.h"
#include "core/atomic_file.h"
#include "core/calibration.h"
#include "io/recording.h"
#include "io/tum.h"

namespace crackscan::app {
namespace fs = std::filesystem;
namespace {

void writePng(const std::string& path, const cv::Mat& img, int max_width) {
  cv::Mat out = img;
  if (max_width > 0 && img.cols > max_width)
    cv::resize(img, out, cv::Size(max_width, img.rows * max_width / img.cols), 0, 0, cv::INTER_AREA);
  if (!cv::imwrite(path, out)) throw std::runtime_error("cannot write " + path);
}

struct LidarCameraArgs {
  std::string calib, pjlab_dir, scan, image, mask, recording, trajectory, out, report;
  std::string trajectory_frame = "imu", tum_order = "xyzw", truth;
  int frames = 6, max_points = 60000, starts = 5, carry = 3, bins = 32, min_points = 300, trials = 0, overlay_width = 1280, overlay_frames = 3;
  double window = 1.0, voxel = 0.005, image_scale = 1.0, trial_deg = 1.0, trial_m = 0.05;
  double start_deg = 1.0, start_m = 0.03, max_deg = 10.0, max_m = 0.25;
  std::vector<double> blur{6.0, 3.0, 1.0};
  std::uint64_t seed = 1;
  bool json = false, no_landscape = false;
  std::string occlusion = "reference-and-every-pose";
};

calib::CalibFrame singleFrame(const std::string& scan, const std::string& image, const std::string& mask) {
  calib::CalibFrame f;
  f.name = fs::path(image).filename().string() + " + " + fs::path(scan).filename().string();
  const io::PointCloud cloud = calib::readPcdAnyFormat(scan);
  if (cloud.size() == 0) throw std::runtime_error(scan + ": the scan has no points");
  if (!cloud.has("intensity")) throw std::runtime_error(scan + ": no 'intensity' field (NID needs LiDAR intensity)");
  const auto& in = cloud.field("intensity");
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud.xyz[i].allFinite()) continue;
    f.points_lidar.push_back(cloud.xyz[i]);
    f.intensity.push_back(static_cast<float>(in[i]));
  }
  f.image = cv::imread(image, cv::IMREAD_UNCHANGED);
  if (f.image.empty()) throw std::runtime_error(image + ": cannot read image");
  if (!mask.empty()) {
    f.mask = cv::imread(mask, cv::IMREAD_GRAYSCALE);
    if (f.mask.empty()) throw std::runtime_error(mask + ": cannot read mask");
    cv::threshold(f.mask, f.mask, 127, 255, cv::THRESH_BINARY);
  }
  return f;
}

void runLidarCamera(const LidarCameraArgs& a) {
  const auto t_begin = std::chrono::steady_clock::now();
  Calibration calib;
  std::string scan = a.scan, image = a.image, mask = a.mask;
  if (!a.pjlab_dir.empty()) {
    const calib::PjlabSample s = calib::loadPjlabDir(a.pjlab_dir);
    for (const auto& w : s.warnings) spdlog::warn("{}", w);
    calib = s.calib;
    if (scan.empty()) scan = s.pcd;
    if (image.empty()) image = s.image;
    spdlog::info("PJLab sample {}: {} + {} (the JSON 4x4 is T_camera_lidar; inverted to T_lidar_camera)", a.pjlab_dir,
                 scan, image);
  }
  if (!a.calib.empty()) {
    const Calibration c = loadCalibration(a.calib);
    if (a.pjlab_dir.empty()) calib = c;
    else calib.T_lidar_camera = c.T_lidar_camera;  // --calib overrides the PJLab guess
  }
  const bool map_mode = !a.recording.empty();
  std::vector<calib::CalibFrame> frames;
  if (map_mode) {
    const io::Recording rec = io::readRecording(a.recording);
    const Trajectory traj = io::readTum(a.trajectory, a.tum_order == "wxyz" ? io::TumOrder::kWxyz : io::TumOrder::kXyzw);
    calib::MapFrameOptions mo;
    mo.frames = a.frames;
    mo.window_s = a.window;
    mo.voxel_m = a.voxel;
    mo.trajectory_frame = a.trajectory_frame == "lidar" ? calib::MapFrameOptions::TrajectoryFrame::kLidar
                                                        : calib::MapFrameOptions::TrajectoryFrame::kImu;
    calib::MapFramesReport rep;
    frames = calib::buildMapFrames(rec, traj, calib, mo, &rep);
    spdlog::info("map mode: {} of {} images usable, {} frames, points per frame: {}", rep.images_usable,
                 rep.images_total, frames.size(), fmt::join(rep.points_per_frame, " "));
  } else {
    frames.push_back(singleFrame(scan, image, mask));
    spdlog::info("single-scan mode: {} points, image {}x{}", frames[0].points_lidar.size(), frames[0].image.cols,
                 frames[0].image.rows);
  }
  CameraModel cam = calib.camera;
  if (a.image_scale != 1.0) {
    cam = cam.scaled(a.image_scale);
    for (auto& f : frames) {
      if (f.image.cols != calib.camera.width || f.image.rows != calib.camera.height)
        throw std::runtime_error("frame '" + f.name + "': image is " + std::to_string(f.image.cols) + "x" +
                                 std::to_string(f.image.rows) + " but the calibration's camera is " +
                                 std::to_string(calib.camera.width) + "x" + std::to_string(calib.camera.height));
      cv::resize(f.image, f.image, cv::Size(cam.width, cam.height), 0, 0, cv::INTER_AREA);
      if (!f.mask.empty()) cv::resize(f.mask, f.mask, cv::Size(cam.width, cam.height), 0, 0, cv::INTER_NEAREST);
    }
  }
  calib::LidarCameraOptions o;
  o.nid.bins = a.bins;
  o.blur_sigmas_px = a.blur;
  for (double& s : o.blur_sigmas_px) s *= a.image_scale;
  o.min_points = a.min_points;
  o.max_points_per_frame = static_cast<std::size_t>(a.max_points);
  using Occlusion = calib::LidarCameraOptions::Occlusion;
  o.occlusion = a.occlusion == "none"         ? Occlusion::kNone
                : a.occlusion == "every-pose" ? Occlusion::kEveryPose
                                              : Occlusion::kReferenceAndEveryPose;
  o.starts = a.starts;
  o.carry = a.carry;
  o.start_rotation_deg = a.start_deg;
  o.max_rotation_deg = a.max_deg;
  o.max_translation_m = a.max_m;
  o.start_translation_m = a.start_m;
  o.seed = a.seed;
  const Pose T_guess = calib.T_lidar_camera;
  calib::NidCalibrator calibrator(std::move(frames), cam, T_guess, o);

  nlohmann::json j;
  j["mode"] = map_mode ? "map" : "single-scan";
  j["frames"] = calibrator.frames().size();
  j["T_lidar_camera_initial"] = poseMatrixJson(T_guess);
  calib::LidarCameraResult r;
  std::optional<Calibration> truth;
  if (!a.truth.empty()) truth = loadCalibration(a.truth);
  if (a.trials > 0) {
    spdlog::info("{} trials from perturbations of {} deg / {} m around the guess", a.trials, a.trial_deg, a.trial_m);
    const calib::TrialsResult tr = calib::runPerturbationTrials(calibrator, T_guess, a.trials, a.trial_deg, a.trial_m, a.seed);
    nlohmann::json jt = nlohmann::json::array();
    std::vector<double> er, et;
    for (const auto& t : tr.trials) {
      nlohmann::json e = {{"nid_start", t.nid_initial}, {"nid_final", t.nid_final},
                          {"rotation_to_medoid_deg", calib::rotationDifferenceDeg(t.T_lidar_camera, tr.T_median)},
                          {"translation_to_medoid_m", calib::translationDifferenceM(t.T_lidar_camera, tr.T_median)},
                          {"evaluations", t.evaluations}};
      if (truth) {
        er.push_back(calib::rotationDifferenceDeg(t.T_lidar_camera, truth->T_lidar_camera));
        et.push_back(calib::translationDifferenceM(t.T_lidar_camera, truth->T_lidar_camera));
        e["rotation_error_deg"] = er.back();
        e["translation_error_m"] = et.back();
      }
      jt.push_back(e);
      spdlog::info("trial: NID {:.5f} -> {:.5f}{}", t.nid_initial, t.nid_final,
                   truth ? fmt::format(", error {:.4f} deg {:.2f} mm", er.back(), 1000 * et.back()) : std::string());
    }
    j["trials"] = jt;
    j["max_pairwise_rotation_deg"] = tr.max_pairwise_rotation_deg;
    j["max_pairwise_translation_m"] = tr.max_pairwise_translation_m;
    spdlog::info("trials agree within {:.4f} deg / {:.2f} mm (max pairwise)", tr.max_pairwise_rotation_deg,
                 1000 * tr.max_pairwise_translation_m);
    if (truth) {
      auto med = [](std::vector<double> v) { std::sort(v.begin(), v.end()); return v[v.size() / 2]; };
      j["rotation_error_deg"] = {{"median", med(er)}, {"worst", *std::max_element(er.begin(), er.end())}};
      j["translation_error_m"] = {{"median", med(et)}, {"worst", *std::max_element(et.begin(), et.end())}};
      spdlog::info("error vs truth: rotation median {:.4f} worst {:.4f} deg; translation median {:.2f} worst {:.2f} mm",
                   med(er), *std::max_element(er.begin(), er.end()), 1000 * med(et),
                   1000 * *std::max_element(et.begin(), et.end()));
    }
    // Reported result: the trial closest to all others, with the NID at the guess itself.
    for (const auto& t : tr.trials)
      if (t.T_lidar_camera.isApprox(tr.T_median)) r = t;
    r.T_initial = T_guess;
    r.nid_initial = calibrator.evaluate(T_guess).nid;
    r.rotation_change_deg = calib::rotationDifferenceDeg(T_guess, r.T_lidar_camera);
    r.translation_change_m = calib::translationDifferenceM(T_guess, r.T_lidar_camera);
  } else {
    r = calibrator.refine(T_guess);
  }
  spdlog::info("NID {:.5f} at the guess -> {:.5f} refined ({} points in {} frames, {} evaluations); change {:.3f} deg, {:.1f} mm",
               r.nid_initial, r.nid_final, r.final_evaluation.points, r.final_evaluation.frames_used, r.evaluations,
               r.rotation_change_deg, 1000 * r.translation_change_m);
  j["nid_initial"] = r.nid_initial;
  j["nid_final"] = r.nid_final;
  j["points"] = r.final_evaluation.points;
  j["frames_used"] = r.final_evaluation.frames_used;
  j["evaluations"] = r.evaluations;
  j["rotation_change_deg"] = r.rotation_change_deg;
  j["translation_change_m"] = r.translation_change_m;
  j["T_lidar_camera"] = poseMatrixJson(r.T_lidar_camera);
  j["T_camera_lidar"] = poseMatrixJson(r.T_lidar_camera.inverse());
  if (truth) {
    j["result_rotation_error_deg"] = calib::rotationDifferenceDeg(r.T_lidar_camera, truth->T_lidar_camera);
    j["result_translation_error_m"] = calib::translationDifferenceM(r.T_lidar_camera, truth->T_lidar_camera);
  }

  // Report folder: overlays before/after, cost landscape (PNG + CSV), report.json.
  const std::string report = a.report.empty() ? (fs::path(a.out).replace_extension("").string() + "_report") : a.report;
  ensureDirectory(report);
  const int nf = std::min<int>(a.overlay_frames, static_cast<int>(calibrator.frames().size()));
  for (int k = 0; k < nf; ++k) {
    writePng((fs::path(report) / ("overlay_before_" + std::to_string(k) + ".png")).string(), calibrator.overlay(k, T_guess),
             a.overlay_width);
    writePng((fs::path(report) / ("overlay_after_" + std::to_string(k) + ".png")).string(),
             calibrator.overlay(k, r.T_lidar_camera), a.overlay_width);
  }
  if (!a.no_landscape) {
    const auto axes = calibrator.landscape(r.T_lidar_camera, 2.0, 0.05, 21);
    writePng((fs::path(report) / "landscape.png").string(), calib::drawLandscape(axes), 0);
    std::string csv = "axis,offset,nid\n";
    nlohmann::json jl;
    for (const auto& ax : axes) {
      for (std::size_t i = 0; i < ax.offsets.size(); ++i) csv += fmt::format("{},{:.6g},{:.6f}\n", ax.name, ax.offsets[i], ax.nid[i]);
      const auto mn = std::min_element(ax.nid.begin(), ax.nid.end()) - ax.nid.begin();
      jl[ax.name] = {{"offsets", ax.offsets}, {"nid", ax.nid}, {"argmin", ax.offsets[mn]}};
    }
    writeFileAtomically((fs::path(report) / "landscape.csv").string(), csv);
    j["landscape"] = jl;
  }
  j["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
  j["report_dir"] = report;
  writeFileAtomically((fs::path(report) / "report.json").string(), j.dump(2) + "\n");

  calib.T_lidar_camera = r.T_lidar_camera;
  saveCalibration(calib, a.out);
  spdlog::info("wrote {} and the report in {}", a.out, report);
  if (a.json) std::cout << j.dump(2) << "\n";
}

struct IntrinsicsArgs {
  std::string images, board = "chessboard", out, model = "radtan", base, report, dict = "DICT_5X5_100";
  int rows = 6, cols = 9;
  double square_mm = 30, marker_mm = 0, reject_factor = 3.0;
  bool json = false, estimate_k3 = false;
};

void runIntrinsics(const IntrinsicsArgs& a) {
  calib::BoardSpec board;
  board.type = a.board == "charuco" ? calib::BoardSpec::Type::kCharuco : calib::BoardSpec::Type::kChessboard;
  board.rows = a.rows, board.cols = a.cols;
  board.square_m = a.square_mm / 1000.0;
  board.marker_m = a.marker_mm / 1000.0;
  board.dictionary = a.dict;
  board.check();
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(a.images)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff")
      files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw std::runtime_error(a.images + ": no images (png/jpg/bmp/tif)");
  std::vector<calib::BoardView> views;
  std::vector<std::string> missed;
  cv::Size size;
  for (const auto& f : files) {
    const cv::Mat img = cv::imread(f, cv::IMREAD_GRAYSCALE);
    if (img.empty()) throw std::runtime_error(f + ": cannot read image");
    if (size.area() == 0) size = img.size();
    if (img.size() != size)
      throw std::runtime_error(f + ": image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                               " but " + files.front() + " is " + std::to_string(size.width) + "x" +
                               std::to_string(size.height));
    calib::BoardView v;
    v.name = fs::path(f).filename().string();
    if (calib::detectBoard(img, board, v))
      views.push_back(v);
    else
      missed.push_back(v.name);
  }
  spdlog::info("board found in {} of {} images", views.size(), files.size());
  calib::IntrinsicsOptions o;
  o.model = distortionModelFromString(a.model);
  o.reject_factor = a.reject_factor;
  o.fix_k3 = !a.estimate_k3;
  const calib::IntrinsicsResult r = calib::calibrateIntrinsics(views, size, board, o);
  const CameraModel& c = r.camera;
  spdlog::info("fx {:.3f} fy {:.3f} cx {:.3f} cy {:.3f} ({}), RMS {:.4f} px, {} views used, {} rejected, coverage {:.0f} %",
               c.fx, c.fy, c.cx, c.cy, toString(c.model), r.rms_px, r.views_used, r.views_rejected, 100 * r.coverage);
  Calibration out = a.base.empty() ? Calibration{} : loadCalibration(a.base);
  out.camera = c;
  saveCalibration(out, a.out);
  const std::string report = a.report.empty() ? (fs::path(a.out).replace_extension("").string() + "_report") : a.report;
  ensureDirectory(report);
  writePng((fs::path(report) / "coverage.png").string(), calib::drawCoverage(views, r, size), 0);
  nlohmann::json j = {{"camera", {{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx},
                                  {"cy", c.cy}, {"model", toString(c.model)},
                                  {"distortion", std::vector<double>(c.dist.begin(), c.dist.end())}}},
                      {"rms_px", r.rms_px}, {"views_used", r.views_used}, {"views_rejected", r.views_rejected},
                      {"coverage", r.coverage}, {"not_detected", missed}};
  nlohmann::json jv = nlohmann::json::array();
  for (std::size_t i = 0; i < r.view_names.size(); ++i)
    jv.push_back({{"image", r.view_names[i]}, {"rms_px", r.view_rms_px[i]}, {"used", static_cast<bool>(r.view_used[i])}});
  j["views"] = jv;
  writeFileAtomically((fs::path(report) / "report.json").string(), j.dump(2) + "\n");
  spdlog::info("wrote {} and {}/coverage.png", a.out, report);
  if (a.json) std::cout << j.dump(2) << "\n";
}

}  // namespace

void addCalibRefineCommands(CLI::App& calib) {
  auto* lc = calib.add_subcommand("lidar-camera",
                                  "Targetless refinement of T_lidar_camera: NID of LiDAR intensity vs image, Nelder-Mead");
  static LidarCameraArgs a;
  lc->add_option("--calib", a.calib, "calibration YAML with the initial T_lidar_camera (and camera)")->check(CLI::ExistingFile);
  lc->add_option("--pjlab-dir", a.pjlab_dir, "PJLab SensorsCalibration sample folder (JSON intrinsics/extrinsic, .pcd, .png)")
      ->check(CLI::ExistingDirectory);
  auto* scan = lc->add_option("--scan", a.scan, "single-scan mode: LiDAR scan (.pcd with intensity)")->check(CLI::ExistingFile);
  auto* image = lc->add_option("--image", a.image, "single-scan mode: image of the same moment")->check(CLI::ExistingFile);
  lc->add_option("--mask", a.mask, "optional mask image (white = usable pixels)")->check(CLI::ExistingFile);
  auto* rec = lc->add_option("--recording", a.recording, "map mode: recording (.bag or folder)")->check(CLI::ExistingPath);
  auto* traj = lc->add_option("--trajectory", a.trajectory, "map mode: TUM trajectory (T_world_imu unless --trajectory-frame lidar)")
                   ->check(CLI::ExistingFile);
  rec->needs(traj);
  traj->needs(rec);
  rec->excludes(scan);
  rec->excludes(image);
  scan->needs(image);
  lc->add_option("--trajectory-frame", a.trajectory_frame, "body frame of the trajectory")
      ->check(CLI::IsMember({"imu", "lidar"}))->capture_default_str();
  lc->add_option("--tum-order", a.tum_order, "quaternion order in the TUM file")->check(CLI::IsMember({"xyzw", "wxyz"}))->capture_default_str();
  lc->add_option("--frames", a.frames, "map mode: images used")->capture_default_str();
  lc->add_option("--window", a.window, "map mode: scans within +-S seconds of each image [s]")->capture_default_str();
  lc->add_option("--voxel", a.voxel, "map mode: map voxel size [m]")->capture_default_str();
  lc->add_option("--out", a.out, "output calibration YAML")->required();
  lc->add_option("--report", a.report, "report folder (default: <out>_report)");
  lc->add_option("--image-scale", a.image_scale, "resize images (and intrinsics) by this factor first")->check(CLI::Range(0.05, 1.0))->capture_default_str();
  lc->add_option("--blur", a.blur, "coarse-to-fine Gaussian blur sigmas [px at full resolution], e.g. 6,3,1")
      ->delimiter(',')->capture_default_str();
  lc->add_option("--occlusion", a.occlusion,
                 "z-buffer test: reference-and-every-pose (also once at the guess with all points) | every-pose | none")
      ->check(CLI::IsMember({"reference-and-every-pose", "every-pose", "none"}))
      ->capture_default_str();
  lc->add_option("--bins", a.bins, "NID histogram bins")->capture_default_str();
  lc->add_option("--max-points", a.max_points, "random subset of points kept per frame")->capture_default_str();
  lc->add_option("--min-points", a.min_points, "frames with fewer projected points are skipped")->capture_default_str();
  lc->add_option("--starts", a.starts, "multi-start: the guess plus N-1 perturbed starts")->capture_default_str();
  lc->add_option("--carry", a.carry, "the best N coarse results are each refined through the finer levels")
      ->capture_default_str();
  lc->add_option("--start-deg", a.start_deg, "perturbation of the extra starts [deg]")->capture_default_str();
  lc->add_option("--start-m", a.start_m, "perturbation of the extra starts [m]")->capture_default_str();
  lc->add_option("--max-deg", a.max_deg, "trust region: the result stays within this rotation of the guess [deg]")
      ->capture_default_str();
  lc->add_option("--max-m", a.max_m, "trust region: the result stays within this translation of the guess [m]")
      ->capture_default_str();
  lc->add_option("--seed", a.seed, "seed of the perturbations")->capture_default_str();
  lc->add_option("--trials", a.trials, "self-check: refine from N random perturbations of the guess; result = medoid")->capture_default_str();
  lc->add_option("--trial-deg", a.trial_deg, "trial perturbation angle [deg]")->capture_default_str();
  lc->add_option("--trial-m", a.trial_m, "trial perturbation distance [m]")->capture_default_str();
  lc->add_option("--truth", a.truth, "calibration YAML with the true T_lidar_camera (simulations): errors are reported")
      ->check(CLI::ExistingFile);
  lc->add_option("--overlay-width", a.overlay_width, "overlay PNG width [px] (0 = image size)")->capture_default_str();
  lc->add_option("--overlay-frames", a.overlay_frames, "frames with overlay PNGs")->capture_default_str();
  lc->add_flag("--no-landscape", a.no_landscape, "skip the cost landscape (6 x 21 evaluations)");
  lc->add_flag("--json", a.json, "print the report as JSON");
  lc->callback([] {
    if (a.calib.empty() && a.pjlab_dir.empty()) throw CLI::ValidationError("lidar-camera", "give --calib FILE or --pjlab-dir DIR");
    if (a.recording.empty() && a.pjlab_dir.empty() && (a.scan.empty() || a.image.empty()))
      throw CLI::ValidationError("lidar-camera", "give --recording + --trajectory (map mode) or --scan + --image");
    runLidarCamera(a);
  });

  auto* in = calib.add_subcommand("intrinsics", "Camera intrinsics from chessboard / ChArUco images");
  static IntrinsicsArgs b;
  in->add_option("--images", b.images, "folder of board images")->required()->check(CLI::ExistingDirectory);
  in->add_option("--board", b.board, "board type")->check(CLI::IsMember({"chessboard", "charuco"}))->capture_default_str();
  in->add_option("--rows", b.rows, "chessboard: inner corners per column; charuco: squares per column")->required();
  in->add_option("--cols", b.cols, "chessboard: inner corners per row; charuco: squares per row")->required();
  in->add_option("--square", b.square_mm, "square side [mm]")->required();
  in->add_option("--marker", b.marker_mm, "charuco marker side [mm] (default 0.75 x square)");
  in->add_option("--dict", b.dict, "charuco dictionary")->capture_default_str();
  in->add_option("--model", b.model, "distortion model")->check(CLI::IsMember({"radtan", "equidistant"}))->capture_default_str();
  in->add_option("--base", b.base, "calibration YAML giving the extrinsics (default identity)")->check(CLI::ExistingFile);
  in->add_option("--reject-factor", b.reject_factor, "drop views with RMS > k x median")->capture_default_str();
  in->add_flag("--estimate-k3", b.estimate_k3, "radtan: also estimate k3");
  in->add_option("--out", b.out, "output calibration YAML")->required();
  in->add_option("--report", b.report, "report folder (default: <out>_report)");
  in->add_flag("--json", b.json, "print the report as JSON");
  in->callback([] { runIntrinsics(b); });
}

}  // namespace crackscan::app
