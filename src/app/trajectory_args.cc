#include "app/trajectory_args.h"

namespace crackscan::app {

void addTrajectoryFrameOptions(CLI::App* cmd, std::string* frame, std::string* tum_order, const std::string& frame_help) {
  cmd->add_option("--trajectory-frame", *frame, frame_help)->check(CLI::IsMember({"imu", "camera"}))->capture_default_str();
  cmd->add_option("--tum-order", *tum_order, "quaternion order of the trajectory file")
      ->check(CLI::IsMember({"xyzw", "wxyz"}))
      ->capture_default_str();
}

void addKeyframeOptions(CLI::App* cmd, fusion::KeyframeOptions* o) {
  cmd->add_option("--kf-translation", o->min_translation_m, "[m] keyframe translation")->capture_default_str();
  cmd->add_option("--kf-rotation", o->min_rotation_deg, "[deg] keyframe rotation")->capture_default_str();
  cmd->add_option("--kf-overlap", o->min_overlap, "keyframe when the frustum overlap drops below this")->capture_default_str();
}

}  // namespace crackscan::app
