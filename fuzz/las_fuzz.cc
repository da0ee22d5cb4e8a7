// LAS 1.4 reader (crackscan's own export format, also read back by inspect).
#include "fuzz/fuzz_util.h"
#include "io/las.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = crackscan::fuzz::writeInput("input.las", data, size);
  crackscan::fuzz::expectReaderErrors(path, [&] { crackscan::io::readLas(path); });
  return 0;
}
