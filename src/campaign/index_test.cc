// The campaign index on hand-made member folders: an ok member with ground truth, one without, a
// failed one, a missing one, and the change since a previous run / a previous campaign's index.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

#include "campaign/campaign.h"
#include "campaign/index.h"

namespace crackscan::campaign {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

void writeJson(const fs::path& p, const json& j) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << j.dump();
}

// A finished run: cracks.json with the given max widths, `measured` of `stations` stations
// measured, timings.json with the odometry verdict.
void finishedRun(const fs::path& run, const std::vector<double>& widths, int stations, int measured, bool odometry_ok) {
  json cracks = json::array();
  for (double w : widths) cracks.push_back({{"id", cracks.size()}, {"max_width_mm", w}, {"stations", json::array()}});
  writeJson(run / "cracks.json",
            {{"cracks", cracks}, {"summary", {{"cracks", widths.size()}, {"stations", stations}, {"stations_measured", measured}}}});
  writeJson(run / "timings.json",
            {{"stages", {{{"stage", "odometry"}, {"seconds", 12.0}}, {{"stage", "report"}, {"seconds", 2.0}}}},
             {"odometry_quality", {{"ok", odometry_ok}, {"scans", {{"suspect", odometry_ok ? 0 : 7}, {"lost", 1}}}}}});
  std::ofstream(run / "report.html") << "<html></html>";
}

struct Fixture {
  fs::path dir;
  Campaign c;
};

Fixture makeCampaign(const std::string& name) {
  Fixture f;
  f.dir = fs::temp_directory_path() / ("campaign_index_test_" + name);
  fs::remove_all(f.dir);
  fs::create_directories(f.dir);
  f.c.options.out_dir = f.dir.string();
  f.c.members = {{"pier-1", "/r1.bag", "/c.yaml", "/sim1", "", ""},
                 {"pier-2", "/r2.bag", "/c.yaml", "", "", ""},
                 {"span-3", "/r3.bag", "/c.yaml", "", "", ""},
                 {"abut-4", "/r4.bag", "/c.yaml", "", "", ""}};
  // pier-1: ok, with ground truth (eval.json's share over the reference stations in view).
  finishedRun(f.dir / "members/pier-1/run", {0.35, 1.25, 0.6}, 40, 30, true);
  writeJson(f.dir / "members/pier-1/run/08-report/eval.json", {{"summary", {{"share_measured", 0.875}}}});
  writeJson(f.dir / "members/pier-1/status.json", {{"status", "ok"}, {"wall_s", 300.0}, {"cpu_s", 540.0}});
  // pier-2: ok, no ground truth, odometry flagged.
  finishedRun(f.dir / "members/pier-2/run", {0.4}, 20, 15, false);
  writeJson(f.dir / "members/pier-2/status.json", {{"status", "ok"}, {"wall_s", 120.0}});
  // span-3: failed in the odometry; its folder has an old cracks.json that must not be shown.
  finishedRun(f.dir / "members/span-3/run", {9.0}, 1, 1, true);
  writeJson(f.dir / "members/span-3/status.json",
            {{"status", "failed"}, {"part", "all"}, {"stage", "odometry"}, {"error", "r3.bag: truncated (exit status 1)"}});
  // abut-4: never ran (or was interrupted): no status.
  return f;
}

TEST(Index, RowsOfOkFailedAndMissingMembers) {
  Fixture f = makeCampaign("rows");
  const CampaignIndex idx = buildIndex(f.c, f.dir.string(), nullptr);
  ASSERT_EQ(idx.rows.size(), 4u);
  EXPECT_EQ(idx.ok, 2u);
  EXPECT_EQ(idx.failed, 1u);
  EXPECT_EQ(idx.missing, 1u);

  const MemberRow& a = idx.rows[0];
  EXPECT_EQ(a.status, "ok");
  EXPECT_EQ(a.cracks, 3);
  EXPECT_DOUBLE_EQ(a.max_width_mm, 1.25);
  EXPECT_DOUBLE_EQ(a.share_measured, 0.875);  // eval.json, not 30/40
  EXPECT_EQ(a.share_basis, "reference stations in view");
  EXPECT_EQ(a.odometry, "ok");
  EXPECT_EQ(a.report, "members/pier-1/run/report.html");
  EXPECT_DOUBLE_EQ(a.cpu_s, 540.0);
  EXPECT_FALSE(a.change.known);

  const MemberRow& b = idx.rows[1];
  EXPECT_DOUBLE_EQ(b.share_measured, 0.75);  // 15 of 20 inventory stations
  EXPECT_EQ(b.share_basis, "inventory stations");
  EXPECT_EQ(b.odometry, "flagged");
  EXPECT_EQ(b.odometry_suspect, 7);

  const MemberRow& c = idx.rows[2];
  EXPECT_EQ(c.status, "failed");
  EXPECT_EQ(c.failed_stage, "odometry");
  EXPECT_NE(c.error.find("truncated"), std::string::npos);
  EXPECT_EQ(c.cracks, -1);  // the stale inventory of an earlier attempt is not reported
  EXPECT_TRUE(c.report.empty());

  EXPECT_EQ(idx.rows[3].status, "missing");

  const json j = indexJson(idx);
  EXPECT_EQ(j["counts"]["failed"], 1);
  EXPECT_EQ(j["members"][2]["failure"]["stage"], "odometry");
  EXPECT_TRUE(j["members"][2]["cracks"].is_null());
  EXPECT_EQ(j["members"][0]["max_width_mm"], 1.25);
  EXPECT_EQ(j["members"][3]["status"], "missing");

  const std::string html = indexHtml(idx);
  EXPECT_NE(html.find("failed in stage odometry: r3.bag: truncated (exit status 1)"), std::string::npos);
  EXPECT_NE(html.find("href=\"members/pier-1/run/report.html\""), std::string::npos);
  EXPECT_NE(html.find("2 ok</span>, <span class=\"failed\">1 failed</span>, <span class=\"missing\">1 missing"),
            std::string::npos);
  EXPECT_EQ(html.find("http"), std::string::npos);  // no external reference
}

TEST(Index, ChangeSincePreviousRunAndPreviousCampaignIndex) {
  Fixture f = makeCampaign("change");
  // pier-1 has a previous run folder: 2 cracks, largest 1.0 mm.
  const fs::path prev_run = f.dir / "old/pier-1/run";
  finishedRun(prev_run, {0.3, 1.0}, 30, 20, true);
  f.c.members[0].previous = prev_run.string();
  // pier-2 has none, but the previous campaign's index lists it (its run folders were deleted).
  const json previous_index = {{"dir", "/campaigns/2025"},
                               {"members",
                                {{{"member", "pier-2"}, {"status", "ok"}, {"cracks", 3}, {"max_width_mm", 0.55}},
                                 {{"member", "span-3"}, {"status", "failed"}, {"cracks", nullptr}}}}};
  const CampaignIndex idx = buildIndex(f.c, f.dir.string(), previous_index);
  const MemberChange& a = idx.rows[0].change;
  ASSERT_TRUE(a.known);
  EXPECT_EQ(a.source, "previous run");
  EXPECT_EQ(a.delta_cracks, 1);
  EXPECT_NEAR(a.delta_max_width_mm, 0.25, 1e-12);
  const MemberChange& b = idx.rows[1].change;
  ASSERT_TRUE(b.known);
  EXPECT_EQ(b.source, "previous index");
  EXPECT_EQ(b.delta_cracks, -2);
  EXPECT_NEAR(b.delta_max_width_mm, 0.4 - 0.55, 1e-12);
  EXPECT_FALSE(idx.rows[2].change.known);  // failed now: no change
  const std::string html = indexHtml(idx);
  EXPECT_NE(html.find("+1 cracks</span>, largest <span class=\"up\">+0.25 mm"), std::string::npos);
  EXPECT_NE(html.find("-2 cracks"), std::string::npos);
  // `crackscan compare` output, when there is one, is linked and its summary kept.
  writeJson(f.dir / "members/pier-1/compare/changes.json",
            {{"summary", {{"significant_growth", 1}, {"grown", 1}, {"unchanged", 2}, {"registration_quality", "good"}}}});
  std::ofstream(f.dir / "members/pier-1/compare/compare.html") << "<html></html>";
  const CampaignIndex with_compare = buildIndex(f.c, f.dir.string(), previous_index);
  const MemberChange& ac = with_compare.rows[0].change;
  EXPECT_EQ(ac.source, "compare + previous run");
  EXPECT_EQ(ac.compare_summary["significant_growth"], 1);
  EXPECT_EQ(ac.compare_html, "members/pier-1/compare/compare.html");
  EXPECT_EQ(ac.delta_cracks, 1);
  EXPECT_NE(indexHtml(with_compare).find("1 grown, 2 unchanged; registration good"), std::string::npos);
  // A compare job that failed is named in the row.
  writeJson(f.dir / "members/pier-2/parts/compare.json", {{"status", "failed"}, {"error", "registration diverged"}});
  const CampaignIndex with_failed = buildIndex(f.c, f.dir.string(), previous_index);
  EXPECT_EQ(with_failed.rows[1].change.compare_error, "registration diverged");
  EXPECT_NE(indexHtml(with_failed).find("compare failed: registration diverged"), std::string::npos);
}

TEST(Index, WriteIndexFromCampaignYamlIsAtomicAndComplete) {
  Fixture f = makeCampaign("write");
  f.c.options.exe = "/bin/true";
  std::ofstream(f.dir / "campaign.yaml") << campaignYaml(f.c);
  const CampaignIndex idx = writeIndex(f.dir.string());
  EXPECT_EQ(idx.rows.size(), 4u);
  std::ifstream in(f.dir / "index.json");
  const json j = json::parse(in);
  EXPECT_EQ(j["members"].size(), 4u);
  EXPECT_EQ(j["format"], "crackscan-campaign-index-1");
  EXPECT_TRUE(fs::exists(f.dir / "index.html"));
  for (const auto& e : fs::directory_iterator(f.dir)) EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos);
}

}  // namespace
}  // namespace crackscan::campaign
