#pragma once
// The stages of `crackscan run`, their output folders, the stage manifest and the `--from` check.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace crackscan::pipeline {

enum class Stage { kOdometry, kCleaning, kKeyframes, kSegmentation, kRefinement, kFusion, kMeasurement, kReport };
constexpr int kStageCount = 8;

/// "odometry", "cleaning", "keyframes", "segmentation", "refinement", "fusion", "measurement", "report".
const char* toString(Stage s);
/// Throws std::invalid_argument listing the stage names.
Stage stageFromString(const std::string& s);
std::vector<Stage> allStages();

/// Output folder of a stage inside --out ("01-odometry", ...).
std::string stageDir(Stage s);

/// The files a stage writes that later stages read, relative to --out.
struct StageFiles {
  static constexpr const char* kTrajectory = "01-odometry/trajectory_imu.tum";
  static constexpr const char* kTrajectoryLidar = "01-odometry/trajectory_lidar.tum";
  static constexpr const char* kDenseMap = "01-odometry/map_dense.pcd";
  static constexpr const char* kCleanCloud = "02-cleaning/cloud_clean.ply";
  static constexpr const char* kKeyframes = "03-keyframes/keyframes.json";
  static constexpr const char* kKeyframeImages = "03-keyframes/images";
  static constexpr const char* kCalibration = "03-keyframes/calibration.yaml";
  static constexpr const char* kBaseMasks = "04-segmentation/masks";
  static constexpr const char* kBaseProb = "04-segmentation/prob";
  static constexpr const char* kMasks = "05-refinement/masks";
  static constexpr const char* kFusedCloud = "06-fusion/fused.ply";
  static constexpr const char* kFusionImages = "06-fusion/images.json";
  static constexpr const char* kMeasurement = "07-measurement/measurement.json";
};

/// Files (relative to --out) that must exist before `stage` can run, produced by earlier stages.
/// A handed-in trajectory (--trajectory) still goes through the odometry stage folder, which then
/// holds that trajectory and the map built with it, so the list does not change.
std::vector<std::string> requiredInputs(Stage stage);

/// Throws std::runtime_error naming the first missing file, the stage that writes it, and what to
/// run instead, when `stage` cannot start from the outputs in `out_dir`.
void validateResume(const std::string& out_dir, Stage stage);

/// One stage's entry in manifest.json.
struct StageRecord {
  Stage stage = Stage::kOdometry;
  std::string status;     ///< "done", "handed-in", "skipped"
  double seconds = 0;     ///< wall time
  std::vector<std::string> outputs;  ///< relative to --out
  nlohmann::json summary; ///< stage figures (counts)
};

/// manifest.json in --out: the stages done so far, in order, with their times and outputs.
class Manifest {
 public:
  /// Reads <out>/manifest.json if present (an unreadable file is an error naming it).
  static Manifest load(const std::string& out_dir);
  void set(const StageRecord& r);
  const StageRecord* find(Stage s) const;
  /// Removes the records of `s` and every later stage (they are rerun).
  void clearFrom(Stage s);
  void save(const std::string& out_dir) const;  ///< atomically
  nlohmann::json toJson() const;
  std::vector<StageRecord> records;
  nlohmann::json inputs;  ///< recording, calibration, gt, trajectory
};

}  // namespace crackscan::pipeline
