// SAM weights: the official state-dict key layout, loading with a precise mismatch report,
// writing, and deterministic random weights for numerical tests.
#include <filesystem>
#include <set>
#include <stdexcept>

#include "sam/model.h"

namespace crackscan::sam {

using torch::Tensor;

namespace {

std::string shapeStr(c10::IntArrayRef s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

bool nonPersistent(const std::string& key) {
  const std::string s = ".attention_bias_idxs";
  return key.size() >= s.size() && key.compare(key.size() - s.size(), s.size(), s) == 0;
}

// Parameters and buffers by full key, module by module (PyTorch's state_dict order).
std::vector<std::pair<std::string, Tensor>> namedTensors(SamImpl& net) {
  std::vector<std::pair<std::string, Tensor>> out;
  for (const auto& m : net.named_modules("", true)) {
    const std::string prefix = m.key().empty() ? "" : m.key() + ".";
    for (const auto& p : m.value()->named_parameters(false))
      if (p.value().defined()) out.emplace_back(prefix + p.key(), p.value());
    for (const auto& b : m.value()->named_buffers(false))
      if (b.value().defined()) out.emplace_back(prefix + b.key(), b.value());
  }
  return out;
}

bool optionalKey(const SamImpl& net, const std::string& key) {
  if (!net.config().tiny_vit) return false;
  return nonPersistent(key) || key.rfind("image_encoder.norm_head.", 0) == 0 ||
         key.rfind("image_encoder.head.", 0) == 0;
}

std::string joinList(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += "\n  " + x;
  return s;
}

}  // namespace

std::vector<std::string> officialKeys(SamImpl& net) {
  std::vector<std::string> keys;
  for (const auto& [k, t] : namedTensors(net))
    if (!nonPersistent(k)) keys.push_back(k);
  return keys;
}

StateDict samStateDict(SamImpl& net) {
  StateDict sd;
  for (const auto& [k, t] : namedTensors(net))
    if (!nonPersistent(k)) sd.add(k, t.detach().to(torch::kCPU).contiguous());
  return sd;
}

void loadSamWeights(SamImpl& net, const StateDict& sd, const std::string& what) {
  const auto named = namedTensors(net);
  std::set<std::string> expected;
  std::vector<std::string> missing, unexpected, misshaped;
  for (const auto& [k, t] : named) {
    expected.insert(k);
    if (!sd.has(k)) {
      if (!optionalKey(net, k) && !nonPersistent(k)) missing.push_back(k + " " + shapeStr(t.sizes()));
      continue;
    }
    const Tensor& s = sd.at(k);
    if (s.sizes() != t.sizes())
      misshaped.push_back(k + ": file " + shapeStr(s.sizes()) + ", model " + shapeStr(t.sizes()));
  }
  for (const auto& k : sd.keys)
    if (!expected.count(k)) unexpected.push_back(k + " " + shapeStr(sd.at(k).sizes()));
  if (!missing.empty() || !unexpected.empty() || !misshaped.empty()) {
    std::string msg = what + " does not match SAM model '" + net.config().model + "':";
    if (!missing.empty()) msg += "\n" + std::to_string(missing.size()) + " missing key(s):" + joinList(missing);
    if (!unexpected.empty()) msg += "\n" + std::to_string(unexpected.size()) + " unexpected key(s):" + joinList(unexpected);
    if (!misshaped.empty()) msg += "\n" + std::to_string(misshaped.size()) + " mis-shaped key(s):" + joinList(misshaped);
    throw std::runtime_error(msg);
  }
  torch::NoGradGuard ng;
  for (auto& [k, t] : named)
    if (sd.has(k)) t.copy_(sd.at(k));
}

Sam loadSam(const SamConfig& cfg, const std::string& path, torch::Device device) {
  if (!std::filesystem::exists(path)) throw std::runtime_error("sam: no checkpoint file '" + path + "'");
  Sam net(cfg);
  const StateDict sd = readStateDict(path);
  loadSamWeights(*net, sd, "checkpoint '" + path + "'");
  net->to(device);
  net->eval();
  return net;
}

Sam randomSam(const SamConfig& cfg, uint64_t seed) {
  torch::manual_seed(seed);
  Sam net(cfg);
  torch::NoGradGuard ng;
  auto ends = [](const std::string& k, const std::string& s) {
    return k.size() >= s.size() && k.compare(k.size() - s.size(), s.size(), s) == 0;
  };
  for (auto& [k, t] : namedTensors(*net)) {
    if (!t.is_floating_point()) continue;
    if (ends(k, "rel_pos_h") || ends(k, "rel_pos_w") || ends(k, "pos_embed")) t.normal_(0.0, 0.02);
    else if (ends(k, "attention_biases")) t.normal_(0.0, 0.1);
    else if (ends(k, "running_var")) t.uniform_(0.5, 1.5);
    else if (ends(k, "running_mean")) t.normal_(0.0, 0.1);
    else if (t.dim() == 1 && ends(k, ".weight")) t.normal_(1.0, 0.1);  // norm scales
    else if (t.dim() == 1 && ends(k, ".bias")) t.normal_(0.0, 0.02);
  }
  net->eval();
  return net;
}

int64_t parameterCount(torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

}  // namespace crackscan::sam
