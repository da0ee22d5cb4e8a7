// PCD reader (ascii, binary, binary_compressed) and the folder layout's scan decoding of its cloud.
#include "fuzz/fuzz_util.h"
#include "io/lidar_layout.h"
#include "io/pcd.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = crackscan::fuzz::writeInput("input.pcd", data, size);
  crackscan::fuzz::expectReaderErrors(path, [&] {
    const auto cloud = crackscan::io::readPcd(path);
    crackscan::io::summarizeCloud(cloud);
    crackscan::io::detail::DecodeStats stats;
    crackscan::io::detail::decodeCloud(cloud, 1000, path, &stats);
  });
  return 0;
}
