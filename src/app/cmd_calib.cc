// `crackscan calib preset|import-kalibr|show`; `lidar-camera` and `intrinsics` have their own files.
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/json_util.h"
#include "core/calibration.h"

namespace crackscan::app {
namespace {

void showCalibration(const std::string& file, bool json) {
  const Calibration c = loadCalibration(file);
  const auto& k = c.camera;
  nlohmann::json j;
  j["camera"] = {{"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy},
                 {"cx", k.cx}, {"cy", k.cy}, {"model", toString(k.model)},
                 {"distortion", std::vector<double>(k.dist.begin(), k.dist.end())}};
  j["T_lidar_camera"] = poseMatrixJson(c.T_lidar_camera);
  j["T_imu_lidar"] = poseMatrixJson(c.T_imu_lidar);
  j["camera_time_offset_s"] = c.camera_time_offset;
  if (json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << "camera " << k.width << "x" << k.height << " fx=" << k.fx << " fy=" << k.fy
            << " cx=" << k.cx << " cy=" << k.cy << " (" << toString(k.model) << ")\n"
            << "T_lidar_camera:\n" << c.T_lidar_camera.matrix() << "\nT_imu_lidar:\n"
            << c.T_imu_lidar.matrix() << "\ncamera_time_offset: " << c.camera_time_offset << " s\n";
}

}  // namespace

void addCalibCommand(CLI::App& app) {
  auto* calib = app.add_subcommand("calib", "Calibration files: presets, Kalibr import, display");
  calib->require_subcommand(1);

  auto* preset = calib->add_subcommand("preset", "Write the reference rig's calibration (reference-code-facts.md)");
  auto preset_out = std::make_shared<std::string>();
  preset->add_option("--out", *preset_out, "output YAML")->required();
  preset->callback([preset_out] {
    saveCalibration(referenceRigCalibration(), *preset_out);
    spdlog::info("wrote {}", *preset_out);
  });

  auto* kalibr = calib->add_subcommand("import-kalibr", "Convert Kalibr camchain-imucam.yaml (T_imu_lidar from --base)");
  struct KalibrArgs {
    std::string in, base, out;
  };
  auto k = std::make_shared<KalibrArgs>();
  kalibr->add_option("--camchain", k->in, "Kalibr camchain-imucam.yaml")->required()->check(CLI::ExistingFile);
  kalibr->add_option("--base", k->base, "calibration giving T_imu_lidar (default: reference rig)");
  kalibr->add_option("--out", k->out, "output YAML")->required();
  kalibr->callback([k] {
    const Calibration base = k->base.empty() ? referenceRigCalibration() : loadCalibration(k->base);
    saveCalibration(loadKalibrCamchain(k->in, base), k->out);
    spdlog::info("wrote {}", k->out);
  });

  addCalibLidarCameraCommand(*calib);
  addCalibIntrinsicsCommand(*calib);

  auto* show = calib->add_subcommand("show", "Print a calibration file");
  struct ShowArgs {
    std::string file;
    bool json = false;
  };
  auto s = std::make_shared<ShowArgs>();
  show->add_option("file", s->file, "calibration YAML")->required();
  show->add_flag("--json", s->json, "JSON output");
  show->callback([s] { showCalibration(s->file, s->json); });
}

}  // namespace crackscan::app
