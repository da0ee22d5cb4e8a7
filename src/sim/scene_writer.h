#pragma once
// Scene YAML writer (docs/scene-format.md): the inverse of parseSceneSpec for scenes built in code
// (random scenes, tools). Every field is written, doubles in their shortest exact decimal form, so
// parseSceneSpec(sceneSpecToYaml(s)) reproduces s (source_path aside; rotations: see below).
#include <string>

#include "sim/scene_spec.h"

namespace crackscan::sim {

/// The scene as YAML. The rig calibration must be the reference one (written `reference`): a
/// scene file cannot hold a calibration inline, so any other throws std::invalid_argument naming
/// rig.calibration. Primitive rotations are written as roll/pitch/yaw degrees; a rotation built
/// with rotationFromRpyDeg from angles with at most 6 decimals round-trips bit for bit, any other
/// to about 1e-15.
std::string sceneSpecToYaml(const SceneSpec& spec);

/// Writes sceneSpecToYaml(spec) to `path` atomically (temporary file + rename); throws
/// std::runtime_error naming the path when it cannot be written.
void saveSceneSpec(const SceneSpec& spec, const std::string& path);

/// R = Rz(yaw) Ry(pitch) Rx(roll) from [roll, pitch, yaw] in degrees, exactly as the scene loader
/// computes `rotation_deg` (build poses with it to make them round-trip through YAML exactly).
Mat3 rotationFromRpyDeg(const Vec3& rpy_deg);
/// Inverse of rotationFromRpyDeg: [roll, pitch, yaw] in degrees, pitch in [-90, 90] (at +-90 the
/// roll is set to 0).
Vec3 rpyDegFromRotation(const Mat3& R);

}  // namespace crackscan::sim
