// crackscan calibration YAML (which also dispatches Kalibr files, those with a cam0 key).
#include "core/calibration.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = crackscan::fuzz::writeInput("calibration.yaml", data, size);
  crackscan::fuzz::expectReaderErrors(path, [&] { crackscan::loadCalibration(path); });
  return 0;
}
