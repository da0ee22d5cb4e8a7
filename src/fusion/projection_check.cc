#include "fusion/projection_check.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

namespace crackscan::fusion {

std::vector<Station> readStations(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot open " + path);
  std::string line;
  std::getline(f, line);
  if (line.rfind("id,crack_id,crack,s_mm,x,y,z,nx,ny,nz,width_mm", 0) != 0)
    throw std::runtime_error(path + ": unexpected header '" + line + "'");
  std::vector<Station> out;
  int lineno = 1;
  while (std::getline(f, line)) {
    ++lineno;
    if (line.empty()) continue;
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) c.push_back(cell);
    if (c.size() < 11) throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected 12 columns");
    try {
      Station s;
      s.id = std::stoi(c[0]);
      s.crack_id = std::stoi(c[1]);
      s.crack = c[2];
      s.p_world = Vec3(std::stod(c[4]), std::stod(c[5]), std::stod(c[6]));
      s.n_world = Vec3(std::stod(c[7]), std::stod(c[8]), std::stod(c[9])).normalized();
      s.width_mm = std::stod(c[10]);
      out.push_back(s);
    } catch (const std::exception&) {
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": bad number in '" + line + "'");
    }
  }
  return out;
}

void ProjectionCheckOptions::check() const {
  if (!(line_half_length_m > 0)) throw std::invalid_argument("ProjectionCheckOptions.line_half_length_m must be > 0");
  if (border_px < 0) throw std::invalid_argument("ProjectionCheckOptions.border_px must be >= 0");
  if (!(max_incidence_deg > 0 && max_incidence_deg <= 90))
    throw std::invalid_argument("ProjectionCheckOptions.max_incidence_deg must be in (0, 90]");
  if (!(min_depth_m > 0 && max_depth_m > min_depth_m))
    throw std::invalid_argument("ProjectionCheckOptions: need 0 < min_depth_m < max_depth_m");
}

double distanceToPolyline(const Vec2& u, const std::vector<Vec2>& line) {
  if (line.empty()) return std::numeric_limits<double>::infinity();
  if (line.size() == 1) return (u - line[0]).norm();
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < line.size(); ++i) {
    const Vec2 a = line[i], d = line[i + 1] - a;
    const double l2 = d.squaredNorm();
    const double t = l2 > 0 ? std::clamp((u - a).dot(d) / l2, 0.0, 1.0) : 0.0;
    best = std::min(best, (u - (a + t * d)).norm());
  }
  return best;
}

std::vector<StationObservation> checkProjections(const std::vector<Station>& stations, const std::vector<GtCrack>& cracks,
                                                 const std::vector<CheckView>& views, const CameraModel& camera,
                                                 const ProjectionCheckOptions& o, const StationVisibility& visible) {
  o.check();
  const double cos_max = std::cos(o.max_incidence_deg * 3.14159265358979323846 / 180.0);
  // Centre-line pieces around each station (world), by station index.
  std::vector<std::vector<Vec3>> pieces(stations.size());
  for (std::size_t s = 0; s < stations.size(); ++s) {
    const Station& st = stations[s];
    const GtCrack* crack = nullptr;
    for (const auto& c : cracks)
      if (c.id == st.crack_id) crack = &c;
    if (!crack) throw std::invalid_argument("station " + std::to_string(st.id) + ": no crack with id " +
                                            std::to_string(st.crack_id) + " in cracks.json");
    for (const auto& p : crack->points)
      if ((p - st.p_world).norm() <= o.line_half_length_m) pieces[s].push_back(p);
  }
  std::vector<StationObservation> out;
  for (std::size_t v = 0; v < views.size(); ++v) {
    const Pose Tt_inv = views[v].T_world_camera_true.inverse(), Te_inv = views[v].T_world_camera_est.inverse();
    const Vec3 cam = views[v].T_world_camera_true.translation();
    for (std::size_t s = 0; s < stations.size(); ++s) {
      const Station& st = stations[s];
      const Vec3 pc = Tt_inv * st.p_world;
      if (pc.z() < o.min_depth_m || pc.z() > o.max_depth_m) continue;
      const Vec3 to_cam = (cam - st.p_world).normalized();
      if (st.n_world.dot(to_cam) < cos_max) continue;  // back face or too grazing
      const auto ut = camera.project(pc);
      if (!ut || !camera.inImage(*ut, o.border_px)) continue;
      if (visible && !visible(st, views[v].T_world_camera_true)) continue;
      const auto ue = camera.project(Te_inv * st.p_world);
      if (!ue) continue;
      std::vector<Vec2> line;
      for (const auto& p : pieces[s]) {
        const auto u = camera.project(Tt_inv * p);
        if (u) line.push_back(*u);
      }
      StationObservation ob;
      ob.station = st.id;
      ob.view = v;
      ob.line_px = distanceToPolyline(*ue, line);
      ob.point_px = (*ue - *ut).norm();
      ob.depth_m = pc.z();
      out.push_back(ob);
    }
  }
  return out;
}

FusedKeyframes readFusedKeyframes(const std::string& images_json, const Trajectory& truth, const Pose& T_gt_est) {
  nlohmann::json ij;
  {
    std::ifstream f(images_json);
    try {
      f >> ij;
    } catch (const std::exception& e) {
      throw std::runtime_error(images_json + ": not JSON (" + e.what() + ")");
    }
  }
  FusedKeyframes r;
  for (const auto& e : ij.at("images")) {
    if (e.value("status", "") != "fused" || !e.contains("T_world_camera")) continue;
    const std::string stamp = e.at("stamp").get<std::string>();
    // "<s>.<6 decimals>": whole microseconds (a double round trip can land 1 ns before the pose).
    const auto dot = stamp.find('.');
    const TimeNs t = std::stoll(stamp.substr(0, dot)) * kNsPerSecond +
                     (dot == std::string::npos ? 0 : std::stoll((stamp.substr(dot + 1) + "000000").substr(0, 6)) * 1000);
    const auto T_true = truth.tryAt(t);
    if (!T_true) {
      ++r.without_truth;
      continue;
    }
    const auto& jt = e["T_world_camera"]["t"];
    const auto& jq = e["T_world_camera"]["q_xyzw"];
    const Pose T_est = makePose(Quat(jq[3].get<double>(), jq[0].get<double>(), jq[1].get<double>(), jq[2].get<double>()),
                                Vec3(jt[0].get<double>(), jt[1].get<double>(), jt[2].get<double>()));
    r.views.push_back({stamp, T_gt_est * T_est, *T_true});
  }
  return r;
}

DistanceSummary summarizeDistances(std::vector<double> v) {
  DistanceSummary d;
  d.n = v.size();
  if (v.empty()) return d;
  std::sort(v.begin(), v.end());
  d.median = v[v.size() / 2];
  d.p95 = v[std::min(v.size() - 1, static_cast<std::size_t>(0.95 * v.size()))];
  d.max = v.back();
  return d;
}

nlohmann::json toJson(const DistanceSummary& d) {
  nlohmann::json j{{"n", d.n}};
  if (d.n == 0) return j;
  j["median"] = d.median;
  j["p95"] = d.p95;
  j["max"] = d.max;
  return j;
}

ProjectionSummary summarizeProjections(const std::vector<StationObservation>& observations) {
  ProjectionSummary s;
  std::vector<double> line, point;
  std::size_t within1 = 0;
  std::set<int> seen;
  for (const auto& o : observations) {
    line.push_back(o.line_px);
    point.push_back(o.point_px);
    within1 += o.line_px <= 1.0;
    seen.insert(o.station);
  }
  s.stations_seen = seen.size();
  s.line_px = summarizeDistances(std::move(line));
  s.point_px = summarizeDistances(std::move(point));
  s.within_1px_fraction = observations.empty() ? 0.0 : static_cast<double>(within1) / observations.size();
  return s;
}

}  // namespace crackscan::fusion
