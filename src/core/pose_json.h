#pragma once
// Pose <-> JSON in the one layout every crackscan output uses:
//   {"t": [x, y, z], "q_xyzw": [qx, qy, qz, qw]}   (t in m, unit quaternion, Hamilton, x y z w order)
#include <nlohmann/json.hpp>
#include <string>

#include "core/pose.h"

namespace crackscan {

nlohmann::json poseToJson(const Pose& T);

/// Reads the layout above (the quaternion is normalised). Throws std::runtime_error naming `what`
/// (e.g. "keyframes.json: keyframes[3].T_world_camera") when a member is missing or not numeric.
Pose poseFromJson(const nlohmann::json& j, const std::string& what);

}  // namespace crackscan
