#include "pipeline/run_summary.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <map>

#include "measure/inventory.h"
#include "pipeline/stages.h"

namespace crackscan::pipeline {
namespace fs = std::filesystem;

std::string profileText(const RunResult& r, std::size_t top) {
  std::string s = fmt::format("\nprofile ({})\n{:<14} {:>9} {:>9} {:>7} {:>9}\n", r.profile_json, "stage", "wall s",
                              "CPU s", "CPU/wall", "peak MB");
  double wall = 0, cpu = 0, peak = 0;
  for (const auto& t : r.timings) {
    s += fmt::format("{:<14} {:>9.1f} {:>9.1f} {:>7.2f} {:>9.0f}\n", t.stage, t.seconds, t.cpu_seconds,
                     t.seconds > 0 ? t.cpu_seconds / t.seconds : 0.0, t.peak_rss_mb);
    wall += t.seconds, cpu += t.cpu_seconds, peak = std::max(peak, t.peak_rss_mb);
  }
  s += fmt::format("{:<14} {:>9.1f} {:>9.1f} {:>7.2f} {:>9.0f}\n", "total", wall, cpu, wall > 0 ? cpu / wall : 0.0, peak);
  std::vector<StepProfile::Entry> steps = r.steps;
  std::sort(steps.begin(), steps.end(), [](const auto& a, const auto& b) { return a.wall_s > b.wall_s; });
  if (steps.size() > top) steps.resize(top);
  if (!steps.empty()) {
    s += fmt::format("\n{:<34} {:>9} {:>9} {:>8} {:>7}\n", "sub-step (top by wall)", "wall s", "CPU s", "calls",
                     "% run");
    for (const auto& e : steps)
      s += fmt::format("{:<34} {:>9.2f} {:>9.2f} {:>8} {:>6.1f}%\n", e.name, e.wall_s, e.cpu_s, e.calls,
                       wall > 0 ? 100 * e.wall_s / wall : 0.0);
  }
  return s;
}

std::string resultText(const RunResult& r, bool json) {
  if (json) {
    nlohmann::json t = nlohmann::json::array();
    for (const auto& s : r.timings) t.push_back({{"stage", s.stage}, {"status", s.status}, {"seconds", s.seconds}});
    return nlohmann::json{{"report", r.report_html}, {"cloud", r.cloud_ply}, {"cracks_json", r.cracks_json},
                          {"cracks_csv", r.cracks_csv}, {"timings", t}, {"summary", r.summary},
                          {"warnings", r.warnings.size()}}
               .dump(2) +
           "\n";
  }
  double total = 0;
  std::string s = fmt::format("\n{:<14} {:<24} {:>9}\n", "stage", "status", "seconds");
  for (const auto& t : r.timings) {
    s += fmt::format("{:<14} {:<24} {:>9.1f}\n", t.stage, t.status, t.seconds);
    total += t.seconds;
  }
  s += fmt::format("{:<14} {:<24} {:>9.1f}\n\n", "total", "", total);
  if (!r.cloud_ply.empty()) s += fmt::format("cloud   {}\n", r.cloud_ply);
  if (!r.cracks_json.empty()) s += fmt::format("cracks  {}, {}\n", r.cracks_json, r.cracks_csv);
  s += fmt::format("timings {}\n", r.timings_json);
  if (!r.report_html.empty()) s += fmt::format("report  {}\n", r.report_html);
  return s;
}

std::string tablesText(const std::string& out_dir, const std::string& gt_dir) {
  const auto inv = measure::readInventoryJson((fs::path(out_dir) / "cracks.json").string());
  std::string s = fmt::format("{:<6} {:>10} {:>10} {:>10} {:>12}\n", "crack", "length mm", "max mm", "mean mm", "stations");
  for (const auto& c : inv.cracks)
    s += fmt::format("#{:<5} {:>10.1f} {:>10.3f} {:>10.3f} {:>5} / {:<5}\n", c.id, c.length_mm, c.max_width_mm,
                     c.mean_width_mm, c.stations_measured, c.stations.size());
  if (gt_dir.empty()) return s;
  // The report stage evaluated the inventory in the ground truth's frame (eval.json in its folder).
  std::ifstream in(fs::path(out_dir) / stageDir(stageFromString("report")) / "eval.json");
  if (!in) return s;
  const nlohmann::json ev = nlohmann::json::parse(in);
  s += "\nwidth against the ground truth (paper table 6, condensed per reference crack):\n";
  s += fmt::format("{:<8} {:>8} {:>14} {:>14} {:>10} {:>8}\n", "crack", "stations", "calculated mm", "reference mm",
                   "AE mm", "RE %");
  std::map<std::string, std::array<double, 5>> per;  // n, calc, ref, ae, re
  for (const auto& r : ev.at("table6")) {
    if (r.at("ae_mm").is_null()) continue;
    auto& p = per[r.at("crack").get<std::string>()];
    p[0] += 1;
    p[1] += r.at("calculated_mm").get<double>();
    p[2] += r.at("reference_mm").get<double>();
    p[3] += r.at("ae_mm").get<double>();
    p[4] += 100 * r.at("re").get<double>();
  }
  for (const auto& [name, p] : per)
    s += fmt::format("{:<8} {:>8.0f} {:>14.3f} {:>14.3f} {:>10.3f} {:>8.1f}\n", name, p[0], p[1] / p[0], p[2] / p[0],
                     p[3] / p[0], p[4] / p[0]);
  const auto& m = ev.at("summary");
  s += fmt::format("{:<8} {:>8} {:>14} {:>14} {:>10.3f} {:>8.1f}   (ME; paper: 0.09 mm, 14.4 %)\n", "ME",
                   m.at("measured").get<int>(), "-", "-", m.at("mean_abs_error_mm").get<double>(),
                   100 * m.at("mean_rel_error").get<double>());
  s += fmt::format("measured {} of {} reference stations in view ({:.1f} %; {} in all: {:.1f} %); station position "
                   "error mean {:.2f} mm; {} of {} measured stations off every true crack\n",
                   m.value("measured_in_view", m.at("measured").get<int>()),
                   m.value("reference_in_view", m.at("reference_stations").get<int>()),
                   100 * m.at("share_measured").get<double>(), m.at("reference_stations").get<int>(),
                   100 * m.value("share_measured_all", m.at("share_measured").get<double>()),
                   m.at("mean_position_error_mm").get<double>(), m.at("stations_off_crack").get<int>(),
                   m.at("stations_measured_total").get<int>());
  return s;
}

}  // namespace crackscan::pipeline
