#pragma once
// The keyframes stage of `crackscan run` (its row: keyframesStage()): keyframe selection,
// keyframes.json, images/, calibration.yaml (the calibration scaled to the image size).
#include <cstddef>
#include <string>
#include <vector>

#include "core/pose.h"
#include "core/time.h"
#include "pipeline/stage_table.h"

namespace crackscan::pipeline {

StageDef keyframesStage();

/// One entry of keyframes.json.
struct Keyframe {
  std::size_t index = 0;  ///< in the recording
  TimeNs stamp = 0;
  std::string name;       ///< "<stamp s, 6 decimals>": images/<name>.tif, masks/<name>.png
  Pose T_world_camera = Pose::Identity();
};

/// The keyframe image `name` in the keyframes stage's `images_dir`: <name>.tif (uncompressed, what
/// the stage writes), else <name>.png (run folders of earlier versions), else the .tif path, so
/// that a reader's error names the file expected.
std::string keyframeImageFile(const std::string& images_dir, const std::string& name);

/// Reads keyframes.json (`path`); throws std::runtime_error naming it and the bad entry.
std::vector<Keyframe> readKeyframes(const std::string& path);

}  // namespace crackscan::pipeline
