#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <iostream>

#include "app/commands.h"
#include "app/json_util.h"
#include "core/calibration.h"

namespace crackscan::app {

void addCalibCommand(CLI::App& app) {
  auto* calib = app.add_subcommand("calib", "Calibration files: presets, Kalibr import, display");
  calib->require_subcommand(1);

  auto* preset = calib->add_subcommand("preset", "Write the reference rig's calibration (reference-code-facts.md)");
  static std::string preset_out;
  preset->add_option("--out", preset_out, "output YAML")->required();
  preset->callback([] {
    saveCalibration(referenceRigCalibration(), preset_out);
    spdlog::info("wrote {}", preset_out);
  });

  auto* kalibr = calib->add_subcommand("import-kalibr", "Convert Kalibr camchain-imucam.yaml (T_imu_lidar from --base)");
  static std::string kalibr_in, kalibr_base, kalibr_out;
  kalibr->add_option("--camchain", kalibr_in, "Kalibr camchain-imucam.yaml")->required()->check(CLI::ExistingFile);
  kalibr->add_option("--base", kalibr_base, "calibration giving T_imu_lidar (default: reference rig)");
  kalibr->add_option("--out", kalibr_out, "output YAML")->required();
  kalibr->callback([] {
    const Calibration base = kalibr_base.empty() ? referenceRigCalibration() : loadCalibration(kalibr_base);
    saveCalibration(loadKalibrCamchain(kalibr_in, base), kalibr_out);
    spdlog::info("wrote {}", kalibr_out);
  });

  addCalibRefineCommands(*calib);

  auto* show = calib->add_subcommand("show", "Print a calibration file");
  static std::string show_in;
  static bool show_json = false;
  show->add_option("file", show_in, "calibration YAML")->required();
  show->add_flag("--json", show_json, "JSON output");
  show->callback([] {
    const Calibration c = loadCalibration(show_in);
    const auto& k = c.camera;
    nlohmann::json j;
    j["camera"] = {{"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy},
                   {"cx", k.cx}, {"cy", k.cy}, {"model", toString(k.model)},
                   {"distortion", std::vector<double>(k.dist.begin(), k.dist.end())}};
    j["T_lidar_camera"] = poseMatrixJson(c.T_lidar_camera);
    j["T_imu_lidar"] = poseMatrixJson(c.T_imu_lidar);
    j["camera_time_offset_s"] = c.camera_time_offset;
    if (show_json) {
      std::cout << j.dump(2) << "\n";
    } else {
      std::cout << "camera " << k.width << "x" << k.height << " fx=" << k.fx << " fy=" << k.fy
                << " cx=" << k.cx << " cy=" << k.cy << " (" << toString(k.model) << ")\n"
                << "T_lidar_camera:\n" << c.T_lidar_camera.matrix() << "\nT_imu_lidar:\n"
                << c.T_imu_lidar.matrix() << "\ncamera_time_offset: " << c.camera_time_offset << " s\n";
    }
  });
}

}  // namespace crackscan::app
