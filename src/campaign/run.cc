#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

#include "campaign/campaign.h"
#include "campaign/process.h"
#include "core/atomic_file.h"

namespace crackscan::campaign {

namespace fs = std::filesystem;

std::pair<std::string, std::string> compareRunFlags(const std::string& help) {
  // An option appears in CLI11's help as "  --name" followed by a space, comma or the line's end.
  auto lists = [&](const std::string& flag) {
    for (std::size_t p = help.find(flag); p != std::string::npos; p = help.find(flag, p + 1)) {
      const char before = p ? help[p - 1] : ' ', after = p + flag.size() < help.size() ? help[p + flag.size()] : '\n';
      if ((before == ' ' || before == ',') && (after == ' ' || after == ',' || after == '\n' || after == '='))
        return true;
    }
    return false;
  };
  for (const auto& [a, b] : std::vector<std::pair<std::string, std::string>>{
           {"--before", "--after"}, {"--earlier", "--later"}, {"--a", "--b"}, {"--run-a", "--run-b"}, {"--old", "--new"}})
    if (lists(a) && lists(b)) return {a, b};
  return {"", ""};
}

bool detectCompareCommand(const std::string& exe, CampaignOptions& o) {
  const fs::path help = fs::temp_directory_path() / ("crackscan-compare-help-" + std::to_string(getpid()) + ".txt");
  ChildSpec spec;
  spec.exe = exe;
  spec.args = {"compare", "--help"};
  spec.log = help.string();
  const bool ran = runChild(spec).ok;
  std::ifstream in(help);
  std::stringstream text;
  text << in.rdbuf();
  std::error_code ec;
  fs::remove(help, ec);
  if (!ran) return false;
  const auto [before, after] = compareRunFlags(text.str());
  if (before.empty()) return false;
  o.compare_before_flag = before;
  o.compare_after_flag = after;
  return true;
}

CampaignRun runCampaign(std::vector<CampaignMember> members, const CampaignOptions& options,
                        const std::string& snakemake_exe) {
  options.check();
  CampaignOptions o = options;
  o.out_dir = fs::absolute(o.out_dir).lexically_normal().string();
  o.workflow_dir = fs::absolute(o.workflow_dir).lexically_normal().string();
  if (!o.previous_campaign.empty()) o.previous_campaign = fs::absolute(o.previous_campaign).lexically_normal().string();
  if (o.member_exe.find('/') != std::string::npos) o.member_exe = fs::absolute(o.member_exe).lexically_normal().string();
  if (!o.pipeline_config.empty()) o.pipeline_config = fs::absolute(o.pipeline_config).lexically_normal().string();
  resolvePrevious(members, o.previous_campaign);
  ensureDirectory(o.out_dir);
  Campaign c{o, members};
  writeFileAtomically((fs::path(o.out_dir) / "campaign.yaml").string(), campaignYaml(c));
  CampaignRun r;
  r.forced = failedTargets(c);
  ChildSpec spec;
  spec.exe = snakemake_exe;
  spec.args = snakemakeArgs(o, r.forced);
  spec.cwd = o.out_dir;
  const ChildOutcome out = runChild(spec);
  if (!out.started && out.what.rfind("cannot start", 0) == 0)
    throw std::runtime_error(out.what + " (Snakemake runs the campaign: apt-get install snakemake)");
  r.snakemake_exit = out.exit_code;
  r.interrupted_by = out.interrupted_by;
  r.snakemake_what = out.what;
  r.wall_s = out.wall_s;
  return r;
}

}  // namespace crackscan::campaign
