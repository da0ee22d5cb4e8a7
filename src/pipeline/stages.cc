#include "pipeline/stages.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "core/atomic_file.h"

namespace crackscan::pipeline {
namespace fs = std::filesystem;

const char* toString(Stage s) { return s.def().name.c_str(); }

Stage stageFromString(const std::string& s) { return Stage(stageIndex(s)); }

std::vector<Stage> allStages() {
  std::vector<Stage> v;
  for (std::size_t i = 0; i < stageTable().size(); ++i) v.push_back(Stage(i));
  return v;
}

std::string stageDir(Stage s) { return s.def().folder; }

std::vector<std::string> requiredInputs(Stage stage) {
  std::vector<std::string> v;
  for (const auto& ref : stage.def().inputs) v.push_back(stageFile(ref));
  return v;
}

void validateResume(const std::string& out_dir, Stage stage) {
  std::error_code ec;
  for (const std::string& ref : stage.def().inputs) {
    const fs::path p = fs::path(out_dir) / stageFile(ref);
    if (fs::exists(p, ec)) continue;
    const std::string writer = ref.substr(0, ref.find('/'));
    throw std::runtime_error("cannot resume from stage '" + std::string(toString(stage)) + "': " + p.string() +
                             " is missing (written by stage '" + writer + "'); use --from " + writer +
                             " or earlier");
  }
}

Manifest Manifest::load(const std::string& out_dir) {
  Manifest m;
  const fs::path p = fs::path(out_dir) / "manifest.json";
  std::error_code ec;
  if (!fs::exists(p, ec)) return m;
  nlohmann::json j;
  try {
    std::ifstream in(p);
    j = nlohmann::json::parse(in);
    if (j.contains("inputs")) m.inputs = j["inputs"];
    for (const auto& e : j.at("stages")) {
      StageRecord r;
      r.stage = stageFromString(e.at("stage").get<std::string>());
      r.status = e.value("status", "");
      r.seconds = e.value("seconds", 0.0);
      r.cpu_seconds = e.value("cpu_seconds", 0.0);
      r.peak_rss_mb = e.value("peak_rss_mb", 0.0);
      r.outputs = e.value("outputs", std::vector<std::string>{});
      if (e.contains("summary")) r.summary = e["summary"];
      m.records.push_back(std::move(r));
    }
  } catch (const std::exception& e) {
    throw std::runtime_error(p.string() + ": unreadable stage manifest (" + e.what() + ")");
  }
  return m;
}

void Manifest::set(const StageRecord& r) {
  for (auto& x : records)
    if (x.stage == r.stage) {
      x = r;
      return;
    }
  records.push_back(r);
  std::sort(records.begin(), records.end(),
            [](const StageRecord& a, const StageRecord& b) { return a.stage < b.stage; });
}

const StageRecord* Manifest::find(Stage s) const {
  for (const auto& x : records)
    if (x.stage == s) return &x;
  return nullptr;
}

void Manifest::clearFrom(Stage s) {
  records.erase(std::remove_if(records.begin(), records.end(), [s](const StageRecord& r) { return r.stage >= s; }),
                records.end());
}

nlohmann::json Manifest::toJson() const {
  nlohmann::json arr = nlohmann::json::array();
  for (const auto& r : records)
    arr.push_back({{"stage", toString(r.stage)},
                   {"folder", stageDir(r.stage)},
                   {"status", r.status},
                   {"seconds", r.seconds},
                   {"cpu_seconds", r.cpu_seconds},
                   {"peak_rss_mb", r.peak_rss_mb},
                   {"outputs", r.outputs},
                   {"summary", r.summary.is_null() ? nlohmann::json::object() : r.summary}});
  return {{"format", "crackscan-run-1"}, {"inputs", inputs.is_null() ? nlohmann::json::object() : inputs},
          {"stages", arr}};
}

void Manifest::save(const std::string& out_dir) const {
  writeFileAtomically((fs::path(out_dir) / "manifest.json").string(), toJson().dump(1) + "\n");
}

}  // namespace crackscan::pipeline
