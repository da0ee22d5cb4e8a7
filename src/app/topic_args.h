#pragma once
// Recording options shared by `crackscan inspect` (cmd_inspect.cc) and `crackscan convert` (cmd_convert.cc).
#include <CLI/CLI.hpp>

#include "io/recording.h"

namespace crackscan::app {

struct TopicArgs {
  io::RecordingTopics topics;
  bool imu_acc_in_g = false;
  bool no_images = false;
};

void addTopicOptions(CLI::App* cmd, TopicArgs* a);
io::ReadOptions readOptions(const TopicArgs& a);

}  // namespace crackscan::app
