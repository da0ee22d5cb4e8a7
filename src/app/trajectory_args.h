#pragma once
// Trajectory and keyframe options shared by `crackscan fuse` (cmd_fuse.cc) and `crackscan measure`
// (cmd_measure3d.cc).
#include <CLI/CLI.hpp>

#include <string>

#include "fusion/options.h"

namespace crackscan::app {

/// --trajectory-frame (imu | camera; help text per command) and --tum-order (xyzw | wxyz).
void addTrajectoryFrameOptions(CLI::App* cmd, std::string* frame, std::string* tum_order, const std::string& frame_help);

/// --kf-translation [m], --kf-rotation [deg], --kf-overlap: the keyframe selection.
void addKeyframeOptions(CLI::App* cmd, fusion::KeyframeOptions* o);

}  // namespace crackscan::app
