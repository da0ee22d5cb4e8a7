#include "measure/evaluate.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"
#include "fusion/semantic_eval.h"

namespace crackscan::measure {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double pointSegmentDistance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

// Distance from p to a polyline (a single point: to that point).
double polylineDistance(const Vec3& p, const std::vector<Vec3>& line) {
  double d = line.size() == 1 ? (p - line[0]).norm() : std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < line.size(); ++i) d = std::min(d, pointSegmentDistance(p, line[i - 1], line[i]));
  return d;
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return 0;
  double s = 0;
  for (double x : v) s += x;
  return s / v.size();
}
double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::vector<GtStation> readStationsJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open reference stations");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.contains("stations") || !j["stations"].is_array()) throw std::runtime_error(path + ": no 'stations' array");
  std::vector<GtStation> out;
  for (std::size_t k = 0; k < j["stations"].size(); ++k) {
    const auto& s = j["stations"][k];
    try {
      GtStation g;
      g.id = s.at("id").get<int>();
      g.crack_id = s.at("crack_id").get<int>();
      g.crack = s.value("crack", std::string());
      g.s_mm = s.at("s_mm").get<double>();
      const auto& p = s.at("p");
      g.p_world = Vec3(p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>());
      if (s.contains("n")) g.n_world = Vec3(s["n"].at(0).get<double>(), s["n"].at(1).get<double>(), s["n"].at(2).get<double>());
      g.width_mm = s.at("width_mm").get<double>();
      out.push_back(g);
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error(path + ": stations[" + std::to_string(k) + "]: " + e.what());
    }
  }
  return out;
}

std::vector<GtStation> readStationsCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open reference stations");
  std::string line;
  std::getline(in, line);  // header: id,crack_id,crack,s_mm,x,y,z,nx,ny,nz,width_mm,depth_mm
  std::vector<GtStation> out;
  int row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (line.empty()) continue;
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) c.push_back(cell);
    if (c.size() < 11) throw std::runtime_error(path + ": line " + std::to_string(row) + ": expected 12 columns");
    try {
      GtStation g;
      g.id = std::stoi(c[0]);
      g.crack_id = std::stoi(c[1]);
      g.crack = c[2];
      g.s_mm = std::stod(c[3]);
      g.p_world = Vec3(std::stod(c[4]), std::stod(c[5]), std::stod(c[6]));
      g.n_world = Vec3(std::stod(c[7]), std::stod(c[8]), std::stod(c[9]));
      g.width_mm = std::stod(c[10]);
      out.push_back(g);
    } catch (const std::exception&) {
      throw std::runtime_error(path + ": line " + std::to_string(row) + ": bad number");
    }
  }
  return out;
}

Vec3 vec3(const nlohmann::json& a, const std::string& what) {
  if (!a.is_array() || a.size() != 3) throw std::runtime_error(what + ": expected [x, y, z]");
  return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()};
}

// Distractors from cracks.json and the 12 edges of every box in object.json (both optional).
std::vector<GtFeature> readFeatures(const fs::path& d) {
  std::vector<GtFeature> out;
  std::error_code ec;
  const fs::path cj = d / "cracks.json";
  try {
    std::ifstream in(cj);
    const auto j = nlohmann::json::parse(in);
    for (const auto& x : j.value("distractors", nlohmann::json::array())) {
      GtFeature f;
      f.name = x.value("name", std::string("?"));
      f.type = x.value("type", std::string("distractor"));
      f.width_mm = x.value("width_mm", 0.0);
      for (const auto& q : x.at("points")) f.polyline.push_back(vec3(q, cj.string() + ": distractor " + f.name));
      if (!f.polyline.empty()) out.push_back(std::move(f));
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(cj.string() + ": distractors: " + e.what());
  }
  const fs::path oj = d / "object.json";
  if (!fs::is_regular_file(oj, ec)) return out;
  try {
    std::ifstream in(oj);
    const auto j = nlohmann::json::parse(in);
    for (const auto& o : j.value("objects", nlohmann::json::array())) {
      if (o.value("type", std::string()) != "box") continue;
      const Vec3 c = vec3(o.at("center"), oj.string() + ": center");
      const Vec3 h = 0.5e-3 * vec3(o.at("size_mm"), oj.string() + ": size_mm");
      Mat3 R = Mat3::Identity();
      if (o.contains("rotation"))
        for (int r = 0; r < 3; ++r) R.row(r) = vec3(o["rotation"][static_cast<std::size_t>(r)], oj.string() + ": rotation").transpose();
      auto corner = [&](int i) {
        return Vec3(c + R * Vec3((i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(), (i & 4 ? 1 : -1) * h.z()));
      };
      for (int a = 0; a < 8; ++a)
        for (int bit = 1; bit < 8; bit <<= 1)
          if (!(a & bit)) out.push_back({o.value("name", std::string("object")) + " edge", "edge", {corner(a), corner(a | bit)}, 0.0});
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(oj.string() + ": " + e.what());
  }
  return out;
}

// Distance from p to a feature's outline (line: centre line minus half the width; marker: disc rim).
double featureDistance(const Vec3& p, const GtFeature& f) {
  return std::max(0.0, polylineDistance(p, f.polyline) - 0.5e-3 * f.width_mm);
}

}  // namespace

GroundTruth readGroundTruth(const std::string& dir) {
  GroundTruth gt;
  const fs::path d(dir);
  std::error_code ec;
  if (fs::is_regular_file(d / "stations.json", ec))
    gt.stations = readStationsJson((d / "stations.json").string());
  else if (fs::is_regular_file(d / "stations.csv", ec))
    gt.stations = readStationsCsv((d / "stations.csv").string());
  else
    throw std::runtime_error(dir + ": no stations.json or stations.csv (simulator ground truth)");
  if (!fs::is_regular_file(d / "cracks.json", ec)) throw std::runtime_error(dir + ": no cracks.json");
  for (const auto& c : fusion::readGtCracks((d / "cracks.json").string())) {
    GtCrack g;
    g.id = c.id;
    g.name = c.name;
    g.polyline = c.points;
    g.width_mm = c.width_mm;
    for (std::size_t i = 1; i < g.polyline.size(); ++i) g.length_mm += (g.polyline[i] - g.polyline[i - 1]).norm() * 1e3;
    gt.cracks.push_back(std::move(g));
  }
  gt.features = readFeatures(d);
  return gt;
}

void EvaluationOptions::check() const {
  if (!(match_radius_mm > 0)) throw std::invalid_argument("EvaluationOptions.match_radius_mm must be positive");
  for (std::size_t i = 0; i < width_class_edges_mm.size(); ++i)
    if (!(width_class_edges_mm[i] > 0) || (i && !(width_class_edges_mm[i] > width_class_edges_mm[i - 1])))
      throw std::invalid_argument("EvaluationOptions.width_class_edges_mm must be positive and increasing");
}

void InViewOptions::check() const {
  if (!(max_incidence_deg > 0 && max_incidence_deg <= 90))
    throw std::invalid_argument("InViewOptions.max_incidence_deg must be in (0, 90]");
  if (!(max_footprint_mm_per_px > 0)) throw std::invalid_argument("InViewOptions.max_footprint_mm_per_px must be positive");
  if (!(min_depth_m > 0)) throw std::invalid_argument("InViewOptions.min_depth_m must be positive");
  if (!(border_px >= 0)) throw std::invalid_argument("InViewOptions.border_px must be >= 0");
  if (!(occlusion_tolerance_mm >= 0)) throw std::invalid_argument("InViewOptions.occlusion_tolerance_mm must be >= 0");
}

InViewResult stationsInView(const std::vector<GtStation>& stations, const std::vector<Pose>& T_world_camera,
                            const CameraModel& camera, const InViewOptions& o, const RaycastFn& raycast) {
  o.check();
  if (camera.width <= 0 || camera.height <= 0)
    throw std::invalid_argument("stationsInView: the camera model has no image size");
  const std::size_t n = stations.size();
  InViewResult r;
  r.in_view.assign(n, false);
  r.views.assign(n, 0);
  r.reason.assign(n, T_world_camera.empty() ? "no-views" : "out-of-frame");
  // Crack direction at each station from its neighbours along the same crack (by arc length):
  // the footprint that limits a width measurement is the one across the crack.
  std::map<int, std::vector<std::size_t>> by_crack;
  for (std::size_t i = 0; i < n; ++i) by_crack[stations[i].crack_id].push_back(i);
  std::vector<Vec3> tangent(n, Vec3::Zero());
  for (auto& [id, idx] : by_crack) {
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return stations[a].s_mm < stations[b].s_mm; });
    for (std::size_t k = 0; k < idx.size() && idx.size() > 1; ++k) {
      const Vec3& a = stations[idx[k == 0 ? 0 : k - 1]].p_world;
      const Vec3& b = stations[idx[k + 1 < idx.size() ? k + 1 : k]].p_world;
      if ((b - a).norm() > 1e-9) tangent[idx[k]] = (b - a).normalized();
    }
  }
  const double cos_max = std::cos(o.max_incidence_deg * M_PI / 180.0);
  const double tol = o.occlusion_tolerance_mm * 1e-3;
  constexpr double kStep = 1e-3;  // [m] offset whose image gives the footprint
  std::vector<Pose> T_camera_world(T_world_camera.size());
  for (std::size_t v = 0; v < T_world_camera.size(); ++v) T_camera_world[v] = T_world_camera[v].inverse();
  for (std::size_t i = 0; i < n; ++i) {
    const GtStation& g = stations[i];
    Vec3 nrm = Vec3::Zero();
    if (g.n_world.norm() > 0.5) nrm = g.n_world.normalized();
    // Unit vector on the surface across the crack (any in-plane direction when unknown).
    Vec3 across = nrm.cross(tangent[i]);
    if (across.norm() < 1e-6) across = nrm.unitOrthogonal();
    across.normalize();
    int best = 0;  // how far the closest view got: 0 frame, 1 facing, 2 footprint, 3 occlusion, 4 seen
    for (std::size_t v = 0; v < T_world_camera.size(); ++v) {
      const Vec3 p_cam = T_camera_world[v] * g.p_world;
      const auto px = camera.project(p_cam, o.min_depth_m);
      if (!px || !camera.inImage(*px, o.border_px)) continue;
      best = std::max(best, 1);
      const Vec3 cam = T_world_camera[v].translation();
      const double range = (cam - g.p_world).norm();
      if (!(range > 0)) continue;
      const Vec3 to_cam = (cam - g.p_world) / range;
      if (nrm.norm() > 0 && nrm.dot(to_cam) < cos_max) continue;
      best = std::max(best, 2);
      const auto px2 = camera.project(T_camera_world[v] * (g.p_world + kStep * across), o.min_depth_m);
      const double px_per_step = px2 ? (*px2 - *px).norm() : 0.0;
      if (!(px_per_step > 0) || kStep * 1e3 / px_per_step > o.max_footprint_mm_per_px) continue;
      best = std::max(best, 3);
      if (raycast) {
        const auto hit = raycast(cam, -to_cam, range + tol);
        if (hit && *hit < range - tol) continue;
      }
      best = 4;
      ++r.views[i];
    }
    static const char* kReason[] = {"out-of-frame", "facing-away", "too-coarse", "occluded", "in-view"};
    if (!T_world_camera.empty()) r.reason[i] = kReason[best];
    r.in_view[i] = best == 4;
    r.stations_in_view += r.in_view[i];
  }
  return r;
}

EvaluationResult evaluateInventory(const CrackInventory& inv, const GroundTruth& gt, const EvaluationOptions& o) {
  o.check();
  if (!o.in_view.empty() && o.in_view.size() != gt.stations.size())
    throw std::invalid_argument("EvaluationOptions.in_view has " + std::to_string(o.in_view.size()) +
                                " entries for " + std::to_string(gt.stations.size()) + " reference stations");
  EvaluationResult r;
  r.reference_stations = gt.stations.size();
  r.cracks_reference = gt.cracks.size();
  std::vector<const Station*> all;
  for (const auto& c : inv.cracks)
    for (const auto& s : c.stations) all.push_back(&s);
  const double mr = o.match_radius_mm * 1e-3;
  std::vector<double> ae, re, aem, rem, aep, rep, dist;
  std::map<std::string, std::set<int>> matches;
  for (std::size_t gi = 0; gi < gt.stations.size(); ++gi) {
    const GtStation& g = gt.stations[gi];
    EvaluationRow row;
    if (!o.in_view.empty()) {
      row.in_view = o.in_view[gi];
    } else if (o.camera.width > 0) {
      row.in_view = false;
      for (const auto& v : inv.views) {
        const Vec3 cam = v.T_world_camera.translation();
        const Vec3 to_cam = (cam - g.p_world).normalized();
        if (g.n_world.norm() > 0.5 && g.n_world.normalized().dot(to_cam) < std::cos(o.max_view_angle_deg * M_PI / 180))
          continue;
        const auto px = o.camera.project(v.T_world_camera.inverse() * g.p_world, 0.05);
        if (px && o.camera.inImage(*px, 2.0)) {
          row.in_view = true;
          break;
        }
      }
    }
    if (row.in_view) ++r.reference_in_view;
    row.gt_id = g.id;
    row.crack = g.crack;
    row.reference_mm = g.width_mm;
    row.calculated_mm = kNaN;
    row.status = "unmatched";
    const Station* best = nullptr;
    double bd = mr;
    for (const Station* s : all) {
      const double d = (s->p_world - g.p_world).norm();
      if (d <= bd) bd = d, best = s;
    }
    if (best) {
      row.matched = true;
      row.station_id = best->id;
      row.crack_id = best->crack_id;
      row.distance_mm = bd * 1e3;
      row.status = best->status;
      ++r.matched;
      if (best->measured()) {
        row.measured = true;
        if (row.in_view) ++r.measured_in_view;
        row.calculated_mm = best->width_mm;
        row.uncertainty_mm = best->uncertainty_mm;
        row.ae_mm = std::abs(best->width_mm - g.width_mm);
        row.re = g.width_mm > 0 ? row.ae_mm / g.width_mm : 0.0;
        ++r.measured;
        ae.push_back(row.ae_mm);
        re.push_back(row.re);
        aem.push_back(std::abs(best->width_mask_mm - g.width_mm));
        rem.push_back(g.width_mm > 0 ? aem.back() / g.width_mm : 0.0);
        aep.push_back(std::abs(best->width_profile_mm - g.width_mm));
        rep.push_back(g.width_mm > 0 ? aep.back() / g.width_mm : 0.0);
        dist.push_back(row.distance_mm);
        matches[g.crack].insert(best->crack_id);
      }
    }
    r.rows.push_back(row);
  }
  r.share_measured_all = r.reference_stations ? static_cast<double>(r.measured) / r.reference_stations : 0.0;
  r.share_measured = r.reference_in_view ? static_cast<double>(r.measured_in_view) / r.reference_in_view : 0.0;
  r.share_measured_in_view = r.share_measured;
  // Breakdown by the true width of the station.
  std::vector<double> edges = {0.0};
  edges.insert(edges.end(), o.width_class_edges_mm.begin(), o.width_class_edges_mm.end());
  edges.push_back(std::numeric_limits<double>::infinity());
  for (std::size_t k = 0; k + 1 < edges.size(); ++k) {
    WidthClassEvaluation c;
    c.lo_mm = edges[k];
    c.hi_mm = edges[k + 1];
    std::vector<double> cae, cre;
    for (const auto& row : r.rows) {
      if (row.reference_mm < c.lo_mm || row.reference_mm >= c.hi_mm) continue;
      ++c.reference;
      c.in_view += row.in_view;
      c.measured_in_view += row.in_view && row.measured;
      if (row.measured) cae.push_back(row.ae_mm), cre.push_back(row.re);
    }
    c.share_measured = c.in_view ? static_cast<double>(c.measured_in_view) / c.in_view : 0.0;
    c.measured = cae.size();
    c.mean_abs_error_mm = mean(cae);
    c.mean_rel_error = mean(cre);
    r.width_classes.push_back(c);
  }
  r.mean_abs_error_mm = mean(ae);
  r.median_abs_error_mm = median(ae);
  r.max_error_mm = ae.empty() ? 0.0 : *std::max_element(ae.begin(), ae.end());
  r.mean_rel_error = mean(re);
  r.mean_abs_error_mask_mm = mean(aem);
  r.mean_rel_error_mask = mean(rem);
  r.mean_abs_error_profile_mm = mean(aep);
  r.mean_rel_error_profile = mean(rep);
  r.mean_match_distance_mm = mean(dist);
  // Cross-track position error of every measured station.
  std::vector<double> pos;
  std::map<std::string, std::size_t> causes;
  for (const Station* s : all) {
    if (!s->measured()) continue;
    ++r.stations_total;
    double d = std::numeric_limits<double>::infinity();
    for (const auto& c : gt.cracks)
      if (c.polyline.size() > 1) d = std::min(d, polylineDistance(s->p_world, c.polyline));
    if (d > mr) {
      ++r.stations_off_crack;
      const GtFeature* cause = nullptr;
      double best = mr;
      for (const auto& f : gt.features) {
        const double df = featureDistance(s->p_world, f);
        if (df <= best) best = df, cause = &f;
      }
      ++causes[cause ? cause->name + " (" + cause->type + ")" : std::string("elsewhere")];
      continue;
    }
    pos.push_back(d * 1e3);
  }
  r.off_crack_causes.assign(causes.begin(), causes.end());
  std::stable_sort(r.off_crack_causes.begin(), r.off_crack_causes.end(),
                   [](const auto& a, const auto& b) { return a.second > b.second; });
  r.mean_position_error_mm = mean(pos);
  r.median_position_error_mm = median(pos);
  r.max_position_error_mm = pos.empty() ? 0.0 : *std::max_element(pos.begin(), pos.end());
  for (const auto& c : gt.cracks) {
    const auto it = matches.find(c.name);
    std::vector<int> ids;
    if (it != matches.end()) ids.assign(it->second.begin(), it->second.end());
    if (!ids.empty()) ++r.cracks_found;
    r.crack_matches.emplace_back(c.name, ids);
    CrackEvaluation ce;
    ce.name = c.name;
    for (double w : c.width_mm) ce.max_width_mm = std::max(ce.max_width_mm, w);
    for (std::size_t gi = 0; gi < gt.stations.size(); ++gi) {
      if (gt.stations[gi].crack != c.name) continue;
      const EvaluationRow& row = r.rows[gi];
      ce.max_width_mm = std::max(ce.max_width_mm, row.reference_mm);
      ++ce.reference;
      ce.in_view += row.in_view;
      ce.matched += row.matched;
      ce.measured += row.measured;
    }
    ce.found = ce.matched > 0;
    r.cracks.push_back(ce);
  }
  return r;
}

nlohmann::json evaluationHeadlineJson(const EvaluationResult& r) {
  return {{"reference_stations", r.reference_stations}, {"measured", r.measured},
          {"share_measured", r.share_measured}, {"reference_in_view", r.reference_in_view},
          {"share_measured_in_view", r.share_measured_in_view}, {"mean_abs_error_mm", r.mean_abs_error_mm},
          {"mean_rel_error", r.mean_rel_error}, {"max_error_mm", r.max_error_mm},
          {"mean_abs_error_mask_mm", r.mean_abs_error_mask_mm},
          {"mean_abs_error_profile_mm", r.mean_abs_error_profile_mm},
          {"mean_rel_error_mask", r.mean_rel_error_mask},
          {"mean_rel_error_profile", r.mean_rel_error_profile},
          {"mean_position_error_mm", r.mean_position_error_mm},
          {"median_position_error_mm", r.median_position_error_mm},
          {"stations_off_crack", r.stations_off_crack}, {"cracks_found", r.cracks_found},
          {"cracks_reference", r.cracks_reference}};
}

void writeEvaluationJson(const EvaluationResult& r, const std::string& path) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  nlohmann::json j;
  j["units"] = {{"widths", "mm"}, {"distances", "mm"}, {"re", "fraction"}};
  j["summary"] = {{"reference_stations", r.reference_stations},
                  {"matched", r.matched},
                  {"measured", r.measured},
                  {"reference_in_view", r.reference_in_view},
                  {"measured_in_view", r.measured_in_view},
                  {"share_measured", r.share_measured},
                  {"share_measured_all", r.share_measured_all},
                  {"share_measured_in_view", r.share_measured_in_view},
                  {"mean_abs_error_mm", r.mean_abs_error_mm},
                  {"median_abs_error_mm", r.median_abs_error_mm},
                  {"mean_rel_error", r.mean_rel_error},
                  {"max_error_mm", r.max_error_mm},
                  {"mean_abs_error_mask_mm", r.mean_abs_error_mask_mm},
                  {"mean_rel_error_mask", r.mean_rel_error_mask},
                  {"mean_abs_error_profile_mm", r.mean_abs_error_profile_mm},
                  {"mean_rel_error_profile", r.mean_rel_error_profile},
                  {"mean_position_error_mm", r.mean_position_error_mm},
                  {"median_position_error_mm", r.median_position_error_mm},
                  {"max_position_error_mm", r.max_position_error_mm},
                  {"mean_match_distance_mm", r.mean_match_distance_mm},
                  {"stations_measured_total", r.stations_total},
                  {"stations_off_crack", r.stations_off_crack},
                  {"cracks_reference", r.cracks_reference},
                  {"cracks_found", r.cracks_found}};
  nlohmann::json cm = nlohmann::json::object();
  for (const auto& [name, ids] : r.crack_matches) cm[name] = ids;
  j["crack_matches"] = std::move(cm);
  nlohmann::json oc = nlohmann::json::array();
  for (const auto& [name, n] : r.off_crack_causes) oc.push_back({{"near", name}, {"stations", n}});
  j["off_crack_causes"] = std::move(oc);
  nlohmann::json cr = nlohmann::json::array();
  for (const auto& c : r.cracks)
    cr.push_back({{"name", c.name}, {"max_width_mm", c.max_width_mm}, {"reference", c.reference},
                  {"in_view", c.in_view}, {"matched", c.matched}, {"measured", c.measured}, {"found", c.found}});
  j["cracks"] = std::move(cr);
  nlohmann::json wc = nlohmann::json::array();
  for (const auto& c : r.width_classes)
    wc.push_back({{"lo_mm", c.lo_mm}, {"hi_mm", num(c.hi_mm)}, {"reference", c.reference}, {"in_view", c.in_view},
                  {"measured_in_view", c.measured_in_view}, {"share_measured", c.share_measured},
                  {"measured", c.measured}, {"mean_abs_error_mm", c.mean_abs_error_mm},
                  {"mean_rel_error", c.mean_rel_error}});
  j["width_classes"] = std::move(wc);
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& w : r.rows)
    rows.push_back({{"id", w.gt_id}, {"crack", w.crack}, {"reference_mm", w.reference_mm},
                    {"calculated_mm", num(w.calculated_mm)}, {"ae_mm", w.measured ? num(w.ae_mm) : nlohmann::json()},
                    {"re", w.measured ? num(w.re) : nlohmann::json()}, {"uncertainty_mm", num(w.uncertainty_mm)},
                    {"in_view", w.in_view}, {"station_id", w.station_id}, {"crack_id", w.crack_id}, {"distance_mm", w.distance_mm},
                    {"status", w.status}});
  j["table6"] = std::move(rows);
  writeFileAtomically(path, j.dump(1) + "\n");
}

}  // namespace crackscan::measure
