// TUM trajectory reader, both quaternion orders.
#include "fuzz/fuzz_util.h"
#include "io/tum.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = crackscan::fuzz::writeInput("input.tum", data, size);
  for (const auto order : {crackscan::io::TumOrder::kXyzw, crackscan::io::TumOrder::kWxyz})
    crackscan::fuzz::expectReaderErrors(path, [&] { crackscan::io::readTum(path, order); });
  return 0;
}
