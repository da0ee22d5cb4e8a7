// The campaign's members, config, snakemake command line and member jobs (docs/campaign.md). The
// member jobs run a fake crackscan (a shell script that writes what `crackscan run` writes) so the
// status files and failure attribution are tested through the real child-process path.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "campaign/campaign.h"
#include "campaign/member_job.h"
#include "campaign/members.h"

namespace crackscan::campaign {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

fs::path freshDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("campaign_test_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

json readJson(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

bool has(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

TEST(Members, CsvColumnsInAnyOrderRelativePathsQuotesAndComments) {
  const fs::path d = freshDir("csv");
  std::ofstream(d / "r.csv") << "# pier campaign\n"
                                "calibration,member,recording,previous\n"
                                "\n"
                                "cal.yaml,pier-1,rec/p1.bag,\n"
                                "/abs/cal.yaml,span_2,\"/data/a, b.bag\",/old/run\n";
  const auto m = readMembersCsv((d / "r.csv").string());
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].id, "pier-1");
  EXPECT_EQ(m[0].recording, (d / "rec/p1.bag").string());
  EXPECT_EQ(m[0].calibration, (d / "cal.yaml").string());
  EXPECT_TRUE(m[0].previous.empty());
  EXPECT_EQ(m[1].recording, "/data/a, b.bag");
  EXPECT_EQ(m[1].previous, "/old/run");
  // The CSV writer's text reads back to the same members.
  std::ofstream(d / "back.csv") << membersCsv(m);
  const auto back = readMembersCsv((d / "back.csv").string());
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].recording, m[1].recording);
  EXPECT_EQ(back[0].calibration, m[0].calibration);
}

TEST(Members, BadCsvNamesFileLineAndField) {
  const fs::path d = freshDir("csv_bad");
  auto error = [&](const std::string& text) {
    std::ofstream(d / "r.csv") << text;
    try {
      readMembersCsv((d / "r.csv").string());
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error("member,recording\na,b\n").find("no column 'calibration'"), std::string::npos);
  EXPECT_NE(error("member,recording,calibration\na,b,c\na,d,e\n").find("r.csv:3: member ID 'a' appears twice"),
            std::string::npos);
  EXPECT_NE(error("member,recording,calibration\na/b,x,y\n").find("member ID 'a/b' is not valid"), std::string::npos);
  EXPECT_NE(error("member,recording,calibration\na,x\n").find("r.csv:2: 2 fields"), std::string::npos);
  EXPECT_NE(error("member,recording,calibration\na,,y\n").find("empty 'recording'"), std::string::npos);
  EXPECT_NE(error("member,recording,calibraton\n").find("unknown column 'calibraton'"), std::string::npos);
  EXPECT_NE(error("member,recording,calibration\n").find("no member"), std::string::npos);
}

TEST(Members, FolderOfSimulationsIsItsOwnGroundTruth) {
  const fs::path d = freshDir("folder");
  fs::create_directories(d / "b-sim");
  std::ofstream(d / "b-sim" / "recording.bag") << "x";
  std::ofstream(d / "b-sim" / "calibration.yaml") << "x";
  std::ofstream(d / "b-sim" / "gt_body.tum") << "x";
  fs::create_directories(d / "a-real");
  std::ofstream(d / "a-real" / "pier.bag") << "x";
  std::ofstream(d / "a-real" / "calibration.yaml") << "x";
  fs::create_directories(d / "not-a-member");
  const auto m = membersFromFolder(d.string());
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].id, "a-real");
  EXPECT_EQ(m[0].recording, (d / "a-real" / "pier.bag").string());
  EXPECT_TRUE(m[0].gt.empty());
  EXPECT_EQ(m[1].gt, (d / "b-sim").string());
  EXPECT_THROW(membersFromFolder((d / "not-a-member").string()), std::runtime_error);
}

Campaign testCampaign(const fs::path& dir, const std::string& exe) {
  Campaign c;
  c.options.out_dir = dir.string();
  c.options.exe = exe;
  c.options.workflow_dir = std::string(CRACKSCAN_TEST_SOURCE_DIR) + "/workflow";
  c.options.pipeline_config = "/cfg/reduced.yaml";
  c.options.threads = 1;
  c.members = {{"good", "/rec/good.bag", "/cal.yaml", "/sim/good", "", ""},
               {"broken", "/rec/broken.bag", "/cal.yaml", "", "/old/broken/run", "/cfg/own.yaml"}};
  return c;
}

TEST(Campaign, YamlRoundTripAndOptionChecks) {
  const fs::path d = freshDir("yaml");
  Campaign c = testCampaign(d, "/bin/crackscan");
  c.options.split_stages = true;
  std::ofstream(d / "campaign.yaml") << campaignYaml(c);
  const Campaign back = readCampaign(d.string());
  ASSERT_EQ(back.members.size(), 2u);
  EXPECT_EQ(back.members[1].previous, "/old/broken/run");
  EXPECT_EQ(back.members[1].config, "/cfg/own.yaml");
  EXPECT_EQ(back.options.threads, 1);
  EXPECT_TRUE(back.options.split_stages);
  EXPECT_EQ(back.member("good").gt, "/sim/good");
  EXPECT_THROW(back.member("nobody"), std::runtime_error);
  EXPECT_NO_THROW(c.options.check());
  CampaignOptions bad = c.options;
  bad.jobs = -1;
  EXPECT_THROW(bad.check(), std::invalid_argument);
  bad = c.options;
  bad.workflow_dir = d.string();  // no Snakefile there
  EXPECT_THROW(bad.check(), std::invalid_argument);
  bad = c.options;
  bad.profile = "pbs";
  EXPECT_THROW(bad.check(), std::invalid_argument);
}

TEST(Campaign, CompareFlagsFromItsHelpAndThroughTheYaml) {
  EXPECT_EQ(compareRunFlags("Options:\n  --a TEXT REQUIRED  earlier run\n  --b TEXT REQUIRED  later run\n  --out TEXT\n"),
            (std::pair<std::string, std::string>{"--a", "--b"}));
  EXPECT_EQ(compareRunFlags("  --before DIR\n  --after DIR\n  --a-thing X\n"),
            (std::pair<std::string, std::string>{"--before", "--after"}));
  // "--a-thing" and "--bx" are not "--a" / "--b".
  EXPECT_EQ(compareRunFlags("  --a-thing X\n  --bx Y\n").first, "");
  const fs::path d = freshDir("flags");
  Campaign c = testCampaign(d, "/bin/crackscan");
  c.options.compare = true;
  c.options.compare_before_flag = "--a";
  c.options.compare_after_flag = "--b";
  c.options.member_exe = "/opt/wrap.sh";
  std::ofstream(d / "campaign.yaml") << campaignYaml(c);
  const Campaign back = readCampaign(d.string());
  EXPECT_EQ(back.options.member_exe, "/opt/wrap.sh");
  const auto a = memberPartArgs(back, back.members[1], "compare");
  const auto at = [&](const std::string& s) { return std::find(a.begin(), a.end(), s) - a.begin(); };
  EXPECT_EQ(at("--a") + 1, at("/old/broken/run"));
  EXPECT_EQ(at("--b") + 1, at((d / "members/broken/run").string()));
}

TEST(Campaign, SnakemakeCommandLineLocalAndSlurm) {
  CampaignOptions o = testCampaign("/tmp/c", "/bin/crackscan").options;
  o.jobs = 3;
  o.threads = 2;
  auto a = snakemakeArgs(o, {"members/x/status.json"});
  // Local: jobs x threads cores, so 3 members run at once.
  auto it = std::find(a.begin(), a.end(), "--cores");
  ASSERT_NE(it, a.end());
  EXPECT_EQ(*(it + 1), "6");
  EXPECT_TRUE(has(a, "--keep-going"));
  EXPECT_TRUE(has(a, "--rerun-incomplete"));
  it = std::find(a.begin(), a.end(), "--forcerun");
  ASSERT_NE(it, a.end());
  EXPECT_EQ(*(it + 1), "members/x/status.json");
  EXPECT_EQ(a[1], o.workflow_dir + "/Snakefile");
  o.profile = "slurm";
  a = snakemakeArgs(o, {});
  it = std::find(a.begin(), a.end(), "--profile");
  ASSERT_NE(it, a.end());
  EXPECT_EQ(*(it + 1), o.workflow_dir + "/profiles/slurm");
  EXPECT_FALSE(has(a, "--cores"));
  EXPECT_FALSE(has(a, "--forcerun"));
  it = std::find(a.begin(), a.end(), "--jobs");
  ASSERT_NE(it, a.end());
  EXPECT_EQ(*(it + 1), "3");
  o.jobs = 0;  // the profile's own jobs
  EXPECT_FALSE(has(snakemakeArgs(o, {}), "--jobs"));
  o.profile.clear();
  a = snakemakeArgs(o, {});
  EXPECT_EQ(*(std::find(a.begin(), a.end(), "--cores") + 1), "2");  // one member at a time
}

TEST(Campaign, MemberPartsAndTheirRunArguments) {
  Campaign c = testCampaign("/tmp/c", "/bin/crackscan");
  EXPECT_EQ(memberParts(c.options), std::vector<std::string>{"all"});
  auto a = memberPartArgs(c, c.members[0], "all");
  EXPECT_TRUE(has(a, "--recording") && has(a, "/rec/good.bag") && has(a, "--gt") && has(a, "/sim/good"));
  EXPECT_TRUE(has(a, "/cfg/reduced.yaml"));  // the campaign's config
  EXPECT_TRUE(has(a, "/tmp/c/members/good/run"));
  a = memberPartArgs(c, c.members[1], "all");
  EXPECT_TRUE(has(a, "/cfg/own.yaml") && !has(a, "/cfg/reduced.yaml"));  // the member's own wins
  c.options.split_stages = true;
  c.options.compare = true;
  EXPECT_EQ(memberParts(c.options), (std::vector<std::string>{"geometry", "masks", "measure", "compare"}));
  a = memberPartArgs(c, c.members[0], "masks");
  EXPECT_FALSE(has(a, "--recording"));  // segmentation and refinement do not read it
  EXPECT_TRUE(has(a, "segmentation") && has(a, "refinement"));
  a = memberPartArgs(c, c.members[1], "compare");
  EXPECT_EQ(a[2], "compare");
  EXPECT_TRUE(has(a, "/old/broken/run"));
  EXPECT_THROW(memberPartArgs(c, c.members[0], "everything"), std::invalid_argument);
  EXPECT_EQ(memberFiles("good").partStatus("geometry"), "members/good/parts/geometry.json");
  EXPECT_EQ(memberFiles("good").partStatus("measure"), "members/good/status.json");
}

TEST(Campaign, PreviousRunsFromAnEarlierCampaign) {
  const fs::path prev = freshDir("prev");
  fs::create_directories(prev / "members/a/run");
  std::ofstream(prev / "members/a/run/cracks.json") << "{}";
  fs::create_directories(prev / "members/b/run");  // b failed there: no cracks.json
  std::vector<CampaignMember> m = {{"a", "", "", "", "", ""}, {"b", "", "", "", "", ""}, {"c", "", "", "", "/mine", ""}};
  resolvePrevious(m, prev.string());
  EXPECT_EQ(m[0].previous, (prev / "members/a/run").string());
  EXPECT_TRUE(m[1].previous.empty());
  EXPECT_EQ(m[2].previous, "/mine");  // an explicit previous run is kept
}

// A fake crackscan: `run --out DIR` writes timings.json with the stages up to $FAKE_STOP (then
// fails with an [error] line) or all of them and report.html.
fs::path fakeCrackscan(const fs::path& dir) {
  const fs::path exe = dir / "fake-crackscan";
  std::ofstream(exe) << R"SH(#!/bin/sh
out=""; rec=""
while [ $# -gt 0 ]; do
  case "$1" in --out) out="$2"; shift;; --recording) rec="$2"; shift;; esac; shift
done
echo "[info] [1/8] odometry"
if [ ! -f "$rec" ]; then echo "[error] $rec: cannot open the recording"; exit 1; fi
if grep -q truncated "$rec"; then
  echo '{"stages":[{"stage":"odometry","seconds":1.5}]}' > "$out/timings.json"
  echo "[error] $rec: bag ends inside a chunk (truncated?)"; exit 1
fi
echo '{"stages":[{"stage":"odometry","seconds":1.5},{"stage":"report","seconds":0.5}]}' > "$out/timings.json"
echo "<html></html>" > "$out/report.html"
)SH";
  fs::permissions(exe, fs::perms::owner_all);
  return exe;
}

TEST(MemberJob, OkAndFailedMembersWriteStatusWithStageAndError) {
  const fs::path d = freshDir("job");
  Campaign c = testCampaign(d, fakeCrackscan(d).string());
  std::ofstream(d / "good.bag") << "fine";
  std::ofstream(d / "broken.bag") << "truncated";
  c.members[0].recording = (d / "good.bag").string();
  c.members[1].recording = (d / "broken.bag").string();
  c.members.push_back({"absent", (d / "absent.bag").string(), "/cal.yaml", "", "", ""});
  std::ofstream(d / "campaign.yaml") << campaignYaml(c);

  const auto good = runMemberJob(d.string(), "good", "all");
  EXPECT_EQ(good.exit_code, 0);
  const json s = readJson(d / "members/good/status.json");
  EXPECT_EQ(s["status"], "ok");
  EXPECT_EQ(s["stages"].size(), 2u);
  EXPECT_GT(s["wall_s"].get<double>(), 0.0);

  const auto broken = runMemberJob(d.string(), "broken", "all");
  EXPECT_EQ(broken.exit_code, 0);  // a failed member is a finished job
  const json b = readJson(d / "members/broken/status.json");
  EXPECT_EQ(b["status"], "failed");
  EXPECT_EQ(b["stage"], "cleaning");  // odometry recorded, the next stage did not finish
  EXPECT_NE(b["error"].get<std::string>().find("truncated"), std::string::npos);
  EXPECT_NE(b["error"].get<std::string>().find("exit status 1"), std::string::npos);

  runMemberJob(d.string(), "absent", "all");
  const json a = readJson(d / "members/absent/status.json");
  EXPECT_EQ(a["status"], "failed");
  EXPECT_EQ(a["stage"], "odometry");
  EXPECT_NE(a["error"].get<std::string>().find("absent.bag: cannot open"), std::string::npos);

  // The re-run redoes exactly the failed members.
  Campaign back = readCampaign(d.string());
  EXPECT_EQ(failedTargets(back), (std::vector<std::string>{"members/broken/status.json", "members/absent/status.json"}));
  // A repaired recording: the next attempt succeeds, and the old failure is gone.
  std::ofstream(d / "broken.bag") << "fine now";
  runMemberJob(d.string(), "broken", "all");
  EXPECT_EQ(readJson(d / "members/broken/status.json")["status"], "ok");
  EXPECT_EQ(failedTargets(back), (std::vector<std::string>{"members/absent/status.json"}));
}

TEST(MemberJob, SplitStagesCarryAnEarlierFailure) {
  const fs::path d = freshDir("split");
  Campaign c = testCampaign(d, "/bin/false");
  c.options.split_stages = true;
  std::ofstream(d / "campaign.yaml") << campaignYaml(c);
  runMemberJob(d.string(), "good", "geometry");
  EXPECT_EQ(readJson(d / "members/good/parts/geometry.json")["status"], "failed");
  runMemberJob(d.string(), "good", "masks");
  runMemberJob(d.string(), "good", "measure");
  const json s = readJson(d / "members/good/status.json");
  EXPECT_EQ(s["status"], "failed");
  EXPECT_EQ(s["failed_part"], "geometry");
  EXPECT_EQ(s["part"], "measure");
  // Forcing the first failed part makes the engine redo the later ones too.
  EXPECT_EQ(failedTargets(readCampaign(d.string())).front(), "members/good/parts/geometry.json");
  EXPECT_THROW(runMemberJob(d.string(), "good", "all"), std::invalid_argument);  // not a part of a split campaign
  EXPECT_THROW(runMemberJob(d.string(), "nobody", "geometry"), std::runtime_error);
}

}  // namespace
}  // namespace crackscan::campaign
