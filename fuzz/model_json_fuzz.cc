// Segmentation model description ("<name>.json" beside the weights), read and checked as
// seg::loadModel does before it builds the network; an accepted description must survive the
// round trip through configToJson / configFromJson unchanged.
#include "fuzz/fuzz_util.h"
#include "fuzz/torch_util.h"
#include "seg/model_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace crackscan;
  const std::string path = fuzz::writeInput("model.json", data, size);
  fuzz::expectReaderErrors(path, [&] {
    const seg::ModelDescription d = seg::readModelDescription(path);
    const nlohmann::json j = seg::configToJson(d.config);
    if (seg::configToJson(seg::configFromJson(j)) != j)
      fuzz::finding("config round trip changed", path, j.dump().c_str());
  });
  return 0;
}
