// PyTorch checkpoint (torch.save zip archive: data.pkl + data/<key> storages), the reader of the
// official SAM / MobileSAM weights and of `segment train --init` torchvision checkpoints.
#include "fuzz/fuzz_util.h"
#include "fuzz/torch_util.h"
#include "sam/checkpoint.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = crackscan::fuzz::writeInput("input.pth", data, size);
  crackscan::fuzz::expectReaderErrors(path, [&] { crackscan::sam::readStateDict(path); });
  return 0;
}
