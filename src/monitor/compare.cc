#include "monitor/compare.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"
#include "io/ply.h"

namespace crackscan::monitor {
namespace fs = std::filesystem;

namespace {

nlohmann::json vec(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

nlohmann::json poseJson(const Pose& T) {
  const Eigen::Quaterniond q(T.linear());
  nlohmann::json m = nlohmann::json::array();
  const Eigen::Matrix4d M = T.matrix();
  for (int r = 0; r < 4; ++r) m.push_back({M(r, 0), M(r, 1), M(r, 2), M(r, 3)});
  return {{"t", vec(T.translation())}, {"q_xyzw", {q.x(), q.y(), q.z(), q.w()}}, {"matrix", m}};
}

double round6(double v) { return std::round(v * 1e6) / 1e6; }

const measure::Crack* findCrack(const measure::CrackInventory& inv, int id) {
  for (const auto& c : inv.cracks)
    if (c.id == id) return &c;
  return nullptr;
}

}  // namespace

void CompareOptions::check() const {
  registration.check();
  matching.check();
  growth.check();
  if (!(new_min_length_mm >= 0)) throw std::invalid_argument("new_min_length_mm: must not be negative");
  if (max_cloud_points < 1000) throw std::invalid_argument("max_cloud_points: must be at least 1000");
}

RunData readRun(const std::string& run_dir) {
  RunData r;
  r.dir = run_dir;
  const fs::path d(run_dir);
  const fs::path cloud = d / "cloud.ply", cracks = d / "cracks.json";
  if (!fs::exists(cloud)) throw std::runtime_error(cloud.string() + ": missing (not a finished run folder?)");
  if (!fs::exists(cracks)) throw std::runtime_error(cracks.string() + ": missing (not a finished run folder?)");
  const io::PointCloud pc = io::readPly(cloud.string());
  r.cloud.reserve(pc.xyz.size());
  for (const auto& p : pc.xyz) r.cloud.push_back(p.cast<double>());
  if (pc.has("nx") && pc.has("ny") && pc.has("nz")) {
    const auto &nx = pc.field("nx"), &ny = pc.field("ny"), &nz = pc.field("nz");
    r.normals.reserve(pc.xyz.size());
    for (std::size_t i = 0; i < pc.xyz.size(); ++i) {
      Vec3 n(nx[i], ny[i], nz[i]);
      r.normals.push_back(n.norm() > 0 ? Vec3(n.normalized()) : Vec3::UnitZ());
    }
  }
  r.inventory = measure::readInventoryJson(cracks.string());
  const fs::path meas = d / "07-measurement";
  if (fs::is_directory(meas))
    for (const auto& e : fs::directory_iterator(meas)) {
      const std::string name = e.path().filename().string();
      if (name.rfind("crackmap_", 0) == 0 && e.path().extension() == ".svg") r.crackmap_svgs.push_back(e.path().string());
    }
  std::sort(r.crackmap_svgs.begin(), r.crackmap_svgs.end());
  const fs::path manifest = d / "manifest.json";
  if (fs::exists(manifest)) {
    std::ifstream in(manifest);
    nlohmann::json j;
    try {
      in >> j;
      if (j.contains("inputs") && j["inputs"].contains("gt") && j["inputs"]["gt"].is_string())
        r.gt_dir = j["inputs"]["gt"].get<std::string>();
      // The manifest keeps the path as given, relative to where `run` was started: try the run
      // folder and the two above it.
      const fs::path g(r.gt_dir);
      if (!r.gt_dir.empty() && g.is_relative() && !fs::exists(g / "gt_body.tum"))
        for (const fs::path& base : {d, d.parent_path(), d.parent_path().parent_path()})
          if (fs::exists(base / g / "gt_body.tum")) {
            r.gt_dir = (base / g).lexically_normal().string();
            break;
          }
    } catch (const std::exception&) {
      // An unreadable manifest only loses the GT link (eval needs it, compare does not).
    }
  }
  return r;
}

std::vector<GrowthCrack> growthCracks(const measure::CrackInventory& inv, const Pose& T) {
  std::vector<GrowthCrack> out;
  for (const auto& c : inv.cracks) {
    GrowthCrack g;
    g.id = c.id;
    for (const Vec3& p : c.polyline) g.polyline.push_back(T * p);
    for (const auto& s : c.stations) {
      GrowthStation gs;
      gs.id = s.id;
      gs.s_mm = s.s_mm;
      gs.p = T * s.p_world;
      gs.width_mm = s.width_mm;
      gs.uncertainty_mm = std::isfinite(s.uncertainty_mm) ? s.uncertainty_mm : 0.0;
      gs.measured = s.measured() && std::isfinite(s.width_mm);
      g.stations.push_back(gs);
    }
    std::sort(g.stations.begin(), g.stations.end(),
              [](const GrowthStation& x, const GrowthStation& y) { return x.s_mm < y.s_mm; });
    out.push_back(std::move(g));
  }
  return out;
}

CompareResult compareRuns(const RunData& a, const RunData& b, const CompareOptions& o) {
  o.check();
  CompareResult res;
  // Thinning by stride keeps the registration's time bounded on full clouds.
  auto thin = [&](const std::vector<Vec3>& p, const std::vector<Vec3>& n, std::vector<Vec3>* np) {
    const std::size_t k = std::max<std::size_t>(1, p.size() / o.max_cloud_points);
    std::vector<Vec3> out;
    for (std::size_t i = 0; i < p.size(); i += k) {
      out.push_back(p[i]);
      if (np && !n.empty()) np->push_back(n[i]);
    }
    return out;
  };
  std::vector<Vec3> na;
  const std::vector<Vec3> pa = thin(a.cloud, a.normals, &na), pb = thin(b.cloud, b.normals, nullptr);
  // The member: the box around A's cracks (registration grows it when it is degenerate).
  Box member;
  bool any = false;
  for (const auto& c : a.inventory.cracks)
    for (const Vec3& p : c.polyline) {
      if (!any) member.min = member.max = p;
      member.min = member.min.cwiseMin(p);
      member.max = member.max.cwiseMax(p);
      any = true;
    }
  if (!any) member = Box{};
  std::vector<Vec3> marks_a, marks_b;
  for (const auto& c : a.inventory.cracks) marks_a.insert(marks_a.end(), c.polyline.begin(), c.polyline.end());
  for (const auto& c : b.inventory.cracks) marks_b.insert(marks_b.end(), c.polyline.begin(), c.polyline.end());
  res.registration = registerClouds(pa, na, pb, member, o.registration, marks_a, marks_b);
  res.cracks_a = growthCracks(a.inventory, Pose::Identity());
  res.cracks_b = growthCracks(b.inventory, res.registration.T_a_b);

  std::vector<CrackLine> la, lb;
  for (const auto& c : res.cracks_a) la.push_back({c.id, c.polyline});
  for (const auto& c : res.cracks_b) lb.push_back({c.id, c.polyline});
  res.match = matchCracks(la, lb, o.matching);
  std::map<int, const GrowthCrack*> ga, gb;
  for (const auto& c : res.cracks_a) ga[c.id] = &c;
  for (const auto& c : res.cracks_b) gb[c.id] = &c;

  for (std::size_t i = 0; i < res.match.groups.size(); ++i) {
    CrackChange ch;
    ch.group = static_cast<int>(i);
    ch.match = res.match.groups[i];
    std::vector<const GrowthCrack*> ca, cb;
    std::size_t npts = 0, stations_a_measured = 0;
    for (int id : ch.match.a) {
      ca.push_back(ga[id]);
      const measure::Crack* c = findCrack(a.inventory, id);
      ch.max_width_a_mm = std::max(ch.max_width_a_mm, c->max_width_mm);
      ch.length_a_mm += c->length_mm;
      stations_a_measured += c->stations_measured;
      for (const Vec3& p : ga[id]->polyline) ch.centre += p, ++npts;
    }
    for (int id : ch.match.b) {
      cb.push_back(gb[id]);
      const measure::Crack* c = findCrack(b.inventory, id);
      ch.max_width_b_mm = std::max(ch.max_width_b_mm, c->max_width_mm);
      ch.length_b_mm += c->length_mm;
      ch.stations_b_measured += c->stations_measured;
      if (ch.match.a.empty())
        for (const Vec3& p : gb[id]->polyline) ch.centre += p, ++npts;
    }
    if (npts) ch.centre /= static_cast<double>(npts);
    if (ch.match.kind == "new") {
      const bool confirmed = ch.length_b_mm >= o.new_min_length_mm && ch.stations_b_measured >= o.new_min_stations;
      ch.status = confirmed ? "new" : "new-unconfirmed";
      if (confirmed) ++res.new_cracks;
    } else if (ch.match.kind == "vanished") {
      const bool confirmed = ch.length_a_mm >= o.new_min_length_mm && stations_a_measured >= o.new_min_stations;
      ch.status = confirmed ? "vanished" : "vanished-unconfirmed";
      if (confirmed) ++res.vanished;
    } else {
      ch.growth = groupGrowth(ca, cb, o.growth);
      bool extended = false, shortened = false;
      for (const auto& e : ch.growth.ends) {
        extended = extended || (e.significant && e.change_mm > 0);
        shortened = shortened || (e.significant && e.change_mm < 0);
      }
      if (ch.growth.width_trend == "widened" || extended) ch.status = "grown";
      else if (ch.growth.width_trend == "narrowed") ch.status = "narrowed";
      else if (shortened) ch.status = "shortened";
      else ch.status = "unchanged";
      if (ch.status == "grown") ++res.grown;
      if (ch.status == "unchanged") ++res.unchanged;
    }
    res.changes.push_back(std::move(ch));
  }
  return res;
}

nlohmann::json changesJson(const CompareResult& r, const RunData& a, const RunData& b, const CompareOptions& o) {
  const RegistrationResult& g = r.registration;
  nlohmann::json j;
  j["format"] = "crackscan-changes/1";
  j["before"] = {{"run", a.dir}, {"gt", a.gt_dir}, {"cracks", a.inventory.cracks.size()}};
  j["after"] = {{"run", b.dir}, {"gt", b.gt_dir}, {"cracks", b.inventory.cracks.size()}};
  j["frame"] = "A's world (the odometry frame of the --before run); B's cracks mapped by T_a_b";
  j["units"] = {{"points", "m"}, {"width", "mm"}, {"length", "mm"}};
  j["registration"] = {{"T_a_b", poseJson(g.T_a_b)},
                       {"T_a_b_coarse", poseJson(g.T_a_b_coarse)},
                       {"coarse_method", g.coarse_method},
                       {"coarse_score", g.coarse_score},
                       {"coarse_marks", g.coarse_marks},
                       {"ransac_found", g.ransac_found},
                       {"region_min", vec(g.region.min)},
                       {"region_max", vec(g.region.max)},
                       {"region_points_a", g.region_points_a},
                       {"region_points_b", g.region_points_b},
                       {"rms_mm", 1e3 * g.rms_m},
                       {"median_mm", 1e3 * g.median_m},
                       {"overlap", g.overlap},
                       {"condition", g.condition},
                       {"converged", g.converged},
                       {"quality", g.quality},
                       {"notes", g.notes}};
  j["options"] = {{"sigmas", o.growth.sigmas},
                  {"width_sigma_floor_mm", o.growth.width_sigma_floor_mm},
                  {"end_sigma_mm", o.growth.end_sigma_mm},
                  {"match_max_distance_mm", o.matching.max_distance_mm},
                  {"match_max_angle_deg", o.matching.max_angle_deg},
                  {"new_min_length_mm", o.new_min_length_mm},
                  {"new_min_stations", o.new_min_stations}};
  j["summary"] = {{"groups", r.changes.size()}, {"grown", r.grown},       {"new", r.new_cracks},
                  {"vanished", r.vanished},     {"unchanged", r.unchanged}, {"registration_quality", g.quality}};
  std::map<int, const GrowthCrack*> gb;
  for (const auto& c : r.cracks_b) gb[c.id] = &c;
  j["changes"] = nlohmann::json::array();
  for (const CrackChange& c : r.changes) {
    nlohmann::json e{{"group", c.group},
                     {"kind", c.match.kind},
                     {"status", c.status},
                     {"cracks_a", c.match.a},
                     {"cracks_b", c.match.b},
                     {"centre", vec(c.centre)},
                     {"length_a_mm", c.length_a_mm},
                     {"length_b_mm", c.length_b_mm},
                     {"max_width_a_mm", c.max_width_a_mm},
                     {"max_width_b_mm", c.max_width_b_mm},
                     {"stations_b_measured", c.stations_b_measured}};
    if (!c.match.a.empty() && !c.match.b.empty()) {
      const GroupGrowth& w = c.growth;
      e["width"] = {{"pairs", w.pairs},
                    {"significant_pairs", w.significant_pairs},
                    {"median_change_mm", w.median_change_mm},
                    {"mean_change_mm", w.mean_change_mm},
                    {"median_sigma_mm", w.median_sigma_mm},
                    {"sigma_of_median_mm", w.median_sigma_of_median_mm},
                    {"max_change_mm", w.max_change_mm},
                    {"trend", w.width_trend},
                    {"significant", w.width_significant}};
      e["ends"] = nlohmann::json::array();
      for (const auto& x : w.ends)
        e["ends"].push_back({{"crack_a", x.a_crack},
                             {"end", x.at_start ? "start" : "end"},
                             {"end_a", vec(x.end_a)},
                             {"end_b", vec(x.end_b)},
                             {"change_mm", x.change_mm},
                             {"sigma_mm", x.sigma_mm},
                             {"significant", x.significant}});
      e["stations"] = nlohmann::json::array();
      for (const auto& s : w.stations) {
        nlohmann::json st{{"crack_a", s.a_crack}, {"station_a", s.a_station}, {"s_mm", s.s_mm}, {"p", vec(s.p)},
                          {"width_a_mm", s.width_a_mm}, {"sigma_a_mm", round6(s.sigma_a_mm)}};
        if (s.b_crack >= 0) {
          st["crack_b"] = s.b_crack;
          st["width_b_mm"] = s.width_b_mm;
          st["sigma_b_mm"] = round6(s.sigma_b_mm);
          st["change_mm"] = s.change_mm;
          st["sigma_mm"] = round6(s.sigma_mm);
          st["distance_mm"] = s.distance_mm;
          st["significant"] = s.significant;
        }
        e["stations"].push_back(std::move(st));
      }
    }
    // Polylines of B (A's frame) for new cracks and the eval.
    e["polylines_b"] = nlohmann::json::array();
    for (int id : c.match.b) {
      nlohmann::json pl = nlohmann::json::array();
      const auto& pts = gb[id]->polyline;
      if (pts.empty()) continue;
      for (std::size_t k = 0; k < pts.size(); k += std::max<std::size_t>(1, pts.size() / 200)) pl.push_back(vec(pts[k]));
      pl.push_back(vec(pts.back()));
      e["polylines_b"].push_back({{"crack_b", id}, {"points", pl}});
    }
    j["changes"].push_back(std::move(e));
  }
  return j;
}

void writeCompareOutputs(const CompareResult& r, const RunData& a, const RunData& b, const CompareOptions& o,
                         const std::string& out_dir) {
  fs::create_directories(out_dir);
  const fs::path d(out_dir);
  writeFileAtomically((d / "changes.json").string(), changesJson(r, a, b, o).dump(1) + "\n");
  std::ostringstream csv;
  csv << "group,kind,status,crack_a,station_a,crack_b,s_mm,x,y,z,width_a_mm,sigma_a_mm,width_b_mm,sigma_b_mm,"
         "change_mm,sigma_mm,significant\n";
  csv.precision(6);
  for (const CrackChange& c : r.changes)
    for (const auto& s : c.growth.stations) {
      csv << c.group << "," << c.match.kind << "," << c.status << "," << s.a_crack << "," << s.a_station << ","
          << s.b_crack << "," << s.s_mm << "," << s.p.x() << "," << s.p.y() << "," << s.p.z() << "," << s.width_a_mm
          << "," << s.sigma_a_mm << ",";
      if (s.b_crack >= 0)
        csv << s.width_b_mm << "," << s.sigma_b_mm << "," << s.change_mm << "," << s.sigma_mm << ","
            << (s.significant ? 1 : 0) << "\n";
      else
        csv << ",,,,\n";
    }
  writeFileAtomically((d / "changes.csv").string(), csv.str());
  writeFileAtomically((d / "compare.html").string(), compareHtml(r, a, b));
}

}  // namespace crackscan::monitor
