#pragma once
// TUM RGB-D trajectory files: "t x y z qx qy qz qw" per line, t in seconds, '#' comments.
// Also the reference code's variant "t x y z qw qx qy qz" (TumOrder::kWxyz).
#include <string>

#include "core/pose.h"

namespace crackscan::io {

enum class TumOrder { kXyzw, kWxyz };

/// Throws std::runtime_error naming file and line for malformed or non-increasing lines.
Trajectory readTum(const std::string& path, TumOrder order = TumOrder::kXyzw);
void writeTum(const std::string& path, const Trajectory& trajectory, TumOrder order = TumOrder::kXyzw);

}  // namespace crackscan::io
