// The recording topic options of `crackscan inspect` and `crackscan convert` (topic_args.h).
#include "app/topic_args.h"

namespace crackscan::app {

void addTopicOptions(CLI::App* cmd, TopicArgs* a) {
  cmd->add_option("--lidar-topic", a->topics.lidar, "sensor_msgs/PointCloud2 topic")->capture_default_str();
  cmd->add_option("--imu-topic", a->topics.imu, "sensor_msgs/Imu topic")->capture_default_str();
  cmd->add_option("--image-topic", a->topics.image,
                  "sensor_msgs/Image or CompressedImage topic (falls back to <topic>/compressed)")
      ->capture_default_str();
  cmd->add_flag("--imu-acc-in-g", a->imu_acc_in_g, "the IMU reports acceleration in g (x 9.80665)");
  cmd->add_flag("--no-images", a->no_images, "do not read images");
}

io::ReadOptions readOptions(const TopicArgs& a) {
  io::ReadOptions o;
  o.topics = a.topics;
  o.imu_acc_in_g = a.imu_acc_in_g;
  o.read_images = !a.no_images;
  return o;
}

}  // namespace crackscan::app
