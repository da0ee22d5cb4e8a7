#pragma once
// `crackscan run`: the stages of the stage table (stage_table.h: odometry or a handed-in
// trajectory -> cleaning -> keyframes -> segmentation -> refinement -> fusion -> measurement ->
// report), each writing into its own folder of --out with a manifest, so that a run can resume
// from any stage (docs/pipeline.md).
#include <nlohmann/json.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/profile.h"
#include "pipeline/options.h"
#include "pipeline/report.h"
#include "pipeline/stages.h"
#include "sim/scene.h"

namespace crackscan::pipeline {

struct RunInputs {
  std::string recording;       ///< ROS1 bag or extractor folder
  std::string calibration;     ///< calibration YAML (docs/calibration.md)
  std::string out_dir;
  std::string gt_dir;          ///< optional simulator ground-truth folder (crackscan simulate --out)
  std::string trajectory;      ///< optional TUM T_world_imu (IMU clock): replaces the odometry
  std::optional<Stage> from;   ///< resume from this stage (earlier outputs must exist)
  /// --resume: continue after the last stage that OUT/manifest.json records as complete (the
  /// manifest is rewritten atomically after each stage, and before a stage's folder is emptied).
  /// Empty inputs above are taken from the manifest; given ones and the options must match the
  /// interrupted run's. Excludes `from`.
  bool resume = false;
  std::optional<Stage> to;     ///< stop after this stage
  std::string config_file;     ///< recorded in the manifest and report
  /// Optional --frame YAML (core/output_frame.h): the frame and units of the exports (cloud.las,
  /// cracks.geojson); "" = world. The stage files stay in world.
  std::string frame_file;
  /// --profile: record the sub-steps (core/profile.h) and write <out>/profile.json with them and
  /// each stage's wall, CPU and peak memory (which timings.json holds either way).
  bool profile = false;
};

struct RunResult {
  std::vector<StageTiming> timings;  ///< every stage of this run (resumed ones with their old time)
  std::string cloud_ply, cracks_json, cracks_csv, report_html, timings_json;
  std::string profile_json;          ///< <out>/profile.json with --profile ("" otherwise)
  std::vector<StepProfile::Entry> steps;  ///< --profile: the sub-steps of this run
  std::string cloud_las, cracks_geojson;  ///< the exports in the --frame ("" when absent)
  nlohmann::json summary;            ///< headline figures (also in report.html)
  std::vector<std::string> warnings;
};

/// Runs the stages; logs progress (spdlog) and draws progress bars on stderr. Throws
/// std::runtime_error naming the file / topic / field on bad input.
RunResult runPipeline(const RunInputs& inputs, const PipelineOptions& options);

/// Whether a stage from `inputs.from` on reads the recording (StageDef::reads_recording): then
/// --recording is required.
bool needsRecording(const RunInputs& inputs);

/// The simulated scene of a ground-truth folder (`crackscan simulate --out`: its scene.yaml), for
/// ray casts (occlusion, stand-off). The rig section is left out when the file cannot be read as it
/// is (a copied preset names its rig file relative to the original folder): only the geometry is
/// needed. Throws std::runtime_error naming the file when there is none or it cannot be read.
std::shared_ptr<const sim::Scene> loadGroundTruthScene(const std::string& gt_dir);

/// Where the shipped segmentation model is: $CRACKSCAN_MODEL, ./models, the source tree.
std::string defaultModelPath();

}  // namespace crackscan::pipeline
