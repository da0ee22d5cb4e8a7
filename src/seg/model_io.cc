#include "seg/model_io.h"

#include <climits>
#include <cmath>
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
  // nlohmann converts a float or an out-of-range integer to int with a plain cast (UB for 1e20).
  auto toInt = [](const nlohmann::json& v, const std::string& key) {
    if (!v.is_number_integer())
      throw std::runtime_error("model config: key '" + key + "': not an integer: " + v.dump());
    if (v.is_number_unsigned() ? v.get<uint64_t>() > uint64_t(INT_MAX)
                               : v.get<int64_t>() < INT_MIN || v.get<int64_t>() > INT_MAX)
      throw std::runtime_error("model config: key '" + key + "': " + v.dump() + " does not fit an int");
    return v.get<int>();
  };
  auto getInt = [&](const char* key, int& v) {
    if (j.contains(key)) v = toInt(j.at(key), key);
  };
  get("backbone", c.backbone);
  getInt("width", c.width);
  getInt("output_stride", c.output_stride);
  getInt("aspp_channels", c.aspp_channels);
  if (j.contains("aspp_rates")) {
    const auto& r = j.at("aspp_rates");
    if (!r.is_array()) throw std::runtime_error("model config: key 'aspp_rates': not an array: " + r.dump());
    c.aspp_rates.clear();
    for (const auto& x : r) c.aspp_rates.push_back(toInt(x, "aspp_rates"));
  }
  get("aspp_pooling", c.aspp_pooling);
  getInt("low_level_channels", c.low_level_channels);
  getInt("decoder_channels", c.decoder_channels);
  get("dropout", c.dropout);
  if (!std::isfinite(c.dropout))  // NaN passes SegModelConfig::check
    throw std::runtime_error("model config: key 'dropout' is not finite");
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

ModelDescription readModelDescription(const std::string& meta_path) {
  std::ifstream in(meta_path);
  if (!in) throw std::runtime_error("model: no description '" + meta_path + "'");
  ModelDescription m;
  try {
    in >> m.meta;
  } catch (const std::exception& e) {
    throw std::runtime_error("model: cannot parse '" + meta_path + "': " + e.what());
  }
  if (!m.meta.is_object()) throw std::runtime_error("model: '" + meta_path + "' is not a JSON object");
  if (!m.meta.contains("model") || !m.meta.at("model").is_object())
    throw std::runtime_error("model: '" + meta_path + "' has no 'model' object");
  try {
    m.config = configFromJson(m.meta.at("model"));
    const SegModelConfig& c = m.config;
    // Beyond these the network alone would take gigabytes (the paper's ResNet-101: width 64,
    // 256/48/256 channels, rates 6/12/18).
    if (c.width > 256) throw std::invalid_argument("width " + std::to_string(c.width) + " > 256");
    for (const int ch : {c.aspp_channels, c.low_level_channels, c.decoder_channels})
      if (ch > 2048) throw std::invalid_argument("a channel count of " + std::to_string(ch) + " > 2048");
    if (c.aspp_rates.size() > 16) throw std::invalid_argument("more than 16 aspp_rates");
    for (const int r : c.aspp_rates)
      if (r > 1024) throw std::invalid_argument("aspp_rate " + std::to_string(r) + " > 1024");
  } catch (const std::exception& e) {
    throw std::runtime_error("model: '" + meta_path + "' field 'model': " + e.what());
  }
  if (m.meta.contains("input")) {
    try {
      const auto& in_j = m.meta.at("input");
      if (!in_j.is_object()) throw std::invalid_argument("not an object");
      auto num = [](const nlohmann::json& v, const char* name) {
        if (!v.is_number() || !(std::fabs(v.get<double>()) < 1e30))  // fits a float
          throw std::invalid_argument(std::string(name) + ": not a number of float range: " + v.dump());
        return v.get<float>();
      };
      for (int c = 0; c < 3; ++c) {
        if (in_j.contains("mean")) m.norm.mean[c] = num(in_j.at("mean").at(c), "mean");
        if (in_j.contains("std")) m.norm.std[c] = num(in_j.at("std").at(c), "std");
      }
      if (in_j.contains("clahe")) {
        m.norm.clahe_clip = num(in_j.at("clahe").at("clip"), "Normalization.clahe_clip");
        const auto& tile = in_j.at("clahe").at("tile_px");
        if (!tile.is_number_integer() || tile.get<int64_t>() < 8 || tile.get<int64_t>() > 65536)
          throw std::invalid_argument("Normalization.clahe_tile_px must be an integer in [8, 65536], got " +
                                      tile.dump());
        m.norm.clahe_tile_px = tile.get<int>();
      }
      m.norm.check();
    } catch (const std::exception& e) {
      throw std::runtime_error("model: '" + meta_path + "' field 'input': " + e.what());
    }
  }
  if (m.meta.contains("threshold")) {
    const auto& t = m.meta.at("threshold");
    if (!t.is_number() || !(t.get<double>() >= 0.0 && t.get<double>() <= 1.0))
      throw std::runtime_error("model: '" + meta_path + "' field 'threshold': not a number in [0, 1]: " +
                               t.dump());
    m.threshold = t.get<float>();
  }
  return m;
}

LoadedModel loadModel(const std::string& weights_path) {
  if (!std::filesystem::exists(weights_path))
    throw std::runtime_error("model: no weights file '" + weights_path + "'");
  const std::string meta_path = metaPathFor(weights_path);
  if (!std::filesystem::exists(meta_path))
    throw std::runtime_error("model: no description '" + meta_path + "' beside the weights");
  ModelDescription d = readModelDescription(meta_path);
  LoadedModel m;
  m.norm = d.norm;
  m.threshold = d.threshold;
  m.meta = std::move(d.meta);
  try {
    m.net = DeepLabV3Plus(d.config);
  } catch (const std::exception& e) {
    throw std::runtime_error("model: cannot build the network '" + meta_path + "' describes: " + e.what());
  }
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
