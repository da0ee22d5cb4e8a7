// `crackscan calib intrinsics`: camera intrinsics from chessboard / ChArUco images. Parse, call src/calib.
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "calib/intrinsics.h"
#include "calib/report_io.h"
#include "core/atomic_file.h"
#include "core/calibration.h"

namespace crackscan::app {
namespace {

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
  const auto files = calib::listBoardImages(a.images);
  const calib::BoardDetections d = calib::detectBoards(files, board);
  spdlog::info("board found in {} of {} images", d.views.size(), files.size());
  calib::IntrinsicsOptions o;
  o.model = distortionModelFromString(a.model);
  o.reject_factor = a.reject_factor;
  o.fix_k3 = !a.estimate_k3;
  const calib::IntrinsicsResult r = calib::calibrateIntrinsics(d.views, d.size, board, o);
  const CameraModel& c = r.camera;
  spdlog::info("fx {:.3f} fy {:.3f} cx {:.3f} cy {:.3f} ({}), RMS {:.4f} px, {} views used, {} rejected, coverage {:.0f} %",
               c.fx, c.fy, c.cx, c.cy, toString(c.model), r.rms_px, r.views_used, r.views_rejected, 100 * r.coverage);
  Calibration out = a.base.empty() ? Calibration{} : loadCalibration(a.base);
  out.camera = c;
  saveCalibration(out, a.out);
  const std::string report = calib::reportDir(a.out, a.report);
  ensureDirectory(report);
  calib::writePng((std::filesystem::path(report) / "coverage.png").string(), calib::drawCoverage(d.views, r, d.size), 0);
  const nlohmann::json j = calib::intrinsicsReportJson(r, d.missed);
  writeFileAtomically((std::filesystem::path(report) / "report.json").string(), j.dump(2) + "\n");
  spdlog::info("wrote {} and {}/coverage.png", a.out, report);
  if (a.json) std::cout << j.dump(2) << "\n";
}

}  // namespace

void addCalibIntrinsicsCommand(CLI::App& calib) {
  auto* in = calib.add_subcommand("intrinsics", "Camera intrinsics from chessboard / ChArUco images");
  auto b = std::make_shared<IntrinsicsArgs>();
  in->add_option("--images", b->images, "folder of board images")->required()->check(CLI::ExistingDirectory);
  in->add_option("--board", b->board, "board type")->check(CLI::IsMember({"chessboard", "charuco"}))->capture_default_str();
  in->add_option("--rows", b->rows, "chessboard: inner corners per column; charuco: squares per column")->required();
  in->add_option("--cols", b->cols, "chessboard: inner corners per row; charuco: squares per row")->required();
  in->add_option("--square", b->square_mm, "square side [mm]")->required();
  in->add_option("--marker", b->marker_mm, "charuco marker side [mm] (default 0.75 x square)");
  in->add_option("--dict", b->dict, "charuco dictionary")->capture_default_str();
  in->add_option("--model", b->model, "distortion model")->check(CLI::IsMember({"radtan", "equidistant"}))->capture_default_str();
  in->add_option("--base", b->base, "calibration YAML giving the extrinsics (default identity)")->check(CLI::ExistingFile);
  in->add_option("--reject-factor", b->reject_factor, "drop views with RMS > k x median")->capture_default_str();
  in->add_flag("--estimate-k3", b->estimate_k3, "radtan: also estimate k3");
  in->add_option("--out", b->out, "output calibration YAML")->required();
  in->add_option("--report", b->report, "report folder (default: <out>_report)");
  in->add_flag("--json", b->json, "print the report as JSON");
  in->callback([b] { runIntrinsics(*b); });
}

}  // namespace crackscan::app
