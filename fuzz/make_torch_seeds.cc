// Writes small valid inputs for the LibTorch fuzz corpora with crackscan's own writers:
//   fuzz_make_torch_seeds OUT_DIR  ->  OUT_DIR/{checkpoint_fuzz,pickle_fuzz,model_json_fuzz}/<file>
// Checkpoints come from sam::writeStateDict and crafted archives (protocol 4 opcodes, nesting, the
// memo, parameters, views, a non-tensor object); pickle_fuzz gets their data.pkl, whose storages
// "0".."31" fit the 256 bytes that pickle_fuzz gives each storage. The model JSON files of
// models/ are added by scripts/fuzz.sh.
#include <caffe2/serialize/inline_container.h>

#include <filesystem>
#include <fstream>
#include <iostream>

#include "sam/checkpoint.h"
#include "seg/model_io.h"

namespace fs = std::filesystem;
using namespace crackscan;

namespace {

void writeFile(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << bytes;
  if (!f) throw std::runtime_error("cannot write " + path);
}

std::string dataPkl(const std::string& checkpoint) {
  caffe2::serialize::PyTorchStreamReader r(checkpoint);
  auto [ptr, n] = r.getRecord("data.pkl");
  return std::string(static_cast<const char*>(ptr.get()), n);
}

// Protocol 4 as Python's pickler writes a training checkpoint: {"model": OrderedDict(...), ...}.
std::string nestedProtocol4() {
  using sam::op::MARK;
  sam::PickleWriter p;
  auto shortStr = [&](const std::string& s) {
    p.op(0x8c).raw(std::string(1, static_cast<char>(s.size())) + s).op(sam::op::MEMOIZE);
  };
  p.proto(4).op(sam::op::FRAME).raw(std::string(8, '\0'));
  p.op(sam::op::EMPTY_DICT).op(sam::op::MEMOIZE).op(MARK);
  shortStr("model");
  shortStr("collections");
  shortStr("OrderedDict");
  p.op(sam::op::STACK_GLOBAL).op(sam::op::EMPTY_TUPLE).op(sam::op::REDUCE).op(MARK);
  p.str("conv.weight").tensorRef("FloatStorage", "0", 8, 0, {2, 1, 2, 2}, {4, 4, 2, 1}).binput(200);
  p.str("conv.weight_t").tensorRef("FloatStorage", "0", 8, 1, {2, 3}, {1, 2});
  p.str("tied").binget(200);
  p.str("bn.num_batches_tracked").tensorRef("LongStorage", "1", 1, 0, {}, {});
  p.str("half").tensorRef("HalfStorage", "2", 4, 0, {4}, {1});
  p.str("param").global("torch._utils", "_rebuild_parameter");
  p.tensorRef("DoubleStorage", "3", 2, 0, {2}, {1}).boolean(true).emptyOrderedDict().op(sam::op::TUPLE3);
  p.op(sam::op::REDUCE);
  p.op(sam::op::SETITEMS).op(sam::op::EMPTY_DICT).op(sam::op::BUILD);
  p.str("epoch").integer(70000);
  p.str("big").integer(int64_t(1) << 40);
  p.str("lr").binfloat(3e-4);
  p.str("flag").boolean(false);
  p.str("none").none();
  p.str("list").op(sam::op::EMPTY_LIST).op(MARK).integer(1).integer(-300).op(sam::op::APPENDS);
  p.str("args").global("argparse", "Namespace").op(sam::op::EMPTY_TUPLE).op(sam::op::REDUCE);
  p.op(sam::op::SETITEMS).op(sam::op::STOP);
  return p.bytes();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_make_torch_seeds OUT_DIR\n";
    return 2;
  }
  const std::string out = argv[1];
  for (const char* d : {"checkpoint_fuzz", "pickle_fuzz", "model_json_fuzz"}) fs::create_directories(out + "/" + d);

  sam::StateDict sd;
  sd.add("weight", torch::arange(6, torch::kFloat32).view({2, 3}));
  sd.add("bias", torch::tensor({0.5f, -1.f}));
  sd.add("running_var", torch::ones({2}, torch::kFloat64));
  sd.add("num_batches_tracked", torch::tensor(int64_t(7)));
  sd.add("mask", torch::tensor({true, false, true}));
  sd.add("half", torch::tensor({1.5f, 2.f}).to(torch::kHalf));
  sd.add("bytes", torch::tensor({1, 2, 3}, torch::kUInt8));
  sd.add("empty", torch::zeros({0, 3}));
  const std::string written = out + "/checkpoint_fuzz/written-state-dict.pth";
  sam::writeStateDict(written, sd);
  writeFile(out + "/pickle_fuzz/written-state-dict.pkl", dataPkl(written));

  std::map<std::string, std::string> st;
  st["0"] = sam::tensorBytes(torch::arange(8, torch::kFloat32));
  st["1"] = sam::tensorBytes(torch::tensor({int64_t(3)}));
  st["2"] = sam::tensorBytes(torch::ones({4}, torch::kHalf));
  st["3"] = sam::tensorBytes(torch::tensor({0.25, -4.0}));
  const std::string nested = nestedProtocol4();
  writeFile(out + "/checkpoint_fuzz/crafted-nested-protocol4.pth", sam::writeArchiveBytes(nested, st));
  writeFile(out + "/pickle_fuzz/crafted-nested-protocol4.pkl", nested);

  seg::SegModelConfig c;
  nlohmann::json j = {{"format", "crackscan-seg-1"},
                      {"architecture", "deeplabv3plus"},
                      {"model", seg::configToJson(c)},
                      {"input", {{"channels", "RGB"}, {"scale", 1.0 / 255.0}, {"mean", {0.5, 0.5, 0.5}},
                                 {"std", {0.25, 0.25, 0.25}}, {"clahe", {{"clip", 1.5}, {"tile_px", 64}}}}},
                      {"threshold", 0.5},
                      {"weights", "m.pt"}};
  writeFile(out + "/model_json_fuzz/written-resnet18.json", j.dump(2));
  c = seg::SegModelConfig::paperResNet101();
  c.output_stride = 8;
  writeFile(out + "/model_json_fuzz/written-resnet101-os8.json",
            nlohmann::json({{"model", seg::configToJson(c)}, {"threshold", 0.35}}).dump());
  c = seg::SegModelConfig{};
  c.backbone = "mobilenet_v3_large";
  c.aspp_rates = {3, 6};
  c.aspp_pooling = false;
  writeFile(out + "/model_json_fuzz/written-mobilenet.json", nlohmann::json({{"model", seg::configToJson(c)}}).dump());
  std::cout << "seeds written to " << out << "\n";
  return 0;
}
