#include "pipeline/pipeline.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/output_frame.h"
#include "pipeline/stage_context.h"
#include "sim/scene_spec.h"
#ifdef CRACKSCAN_PIPELINE_WITH_TORCH
#include "seg/model_io.h"
#endif

namespace crackscan::pipeline {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string path(const std::string& out, const std::string& rel) { return (fs::path(out) / rel).string(); }

/// Runs the rows from..to of the stage table, keeping the manifest and timings.json current.
class Runner {
 public:
  Runner(const RunInputs& in, const PipelineOptions& o) : in_(in), o_(o), out_(in.out_dir) {}

  RunResult run() {
    o_.check();
    ensureDirectory(out_);
    const auto& table = stageTable();
    const Stage from = in_.from.value_or(Stage(0));
    const Stage to = in_.to.value_or(Stage(table.size() - 1));
    if (in_.from) validateResume(out_, from);
    manifest_ = in_.from ? Manifest::load(out_) : Manifest{};
    manifest_.clearFrom(from);
    // Exports of stages that are not re-run keep the earlier frame (each file states its own).
    const std::string old_frame = manifest_.inputs.is_object() ? manifest_.inputs.value("frame", std::string()) : "";
    std::string kept;
    if (stageFromString("fusion") < from) kept += " cloud.las";
    if (stageFromString("measurement") < from) kept += " cracks.geojson";
    if (in_.from && old_frame != in_.frame_file && !kept.empty())
      warn(fmt::format("--frame '{}' differs from the earlier run's '{}': kept from the earlier run in its frame:{}",
                       in_.frame_file, old_frame, kept));
    manifest_.inputs = {{"recording", in_.recording}, {"calibration", in_.calibration}, {"gt", in_.gt_dir},
                        {"trajectory", in_.trajectory}, {"config", in_.config_file}, {"frame", in_.frame_file},
                        {"from", toString(from)}};
    writeFileAtomically(path(out_, "config.yaml"), toYaml(o_));
    calib_ = loadCalibration(in_.calibration);
    for (Stage s = from; s <= to; s = Stage(s.index() + 1)) {
      const StageDef& def = s.def();
      const auto t0 = Clock::now();
      spdlog::info("[{}/{}] {}", s.index() + 1, table.size(), def.name);
      // A rerun must not mix with old outputs.
      const fs::path dir = fs::path(out_) / def.folder;
      std::error_code ec;
      fs::remove_all(dir, ec);
      ensureDirectory(dir.string());
      StageRecord r;
      r.stage = s;
      r.status = "done";
      StageContext ctx{def, in_, o_, calib_, manifest_, r, res_, [this] { return timings(); }};
      def.run(ctx);
      for (const auto& f : def.outputs)
        if (fs::exists(dir / f, ec)) r.outputs.push_back(def.folder + "/" + f);
      r.outputs.insert(r.outputs.end(), def.products.begin(), def.products.end());
      r.seconds = since(t0);
      spdlog::info("[{}/{}] {} {} in {:.1f} s", s.index() + 1, table.size(), def.name, r.status, r.seconds);
      manifest_.set(r);
      manifest_.save(out_);
      writeTimings();
    }
    res_.timings = timings();
    res_.timings_json = path(out_, "timings.json");
    // Final products, also when they come from an earlier run (--from).
    auto existing = [&](const char* f) { return fs::exists(path(out_, f)) ? path(out_, f) : std::string(); };
    res_.cloud_ply = existing("cloud.ply");
    res_.cracks_json = existing("cracks.json");
    res_.cracks_csv = existing("cracks.csv");
    res_.cloud_las = existing("cloud.las");
    res_.cracks_geojson = existing("cracks.geojson");
    res_.report_html = existing("report.html");
    return res_;
  }

 private:
  void warn(const std::string& w) {
    spdlog::warn("{}", w);
    res_.warnings.push_back(w);
  }

  std::vector<StageTiming> timings() const {
    std::vector<StageTiming> v;
    const Stage from = in_.from.value_or(Stage(0));
    for (const auto& r : manifest_.records) {
      StageTiming t;
      t.stage = toString(r.stage);
      t.status = r.stage < from ? "resumed (earlier run)" : r.status;
      t.seconds = r.seconds;
      if (r.summary.contains("detail")) t.detail = r.summary["detail"].get<std::string>();
      v.push_back(t);
    }
    return v;
  }

  void writeTimings() const {
    json stages = json::array();
    double total = 0;
    for (const auto& t : timings()) {
      stages.push_back({{"stage", t.stage}, {"status", t.status}, {"seconds", t.seconds}, {"detail", t.detail}});
      total += t.seconds;
    }
    // The warnings go with the timings so that a script reading timings.json sees a bad stretch
    // of odometry (or any other stage's warning) without parsing the log.
    json j{{"stages", stages}, {"total_seconds", total}, {"warnings", res_.warnings}};
    if (const StageRecord* r = manifest_.find("odometry"); r && r->summary.contains("quality"))
      j["odometry_quality"] = r->summary["quality"];
    writeFileAtomically(path(out_, "timings.json"), j.dump(1) + "\n");
  }

  RunInputs in_;
  PipelineOptions o_;
  std::string out_;
  Calibration calib_;
  Manifest manifest_;
  RunResult res_;
};

}  // namespace

std::shared_ptr<const sim::Scene> loadGroundTruthScene(const std::string& gt_dir) {
  const std::string file = path(gt_dir, "scene.yaml");
  if (!fs::exists(file)) throw std::runtime_error(file + ": not found (no scene geometry in the ground truth)");
  sim::SceneSpec spec;
  try {
    spec = sim::loadSceneSpec(file);
  } catch (const std::exception& first) {
    try {
      YAML::Node y = YAML::LoadFile(file);
      y.remove("rig");
      YAML::Emitter e;
      e << y;
      spec = sim::parseSceneSpec(e.c_str(), file, gt_dir);
    } catch (const std::exception&) {
      throw std::runtime_error(first.what());
    }
  }
  return std::make_shared<const sim::Scene>(std::make_shared<const sim::SceneSpec>(std::move(spec)));
}

std::string defaultModelPath() {
#ifdef CRACKSCAN_SOURCE_DIR
  return seg::defaultModelPath(CRACKSCAN_SOURCE_DIR);
#else
  return seg::defaultModelPath();
#endif
}

RunResult runPipeline(const RunInputs& inputs, const PipelineOptions& options) {
  if (inputs.out_dir.empty()) throw std::invalid_argument("runPipeline: --out is empty");
  auto need = [](const std::string& p, const char* what) {
    if (p.empty()) throw std::invalid_argument(std::string("runPipeline: ") + what + " is empty");
    if (!fs::exists(p)) throw std::runtime_error(std::string(what) + " " + p + ": not found");
  };
  need(inputs.calibration, "--calib");
  if (needsRecording(inputs)) need(inputs.recording, "--recording");
  if (!inputs.trajectory.empty()) need(inputs.trajectory, "--trajectory");
  // A bad frame file fails now, not after the odometry.
  if (!inputs.frame_file.empty()) loadOutputFrame(inputs.frame_file);
  if (!inputs.gt_dir.empty() && !fs::is_directory(inputs.gt_dir))
    throw std::runtime_error("--gt " + inputs.gt_dir + ": not a folder");
  return Runner(inputs, options).run();
}

bool needsRecording(const RunInputs& inputs) {
  const Stage from = inputs.from.value_or(Stage(0));
  for (Stage s = from; s.index() < stageTable().size(); s = Stage(s.index() + 1))
    if (s.def().reads_recording) return true;
  return false;
}

}  // namespace crackscan::pipeline
