#pragma once
// Shared by the LibTorch fuzz targets: one intra-op thread, so that a fuzzer uses one core.
#include <torch/torch.h>

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  torch::set_num_threads(1);
  return 0;
}
