#pragma once
// The stages of `crackscan run` by name and position (the rows of stage_table.h), their output
// folders, the stage manifest and the `--from` check.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>
#include <vector>

#include "pipeline/stage_table.h"

namespace crackscan::pipeline {

/// A stage: a row of the stage table, ordered as the table.
class Stage {
 public:
  constexpr Stage() = default;
  constexpr explicit Stage(std::size_t index) : index_(index) {}
  std::size_t index() const { return index_; }
  const StageDef& def() const { return stageTable().at(index_); }
  friend bool operator==(Stage a, Stage b) { return a.index_ == b.index_; }
  friend bool operator!=(Stage a, Stage b) { return a.index_ != b.index_; }
  friend bool operator<(Stage a, Stage b) { return a.index_ < b.index_; }
  friend bool operator<=(Stage a, Stage b) { return a.index_ <= b.index_; }
  friend bool operator>(Stage a, Stage b) { return a.index_ > b.index_; }
  friend bool operator>=(Stage a, Stage b) { return a.index_ >= b.index_; }

 private:
  std::size_t index_ = 0;
};

/// The row's name: "odometry", "cleaning", ...
const char* toString(Stage s);
/// Throws std::invalid_argument listing the stage names.
Stage stageFromString(const std::string& s);
std::vector<Stage> allStages();

/// Output folder of a stage inside --out ("01-odometry", ...): the row's folder.
std::string stageDir(Stage s);

/// The files a stage writes that later stages (and bench_scenes) read, relative to --out, looked
/// up in the table.
struct StageFiles {
  static inline const std::string kTrajectory = stageFile("odometry/trajectory_imu.tum");
  static inline const std::string kTrajectoryLidar = stageFile("odometry/trajectory_lidar.tum");
  static inline const std::string kMap = stageFile("odometry/map.pcd");
  static inline const std::string kCleanCloud = stageFile("cleaning/cloud_clean.ply");
  static inline const std::string kKeyframes = stageFile("keyframes/keyframes.json");
  static inline const std::string kKeyframeImages = stageFile("keyframes/images");
  static inline const std::string kCalibration = stageFile("keyframes/calibration.yaml");
  static inline const std::string kBaseMasks = stageFile("segmentation/masks");
  static inline const std::string kBaseProb = stageFile("segmentation/prob");
  static inline const std::string kMasks = stageFile("refinement/masks");
  static inline const std::string kFusedCloud = stageFile("fusion/fused.ply");
  static inline const std::string kFusionImages = stageFile("fusion/images.json");
  static inline const std::string kMeasurement = stageFile("measurement/measurement.json");
};

/// Files (relative to --out) that must exist before `stage` can run: the row's inputs.
/// A handed-in trajectory (--trajectory) still goes through the odometry stage folder, which then
/// holds that trajectory and the map built with it, so the list does not change.
std::vector<std::string> requiredInputs(Stage stage);

/// Throws std::runtime_error naming the first missing file, the stage that writes it, and what to
/// run instead, when `stage` cannot start from the outputs in `out_dir`.
void validateResume(const std::string& out_dir, Stage stage);

/// One stage's entry in manifest.json.
struct StageRecord {
  Stage stage;
  std::string status;     ///< "done", "handed-in", "skipped"
  double seconds = 0;     ///< wall time
  std::vector<std::string> outputs;  ///< relative to --out
  nlohmann::json summary; ///< stage figures (counts)
  double cpu_seconds = 0; ///< [s] process CPU (user + system, every thread) during the stage
  double peak_rss_mb = 0; ///< [MB] peak resident memory during the stage (core/profile.h)
};

/// manifest.json in --out: the stages done so far, in order, with their times and outputs.
class Manifest {
 public:
  /// Reads <out>/manifest.json if present (an unreadable file is an error naming it).
  static Manifest load(const std::string& out_dir);
  void set(const StageRecord& r);
  const StageRecord* find(Stage s) const;
  const StageRecord* find(const std::string& stage) const { return find(stageFromString(stage)); }
  /// Removes the records of `s` and every later stage (they are rerun).
  void clearFrom(Stage s);
  void save(const std::string& out_dir) const;  ///< atomically
  nlohmann::json toJson() const;
  std::vector<StageRecord> records;
  nlohmann::json inputs;  ///< recording, calibration, gt, trajectory
};

}  // namespace crackscan::pipeline
