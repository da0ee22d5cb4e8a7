#include "monitor/compare_eval.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <stdexcept>
#include <tuple>

#include "core/json_file.h"
#include "core/pose.h"
#include "io/ply.h"
#include "lio/gt_frame.h"
#include "measure/evaluate.h"
#include "monitor/matching.h"

namespace crackscan::monitor {
namespace fs = std::filesystem;
namespace {

nlohmann::json readJson(const std::string& path) { return readJsonFile(path); }

Vec3 vec(const nlohmann::json& j) { return Vec3(j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()); }

Pose poseFromMatrix(const nlohmann::json& m) {
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = m.at(r).at(c).get<double>();
  Pose T = Pose::Identity();
  T.linear() = M.topLeftCorner<3, 3>();
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

/// Width of a truth crack at its point nearest to p (linear between vertices) and the distance.
double widthAt(const measure::GtCrack& c, const Vec3& p, double* distance) {
  const Projection pr = projectOnto(c.polyline, p);
  *distance = pr.distance;
  if (c.width_mm.size() != c.polyline.size() || c.polyline.size() < 2) return c.width_mm.empty() ? 0.0 : c.width_mm[0];
  const std::size_t i = pr.segment;
  const double L = (c.polyline[i + 1] - c.polyline[i]).norm();
  const double t = L > 0 ? std::clamp((pr.point - c.polyline[i]).norm() / L, 0.0, 1.0) : 0.0;
  return (1 - t) * c.width_mm[i] + t * c.width_mm[i + 1];
}

/// Share of `pts` within `d` [m] of the polyline.
double shareNear(const std::vector<Vec3>& pts, const std::vector<Vec3>& line, double d) {
  if (pts.empty() || line.empty()) return 0.0;
  std::size_t n = 0;
  for (const Vec3& p : pts) n += projectOnto(line, p).distance <= d;
  return static_cast<double>(n) / pts.size();
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}
double medianOf(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

void CompareEvalOptions::check() const {
  if (align != "se3" && align != "first") throw std::invalid_argument("align: must be se3 or first, got '" + align + "'");
  if (!(on_crack_mm > 0)) throw std::invalid_argument("on_crack_mm: must be positive");
  if (!(end_search_mm > 0)) throw std::invalid_argument("end_search_mm: must be positive");
  if (!(near_mm > 0)) throw std::invalid_argument("near_mm: must be positive");
  if (!(near_fraction > 0 && near_fraction <= 1)) throw std::invalid_argument("near_fraction: must be in (0, 1]");
}

nlohmann::json evaluateCompare(const std::string& compare_dir, const std::string& truth_path, const std::string& gt_a_in,
                               const std::string& gt_b_in, const CompareEvalOptions& o) {
  o.check();
  const std::string changes_path = (fs::path(compare_dir) / "changes.json").string();
  const nlohmann::json ch = readJson(changes_path);
  const nlohmann::json truth = readJson(truth_path);
  const std::string run_a = ch.at("before").at("run"), run_b = ch.at("after").at("run");
  const std::string gt_a = gt_a_in.empty() ? ch.at("before").value("gt", "") : gt_a_in;
  const std::string gt_b = gt_b_in.empty() ? ch.at("after").value("gt", "") : gt_b_in;
  if (gt_a.empty() || gt_b.empty())
    throw std::runtime_error(changes_path + ": a run has no GT folder in its manifest; give --gt-a / --gt-b");
  auto traj = [](const std::string& run) { return (fs::path(run) / "01-odometry" / "trajectory_imu.tum").string(); };
  const Pose T_sim_a = lio::gtFromEstFrame(traj(run_a), gt_a, o.align);
  const Pose T_sim_b = lio::gtFromEstFrame(traj(run_b), gt_b, o.align);
  const Pose T_a_sim = T_sim_a.inverse();
  const Pose T_true = T_a_sim * T_sim_b;
  const Pose T_est = poseFromMatrix(ch.at("registration").at("T_a_b").at("matrix"));

  nlohmann::json out;
  out["format"] = "crackscan-compare-eval/1";
  out["compare"] = compare_dir;
  out["truth"] = truth_path;
  out["align"] = o.align;

  // Registration error on the member: where T_est puts the B point that truly lies at A's p.
  {
    const Vec3 lo = vec(ch["registration"]["region_min"]), hi = vec(ch["registration"]["region_max"]);
    const io::PointCloud pc = io::readPly((fs::path(run_a) / "cloud.ply").string());
    std::vector<Vec3> pts;
    for (const auto& q : pc.xyz) {
      const Vec3 p = q.cast<double>();
      if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) pts.push_back(p);
    }
    const std::size_t k = std::max<std::size_t>(1, pts.size() / std::max<std::size_t>(1, o.registration_points));
    const Pose D = T_est * T_true.inverse();
    double ss = 0, mx = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < pts.size(); i += k, ++n) {
      const double e = (D * pts[i] - pts[i]).norm();
      ss += e * e;
      mx = std::max(mx, e);
    }
    const Eigen::AngleAxisd aa(D.linear());
    out["registration"] = {{"rms_error_mm", n ? 1e3 * std::sqrt(ss / n) : 0.0},
                           {"max_error_mm", 1e3 * mx},
                           {"points", n},
                           {"rotation_error_deg", aa.angle() * 180.0 / M_PI},
                           {"translation_error_mm", 1e3 * D.translation().norm()},
                           {"quality", ch["registration"]["quality"]},
                           {"residual_rms_mm", ch["registration"]["rms_mm"]}};
  }

  // Truth in A's frame.
  measure::GroundTruth ga = measure::readGroundTruth(gt_a), gb = measure::readGroundTruth(gt_b);
  for (auto* g : {&ga, &gb})
    for (auto& c : g->cracks)
      for (auto& p : c.polyline) p = T_a_sim * p;
  std::map<std::string, const measure::GtCrack*> ca, cb;
  for (const auto& c : ga.cracks) ca[c.name] = &c;
  for (const auto& c : gb.cracks) cb[c.name] = &c;
  std::map<std::string, nlohmann::json> tc;
  for (const auto& c : truth.at("cracks")) tc[c.at("name")] = c;
  auto truthStatus = [&](const std::string& n) { return tc.count(n) ? tc[n].value("status", "?") : std::string("?"); };

  // Width change per station pair; and the truth crack of each group (most stations on it).
  std::vector<double> errors, abs_errors;
  nlohmann::json per_group = nlohmann::json::array();
  std::size_t false_alarms = 0, listed = 0, missed_in_a = 0;
  std::map<std::string, std::string> group_status_of_truth;  // truth crack -> status of its group
  const double on = o.on_crack_mm * 1e-3;
  for (const auto& g : ch.at("changes")) {
    const std::string status = g.at("status");
    std::map<std::string, int> votes;
    std::vector<double> g_err;
    if (g.contains("stations"))
      for (const auto& s : g["stations"]) {
        const Vec3 p = vec(s.at("p"));
        const measure::GtCrack* best = nullptr;
        double bd = 1e9, w0 = 0;
        for (const auto& c : ga.cracks) {
          double d = 0;
          const double w = widthAt(c, p, &d);
          if (d < bd) bd = d, best = &c, w0 = w;
        }
        if (!best || bd > on) continue;
        ++votes[best->name];
        if (!s.contains("change_mm") || !cb.count(best->name)) continue;
        double d1 = 0;
        const double w1 = widthAt(*cb[best->name], p, &d1);
        const double e = s["change_mm"].get<double>() - (w1 - w0);
        errors.push_back(e);
        abs_errors.push_back(std::abs(e));
        g_err.push_back(std::abs(e));
      }
    // A groups without stations on a crack, and B-only groups: by their B polyline.
    std::vector<Vec3> pb;
    for (const auto& pl : g.at("polylines_b"))
      for (const auto& p : pl.at("points")) pb.push_back(vec(p));
    std::string truth_crack, truth_kind = "none";
    if (!votes.empty()) {
      truth_crack = std::max_element(votes.begin(), votes.end(), [](auto& x, auto& y) { return x.second < y.second; })->first;
      truth_kind = "crack";
    } else {
      double best = 0;
      for (const auto& c : gb.cracks) {
        const double f = shareNear(pb, c.polyline, o.near_mm * 1e-3);
        if (f >= o.near_fraction && f > best) best = f, truth_crack = c.name, truth_kind = "crack";
      }
      if (truth_crack.empty())
        for (const auto& d : truth.at("distractors")) {
          std::vector<Vec3> line;
          for (const auto& p : d.at("points")) line.push_back(T_a_sim * vec(p));
          const double f = shareNear(pb, line, std::max(o.near_mm * 1e-3, 0.5e-3 * d.value("width_mm", 1.0) + 5e-3));
          if (f >= o.near_fraction && f > best) best = f, truth_crack = d.at("name"), truth_kind = d.value("type", "look-alike");
        }
    }
    const std::string ts = truth_kind == "crack" ? truthStatus(truth_crack) : truth_kind;
    bool false_alarm = false, a_missed = false;
    // Listed new on a crack that existed: A's run did not detect it there (not a change).
    a_missed = status == "new" && truth_kind == "crack" && ts != "new";
    if (status == "new") false_alarm = !(truth_kind == "crack" && ts == "new");
    else if (status == "grown") false_alarm = !(truth_kind == "crack" && (ts == "grown" || ts == "new"));
    else if (status == "vanished") false_alarm = ts != "removed";
    // The unconfirmed are drawn but not listed: no verdict, no false alarm.
    else if (status == "narrowed" || status == "shortened") false_alarm = true;
    if (status != "new-unconfirmed" && status != "vanished-unconfirmed") ++listed;
    false_alarms += false_alarm;
    missed_in_a += a_missed;
    if (truth_kind == "crack" && !truth_crack.empty()) {
      // A truth crack in several groups (fragments): grown wins, then new, then the rest.
      auto rank = [](const std::string& x) { return x == "grown" ? 0 : x == "new" ? 1 : 2; };
      auto& st = group_status_of_truth[truth_crack];
      if (st.empty() || rank(status) < rank(st)) st = status;
    }
    per_group.push_back({{"group", g.at("group")},
                         {"status", status},
                         {"kind", g.at("kind")},
                         {"truth", truth_crack},
                         {"truth_kind", truth_kind},
                         {"truth_status", ts},
                         {"false_alarm", false_alarm},
                         {"new_on_existing_crack", a_missed},
                         {"width_pairs_on_truth", g_err.size()},
                         {"width_mae_mm", mean(g_err)}});
  }
  out["width_change"] = {{"pairs", errors.size()},
                         {"mae_mm", mean(abs_errors)},
                         {"median_abs_error_mm", medianOf(abs_errors)},
                         {"bias_mm", mean(errors)},
                         {"target_mae_mm", 0.03}};

  // Extensions: each truth end grown by more than grown_min_mm, paired with an end of A's cracks
  // within end_search_mm, nearest pairs first and each end of A used once (the two ends of a ring
  // crack lie close together).
  struct TruthEnd {
    std::string crack;
    bool at_start;
    double ext;
    Vec3 p;
  };
  std::vector<TruthEnd> truth_ends;
  for (const auto& [name, c] : tc) {
    if (c.value("status", "") != "grown" || !c.contains("start_base")) continue;
    for (const bool at_start : {true, false}) {
      const double ext = c.value(at_start ? "extension_start_mm" : "extension_end_mm", 0.0);
      if (ext > o.grown_min_mm)
        truth_ends.push_back({name, at_start, ext, T_a_sim * vec(c.at(at_start ? "start_base" : "end_base"))});
    }
  }
  std::vector<const nlohmann::json*> a_ends;
  for (const auto& g : ch.at("changes"))
    if (g.contains("ends"))
      for (const auto& e : g["ends"]) a_ends.push_back(&e);
  std::vector<std::tuple<double, std::size_t, std::size_t>> cand;
  for (std::size_t i = 0; i < truth_ends.size(); ++i)
    for (std::size_t k = 0; k < a_ends.size(); ++k) {
      const double d = (vec(a_ends[k]->at("end_a")) - truth_ends[i].p).norm();
      if (d < o.end_search_mm * 1e-3) cand.emplace_back(d, i, k);
    }
  std::sort(cand.begin(), cand.end());
  std::vector<int> pair_of(truth_ends.size(), -1);
  std::vector<double> pair_d(truth_ends.size(), 0.0);
  std::vector<char> used(a_ends.size(), 0);
  for (const auto& [d, i, k] : cand)
    if (pair_of[i] < 0 && !used[k]) pair_of[i] = static_cast<int>(k), pair_d[i] = d, used[k] = 1;
  nlohmann::json ends = nlohmann::json::array();
  const std::size_t ext_total = truth_ends.size();
  std::size_t ext_found = 0, ext_within = 0;
  for (std::size_t i = 0; i < truth_ends.size(); ++i) {
    const TruthEnd& t = truth_ends[i];
    nlohmann::json r{{"crack", t.crack}, {"end", t.at_start ? "start" : "end"}, {"truth_mm", t.ext}};
    if (pair_of[i] < 0) {
      r["found"] = false;
      r["note"] = "no (free) end of A's cracks within " + std::to_string(static_cast<int>(o.end_search_mm)) +
                  " mm of the true end";
    } else {
      const nlohmann::json& e = *a_ends[pair_of[i]];
      const double m = e.at("change_mm").get<double>();
      const bool found = e.at("significant").get<bool>() && m > 0;
      r["found"] = found;
      r["measured_mm"] = m;
      r["error_mm"] = m - t.ext;
      r["a_end_to_true_end_mm"] = 1e3 * pair_d[i];
      r["within_tolerance"] = found && std::abs(m - t.ext) <= o.length_tolerance_mm;
      ext_found += found;
      ext_within += found && std::abs(m - t.ext) <= o.length_tolerance_mm;
    }
    ends.push_back(std::move(r));
  }
  out["extensions"] = {{"truth_ends", ext_total},
                       {"found", ext_found},
                       {"within_tolerance", ext_within},
                       {"tolerance_mm", o.length_tolerance_mm},
                       {"ends", ends}};

  // New cracks and new look-alikes.
  nlohmann::json news = nlohmann::json::array();
  std::size_t new_total = 0, new_listed = 0;
  for (const auto& [name, c] : tc) {
    if (c.value("status", "") != "new") continue;
    const double w = c.value("width_max_mm", 0.0);
    const bool must = w >= o.new_min_width_mm;
    new_total += must;
    const std::string got = group_status_of_truth.count(name) ? group_status_of_truth[name] : "not listed";
    new_listed += must && got == "new";
    news.push_back({{"crack", name}, {"width_max_mm", w}, {"required", must}, {"listed_as", got}});
  }
  nlohmann::json pens = nlohmann::json::array();
  std::size_t pens_listed = 0;
  for (const auto& d : truth.at("distractors")) {
    if (d.value("status", "") != "new") continue;
    bool hit = false;
    for (const auto& g : per_group)
      if (g["truth"] == d.at("name") && g["status"] == "new") hit = true;
    pens_listed += hit;
    pens.push_back({{"name", d.at("name")}, {"type", d.value("type", "")}, {"listed_new", hit}});
  }
  out["new_cracks"] = {{"required", new_total}, {"listed_new", new_listed}, {"cracks", news}};
  out["new_lookalikes"] = {{"listed_new", pens_listed}, {"lookalikes", pens}};
  // Cracks that truly grew: did their group say so?
  std::size_t grown_total = 0, grown_listed = 0;
  for (const auto& [name, c] : tc)
    if (c.value("status", "") == "grown") {
      ++grown_total;
      grown_listed += group_status_of_truth.count(name) && group_status_of_truth[name] == "grown";
    }
  out["grown_cracks"] = {{"truth", grown_total}, {"listed_grown", grown_listed}};
  out["false_alarms"] = {{"groups_listed", listed},
                         {"false_alarms", false_alarms},
                         {"of_which_new_on_existing_crack", missed_in_a},
                         {"rate_per_crack", listed ? static_cast<double>(false_alarms) / listed : 0.0}};
  out["groups"] = per_group;
  return out;
}

}  // namespace crackscan::monitor
