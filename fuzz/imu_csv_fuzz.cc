// The extractor folder's imu.csv, read through the folder recording reader (empty lidar/, no images).
#include <filesystem>

#include "fuzz/fuzz_util.h"
#include "io/recording.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string dir = crackscan::fuzz::scratchDir() + "/folder";
  std::filesystem::create_directories(dir + "/lidar");
  const std::string csv = crackscan::fuzz::writeInput("folder/imu.csv", data, size);
  crackscan::io::ReadOptions options;
  options.read_images = false;
  crackscan::io::RecordingHandlers handlers;
  handlers.on_imu = [](const crackscan::ImuSample&) {};
  // Errors name the folder or its imu.csv; both start with `dir`.
  crackscan::fuzz::expectReaderErrors(dir, [&] { crackscan::io::streamRecording(dir, handlers, options); });
  return 0;
}
