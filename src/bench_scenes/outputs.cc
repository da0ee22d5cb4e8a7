#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "bench_scenes/results.h"
#include "core/atomic_file.h"
#include "pipeline/report.h"

namespace crackscan::bench {
namespace {

using json = nlohmann::json;

json num(double v) { return std::isfinite(v) ? json(v) : json(); }

std::string className(const WidthClassFigures& c) {
  if (!std::isfinite(c.hi_mm)) return fmt::format(">= {:g} mm", c.lo_mm);
  if (c.lo_mm <= 0) return fmt::format("< {:g} mm", c.hi_mm);
  return fmt::format("{:g}-{:g} mm", c.lo_mm, c.hi_mm);
}

json classesJson(const std::vector<WidthClassFigures>& classes) {
  json a = json::array();
  for (const auto& c : classes)
    a.push_back({{"class", className(c)}, {"lo_mm", c.lo_mm}, {"hi_mm", num(c.hi_mm)}, {"in_view", c.in_view},
                 {"measured_in_view", c.measured_in_view},
                 {"share_measured", num(c.in_view ? static_cast<double>(c.measured_in_view) / c.in_view : kNaN)},
                 {"measured", c.measured}, {"mae_mm", num(c.mae_mm)}, {"mean_re", num(c.mean_re)}});
  return a;
}

json sceneJson(const SceneResult& r) {
  json j = {{"id", r.scene.id}, {"source", toString(r.scene.source)}, {"seed", r.scene.seed},
            {"split", r.scene.split()}, {"evaluation_seed", r.scene.evaluation()}, {"ok", r.ok}};
  if (!r.scene.preset.empty()) j["preset"] = r.scene.preset;
  if (!r.scene.file.empty()) j["file"] = r.scene.file;
  if (!r.ok) j["failure"] = {{"stage", r.failed_stage}, {"reason", r.reason}};
  j["member"] = r.member;
  j["standoff_m"] = num(r.standoff_m);
  j["speed_m_s"] = num(r.speed_m_s);
  j["duration_s"] = num(r.duration_s);
  j["ate_se3_mm"] = num(r.ate_mm);
  j["odometry"] = {{"ok", r.odometry_ok}, {"suspect_scans", r.odometry_suspect_scans}, {"lost_scans", r.odometry_lost_scans}};
  j["stations"] = {{"reference", r.reference_stations},
                   {"in_view_ge_0_2mm", r.in_view},
                   {"measured_in_view_ge_0_2mm", r.measured_in_view},
                   {"share_measured", num(r.share_measured)},
                   {"share_measured_all", num(r.share_measured_all)},
                   {"matched_measured", r.matched_measured},
                   {"mae_mm", num(r.mae_mm)},
                   {"mean_re", num(r.mean_re)},
                   {"measured_total", r.stations_measured},
                   {"off_crack", r.stations_off_crack},
                   {"off_crack_share", num(offCrackShare(r))}};
  j["cracks"] = {{"wide_ge_0_3mm", r.wide_cracks}, {"wide_found", r.wide_found},
                 {"wide_found_share", num(wideFoundShare(r))}, {"hairline_lt_0_2mm", r.hairline_cracks},
                 {"hairline_found", r.hairline_found}, {"hairline_recall", num(hairlineRecall(r))}};
  j["width_classes"] = classesJson(r.classes);
  json t = json::object();
  for (const auto& [stage, s] : r.stage_seconds) t[stage] = s;
  j["seconds"] = t;
  j["total_seconds"] = r.total_seconds;
  return j;
}

json aggregateJson(const Aggregate& a) {
  return {{"name", a.name},
          {"scenes", a.scenes},
          {"failed", a.failed},
          {"median_ate_se3_mm", num(a.median_ate_mm)},
          {"worst_ate_se3_mm", num(a.worst_ate_mm)},
          {"worst_ate_scene", a.worst_ate_scene},
          {"median_share_measured", num(a.median_share_measured)},
          {"pooled_share_measured", num(a.pooled_share_measured)},
          {"in_view_ge_0_2mm", a.in_view},
          {"measured_in_view_ge_0_2mm", a.measured_in_view},
          {"matched_measured", a.matched_measured},
          {"pooled_mae_mm", num(a.pooled_mae_mm)},
          {"pooled_mean_re", num(a.pooled_mean_re)},
          {"stations_measured", a.stations_measured},
          {"stations_off_crack", a.stations_off_crack},
          {"pooled_off_crack_share", num(a.pooled_off_crack_share)},
          {"wide_cracks", a.wide_cracks},
          {"wide_found", a.wide_found},
          {"wide_found_share", num(a.wide_cracks ? static_cast<double>(a.wide_found) / a.wide_cracks : kNaN)},
          {"hairline_cracks", a.hairline_cracks},
          {"hairline_found", a.hairline_found},
          {"hairline_recall", num(a.hairline_cracks ? static_cast<double>(a.hairline_found) / a.hairline_cracks : kNaN)},
          {"width_classes", classesJson(a.classes)},
          {"members", a.members},
          {"evaluation_scenes", a.evaluation_scenes},
          {"other_scenes", a.other_scenes},
          {"non_evaluation_seeds", a.non_evaluation_seeds},
          {"warnings", a.warnings}};
}

std::string csvCell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}
std::string csvNum(double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : ""; }

std::string html(const std::string& s) { return pipeline::htmlEscape(s); }
std::string base64(const std::string& in) {
  return pipeline::base64Encode(std::vector<unsigned char>(in.begin(), in.end()));
}

std::string fmtNum(double v, const char* f = "{:.3f}") { return std::isfinite(v) ? fmt::format(f, v) : "-"; }
std::string pct(double v) { return std::isfinite(v) ? fmt::format("{:.1f} %", 100 * v) : "-"; }

struct Point {
  std::string x_label;  ///< categorical x (empty: numeric)
  double x = 0, y = 0;
  std::string tip;
};

// Scatter plot as inline SVG: numeric x, or one column per category (x_label).
std::string svgPlot(const std::string& title, const std::string& x_name, const std::string& y_name,
                    const std::vector<Point>& pts) {
  constexpr double W = 360, H = 220, L = 48, R = 12, T = 24, B = 40;
  std::vector<Point> p;
  for (const auto& q : pts)
    if (std::isfinite(q.y) && (!q.x_label.empty() || std::isfinite(q.x))) p.push_back(q);
  std::string s = fmt::format("<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}' class='plot'>"
                              "<text x='{}' y='15' class='t'>{}</text>", W, H, L, html(title));
  s += fmt::format("<line x1='{}' y1='{}' x2='{}' y2='{}' class='ax'/><line x1='{}' y1='{}' x2='{}' y2='{}' class='ax'/>",
                   L, H - B, W - R, H - B, L, T, L, H - B);
  s += fmt::format("<text x='{}' y='{}' class='l'>{}</text>", (L + W - R) / 2 - 30, H - 6, html(x_name));
  s += fmt::format("<text x='10' y='{}' class='l' transform='rotate(-90 10 {})'>{}</text>", (T + H - B) / 2 + 30,
                   (T + H - B) / 2 + 30, html(y_name));
  if (p.empty()) return s + fmt::format("<text x='{}' y='{}' class='l'>no data</text></svg>", L + 20, T + 40);
  std::vector<std::string> cats;
  for (const auto& q : p)
    if (!q.x_label.empty() && std::find(cats.begin(), cats.end(), q.x_label) == cats.end()) cats.push_back(q.x_label);
  double x0 = 0, x1 = 1, y0 = 0, y1 = 0;
  if (cats.empty()) {
    x0 = x1 = p[0].x;
    for (const auto& q : p) x0 = std::min(x0, q.x), x1 = std::max(x1, q.x);
    if (x1 - x0 < 1e-9) x0 -= 0.5 * std::max(1e-3, std::abs(x0)), x1 += 0.5 * std::max(1e-3, std::abs(x1));
  }
  for (const auto& q : p) y1 = std::max(y1, q.y);
  if (y1 <= 0) y1 = 1;
  y1 *= 1.1;
  auto X = [&](const Point& q) {
    if (!cats.empty()) {
      const auto i = std::find(cats.begin(), cats.end(), q.x_label) - cats.begin();
      return L + (W - L - R) * (i + 0.5) / cats.size();
    }
    return L + 10 + (W - L - R - 20) * (q.x - x0) / (x1 - x0);
  };
  auto Y = [&](double y) { return H - B - (H - B - T) * y / y1; };
  for (int k = 0; k <= 4; ++k) {
    const double y = y1 * k / 4;
    s += fmt::format("<text x='{}' y='{}' class='k' text-anchor='end'>{:.3g}</text>", L - 4, Y(y) + 4, y);
  }
  if (cats.empty()) {
    for (int k = 0; k <= 4; ++k) {
      const double x = x0 + (x1 - x0) * k / 4;
      s += fmt::format("<text x='{}' y='{}' class='k' text-anchor='middle'>{:.3g}</text>",
                       L + 10 + (W - L - R - 20) * k / 4, H - B + 14, x);
    }
  } else {
    for (std::size_t i = 0; i < cats.size(); ++i)
      s += fmt::format("<text x='{}' y='{}' class='k' text-anchor='middle'>{}</text>",
                       L + (W - L - R) * (i + 0.5) / cats.size(), H - B + 14, html(cats[i]));
  }
  for (const auto& q : p)
    s += fmt::format("<circle cx='{:.1f}' cy='{:.1f}' r='4'><title>{}</title></circle>", X(q), Y(q.y), html(q.tip));
  return s + "</svg>";
}

}  // namespace

json benchJson(const std::vector<SceneResult>& results, const std::vector<Aggregate>& aggregates, const json& options) {
  json j;
  j["units"] = {{"ate", "mm"}, {"widths", "mm"}, {"shares", "fraction"}, {"standoff", "m"}, {"speed", "m/s"},
                {"seconds", "s"}};
  j["options"] = options;
  j["seed_split"] = {{"training_tuning", fmt::format("0-{}", kFirstEvaluationSeed - 1)},
                     {"evaluation", fmt::format("{}+", kFirstEvaluationSeed)}, {"rule", kSeedSplitRule}};
  json scenes = json::array();
  for (const auto& r : results) scenes.push_back(sceneJson(r));
  j["scenes"] = std::move(scenes);
  json aggs = json::object(), warnings = json::array(), failures = json::array();
  bool non_eval = false;
  for (const auto& a : aggregates) {
    aggs[a.name] = aggregateJson(a);
    for (const auto& w : a.warnings) warnings.push_back(w);
    non_eval = non_eval || a.non_evaluation_seeds;
  }
  for (const auto& r : results)
    if (!r.ok) failures.push_back({{"id", r.scene.id}, {"stage", r.failed_stage}, {"reason", r.reason}});
  j["aggregates"] = std::move(aggs);
  j["failures"] = std::move(failures);
  j["non_evaluation_seeds_in_evaluation_aggregate"] = non_eval;
  j["warnings"] = std::move(warnings);
  return j;
}

std::string benchCsv(const std::vector<SceneResult>& results) {
  std::ostringstream o;
  o << "id,source,seed,split,ok,failed_stage,reason,member,standoff_m,speed_m_s,duration_s,ate_se3_mm,"
       "odometry_ok,odometry_suspect_scans,odometry_lost_scans,reference_stations,in_view_ge_0_2mm,measured_in_view_ge_0_2mm,share_measured,share_measured_all,"
       "matched_measured,mae_mm,mean_re,stations_measured,stations_off_crack,off_crack_share,wide_cracks,wide_found,"
       "wide_found_share,hairline_cracks,hairline_found,hairline_recall,total_seconds\n";
  for (const auto& r : results) {
    o << csvCell(r.scene.id) << ',' << toString(r.scene.source) << ',' << r.scene.seed << ',' << r.scene.split() << ','
      << (r.ok ? 1 : 0) << ',' << csvCell(r.failed_stage) << ',' << csvCell(r.reason) << ',' << csvCell(r.member) << ','
      << csvNum(r.standoff_m) << ',' << csvNum(r.speed_m_s) << ',' << csvNum(r.duration_s) << ',' << csvNum(r.ate_mm)
      << ',' << (r.odometry_ok ? 1 : 0) << ',' << r.odometry_suspect_scans << ',' << r.odometry_lost_scans
      << ',' << r.reference_stations << ',' << r.in_view << ',' << r.measured_in_view << ',' << csvNum(r.share_measured)
      << ',' << csvNum(r.share_measured_all) << ',' << r.matched_measured << ',' << csvNum(r.mae_mm) << ','
      << csvNum(r.mean_re) << ',' << r.stations_measured << ',' << r.stations_off_crack << ','
      << csvNum(offCrackShare(r)) << ',' << r.wide_cracks << ',' << r.wide_found << ',' << csvNum(wideFoundShare(r))
      << ',' << r.hairline_cracks << ',' << r.hairline_found << ',' << csvNum(hairlineRecall(r)) << ','
      << csvNum(r.total_seconds) << '\n';
  }
  return o.str();
}

std::string benchHtml(const std::vector<SceneResult>& results, const std::vector<Aggregate>& aggregates) {
  std::string s = "<!DOCTYPE html><html><head><meta charset='utf-8'><title>crackscan bench scenes</title><style>"
                  "body{font-family:sans-serif;margin:20px;color:#222}table{border-collapse:collapse;margin:6px 0}"
                  "td,th{border:1px solid #ccc;padding:3px 7px;font-size:13px;text-align:left}th{background:#f2f2f2}"
                  ".scene{display:flex;gap:16px;margin:14px 0;border-top:1px solid #ddd;padding-top:10px}"
                  ".warn{background:#fff3cd;padding:6px 10px;border:1px solid #e0c36a}.fail{color:#a00}"
                  ".plot{margin:6px;border:1px solid #ddd;background:#fff}.plot circle{fill:#2b6cb0;fill-opacity:.75}"
                  ".plot .ax{stroke:#555}.plot .t{font-size:13px;font-weight:bold}.plot .l{font-size:11px}"
                  ".plot .k{font-size:10px;fill:#555}</style></head><body><h1>crackscan bench scenes</h1>";
  for (const auto& a : aggregates)
    for (const auto& w : a.warnings) s += "<p class='warn'>" + html(w) + "</p>";
  s += "<h2>Aggregates</h2><table><tr><th>aggregate</th><th>scenes (failed)</th><th>median ATE</th><th>worst ATE</th>"
       "<th>median share measured</th><th>pooled MAE</th><th>pooled mean RE</th><th>off-crack stations</th>"
       "<th>wide cracks found</th><th>hairline recall</th><th>members</th></tr>";
  for (const auto& a : aggregates) {
    std::string members;
    for (const auto& [m, n] : a.members) members += fmt::format("{}{} {}", members.empty() ? "" : ", ", m, n);
    s += fmt::format("<tr><td>{}</td><td>{} ({})</td><td>{} mm</td><td>{} mm ({})</td><td>{}</td><td>{} mm</td>"
                     "<td>{}</td><td>{} of {} ({})</td><td>{} of {}</td><td>{} of {}</td><td>{}</td></tr>",
                     html(a.name), a.scenes, a.failed, fmtNum(a.median_ate_mm, "{:.1f}"), fmtNum(a.worst_ate_mm, "{:.1f}"),
                     html(a.worst_ate_scene), pct(a.median_share_measured), fmtNum(a.pooled_mae_mm),
                     pct(a.pooled_mean_re), a.stations_off_crack, a.stations_measured, pct(a.pooled_off_crack_share),
                     a.wide_found, a.wide_cracks, a.hairline_found, a.hairline_cracks, html(members));
  }
  s += "</table>";
  // Plots of the figures against the scene parameters.
  std::vector<Point> ate_so, share_so, ate_sp, share_sp, share_m, mae_m, cls_share, cls_mae;
  for (const auto& r : results) {
    if (!r.ok) continue;
    const std::string tip = "scene " + r.scene.id + " (" + r.member + ")";
    ate_so.push_back({"", r.standoff_m, r.ate_mm, tip});
    share_so.push_back({"", r.standoff_m, 100 * r.share_measured, tip});
    ate_sp.push_back({"", r.speed_m_s, r.ate_mm, tip});
    share_sp.push_back({"", r.speed_m_s, 100 * r.share_measured, tip});
    share_m.push_back({r.member, 0, 100 * r.share_measured, tip});
    mae_m.push_back({r.member, 0, r.mae_mm, tip});
    for (const auto& c : r.classes) {
      if (c.in_view) cls_share.push_back({className(c), 0, 100.0 * c.measured_in_view / c.in_view, tip});
      if (c.measured) cls_mae.push_back({className(c), 0, c.mae_mm, tip});
    }
  }
  s += "<h2>Figures against stand-off, speed, member type and crack width</h2><div>";
  s += svgPlot("ATE vs stand-off", "stand-off [m]", "ATE [mm]", ate_so);
  s += svgPlot("share measured vs stand-off", "stand-off [m]", "measured [%]", share_so);
  s += svgPlot("ATE vs speed", "speed [m/s]", "ATE [mm]", ate_sp);
  s += svgPlot("share measured vs speed", "speed [m/s]", "measured [%]", share_sp);
  s += svgPlot("share measured by member", "member", "measured [%]", share_m);
  s += svgPlot("width MAE by member", "member", "MAE [mm]", mae_m);
  s += svgPlot("share measured by width class", "true station width", "measured [%]", cls_share);
  s += svgPlot("width MAE by width class", "true station width", "MAE [mm]", cls_mae);
  s += "</div><h2>Scenes</h2>";
  for (const auto& r : results) {
    s += "<div class='scene'><div>";
    if (!r.thumbnail_jpeg.empty())
      s += "<img alt='keyframe' width='260' src='data:image/jpeg;base64," + base64(r.thumbnail_jpeg) + "'>";
    s += "</div><div><h3>scene " + html(r.scene.id) + " &mdash; " + html(r.member) + " (" + html(r.scene.split()) +
         ")</h3>";
    if (!r.ok) s += "<p class='fail'>failed in " + html(r.failed_stage) + ": " + html(r.reason) + "</p>";
    s += "<table>";
    auto row = [&](const std::string& k, const std::string& v) { s += "<tr><th>" + html(k) + "</th><td>" + html(v) + "</td></tr>"; };
    row("source", std::string(toString(r.scene.source)) + (r.scene.preset.empty() ? "" : " " + r.scene.preset) +
                      ", seed " + std::to_string(r.scene.seed));
    row("odometry flag", r.odometry_ok ? std::string("ok")
                                       : fmt::format("NOT ok: {} suspect, {} lost scans", r.odometry_suspect_scans,
                                                     r.odometry_lost_scans));
    row("stand-off / speed", fmtNum(r.standoff_m, "{:.2f}") + " m / " + fmtNum(r.speed_m_s, "{:.2f}") + " m/s");
    row("ATE (SE(3)-aligned)", fmtNum(r.ate_mm, "{:.1f}") + " mm");
    row("stations >= 0.2 mm measured / in view", fmt::format("{} / {} ({}; of all stations {})", r.measured_in_view,
                                                             r.in_view, pct(r.share_measured), pct(r.share_measured_all)));
    row("width MAE / mean RE", fmtNum(r.mae_mm) + " mm / " + pct(r.mean_re) + " over " +
                                   std::to_string(r.matched_measured) + " matched stations");
    row("measured stations on no true crack", fmt::format("{} of {} ({})", r.stations_off_crack, r.stations_measured,
                                                          pct(offCrackShare(r))));
    row("cracks >= 0.3 mm found", fmt::format("{} of {}", r.wide_found, r.wide_cracks));
    row("hairline cracks (< 0.2 mm) found", fmt::format("{} of {}", r.hairline_found, r.hairline_cracks));
    std::string cls;
    for (const auto& c : r.classes)
      cls += fmt::format("{}{}: {}/{} in view measured, MAE {} mm", cls.empty() ? "" : "; ", className(c),
                         c.measured_in_view, c.in_view, fmtNum(c.mae_mm));
    row("by width class", cls);
    std::string t;
    for (const auto& [stage, sec] : r.stage_seconds) t += fmt::format("{}{} {:.1f}", t.empty() ? "" : ", ", stage, sec);
    row("seconds", t + fmt::format(" (total {:.0f})", r.total_seconds));
    s += "</table></div></div>";
  }
  return s + "</body></html>\n";
}

std::vector<std::string> writeBenchOutputs(const std::string& dir, const std::vector<SceneResult>& results,
                                           const std::vector<Aggregate>& aggregates, const json& options) {
  ensureDirectory(dir);
  const std::filesystem::path d(dir);
  const std::string j = (d / "bench.json").string(), c = (d / "bench.csv").string(), h = (d / "bench.html").string();
  writeFileAtomically(j, benchJson(results, aggregates, options).dump(1) + "\n");
  writeFileAtomically(c, benchCsv(results));
  writeFileAtomically(h, benchHtml(results, aggregates));
  return {j, c, h};
}

}  // namespace crackscan::bench
