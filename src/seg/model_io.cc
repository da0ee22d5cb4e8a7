#include "seg/model_io.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"

namespace crackscan::seg {

namespace {
std::string shapeStr(const at::IntArrayRef s) {
  std::ostringstream o;
  o << "[";
  for (size_t i = 0; i < s.size(); ++i) o << (i ? "," : "") << s[i];
  o << "]";
  return o.str();
}
}  // namespace

nlohmann::json configToJson(const SegModelConfig& c) {
  return {{"backbone", c.backbone},           {"width", c.width},
          {"output_stride", c.output_stride}, {"aspp_channels", c.aspp_channels},
          {"aspp_rates", c.aspp_rates},       {"aspp_pooling", c.aspp_pooling},
          {"low_level_channels", c.low_level_channels},
          {"decoder_channels", c.decoder_channels}, {"dropout", c.dropout}};
}

SegModelConfig configFromJson(const nlohmann::json& j) {
  SegModelConfig c;
  auto get = [&](const char* key, auto& v) {
    if (!j.contains(key)) return;
    try {
      j.at(key).get_to(v);
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string("model config: key '") + key + "': " + e.what());
    }
  };
  get("backbone", c.backbone);
  get("width", c.width);
  get("output_stride", c.output_stride);
  get("aspp_channels", c.aspp_channels);
  get("aspp_rates", c.aspp_rates);
  get("aspp_pooling", c.aspp_pooling);
  get("low_level_channels", c.low_level_channels);
  get("decoder_channels", c.decoder_channels);
  get("dropout", c.dropout);
  c.check();
  return c;
}

std::string metaPathFor(const std::string& weights_path) {
  return std::filesystem::path(weights_path).replace_extension(".json").string();
}

void saveModel(DeepLabV3Plus& net, const Normalization& norm, float threshold,
               const std::string& weights_path, const nlohmann::json& extra_meta) {
  nlohmann::json j = extra_meta.is_object() ? extra_meta : nlohmann::json::object();
  j["format"] = "crackscan-seg-1";
  j["architecture"] = "deeplabv3plus";
  j["model"] = configToJson(net->config());
  j["input"] = {{"channels", "RGB"},
                {"scale", 1.0 / 255.0},
                {"mean", {norm.mean[0], norm.mean[1], norm.mean[2]}},
                {"std", {norm.std[0], norm.std[1], norm.std[2]}}};
  if (norm.clahe_clip > 0) j["input"]["clahe"] = {{"clip", norm.clahe_clip}, {"tile_px", norm.clahe_tile_px}};
  j["threshold"] = threshold;
  j["weights"] = std::filesystem::path(weights_path).filename().string();
  torch::serialize::OutputArchive a;
  // Model files hold CPU tensors so that they load anywhere (a CUDA-trained net is copied back).
  const torch::Device dev = net->parameters().front().device();
  if (!dev.is_cpu()) net->to(torch::kCPU);
  net->save(a);
  if (!dev.is_cpu()) net->to(dev);
  const std::string tmp = weights_path + ".tmp.w";
  a.save_to(tmp);
  std::filesystem::rename(tmp, weights_path);
  writeFileAtomically(metaPathFor(weights_path), j.dump(2) + "\n");
}

namespace {

// Module::save writes one nested archive per submodule: "backbone.stem.0.weight" is tensor
// "weight" in archive "0" in "stem" in "backbone".
bool readNested(torch::serialize::InputArchive& root, const std::string& key, torch::Tensor& t,
                bool buffer) {
  const auto dot = key.find('.');
  if (dot == std::string::npos) return root.try_read(key, t, buffer);
  torch::serialize::InputArchive sub;
  if (!root.try_read(key.substr(0, dot), sub)) return false;
  return readNested(sub, key.substr(dot + 1), t, buffer);
}

void listTensorKeys(torch::serialize::InputArchive& a, const std::string& prefix,
                    std::vector<std::string>& out) {
  for (const auto& k : a.keys()) {
    torch::serialize::InputArchive sub;
    if (a.try_read(k, sub)) listTensorKeys(sub, prefix + k + ".", out);
    else out.push_back(prefix + k);
  }
}

}  // namespace

void loadWeightsChecked(torch::nn::Module& net, torch::serialize::InputArchive& archive,
                        const std::string& what) {
  torch::NoGradGuard ng;
  std::set<std::string> expected;
  auto copy = [&](const std::string& key, torch::Tensor& dst, bool buffer) {
    expected.insert(key);
    torch::Tensor src;
    if (!readNested(archive, key, src, buffer))
      throw std::runtime_error(what + ": missing tensor '" + key + "' (expected shape " +
                               shapeStr(dst.sizes()) + "); architecture mismatch?");
    if (src.sizes() != dst.sizes())
      throw std::runtime_error(what + ": tensor '" + key + "' has shape " + shapeStr(src.sizes()) +
                               " but the model expects " + shapeStr(dst.sizes()) +
                               "; architecture mismatch (check the model JSON)");
    dst.copy_(src);
  };
  for (auto& p : net.named_parameters(true)) copy(p.key(), p.value(), false);
  for (auto& b : net.named_buffers(true)) copy(b.key(), b.value(), true);
  std::vector<std::string> present;
  listTensorKeys(archive, "", present);
  for (const auto& k : present)
    if (!expected.count(k))
      throw std::runtime_error(what + ": unexpected tensor '" + k +
                               "' not in the model; architecture mismatch (check the model JSON)");
}

LoadedModel loadModel(const std::string& weights_path) {
  if (!std::filesystem::exists(weights_path))
    throw std::runtime_error("model: no weights file '" + weights_path + "'");
  const std::string meta_path = metaPathFor(weights_path);
  std::ifstream in(meta_path);
  if (!in) throw std::runtime_error("model: no description '" + meta_path + "' beside the weights");
  LoadedModel m;
  try {
    in >> m.meta;
  } catch (const std::exception& e) {
    throw std::runtime_error("model: cannot parse '" + meta_path + "': " + e.what());
  }
  if (!m.meta.contains("model"))
    throw std::runtime_error("model: '" + meta_path + "' has no 'model' section");
  const SegModelConfig cfg = configFromJson(m.meta.at("model"));
  if (m.meta.contains("input")) {
    try {
      const auto& in_j = m.meta.at("input");
      for (int c = 0; c < 3; ++c) {
        if (in_j.contains("mean")) m.norm.mean[c] = in_j.at("mean").at(c).get<float>();
        if (in_j.contains("std")) m.norm.std[c] = in_j.at("std").at(c).get<float>();
      }
      if (in_j.contains("clahe")) {
        m.norm.clahe_clip = in_j.at("clahe").at("clip").get<float>();
        m.norm.clahe_tile_px = in_j.at("clahe").at("tile_px").get<int>();
      }
      m.norm.check();
    } catch (const std::exception& e) {
      throw std::runtime_error("model: '" + meta_path + "' field 'input': " + e.what());
    }
  }
  if (m.meta.contains("threshold")) m.threshold = m.meta.at("threshold").get<float>();
  m.net = DeepLabV3Plus(cfg);
  torch::serialize::InputArchive a;
  try {
    a.load_from(weights_path);
  } catch (const std::exception& e) {
    throw std::runtime_error("model: cannot read weights '" + weights_path + "': " + e.what());
  }
  loadWeightsChecked(*m.net, a, "model '" + weights_path + "'");
  m.net->eval();
  return m;
}

std::string defaultModelPath(const std::string& source_dir) {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("CRACKSCAN_MODEL")) candidates.emplace_back(env);
  candidates.emplace_back("models/crackseg-default.pt");
  if (!source_dir.empty()) candidates.emplace_back(fs::path(source_dir) / "models/crackseg-default.pt");
  for (const auto& c : candidates)
    if (fs::exists(c)) return c.string();
  return "models/crackseg-default.pt";
}

}  // namespace crackscan::seg
