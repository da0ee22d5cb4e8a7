// ROS1 bag through crackscan's reader (librosbag underneath), all topics at their defaults.
#include "fuzz/fuzz_util.h"
#include "io/recording.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = crackscan::fuzz::writeInput("input.bag", data, size);
  crackscan::fuzz::expectReaderErrors(path, [&] { crackscan::io::readRecording(path); });
  return 0;
}
