// Simulator scene YAML (crackscan simulate --scene), parsed from text.
#include "fuzz/fuzz_util.h"
#include "sim/scene_spec.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string origin = "fuzz-scene.yaml";
  crackscan::fuzz::expectReaderErrors(origin, [&] {
    crackscan::sim::parseSceneSpec(text, origin, crackscan::fuzz::scratchDir());
  });
  return 0;
}
