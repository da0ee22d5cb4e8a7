#pragma once
// JSON helpers shared by the command front-ends.
#include <nlohmann/json.hpp>

#include "core/pose.h"

namespace crackscan::app {

/// A pose as its 4x4 row-major matrix (the same layout as the calibration YAML).
inline nlohmann::json poseMatrixJson(const Pose& T) {
  std::vector<std::vector<double>> m(4, std::vector<double>(4));
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[r][c] = T.matrix()(r, c);
  return m;
}

}  // namespace crackscan::app
