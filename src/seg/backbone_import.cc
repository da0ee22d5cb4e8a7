#include "seg/backbone_import.h"

#include <functional>
#include <sstream>
#include <stdexcept>

namespace crackscan::seg {

namespace {

std::string shapeString(const torch::Tensor& t) {
  std::ostringstream s;
  s << t.sizes();
  return s.str();
}

bool startsWith(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }

// Lists at most `cap` entries, then how many more.
void appendList(std::ostringstream& msg, const std::string& title, const std::vector<std::string>& v) {
  if (v.empty()) return;
  constexpr size_t cap = 12;
  msg << "\n  " << v.size() << " " << title << ":";
  for (size_t i = 0; i < v.size() && i < cap; ++i) msg << "\n    " << v[i];
  if (v.size() > cap) msg << "\n    ... and " << v.size() - cap << " more";
}

}  // namespace

std::string torchvisionResNetKey(const std::string& k) {
  auto fail = [&] {
    throw std::invalid_argument("torchvisionResNetKey: no torchvision key for '" + k + "'");
  };
  if (startsWith(k, "stem.0.")) return "conv1." + k.substr(7);
  if (startsWith(k, "stem.1.")) return "bn1." + k.substr(7);
  if (!startsWith(k, "layer")) fail();
  // layerL.B.<rest>
  const size_t p1 = k.find('.');
  const size_t p2 = p1 == std::string::npos ? p1 : k.find('.', p1 + 1);
  if (p2 == std::string::npos) fail();
  const std::string head = k.substr(0, p2 + 1), rest = k.substr(p2 + 1);
  if (startsWith(rest, "down.")) return head + "downsample." + rest.substr(5);
  if (!startsWith(rest, "body.")) fail();
  const size_t p3 = rest.find('.', 5);
  if (p3 == std::string::npos) fail();
  const std::string idx = rest.substr(5, p3 - 5), leaf = rest.substr(p3);
  // Bottleneck body: conv 0, bn 1, relu 2, conv 3, bn 4, relu 5, conv 6, bn 7; basic: 0 1 (2) 3 4.
  static const std::map<std::string, std::string> names = {
      {"0", "conv1"}, {"1", "bn1"}, {"3", "conv2"}, {"4", "bn2"}, {"6", "conv3"}, {"7", "bn3"}};
  const auto it = names.find(idx);
  if (it == names.end()) fail();
  return head + it->second + leaf;
}

namespace {

// Copies `sd` into `net` through `key_of` (our key -> the checkpoint's); keys starting with
// `ignored_prefix` (the classifier) are skipped, every other mismatch is collected into one error.
BackboneImportResult importMapped(torch::nn::Module& net,
                                  const std::function<std::string(const std::string&)>& key_of,
                                  const std::string& ignored_prefix,
                                  const std::map<std::string, torch::Tensor>& sd,
                                  const std::string& what, const std::string& hint) {
  std::vector<std::pair<torch::Tensor, torch::Tensor>> copies;  // (ours, theirs)
  std::vector<std::string> missing, misshaped, unexpected;
  std::map<std::string, bool> used;
  auto visit = [&](const std::string& key, torch::Tensor& ours) {
    const std::string tv = key_of(key);
    const auto it = sd.find(tv);
    if (it == sd.end()) {
      missing.push_back(tv + " " + shapeString(ours));
      return;
    }
    used[tv] = true;
    if (it->second.sizes() != ours.sizes()) {
      misshaped.push_back(tv + ": checkpoint " + shapeString(it->second) + ", model " + shapeString(ours));
      return;
    }
    copies.emplace_back(ours, it->second);
  };
  for (auto& p : net.named_parameters(true)) visit(p.key(), p.value());
  for (auto& b : net.named_buffers(true)) visit(b.key(), b.value());
  BackboneImportResult res;
  for (const auto& kv : sd) {
    if (used.count(kv.first)) continue;
    if (startsWith(kv.first, ignored_prefix)) res.ignored.push_back(kv.first);
    else unexpected.push_back(kv.first + " " + shapeString(kv.second));
  }
  if (!missing.empty() || !misshaped.empty() || !unexpected.empty()) {
    std::ostringstream msg;
    msg << what << ": not a torchvision checkpoint of this backbone";
    appendList(msg, "missing key(s) (expected shape)", missing);
    appendList(msg, "mis-shaped key(s)", misshaped);
    appendList(msg, "unexpected key(s)", unexpected);
    if (!misshaped.empty() || !missing.empty()) msg << "\n  (" << hint << ")";
    throw std::runtime_error(msg.str());
  }
  torch::NoGradGuard ng;
  for (auto& c : copies) c.first.copy_(c.second.to(c.first.dtype()));
  res.tensors_loaded = static_cast<int>(copies.size());
  return res;
}

}  // namespace

BackboneImportResult importTorchvisionResNet(ResNetBackboneImpl& net,
                                             const std::map<std::string, torch::Tensor>& sd,
                                             const std::string& what) {
  return importMapped(net, torchvisionResNetKey, "fc.", sd, what,
                      "torchvision ResNets have stem width 64; --backbone must name the file's ResNet");
}

BackboneImportResult importTorchvisionMobileNetV3(MobileNetV3BackboneImpl& net,
                                                  const std::map<std::string, torch::Tensor>& sd,
                                                  const std::string& what) {
  return importMapped(net, [](const std::string& k) { return k; }, "classifier.", sd, what,
                      "expected torchvision's mobilenet_v3_large");
}

BackboneImportResult importTorchvisionBackbone(DeepLabV3PlusImpl& net,
                                               const std::map<std::string, torch::Tensor>& sd,
                                               const std::string& what) {
  if (net.mobilenet()) return importTorchvisionMobileNetV3(*net.mobilenet(), sd, what);
  return importTorchvisionResNet(*net.backbone(), sd, what);
}

Normalization imageNetNormalization() {
  Normalization n;
  const float mean[3] = {0.485f, 0.456f, 0.406f}, sd[3] = {0.229f, 0.224f, 0.225f};
  for (int c = 0; c < 3; ++c) n.mean[c] = mean[c], n.std[c] = sd[c];
  return n;
}

}  // namespace crackscan::seg
