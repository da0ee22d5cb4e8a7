#include "campaign/member_job.h"

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "bench_scenes/results.h"
#include "core/json_file.h"
#include "core/atomic_file.h"

namespace crackscan::campaign {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string nowIso() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

json readJsonOr(const fs::path& p, json fallback) { return readJsonFileOr(p.string(), std::move(fallback)); }

// The run parts before `part` (their status must be ok for it to run).
std::vector<std::string> earlierParts(const CampaignOptions& o, const std::string& part) {
  std::vector<std::string> out;
  for (const auto& p : memberParts(o)) {
    if (p == part) break;
    out.push_back(p);
  }
  if (part == "compare") out = {o.split_stages ? "measure" : "all"};
  return out;
}

}  // namespace

std::vector<std::string> memberPartArgs(const Campaign& c, const CampaignMember& m, const std::string& part) {
  const fs::path dir = fs::absolute(c.options.out_dir);
  const MemberFiles f = memberFiles(m.id);
  const std::string run = (dir / f.run).string();
  std::vector<std::string> a = {"--log-level", c.options.log_level};
  if (part == "compare") {
    a.insert(a.end(), {"compare", c.options.compare_before_flag, m.previous, c.options.compare_after_flag, run, "--out",
                       (dir / f.compare_dir).string()});
    return a;
  }
  if (part != "all" && part != "geometry" && part != "masks" && part != "measure")
    throw std::invalid_argument("campaign member part '" + part + "' is not one of all, geometry, masks, measure, compare");
  a.insert(a.end(), {"run", "--calib", m.calibration, "--out", run});
  // The recording is read by odometry and keyframes only (docs/pipeline.md).
  if (part == "all" || part == "geometry") a.insert(a.end(), {"--recording", m.recording});
  if (!m.gt.empty()) a.insert(a.end(), {"--gt", m.gt});
  const std::string config = m.config.empty() ? c.options.pipeline_config : m.config;
  if (!config.empty()) a.insert(a.end(), {"--config", config});
  if (part == "geometry") a.insert(a.end(), {"--to", "keyframes"});
  if (part == "masks") a.insert(a.end(), {"--from", "segmentation", "--to", "refinement"});
  if (part == "measure") a.insert(a.end(), {"--from", "fusion"});
  return a;
}

json partStatusJson(const CampaignMember& m, const std::string& part, const std::string& run_dir,
                    const std::string& log_text, const ChildOutcome& outcome) {
  const MemberFiles f = memberFiles(m.id);
  json j = {{"member", m.id}, {"part", part}, {"run", f.run}, {"log", f.log}, {"exit", outcome.what},
            {"wall_s", outcome.wall_s}, {"cpu_s", outcome.cpu_s}, {"max_rss_mb", outcome.max_rss_mb},
            {"finished", nowIso()}};
  const bool last = part == "all" || part == "measure";
  bool ok = outcome.ok;
  std::string stage, error;
  if (ok && last && !fs::exists(fs::path(run_dir) / "report.html")) {
    ok = false;
    stage = "report";
    error = "the run ended without " + (fs::path(run_dir) / "report.html").string();
  }
  if (!ok && stage.empty()) {
    if (part == "compare") {
      stage = "compare";
      error = bench::lastErrorLine(log_text);
    } else if (!outcome.started) {
      stage = "setup";
      error = outcome.what;
    } else {
      std::tie(stage, error) = bench::failureFromRun(run_dir, log_text);
    }
    if (error.empty()) error = outcome.what;
    else if (!outcome.ok) error += " (" + outcome.what + ")";
  }
  j["status"] = ok ? "ok" : "failed";
  if (!ok) j["stage"] = stage, j["error"] = error;
  const json timings = readJsonOr(fs::path(run_dir) / "timings.json", json::object());
  json stages = json::array();
  for (const auto& s : timings.value("stages", json::array()))
    if (s.contains("stage") && s.contains("seconds")) stages.push_back({{"stage", s["stage"]}, {"seconds", s["seconds"]}});
  if (part != "compare") j["stages"] = stages;
  return j;
}

json carriedFailure(const json& earlier, const std::string& part) {
  json j = earlier;
  j["part"] = part;
  j["failed_part"] = earlier.value("failed_part", earlier.value("part", std::string()));
  j["status"] = "failed";
  j["finished"] = nowIso();
  j["wall_s"] = 0.0, j["cpu_s"] = 0.0, j["max_rss_mb"] = 0.0;
  return j;
}

MemberJobResult runMemberJob(const std::string& campaign_dir, const std::string& id, const std::string& part) {
  const Campaign c = readCampaign(campaign_dir);
  const CampaignMember& m = c.member(id);
  const auto parts = memberParts(c.options);
  if (std::find(parts.begin(), parts.end(), part) == parts.end())
    throw std::invalid_argument("campaign " + campaign_dir + ": member part '" + part + "' is not one of this campaign's");
  const fs::path dir = fs::absolute(campaign_dir);
  const MemberFiles f = memberFiles(id);
  const fs::path status_file = dir / f.partStatus(part), run = dir / f.run, log = dir / f.log;
  ensureDirectory(status_file.parent_path().string());
  MemberJobResult res;
  // An earlier part that failed: this one does not run, it carries the failure (compare: skipped).
  for (const auto& p : earlierParts(c.options, part)) {
    const json e = readJsonOr(dir / f.partStatus(p), json::object());
    if (e.value("status", "") == "ok") continue;
    res.status = part == "compare" ? json{{"member", id}, {"part", part}, {"status", "skipped"},
                                          {"error", "the member's run did not finish"}, {"finished", nowIso()}}
                                   : carriedFailure(e.empty() ? json{{"part", p}, {"stage", "setup"},
                                                                     {"error", "no status of part " + p}}
                                                              : e,
                                                    part);
    writeFileAtomically(status_file.string(), res.status.dump(1) + "\n");
    return res;
  }
  if (part == "all" || part == "geometry") {
    std::error_code ec;
    fs::remove_all(run, ec);  // a fresh attempt: nothing of an earlier one survives
  }
  if (part == "compare") fs::remove_all(dir / f.compare_dir);
  ensureDirectory(run.string());
  ChildSpec spec;
  spec.exe = c.options.member_exe.empty() ? c.options.exe : c.options.member_exe;
  spec.args = memberPartArgs(c, m, part);
  spec.log = log.string();
  const std::uintmax_t log_start = fs::exists(log) ? fs::file_size(log) : 0;
  {
    std::ofstream l(log, std::ios::app);
    l << "\n[" << nowIso() << "] campaign member " << id << " part " << part << "\n$ " << spec.exe << " "
      << shellJoin(spec.args) << "\n";
  }
  const ChildOutcome out = runChild(spec);
  if (out.interrupted_by) {
    // Stopped by the engine or the user: no status, so the job counts as not done.
    std::ofstream(log, std::ios::app) << "[" << nowIso() << "] interrupted by signal " << out.interrupted_by << "\n";
    res.exit_code = 128 + out.interrupted_by;
    return res;
  }
  const std::string text = readText(log);
  res.status = partStatusJson(m, part, run.string(), text.substr(std::min<std::size_t>(log_start, text.size())), out);
  if (part == "measure") {
    // The member's totals over its parts.
    json per = json::object();
    double wall = 0, cpu = 0, rss = 0;
    for (const auto& p : {"geometry", "masks"}) {
      const json e = readJsonOr(dir / f.partStatus(p), json::object());
      per[p] = {{"wall_s", e.value("wall_s", 0.0)}, {"cpu_s", e.value("cpu_s", 0.0)}, {"max_rss_mb", e.value("max_rss_mb", 0.0)}};
      wall += e.value("wall_s", 0.0), cpu += e.value("cpu_s", 0.0), rss = std::max(rss, e.value("max_rss_mb", 0.0));
    }
    per["measure"] = {{"wall_s", out.wall_s}, {"cpu_s", out.cpu_s}, {"max_rss_mb", out.max_rss_mb}};
    res.status["parts"] = per;
    res.status["wall_s"] = wall + out.wall_s;
    res.status["cpu_s"] = cpu + out.cpu_s;
    res.status["max_rss_mb"] = std::max(rss, out.max_rss_mb);
  }
  writeFileAtomically(status_file.string(), res.status.dump(1) + "\n");
  return res;
}

}  // namespace crackscan::campaign
