#include "bench_scenes/scenes.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <set>
#include <stdexcept>

namespace crackscan::bench {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

std::uint64_t parseSeed(const std::string& item, const std::string& whole) {
  const std::string t = trim(item);
  if (t.empty() || !std::all_of(t.begin(), t.end(), [](unsigned char c) { return std::isdigit(c); }))
    throw std::invalid_argument("seed list '" + whole + "': '" + item + "' is not a seed (a non-negative integer)");
  try {
    return std::stoull(t);
  } catch (const std::out_of_range&) {
    throw std::invalid_argument("seed list '" + whole + "': '" + item + "' is out of range");
  }
}

}  // namespace

std::vector<std::uint64_t> parseSeedList(const std::string& text) {
  if (trim(text).empty()) throw std::invalid_argument("seed list is empty (expected e.g. 1000-1019 or 1,3,7-9)");
  std::set<std::uint64_t> seeds;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, comma - start);
    if (trim(item).empty()) throw std::invalid_argument("seed list '" + text + "': empty item");
    const std::size_t dash = item.find('-');
    if (dash == std::string::npos) {
      seeds.insert(parseSeed(item, text));
    } else {
      const std::uint64_t a = parseSeed(item.substr(0, dash), text), b = parseSeed(item.substr(dash + 1), text);
      if (b < a) throw std::invalid_argument("seed list '" + text + "': range '" + trim(item) + "' runs backwards");
      if (b - a >= 100000) throw std::invalid_argument("seed list '" + text + "': range '" + trim(item) + "' is too long");
      for (std::uint64_t s = a;; ++s) {
        seeds.insert(s);
        if (s == b) break;
      }
    }
    start = comma + 1;
  }
  return {seeds.begin(), seeds.end()};
}

const char* toString(SceneSource s) {
  switch (s) {
    case SceneSource::kRandom: return "random";
    case SceneSource::kPreset: return "preset";
    case SceneSource::kFile: return "file";
  }
  return "?";
}

std::string BenchScene::split() const {
  if (source != SceneSource::kRandom) return "preset";
  return evaluation() ? "evaluation" : "training";
}

std::vector<BenchScene> makeScenes(const std::vector<std::uint64_t>& seeds, const std::vector<std::string>& presets,
                                   const std::vector<std::string>& files, std::uint64_t noise_seed) {
  std::vector<BenchScene> out;
  for (std::uint64_t s : seeds) {
    BenchScene b;
    b.id = std::to_string(s);
    b.seed = s;
    out.push_back(b);
  }
  for (const auto& p : presets) {
    BenchScene b;
    b.id = p;
    b.source = SceneSource::kPreset;
    b.preset = p;
    b.seed = noise_seed;
    out.push_back(b);
  }
  for (const auto& f : files) {
    BenchScene b;
    b.id = std::filesystem::path(f).stem().string();
    b.source = SceneSource::kFile;
    b.file = std::filesystem::absolute(f).string();
    b.seed = noise_seed;
    out.push_back(b);
  }
  std::set<std::string> ids;
  for (const auto& b : out)
    if (!ids.insert(b.id).second) throw std::invalid_argument("two bench scenes share the folder scenes/" + b.id);
  return out;
}

}  // namespace crackscan::bench
