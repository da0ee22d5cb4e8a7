// Pipeline options YAML (crackscan run --config), parsed from text.
#include "fuzz/fuzz_util.h"
#include "pipeline/options.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string origin = "fuzz-options.yaml";
  crackscan::fuzz::expectReaderErrors(origin, [&] { crackscan::pipeline::parsePipelineOptions(text, origin); });
  return 0;
}
