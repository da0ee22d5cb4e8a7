// Kalibr camchain-imucam.yaml import (crackscan calib import-kalibr).
#include "core/calibration.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const crackscan::Calibration base = crackscan::referenceRigCalibration();
  const std::string path = crackscan::fuzz::writeInput("camchain-imucam.yaml", data, size);
  crackscan::fuzz::expectReaderErrors(path, [&] { crackscan::loadKalibrCamchain(path, base); });
  return 0;
}
