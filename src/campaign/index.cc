#include "campaign/index.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/json_file.h"
#include "core/atomic_file.h"
#include "pipeline/report.h"

namespace crackscan::campaign {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

json readJsonOr(const fs::path& p, json fallback = nullptr) { return readJsonFileOr(p.string(), std::move(fallback)); }

json num(double v) { return std::isfinite(v) ? json(v) : json(); }
double numOr(const json& j, const char* key, double fallback = kNaN) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

struct Inventory {
  bool ok = false;
  long cracks = 0, stations = 0, stations_measured = 0;
  double max_width_mm = kNaN;
};

// cracks.json (measure::writeInventoryJson): summary counts and the largest crack width.
Inventory readInventory(const fs::path& cracks_json) {
  Inventory inv;
  const json j = readJsonOr(cracks_json);
  if (!j.is_object() || !j.contains("cracks") || !j["cracks"].is_array()) return inv;
  inv.ok = true;
  inv.cracks = static_cast<long>(j["cracks"].size());
  const json s = j.value("summary", json::object());
  inv.stations = static_cast<long>(numOr(s, "stations", 0));
  inv.stations_measured = static_cast<long>(numOr(s, "stations_measured", 0));
  for (const auto& c : j["cracks"]) {
    const double w = numOr(c, "max_width_mm");
    if (std::isfinite(w) && !(w <= inv.max_width_mm)) inv.max_width_mm = w;
  }
  return inv;
}

// The previous campaign's row of this member, when it finished there.
const json* previousRow(const json& previous_index, const std::string& id) {
  if (!previous_index.is_object() || !previous_index.contains("members")) return nullptr;
  for (const auto& r : previous_index["members"])
    if (r.value("member", "") == id && r.value("status", "") == "ok") return &r;
  return nullptr;
}

MemberChange change(const CampaignMember& m, const fs::path& dir, const MemberRow& row, const json& previous_index) {
  MemberChange ch;
  if (row.status != "ok") return ch;
  if (!m.previous.empty()) {
    const Inventory before = readInventory(fs::path(m.previous) / "cracks.json");
    if (before.ok) {
      ch.known = true;
      ch.source = "previous run";
      ch.previous = m.previous;
      ch.cracks_before = before.cracks;
      ch.max_width_before_mm = before.max_width_mm;
    }
  }
  if (!ch.known) {
    if (const json* r = previousRow(previous_index, m.id); r && (*r)["cracks"].is_number()) {
      ch.known = true;
      ch.source = "previous index";
      ch.previous = previous_index.value("dir", std::string()) + "/index.json";
      ch.cracks_before = (*r)["cracks"].get<long>();
      ch.max_width_before_mm = numOr(*r, "max_width_mm");
    }
  }
  // `crackscan compare` (when the campaign ran it) gives the crack-by-crack change.
  const MemberFiles f = memberFiles(m.id);
  const json changes = readJsonOr(dir / f.compare_dir / "changes.json");
  if (changes.is_object()) {
    ch.source = ch.known ? "compare + " + ch.source : "compare";
    ch.known = true;
    if (changes.contains("summary")) ch.compare_summary = changes["summary"];
    if (fs::exists(dir / f.compare_dir / "compare.html")) ch.compare_html = f.compare_dir + "/compare.html";
  }
  const json cs = readJsonOr(dir / f.partStatus("compare"));
  if (cs.is_object() && cs.value("status", "") == "failed") ch.compare_error = cs.value("error", std::string("failed"));
  if (ch.known && ch.source != "compare") {
    ch.delta_cracks = row.cracks - ch.cracks_before;
    ch.delta_max_width_mm = row.max_width_mm - ch.max_width_before_mm;
  }
  return ch;
}

std::string fmtNum(double v, const char* f) { return std::isfinite(v) ? fmt::format(f, v) : "-"; }

std::string nowIso() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", std::gmtime(&t));
  return buf;
}

}  // namespace

MemberRow memberRow(const CampaignMember& m, const std::string& dir_s, const json& previous_index) {
  const fs::path dir(dir_s);
  const MemberFiles f = memberFiles(m.id);
  MemberRow r;
  r.id = m.id;
  r.log = f.log;
  const json st = readJsonOr(dir / f.status);
  if (st.is_object() && (st.value("status", "") == "ok" || st.value("status", "") == "failed")) {
    r.status = st["status"].get<std::string>();
    r.wall_s = numOr(st, "wall_s");
    r.cpu_s = numOr(st, "cpu_s");
    r.max_rss_mb = numOr(st, "max_rss_mb");
    if (r.status == "failed") {
      r.failed_part = st.value("failed_part", st.value("part", std::string()));
      r.failed_stage = st.value("stage", std::string("unknown"));
      r.error = st.value("error", std::string());
    }
  }
  const fs::path run = dir / f.run;
  const json timings = readJsonOr(run / "timings.json");
  if (timings.is_object()) {
    for (const auto& s : timings.value("stages", json::array()))
      if (s.contains("stage") && s["seconds"].is_number())
        r.stage_seconds.emplace_back(s["stage"].get<std::string>(), s["seconds"].get<double>());
    if (timings.contains("odometry_quality")) {
      const json& q = timings["odometry_quality"];
      r.odometry = q.value("ok", true) ? "ok" : "flagged";
      const json scans = q.value("scans", json::object());
      r.odometry_suspect = static_cast<long>(numOr(scans, "suspect", 0));
      r.odometry_lost = static_cast<long>(numOr(scans, "lost", 0));
    }
  }
  if (r.status == "ok") {
    const Inventory inv = readInventory(run / "cracks.json");
    if (inv.ok) {
      r.cracks = inv.cracks;
      r.max_width_mm = inv.max_width_mm;
      r.stations = inv.stations;
      r.stations_measured = inv.stations_measured;
    }
    const json ev = readJsonOr(run / "08-report" / "eval.json");
    const double gt_share = ev.is_object() ? numOr(ev.value("summary", json::object()), "share_measured") : kNaN;
    if (std::isfinite(gt_share)) {
      r.share_measured = gt_share;
      r.share_basis = "reference stations in view";
    } else if (r.stations > 0) {
      r.share_measured = static_cast<double>(r.stations_measured) / static_cast<double>(r.stations);
      r.share_basis = "inventory stations";
    }
    if (fs::exists(run / "report.html")) r.report = f.run + "/report.html";
  }
  r.change = change(m, dir, r, previous_index);
  return r;
}

CampaignIndex buildIndex(const Campaign& c, const std::string& dir, const json& previous_index) {
  CampaignIndex idx;
  idx.dir = dir;
  for (const auto& m : c.members) {
    idx.rows.push_back(memberRow(m, dir, previous_index));
    const std::string& s = idx.rows.back().status;
    (s == "ok" ? idx.ok : s == "failed" ? idx.failed : idx.missing)++;
  }
  return idx;
}

json indexJson(const CampaignIndex& idx) {
  json rows = json::array();
  for (const auto& r : idx.rows) {
    json j = {{"member", r.id}, {"status", r.status}, {"log", r.log}};
    if (r.status == "failed") j["failure"] = {{"part", r.failed_part}, {"stage", r.failed_stage}, {"error", r.error}};
    j["cracks"] = r.cracks >= 0 ? json(r.cracks) : json();
    j["max_width_mm"] = num(r.max_width_mm);
    j["stations"] = r.stations >= 0 ? json(r.stations) : json();
    j["stations_measured"] = r.stations_measured >= 0 ? json(r.stations_measured) : json();
    j["share_measured"] = num(r.share_measured);
    j["share_basis"] = r.share_basis;
    j["odometry"] = {{"flag", r.odometry}, {"suspect_scans", r.odometry_suspect}, {"lost_scans", r.odometry_lost}};
    j["report"] = r.report.empty() ? json() : json(r.report);
    j["wall_s"] = num(r.wall_s);
    j["cpu_s"] = num(r.cpu_s);
    j["max_rss_mb"] = num(r.max_rss_mb);
    json st = json::object();
    for (const auto& [s, sec] : r.stage_seconds) st[s] = sec;
    j["stage_seconds"] = st;
    const MemberChange& ch = r.change;
    json c = {{"known", ch.known}};
    if (ch.known) {
      c["source"] = ch.source;
      c["previous"] = ch.previous;
      if (ch.source != "compare") {
        c["cracks_before"] = ch.cracks_before;
        c["max_width_before_mm"] = num(ch.max_width_before_mm);
        c["delta_cracks"] = ch.delta_cracks;
        c["delta_max_width_mm"] = num(ch.delta_max_width_mm);
      }
      if (!ch.compare_html.empty()) c["compare_html"] = ch.compare_html;
      if (!ch.compare_summary.is_null()) c["compare_summary"] = ch.compare_summary;
    }
    if (!ch.compare_error.empty()) c["compare_error"] = ch.compare_error;
    j["change"] = c;
    rows.push_back(j);
  }
  return {{"format", "crackscan-campaign-index-1"},
          {"dir", fs::absolute(idx.dir).lexically_normal().string()},
          {"units", {{"max_width_mm", "mm"}, {"wall_s", "s"}, {"cpu_s", "s"}, {"max_rss_mb", "MiB"}}},
          {"counts", {{"members", idx.rows.size()}, {"ok", idx.ok}, {"failed", idx.failed}, {"missing", idx.missing}}},
          {"previous_index", idx.previous_index},
          {"members", rows}};
}

std::string indexHtml(const CampaignIndex& idx) {
  using pipeline::htmlEscape;
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>Campaign index</title>\n<style>\n"
       "body{font-family:system-ui,-apple-system,\"Segoe UI\",Roboto,sans-serif;margin:0;color:#222;background:#f6f6f4}\n"
       "main{max-width:1180px;margin:0 auto;padding:16px 24px 48px}h1{font-size:1.6em;margin:.4em 0 .1em}\n"
       "table{border-collapse:collapse;margin:.6em 0 1em;font-size:.9em;background:#fff}\n"
       "th,td{border:1px solid #ccc;padding:4px 8px;text-align:right}th{background:#eee}td.l,th.l{text-align:left}\n"
       "td.id{white-space:nowrap}\n"
       ".ok{color:#176b2c;font-weight:600}.failed{color:#b00;font-weight:600}.missing{color:#777;font-weight:600}\n"
       ".flagged{color:#a04000;font-weight:600}.muted{color:#777}.err{color:#b00;text-align:left;max-width:520px}\n"
       ".up{color:#b00}.down{color:#176b2c}\n</style>\n</head>\n<body>\n<main>\n";
  h << "<h1>Campaign index</h1>\n<p class=\"muted\">" << htmlEscape(fs::absolute(idx.dir).lexically_normal().string())
    << " &middot; " << htmlEscape(nowIso()) << "</p>\n";
  h << "<p>" << idx.rows.size() << " members: <span class=\"ok\">" << idx.ok << " ok</span>, <span class=\"failed\">"
    << idx.failed << " failed</span>, <span class=\"missing\">" << idx.missing << " missing</span>"
    << (idx.missing ? " (not run yet or interrupted: run the campaign again)" : "") << "</p>\n";
  h << "<table>\n<tr><th class=\"l\">member</th><th class=\"l\">status</th><th>cracks</th><th>largest width (mm)</th>"
       "<th>stations measured</th><th class=\"l\">odometry</th><th class=\"l\">change since previous</th>"
       "<th>run time (min)</th><th class=\"l\">report</th></tr>\n";
  for (const auto& r : idx.rows) {
    h << "<tr><td class=\"l id\">" << htmlEscape(r.id) << "</td><td class=\"l " << r.status << "\">" << r.status << "</td>";
    if (r.status != "ok") {
      std::string what = r.status == "failed"
                             ? "failed in stage " + r.failed_stage + (r.failed_part.empty() || r.failed_part == "all"
                                                                          ? std::string()
                                                                          : " (part " + r.failed_part + ")") +
                                   ": " + r.error
                             : "no result yet";
      h << "<td colspan=\"5\" class=\"err\">" << htmlEscape(what) << "</td><td>" << fmtNum(r.wall_s / 60, "{:.1f}")
        << "</td><td class=\"l\"><a href=\"" << htmlEscape(r.log) << "\">log</a></td></tr>\n";
      continue;
    }
    h << "<td>" << (r.cracks >= 0 ? std::to_string(r.cracks) : "-") << "</td><td>" << fmtNum(r.max_width_mm, "{:.2f}")
      << "</td><td title=\"" << htmlEscape(r.share_basis) << "\">" << fmtNum(100 * r.share_measured, "{:.0f} %")
      << (r.share_basis == "inventory stations" ? "" : " <span class=\"muted\">(in view)</span>") << "</td>";
    h << "<td class=\"l" << (r.odometry == "flagged" ? " flagged" : "") << "\">" << r.odometry;
    if (r.odometry == "flagged") h << " (" << r.odometry_suspect << " suspect, " << r.odometry_lost << " lost scans)";
    h << "</td><td class=\"l\">";
    const MemberChange& ch = r.change;
    if (!ch.compare_error.empty()) h << "<span class=\"failed\">compare failed: " << htmlEscape(ch.compare_error) << "</span> ";
    if (!ch.known) {
      if (ch.compare_error.empty()) h << "<span class=\"muted\">no previous run</span>";
    } else {
      if (ch.source != "compare") {
        const auto cls = [](double d) { return d > 0 ? "up" : d < 0 ? "down" : "muted"; };
        h << "<span class=\"" << cls(static_cast<double>(ch.delta_cracks)) << "\">" << fmt::format("{:+d}", ch.delta_cracks)
          << " cracks</span>, largest <span class=\"" << cls(ch.delta_max_width_mm) << "\">"
          << fmtNum(ch.delta_max_width_mm, "{:+.2f}") << " mm</span> <span class=\"muted\">(" << htmlEscape(ch.source)
          << ")</span>";
      }
      if (ch.compare_summary.is_object()) {
        // crackscan compare's verdicts (docs/monitoring.md): the counts that are not zero.
        std::string v;
        for (const char* k : {"grown", "new", "vanished", "unchanged"})
          if (ch.compare_summary.contains(k) && ch.compare_summary[k].is_number() && ch.compare_summary[k].get<double>() > 0)
            v += (v.empty() ? "" : ", ") + fmt::format("{} {}", ch.compare_summary[k].get<long>(), k);
        if (ch.compare_summary.contains("registration_quality") && ch.compare_summary["registration_quality"].is_string())
          v += (v.empty() ? "" : "; ") + std::string("registration ") +
               ch.compare_summary["registration_quality"].get<std::string>();
        if (!v.empty()) h << "<br>" << htmlEscape(v);
      }
      if (!ch.compare_html.empty()) h << " <a href=\"" << htmlEscape(ch.compare_html) << "\">compare</a>";
    }
    h << "</td><td>" << fmtNum(r.wall_s / 60, "{:.1f}") << "</td><td class=\"l\">";
    if (!r.report.empty()) h << "<a href=\"" << htmlEscape(r.report) << "\">report</a> &middot; ";
    h << "<a href=\"" << htmlEscape(r.log) << "\">log</a></td></tr>\n";
  }
  h << "</table>\n<p class=\"muted\">Stations measured: with ground truth, the reference stations (at least 0.2 mm "
       "wide) in view of a keyframe that got a width; otherwise the inventory stations that got a width. Odometry "
       "flagged: the odometry marked suspect or lost scans (docs/odometry.md). Machine-readable: index.json.</p>\n";
  h << "</main>\n</body>\n</html>\n";
  return h.str();
}

CampaignIndex writeIndex(const std::string& dir) {
  const Campaign c = readCampaign(dir);
  json previous;
  std::string previous_file;
  if (!c.options.previous_campaign.empty()) {
    previous_file = (fs::path(c.options.previous_campaign) / "index.json").string();
    previous = readJsonOr(previous_file);
    if (previous.is_object()) previous["dir"] = c.options.previous_campaign;
    else previous_file.clear();
  }
  CampaignIndex idx = buildIndex(c, dir, previous);
  idx.previous_index = previous_file;
  writeFileAtomically((fs::path(dir) / "index.json").string(), indexJson(idx).dump(1) + "\n");
  writeFileAtomically((fs::path(dir) / "index.html").string(), indexHtml(idx));
  return idx;
}

}  // namespace crackscan::campaign
