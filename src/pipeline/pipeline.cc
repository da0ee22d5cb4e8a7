#include "pipeline/pipeline.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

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
    const Stage to = in_.to.value_or(Stage(table.size() - 1));
    if (in_.resume) {
      manifest_ = Manifest::load(out_);
      from_ = firstIncomplete(to);
      removeTemporaries();
      if (from_ > to) {
        spdlog::info("--resume: every stage up to '{}' is complete in {}; nothing to do", toString(to),
                     path(out_, "manifest.json"));
        return finish();
      }
      if (from_ > Stage(0))
        spdlog::info("--resume: stages up to '{}' complete; resuming from '{}'", toString(Stage(from_.index() - 1)),
                     toString(from_));
      else
        spdlog::info("--resume: no complete stage in {}; running from the start", out_);
    } else {
      from_ = in_.from.value_or(Stage(0));
      if (in_.from) validateResume(out_, from_);
      manifest_ = in_.from ? Manifest::load(out_) : Manifest{};
      if (in_.from) checkInputsComplete(from_);
    }
    const Stage from = from_;
    manifest_.clearFrom(from);
    // The warnings of the stages kept from the earlier run stay in timings.json and the report.
    for (const auto& r : manifest_.records)
      if (r.summary.is_object() && r.summary.contains(kWarningsKey))
        for (const auto& w : r.summary[kWarningsKey]) res_.warnings.push_back(w.get<std::string>());
    // Exports of stages that are not re-run keep the earlier frame (each file states its own).
    const std::string old_frame = manifest_.inputs.is_object() ? manifest_.inputs.value("frame", std::string()) : "";
    std::string kept;
    if (stageFromString("fusion") < from) kept += " cloud.las";
    if (stageFromString("measurement") < from) kept += " cracks.geojson";
    if (from > Stage(0) && old_frame != in_.frame_file && !kept.empty())
      warn(fmt::format("--frame '{}' differs from the earlier run's '{}': kept from the earlier run in its frame:{}",
                       in_.frame_file, old_frame, kept));
    manifest_.inputs = {{"recording", in_.recording}, {"calibration", in_.calibration}, {"gt", in_.gt_dir},
                        {"trajectory", in_.trajectory}, {"config", in_.config_file}, {"frame", in_.frame_file},
                        {"from", toString(from)}};
    // The manifest lists a stage only once it is complete: it is saved (atomically) without the
    // stages to run before any of their folders is emptied (and before config.yaml changes), so a
    // run killed at any moment leaves a manifest that --resume can trust.
    manifest_.save(out_);
    writeFileAtomically(path(out_, "config.yaml"), toYaml(o_));
    calib_ = loadCalibration(in_.calibration);
    StepProfile& steps = StepProfile::global();
    steps.clear();
    steps.enable(in_.profile);
    RssSampler rss;
    for (Stage s = from; s <= to; s = Stage(s.index() + 1)) {
      const StageDef& def = s.def();
      rss.mark();  // each stage's own peak
      const double cpu0 = processCpuSeconds();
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
      const std::size_t warnings_before = res_.warnings.size();
      def.run(ctx);
      if (res_.warnings.size() > warnings_before) {
        if (!r.summary.is_object()) r.summary = json::object();
        r.summary[kWarningsKey] = std::vector<std::string>(res_.warnings.begin() + warnings_before, res_.warnings.end());
      }
      for (const auto& f : def.outputs)
        if (fs::exists(dir / f, ec)) r.outputs.push_back(def.folder + "/" + f);
      r.outputs.insert(r.outputs.end(), def.products.begin(), def.products.end());
      r.seconds = since(t0);
      r.cpu_seconds = processCpuSeconds() - cpu0;
      r.peak_rss_mb = rss.peakBytes() / 1e6;
      spdlog::info("[{}/{}] {} {} in {:.1f} s (CPU {:.1f} s, peak {:.0f} MB)", s.index() + 1, table.size(), def.name,
                   r.status, r.seconds, r.cpu_seconds, r.peak_rss_mb);
      manifest_.set(r);
      manifest_.save(out_);
      writeTimings();
    }
    steps.enable(false);
    if (in_.profile) writeProfile(steps.entries());
    return finish();
  }

 private:
  /// Key of a stage's own warnings in its manifest summary (restored when a later run resumes).
  static constexpr const char* kWarningsKey = "warnings";

  /// The result from what is in --out now (also the stages of an earlier run).
  RunResult finish() {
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
    if (in_.profile) res_.profile_json = existing("profile.json");
    return res_;
  }

  /// --resume: the first stage up to `to` without a complete record (or whose recorded outputs
  /// are gone); every stage after it is rerun too.
  Stage firstIncomplete(Stage to) const {
    std::error_code ec;
    for (Stage s = Stage(0); s <= to; s = Stage(s.index() + 1)) {
      const StageRecord* r = manifest_.find(s);
      if (!r || r->status.empty()) return s;
      for (const auto& o : r->outputs)
        if (!fs::exists(path(out_, o), ec)) {
          spdlog::warn("--resume: {} (recorded by stage '{}') is missing; rerunning from '{}'", path(out_, o),
                       toString(s), toString(s));
          return s;
        }
    }
    return Stage(to.index() + 1);
  }

  /// --from: every input file must come from a stage the manifest records as complete (a file of
  /// a stage that was interrupted may be half-written). Folders without a manifest (made by hand)
  /// are taken as they are.
  void checkInputsComplete(Stage from) const {
    std::error_code ec;
    if (!fs::exists(path(out_, "manifest.json"), ec)) return;
    for (const std::string& ref : from.def().inputs) {
      const std::string writer = ref.substr(0, ref.find('/'));
      if (!manifest_.find(writer))
        throw std::runtime_error("cannot resume from stage '" + std::string(toString(from)) + "': " +
                                 path(out_, stageFile(ref)) + " is from an incomplete run of stage '" + writer +
                                 "' (not in " + path(out_, "manifest.json") + "); use --from " + writer +
                                 " or --resume");
    }
  }

  /// Temporary files of an interrupted atomic write at the top of --out ("<file>.tmp.<pid>"); the
  /// stage folders are emptied when their stage reruns.
  void removeTemporaries() const {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(out_, ec))
      if (e.is_regular_file(ec) && e.path().filename().string().find(".tmp.") != std::string::npos)
        fs::remove(e.path(), ec);
  }

  void warn(const std::string& w) {
    spdlog::warn("{}", w);
    res_.warnings.push_back(w);
  }

  std::vector<StageTiming> timings() const {
    std::vector<StageTiming> v;
    const Stage from = from_;
    for (const auto& r : manifest_.records) {
      StageTiming t;
      t.stage = toString(r.stage);
      t.status = r.stage < from ? "resumed (earlier run)" : r.status;
      t.seconds = r.seconds;
      t.cpu_seconds = r.cpu_seconds;
      t.peak_rss_mb = r.peak_rss_mb;
      if (r.summary.contains("detail")) t.detail = r.summary["detail"].get<std::string>();
      v.push_back(t);
    }
    return v;
  }

  void writeTimings() const {
    json stages = json::array();
    double total = 0;
    for (const auto& t : timings()) {
      stages.push_back({{"stage", t.stage},
                        {"status", t.status},
                        {"seconds", t.seconds},
                        {"cpu_seconds", t.cpu_seconds},
                        {"peak_rss_mb", t.peak_rss_mb},
                        {"detail", t.detail}});
      total += t.seconds;
    }
    // The warnings go with the timings so that a script reading timings.json sees a bad stretch
    // of odometry (or any other stage's warning) without parsing the log.
    json j{{"stages", stages}, {"total_seconds", total}, {"warnings", res_.warnings}};
    if (const StageRecord* r = manifest_.find("odometry"); r && r->summary.contains("quality"))
      j["odometry_quality"] = r->summary["quality"];
    writeFileAtomically(path(out_, "timings.json"), j.dump(1) + "\n");
  }

  /// <out>/profile.json: the stages (wall, CPU, peak memory) and the sub-steps of this run.
  void writeProfile(const std::vector<StepProfile::Entry>& entries) {
    res_.steps = entries;
    json stages = json::array(), steps = json::array();
    double peak = 0;
    for (const auto& t : timings()) {
      stages.push_back({{"stage", t.stage}, {"status", t.status}, {"seconds", t.seconds},
                        {"cpu_seconds", t.cpu_seconds}, {"peak_rss_mb", t.peak_rss_mb}});
      peak = std::max(peak, t.peak_rss_mb);
    }
    for (const auto& e : entries)
      steps.push_back({{"step", e.name}, {"seconds", e.wall_s}, {"cpu_seconds", e.cpu_s}, {"calls", e.calls}});
    writeFileAtomically(path(out_, "profile.json"),
                        json{{"stages", stages}, {"steps", steps}, {"peak_rss_mb", peak},
                             {"threads", std::thread::hardware_concurrency()}}
                                .dump(1) +
                            "\n");
  }

  RunInputs in_;
  PipelineOptions o_;
  std::string out_;
  Calibration calib_;
  Manifest manifest_;
  RunResult res_;
  Stage from_;  ///< the first stage this run runs (--from, --resume's first incomplete one, or 0)
};

/// --resume: the interrupted run's inputs (OUT/manifest.json) fill the empty ones; a given one
/// that differs, or other options (OUT/config.yaml), is an error: the outputs would mix two runs.
RunInputs resumeInputs(const RunInputs& given, const PipelineOptions& options) {
  RunInputs in = given;
  if (in.from) throw std::invalid_argument("--resume and --from exclude each other");
  const fs::path mpath = fs::path(in.out_dir) / "manifest.json";
  std::error_code ec;
  if (!fs::exists(mpath, ec)) {  // stopped before its first stage: a fresh run
    if (in.calibration.empty() || (in.recording.empty() && needsRecording(in)))
      throw std::runtime_error("--resume: " + mpath.string() + " not found (the run stopped before its first stage); "
                               "give --recording and --calib as for a new run");
    return in;
  }
  const Manifest m = Manifest::load(in.out_dir);
  const json& mi = m.inputs;
  auto take = [&](std::string* field, const char* key, const char* flag) {
    const std::string before = mi.is_object() ? mi.value(key, std::string()) : std::string();
    if (field->empty()) *field = before;
    else if (*field != before)
      throw std::runtime_error(fmt::format("--resume: {} '{}' differs from the interrupted run's '{}' ({}); use the "
                                           "same inputs, or --from STAGE to rerun with new ones",
                                           flag, *field, before, mpath.string()));
  };
  take(&in.recording, "recording", "--recording");
  take(&in.calibration, "calibration", "--calib");
  take(&in.gt_dir, "gt", "--gt");
  take(&in.trajectory, "trajectory", "--trajectory");
  take(&in.config_file, "config", "--config");
  take(&in.frame_file, "frame", "--frame");
  const fs::path cpath = fs::path(in.out_dir) / "config.yaml";
  if (fs::exists(cpath, ec)) {
    std::ifstream f(cpath, std::ios::binary);
    std::stringstream before;
    before << f.rdbuf();
    const std::string now = toYaml(options);
    if (before.str() != now) {
      // Name the first option line that differs.
      std::istringstream a(before.str()), b(now);
      std::string la, lb;
      while (std::getline(a, la) && std::getline(b, lb) && la == lb) {
      }
      throw std::runtime_error(fmt::format("--resume: the options differ from the interrupted run's ({}: '{}', now "
                                           "'{}'); pass the same --config and flags, or --from STAGE",
                                           cpath.string(), la, lb));
    }
  }
  return in;
}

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

RunResult runPipeline(const RunInputs& given, const PipelineOptions& options) {
  if (given.out_dir.empty()) throw std::invalid_argument("runPipeline: --out is empty");
  const RunInputs inputs = given.resume ? resumeInputs(given, options) : given;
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
