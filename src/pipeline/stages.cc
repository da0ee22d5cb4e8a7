#include "pipeline/stages.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "core/atomic_file.h"

namespace crackscan::pipeline {
namespace fs = std::filesystem;

namespace {
constexpr const char* kNames[kStageCount] = {"odometry",   "cleaning", "keyframes",   "segmentation",
                                             "refinement", "fusion",   "measurement", "report"};
}  // namespace

const char* toString(Stage s) { return kNames[static_cast<int>(s)]; }

Stage stageFromString(const std::string& s) {
  for (int i = 0; i < kStageCount; ++i)
    if (s == kNames[i]) return static_cast<Stage>(i);
  std::string all;
  for (const char* n : kNames) all += (all.empty() ? "" : ", ") + std::string(n);
  throw std::invalid_argument("unknown stage '" + s + "' (stages: " + all + ")");
}

std::vector<Stage> allStages() {
  std::vector<Stage> v;
  for (int i = 0; i < kStageCount; ++i) v.push_back(static_cast<Stage>(i));
  return v;
}

std::string stageDir(Stage s) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%02d-%s", static_cast<int>(s) + 1, toString(s));
  return buf;
}

std::vector<std::string> requiredInputs(Stage stage) {
  using F = StageFiles;
  switch (stage) {
    case Stage::kOdometry: return {};
    case Stage::kCleaning: return {F::kTrajectory, F::kDenseMap};
    case Stage::kKeyframes: return {F::kTrajectory, F::kCleanCloud};
    case Stage::kSegmentation: return {F::kKeyframes, F::kKeyframeImages, F::kCalibration};
    case Stage::kRefinement: return {F::kKeyframes, F::kKeyframeImages, F::kBaseMasks};
    case Stage::kFusion: return {F::kTrajectory, F::kCleanCloud, F::kKeyframes, F::kKeyframeImages, F::kMasks, F::kCalibration};
    case Stage::kMeasurement: return {F::kKeyframes, F::kKeyframeImages, F::kMasks, F::kFusedCloud, F::kCalibration};
    case Stage::kReport:
      return {F::kTrajectory, F::kKeyframes, F::kKeyframeImages, F::kMasks, F::kFusedCloud, F::kMeasurement,
              F::kCalibration};
  }
  return {};
}

void validateResume(const std::string& out_dir, Stage stage) {
  std::error_code ec;
  for (const std::string& rel : requiredInputs(stage)) {
    const fs::path p = fs::path(out_dir) / rel;
    if (fs::exists(p, ec)) continue;
    // The stage that writes it is named by the folder prefix "NN-name".
    const std::string folder = rel.substr(0, rel.find('/'));
    Stage writer = Stage::kOdometry;
    for (Stage s : allStages())
      if (stageDir(s) == folder) writer = s;
    throw std::runtime_error("cannot resume from stage '" + std::string(toString(stage)) + "': " + p.string() +
                             " is missing (written by stage '" + toString(writer) + "'); use --from " +
                             toString(writer) + " or earlier");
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
                   {"outputs", r.outputs},
                   {"summary", r.summary.is_null() ? nlohmann::json::object() : r.summary}});
  return {{"format", "crackscan-run-1"}, {"inputs", inputs.is_null() ? nlohmann::json::object() : inputs},
          {"stages", arr}};
}

void Manifest::save(const std::string& out_dir) const {
  writeFileAtomically((fs::path(out_dir) / "manifest.json").string(), toJson().dump(1) + "\n");
}

}  // namespace crackscan::pipeline
