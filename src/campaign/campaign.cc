#include "campaign/campaign.h"

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace crackscan::campaign {
namespace {

namespace fs = std::filesystem;

// The last part of a member's run writes status.json; the others (and compare) parts/<part>.json.
bool isLastRunPart(const std::string& part) { return part == "all" || part == "measure"; }

std::string str(const YAML::Node& n, const char* key, const std::string& file) {
  if (!n[key]) return "";
  try {
    return n[key].as<std::string>();
  } catch (const YAML::Exception&) {
    throw std::runtime_error(file + ": '" + key + "' is not a string");
  }
}

template <typename T>
T num(const YAML::Node& n, const char* key, T fallback, const std::string& file) {
  if (!n[key]) return fallback;
  try {
    return n[key].as<T>();
  } catch (const YAML::Exception&) {
    throw std::runtime_error(file + ": '" + key + "' is not a valid value ('" + n[key].as<std::string>("?") + "')");
  }
}

}  // namespace

void CampaignOptions::check() const {
  auto bad = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("campaign option '" + field + "' " + why);
  };
  if (out_dir.empty()) bad("out_dir", "is empty (--out DIR)");
  if (exe.empty()) bad("exe", "is empty (the crackscan binary)");
  if (workflow_dir.empty() || !fs::exists(fs::path(workflow_dir) / "Snakefile"))
    bad("workflow_dir", "'" + workflow_dir + "' holds no Snakefile (set CRACKSCAN_WORKFLOW_DIR or --workflow)");
  if (jobs < 0) bad("jobs", "must be at least 1 (or 0: the default), not " + std::to_string(jobs));
  if (threads < 1) bad("threads", "must be at least 1, not " + std::to_string(threads));
  if (mem_mb < 100) bad("mem_mb", "must be at least 100 MiB, not " + std::to_string(mem_mb));
  if (runtime_min < 1) bad("runtime_min", "must be at least 1 min, not " + std::to_string(runtime_min));
  if (!profile.empty() && profile != "slurm" && !fs::is_directory(profile))
    bad("profile", "'" + profile + "' is neither 'slurm' nor a profile folder");
}

const CampaignMember& Campaign::member(const std::string& id) const {
  for (const auto& m : members)
    if (m.id == id) return m;
  throw std::runtime_error("campaign " + options.out_dir + ": no member '" + id + "'");
}

std::vector<std::string> memberParts(const CampaignOptions& o) {
  std::vector<std::string> p = o.split_stages ? std::vector<std::string>{"geometry", "masks", "measure"}
                                              : std::vector<std::string>{"all"};
  if (o.compare) p.push_back("compare");
  return p;
}

std::string MemberFiles::partStatus(const std::string& part) const {
  return isLastRunPart(part) ? status : dir + "/parts/" + part + ".json";
}

MemberFiles memberFiles(const std::string& id) {
  MemberFiles f;
  f.dir = "members/" + id;
  f.run = f.dir + "/run";
  f.log = f.dir + "/log.txt";
  f.status = f.dir + "/status.json";
  f.compare_dir = f.dir + "/compare";
  return f;
}

void resolvePrevious(std::vector<CampaignMember>& members, const std::string& previous_campaign) {
  if (previous_campaign.empty()) return;
  for (auto& m : members) {
    if (!m.previous.empty()) continue;
    const fs::path run = fs::absolute(fs::path(previous_campaign) / memberFiles(m.id).run).lexically_normal();
    if (fs::exists(run / "cracks.json")) m.previous = run.string();
  }
}

std::string campaignYaml(const Campaign& c) {
  const CampaignOptions& o = c.options;
  YAML::Emitter e;
  e << YAML::Comment("Written by `crackscan campaign` (docs/campaign.md): the config of workflow/Snakefile");
  e << YAML::BeginMap;
  e << YAML::Key << "crackscan" << YAML::Value << o.exe;
  e << YAML::Key << "member_crackscan" << YAML::Value << o.member_exe;
  e << YAML::Key << "workflow" << YAML::Value << o.workflow_dir;
  e << YAML::Key << "out" << YAML::Value << o.out_dir;
  e << YAML::Key << "pipeline_config" << YAML::Value << o.pipeline_config;
  e << YAML::Key << "previous_campaign" << YAML::Value << o.previous_campaign;
  e << YAML::Key << "threads" << YAML::Value << o.threads;
  e << YAML::Key << "mem_mb" << YAML::Value << o.mem_mb;
  e << YAML::Key << "runtime_min" << YAML::Value << o.runtime_min;
  e << YAML::Key << "split_stages" << YAML::Value << o.split_stages;
  e << YAML::Key << "compare" << YAML::Value << o.compare;
  e << YAML::Key << "compare_flags" << YAML::Value << YAML::Flow << YAML::BeginSeq << o.compare_before_flag
    << o.compare_after_flag << YAML::EndSeq;
  e << YAML::Key << "log_level" << YAML::Value << o.log_level;
  e << YAML::Key << "members" << YAML::Value << YAML::BeginSeq;
  for (const auto& m : c.members) {
    e << YAML::BeginMap;
    e << YAML::Key << "id" << YAML::Value << m.id;
    e << YAML::Key << "recording" << YAML::Value << m.recording;
    e << YAML::Key << "calibration" << YAML::Value << m.calibration;
    e << YAML::Key << "gt" << YAML::Value << m.gt;
    e << YAML::Key << "previous" << YAML::Value << m.previous;
    e << YAML::Key << "config" << YAML::Value << m.config;
    e << YAML::EndMap;
  }
  e << YAML::EndSeq << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

Campaign readCampaign(const std::string& dir) {
  const std::string file = (fs::path(dir) / "campaign.yaml").string();
  if (!fs::exists(file)) throw std::runtime_error(file + ": not found (write it with `crackscan campaign`)");
  YAML::Node y;
  try {
    y = YAML::LoadFile(file);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(file + ": not valid YAML (" + e.what() + ")");
  }
  Campaign c;
  CampaignOptions& o = c.options;
  o.exe = str(y, "crackscan", file);
  o.member_exe = str(y, "member_crackscan", file);
  o.workflow_dir = str(y, "workflow", file);
  o.out_dir = str(y, "out", file);
  o.pipeline_config = str(y, "pipeline_config", file);
  o.previous_campaign = str(y, "previous_campaign", file);
  o.threads = num(y, "threads", o.threads, file);
  o.mem_mb = num(y, "mem_mb", o.mem_mb, file);
  o.runtime_min = num(y, "runtime_min", o.runtime_min, file);
  o.split_stages = num(y, "split_stages", false, file);
  o.compare = num(y, "compare", false, file);
  if (y["compare_flags"]) {
    if (!y["compare_flags"].IsSequence() || y["compare_flags"].size() != 2)
      throw std::runtime_error(file + ": 'compare_flags' is not a list of two options");
    o.compare_before_flag = y["compare_flags"][0].as<std::string>();
    o.compare_after_flag = y["compare_flags"][1].as<std::string>();
  }
  if (y["log_level"]) o.log_level = str(y, "log_level", file);
  if (!y["members"] || !y["members"].IsSequence()) throw std::runtime_error(file + ": 'members' is not a list");
  for (const auto& n : y["members"]) {
    CampaignMember m;
    m.id = str(n, "id", file);
    checkMemberId(m.id, file);
    m.recording = str(n, "recording", file);
    m.calibration = str(n, "calibration", file);
    m.gt = str(n, "gt", file);
    m.previous = str(n, "previous", file);
    m.config = str(n, "config", file);
    c.members.push_back(m);
  }
  return c;
}

std::vector<std::string> failedTargets(const Campaign& c) {
  std::vector<std::string> out;
  const fs::path dir(c.options.out_dir);
  for (const auto& m : c.members) {
    const MemberFiles f = memberFiles(m.id);
    for (const auto& part : memberParts(c.options)) {
      const fs::path p = dir / f.partStatus(part);
      std::ifstream in(p);
      if (!in) continue;
      try {
        if (nlohmann::json::parse(in).value("status", "") == "failed") {
          out.push_back(f.partStatus(part));
          break;  // forcing the first failed part reruns the later ones too
        }
      } catch (const std::exception&) {
        out.push_back(f.partStatus(part));  // unreadable: redo
        break;
      }
    }
  }
  return out;
}

std::vector<std::string> snakemakeArgs(const CampaignOptions& o, const std::vector<std::string>& force) {
  const fs::path wf(o.workflow_dir);
  std::vector<std::string> a = {"--snakefile", (wf / "Snakefile").string(), "--configfile",
                                (fs::absolute(o.out_dir) / "campaign.yaml").string()};
  if (o.profile.empty()) {
    // Local: --jobs members at once, each declaring `threads` cores.
    a.insert(a.end(), {"--cores", std::to_string(std::max(1, o.jobs) * o.threads)});
  } else {
    const std::string profile = o.profile == "slurm" ? (wf / "profiles" / "slurm").string() : o.profile;
    a.insert(a.end(), {"--profile", fs::absolute(profile).string()});
    if (o.jobs > 0) a.insert(a.end(), {"--jobs", std::to_string(o.jobs)});
  }
  // A failed member is recorded in its status file and does not stop the others; a killed run
  // leaves incomplete outputs that the next run redoes. Reruns follow file times, inputs and
  // parameters, not edits of the Snakefile's code.
  a.insert(a.end(), {"--keep-going", "--rerun-incomplete", "--printshellcmds", "--rerun-triggers", "mtime", "params",
                     "input"});
  if (o.dry_run) a.push_back("--dry-run");
  if (!force.empty()) {
    a.push_back("--forcerun");
    a.insert(a.end(), force.begin(), force.end());
  }
  a.insert(a.end(), o.snakemake_args.begin(), o.snakemake_args.end());
  return a;
}

std::string defaultWorkflowDir() {
  if (const char* env = std::getenv("CRACKSCAN_WORKFLOW_DIR"); env && *env) return env;
#ifdef CRACKSCAN_WORKFLOW_SOURCE_DIR
  return CRACKSCAN_WORKFLOW_SOURCE_DIR;
#else
  return "workflow";
#endif
}

}  // namespace crackscan::campaign
