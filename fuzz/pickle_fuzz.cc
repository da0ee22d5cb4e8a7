// The data.pkl of a checkpoint: the input is the pickle, wrapped here into a valid archive (the
// zip's CRCs hide the pickle from checkpoint_fuzz's mutations) whose storages "0".."31" hold 256
// bytes each, then read with sam::readStateDict (unpickling, persistent ids, tensor views).
#include <map>

#include "fuzz/fuzz_util.h"
#include "fuzz/torch_util.h"
#include "sam/checkpoint.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::map<std::string, std::string> storages = [] {
    std::map<std::string, std::string> s;
    for (int k = 0; k < 32; ++k) {
      std::string b(256, '\0');
      for (size_t i = 0; i < b.size(); ++i) b[i] = static_cast<char>(i * 37 + k);
      s[std::to_string(k)] = b;
    }
    return s;
  }();
  const std::string pickle(reinterpret_cast<const char*>(data), size);
  const std::string archive = crackscan::sam::writeArchiveBytes(pickle, storages);
  const std::string path = crackscan::fuzz::writeInput(
      "pickle.pth", reinterpret_cast<const std::uint8_t*>(archive.data()), archive.size());
  crackscan::fuzz::expectReaderErrors(path, [&] { crackscan::sam::readStateDict(path); });
  return 0;
}
