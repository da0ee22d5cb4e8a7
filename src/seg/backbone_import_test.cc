// Parity of the torchvision import: Debian's python3-torchvision builds resnet50 / resnet101 /
// mobilenet_v3_large (dilated as ours) with random weights (weights=None, seeded; BatchNorm statistics from a few training-mode passes so
// that the activations are O(1)), saves the state dict and the low / high features for one fixed
// 1x3x64x64 input; our backbone loads the state dict and must give the same features to 1e-4.
// Skips when /usr/bin/python3 ($CRACKSCAN_TEST_PYTHON) cannot import torchvision.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "sam/checkpoint.h"
#include "seg/backbone_import.h"
#include "seg/model.h"

namespace crackscan::seg {
namespace {

namespace fs = std::filesystem;

const char* kScript = R"PY(
import sys, torch, torchvision
out = sys.argv[1]
torch.manual_seed(0)
x = torch.randn(1, 3, 64, 64)
cases = [("resnet50_os16", "resnet50", [False, False, True]),
         ("resnet50_os8", "resnet50", [False, True, True]),
         ("resnet101_os16", "resnet101", [False, False, True]),
         ("mobilenet_v3_large", "mobilenet_v3_large", None)]
def features(m, x):
    if hasattr(m, "layer1"):
        l1 = m.layer1(m.maxpool(m.relu(m.bn1(m.conv1(x)))))
        return l1, m.layer4(m.layer3(m.layer2(l1)))
    low = m.features[:4](x)
    return low, m.features[4:](low)
for name, arch, dil in cases:
    torch.manual_seed(1)
    if dil is None:
        m = torchvision.models.mobilenet_v3_large(weights=None, dilated=True)
    else:
        m = getattr(torchvision.models, arch)(weights=None, replace_stride_with_dilation=dil)
    for mod in m.modules():
        if isinstance(mod, torch.nn.BatchNorm2d):
            mod.momentum = None  # cumulative average over the calibration passes
            with torch.no_grad():
                mod.weight.uniform_(0.5, 1.5)
                mod.bias.normal_(0.0, 0.1)
    m.train()
    with torch.no_grad():
        for _ in range(2):
            m(torch.randn(4, 3, 64, 64))
    m.eval()
    torch.save(m.state_dict(), f"{out}/{name}.pth")
    feats = {"input": x}
    for tag, dtype in (("", torch.float32), ("64", torch.float64)):
        m.to(dtype)
        with torch.no_grad():
            l1, l4 = features(m, x.to(dtype))
        feats["layer1" + tag] = l1.contiguous()
        feats["layer4" + tag] = l4.contiguous()
    torch.save(feats, f"{out}/{name}_features.pth")
)PY";

// /usr/bin/python3 (Debian's, where python3-torchvision lives); $CRACKSCAN_TEST_PYTHON overrides.
std::string python() {
  const char* p = std::getenv("CRACKSCAN_TEST_PYTHON");
  return p && *p ? p : "/usr/bin/python3";
}

bool haveTorchvision() {
  return std::system((python() + " -c 'import torchvision' >/dev/null 2>&1").c_str()) == 0;
}

class TorchvisionParity : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    have_ = haveTorchvision();
    if (!have_) return;
    dir_ = fs::temp_directory_path() / ("crackscan_seg_import_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    std::ofstream((dir_ / "make.py").string()) << kScript;
    const std::string cmd = python() + " " + (dir_ / "make.py").string() + " " + dir_.string() +
                            " >" + (dir_ / "log.txt").string() + " 2>&1";
    ok_ = std::system(cmd.c_str()) == 0;
  }
  static void TearDownTestSuite() {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  void SetUp() override {
    if (!have_) GTEST_SKIP() << python() << " cannot import torchvision (python3-torchvision)";
    ASSERT_TRUE(ok_) << "python script failed; see " << (dir_ / "log.txt");
  }

  // Loads case `name` into a fresh backbone; returns max |ours - torchvision| over layer1 and layer4.
  static void compare(const std::string& name, const std::string& arch, int os) {
    SegModelConfig cfg;
    cfg.backbone = arch;
    cfg.width = 64;
    cfg.output_stride = os;
    DeepLabV3Plus net(cfg);
    const auto sd = sam::readStateDict((dir_ / (name + ".pth")).string());
    const auto r = importTorchvisionBackbone(*net, sd.tensors, name);
    // fc.weight / fc.bias; classifier.{0,3}.{weight,bias}
    EXPECT_EQ(r.ignored.size(), net->mobilenet() ? 4u : 2u);
    auto backbone = [&](const torch::Tensor& x) {
      return net->mobilenet() ? net->mobilenet()->forward(x) : net->backbone()->forward(x);
    };
    EXPECT_EQ(static_cast<size_t>(r.tensors_loaded) + r.ignored.size(), sd.size());
    const auto f = sam::readStateDict((dir_ / (name + "_features.pth")).string());
    net->eval();
    torch::NoGradGuard ng;
    auto maxDiff = [](const torch::Tensor& a, const torch::Tensor& b) {
      return (a.to(torch::kDouble) - b.to(torch::kDouble)).abs().max().item<double>();
    };
    // float32, channels-last input as DeepLabV3Plus::forward feeds it.
    const auto x = f.at("input");
    const auto o32 = backbone(x.contiguous(at::MemoryFormat::ChannelsLast));
    ASSERT_EQ(o32.low.sizes(), f.at("layer1").sizes());
    ASSERT_EQ(o32.high.sizes(), f.at("layer4").sizes());
    // float64 on both sides: the key mapping and the dilation layout, free of rounding.
    net->to(torch::kDouble);
    const auto o64 = backbone(x.to(torch::kDouble));
    const double d1 = maxDiff(o64.low, f.at("layer164")), d4 = maxDiff(o64.high, f.at("layer464"));
    // float32 against torchvision float32, and each against the float64 reference.
    const double e4 = maxDiff(o32.high, f.at("layer4"));
    const double ours4 = maxDiff(o32.high, f.at("layer464")), tv4 = maxDiff(f.at("layer4"), f.at("layer464"));
    std::printf("[ parity ] %s: float64 max |diff| low %.3g, high %.3g; float32 low %.3g, "
                "high %.3g (high max |value| %.3g; float32 high error vs float64: ours %.3g, "
                "torchvision %.3g)\n",
                name.c_str(), d1, d4, maxDiff(o32.low, f.at("layer1")), e4,
                f.at("layer4").abs().max().item<double>(), ours4, tv4);
    EXPECT_LT(d1, 1e-4);
    EXPECT_LT(d4, 1e-4);
    EXPECT_LT(maxDiff(o32.low, f.at("layer1")), 1e-4);
    // Deep float32 stacks differ by rounding (oneDNN channels-last vs PyTorch's NCHW path): ours must
    // be as close to the float64 reference as torchvision's own float32 result is.
    EXPECT_LT(ours4, 4 * tv4 + 1e-4);
  }

  static inline fs::path dir_;
  static inline bool have_ = false, ok_ = false;
};

TEST_F(TorchvisionParity, ResNet50OutputStride16) { compare("resnet50_os16", "resnet50", 16); }
TEST_F(TorchvisionParity, ResNet50OutputStride8) { compare("resnet50_os8", "resnet50", 8); }
TEST_F(TorchvisionParity, ResNet101OutputStride16) { compare("resnet101_os16", "resnet101", 16); }

TEST_F(TorchvisionParity, MobileNetV3Large) { compare("mobilenet_v3_large", "mobilenet_v3_large", 16); }

TEST_F(TorchvisionParity, WrongArchitectureNamesKeysInOneError) {
  SegModelConfig cfg;
  cfg.backbone = "resnet101";
  cfg.width = 64;
  DeepLabV3Plus net(cfg);
  const auto sd = sam::readStateDict((dir_ / "resnet50_os16.pth").string());
  try {
    importTorchvisionResNet(*net->backbone(), sd.tensors, "resnet50.pth");
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("resnet50.pth"), std::string::npos) << m;
    EXPECT_NE(m.find("missing key"), std::string::npos) << m;
    EXPECT_NE(m.find("layer3.6.conv1.weight"), std::string::npos) << m;
  }
}

}  // namespace

TEST(BackboneImport, KeyMapping) {
  EXPECT_EQ(torchvisionResNetKey("stem.0.weight"), "conv1.weight");
  EXPECT_EQ(torchvisionResNetKey("stem.1.running_var"), "bn1.running_var");
  EXPECT_EQ(torchvisionResNetKey("layer3.12.body.6.weight"), "layer3.12.conv3.weight");
  EXPECT_EQ(torchvisionResNetKey("layer1.0.body.4.num_batches_tracked"), "layer1.0.bn2.num_batches_tracked");
  EXPECT_EQ(torchvisionResNetKey("layer4.0.down.1.bias"), "layer4.0.downsample.1.bias");
  EXPECT_THROW(torchvisionResNetKey("layer1.0.body.2.weight"), std::invalid_argument);
  EXPECT_THROW(torchvisionResNetKey("aspp.branch0.0.weight"), std::invalid_argument);
}

TEST(BackboneImport, MissingExtraAndMisshapedInOneError) {
  SegModelConfig cfg;
  cfg.backbone = "resnet18";
  cfg.width = 8;
  DeepLabV3Plus net(cfg);
  std::map<std::string, torch::Tensor> sd;
  for (auto& p : net->backbone()->named_parameters(true))
    sd[torchvisionResNetKey(p.key())] = p.value().detach().clone();
  for (auto& b : net->backbone()->named_buffers(true))
    sd[torchvisionResNetKey(b.key())] = b.value().detach().clone();
  sd["fc.weight"] = torch::zeros({10, 64});
  // A full set loads.
  const auto ok = importTorchvisionResNet(*net->backbone(), sd, "full.pth");
  EXPECT_EQ(ok.ignored, std::vector<std::string>{"fc.weight"});
  sd.erase("layer2.1.bn2.running_mean");
  sd["conv1.weight"] = torch::zeros({8, 3, 3, 3});
  sd["layer5.0.conv1.weight"] = torch::zeros({1});
  try {
    importTorchvisionResNet(*net->backbone(), sd, "broken.pth");
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("broken.pth"), std::string::npos) << m;
    EXPECT_NE(m.find("layer2.1.bn2.running_mean"), std::string::npos) << m;
    EXPECT_NE(m.find("conv1.weight: checkpoint [8, 3, 3, 3], model [8, 3, 7, 7]"), std::string::npos) << m;
    EXPECT_NE(m.find("layer5.0.conv1.weight"), std::string::npos) << m;
  }
}

TEST(BackboneImport, ParseDevice) {
  EXPECT_TRUE(parseDevice("cpu").is_cpu());
  EXPECT_THROW(parseDevice("tpu"), std::invalid_argument);
  if (!torch::cuda::is_available()) {
    try {
      parseDevice("cuda");
      FAIL() << "expected an error";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("docs/pretrained.md"), std::string::npos);
    }
  }
}

}  // namespace crackscan::seg
