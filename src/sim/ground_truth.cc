#include "sim/ground_truth.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "core/atomic_file.h"

namespace crackscan::sim {
namespace {

nlohmann::json vec(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

std::string primitiveTypeName(PrimitiveType t) {
  return t == PrimitiveType::kBox ? "box" : t == PrimitiveType::kPlane ? "plane" : "cylinder";
}

}  // namespace

std::vector<ReferenceStation> referenceStations(const Scene& scene, double spacing_mm) {
  std::vector<ReferenceStation> out;
  if (!(spacing_mm > 0)) throw std::invalid_argument("referenceStations: spacing_mm must be positive");
  for (const CrackGeometry& g : scene.cracks()) {
    if (g.points.size() < 2) continue;
    std::size_t j = 0;
    for (double s = 0; s <= g.length_mm() + 1e-9; s += spacing_mm) {
      while (j + 2 < g.arc_mm.size() && g.arc_mm[j + 1] < s) ++j;
      const double len = g.arc_mm[j + 1] - g.arc_mm[j];
      const double a = len > 0 ? std::clamp((s - g.arc_mm[j]) / len, 0.0, 1.0) : 0.0;
      ReferenceStation st;
      st.id = static_cast<int>(out.size());
      st.crack_id = g.id;
      st.crack = g.name;
      st.s_mm = s;
      st.p_world = g.points[j] + a * (g.points[j + 1] - g.points[j]);
      st.n_world = (a < 0.5 ? g.normals[j] : g.normals[j + 1]);
      st.width_mm = g.width_mm[j] + a * (g.width_mm[j + 1] - g.width_mm[j]);
      st.depth_mm = g.depth_mm[j] + a * (g.depth_mm[j + 1] - g.depth_mm[j]);
      out.push_back(st);
    }
  }
  return out;
}

void writeCracksJson(const Scene& scene, const std::string& path) {
  nlohmann::json j;
  j["units"] = {{"points", "m (world)"}, {"width", "mm"}, {"depth", "mm"}, {"arc", "mm"}};
  j["cracks"] = nlohmann::json::array();
  for (const CrackGeometry& g : scene.cracks()) {
    nlohmann::json c;
    c["id"] = g.id;
    c["name"] = g.name;
    c["host"] = scene.spec().primitives[g.host].name;
    c["length_mm"] = g.length_mm();
    const auto [wmin, wmax] = std::minmax_element(g.width_mm.begin(), g.width_mm.end());
    c["width_min_mm"] = *wmin;
    c["width_max_mm"] = *wmax;
    nlohmann::json pts = nlohmann::json::array();
    for (std::size_t i = 0; i < g.points.size(); ++i)
      pts.push_back({{"p", vec(g.points[i])}, {"n", vec(g.normals[i])}, {"width_mm", g.width_mm[i]},
                     {"depth_mm", g.depth_mm[i]}, {"s_mm", g.arc_mm[i]}});
    c["polyline"] = std::move(pts);
    j["cracks"].push_back(std::move(c));
  }
  nlohmann::json d = nlohmann::json::array();
  static const char* kinds[] = {"joint", "pen", "shadow", "marker"};
  for (const auto& ds : scene.spec().distractors) {
    nlohmann::json e{{"name", ds.name}, {"type", kinds[static_cast<int>(ds.type)]},
                     {"host", scene.spec().primitives[ds.host].name}, {"width_mm", ds.width_mm}};
    e["points"] = nlohmann::json::array();
    for (const Vec3& p : ds.points) e["points"].push_back(vec(p));
    d.push_back(std::move(e));
  }
  j["distractors"] = std::move(d);
  writeFileAtomically(path, j.dump(1) + "\n");
}

void writeStationsCsv(const std::vector<ReferenceStation>& stations, const std::string& path) {
  std::ostringstream os;
  os << "id,crack_id,crack,s_mm,x,y,z,nx,ny,nz,width_mm,depth_mm\n";
  char buf[512];
  for (const auto& s : stations) {
    std::snprintf(buf, sizeof(buf), "%d,%d,%s,%.3f,%.6f,%.6f,%.6f,%.5f,%.5f,%.5f,%.4f,%.3f\n", s.id, s.crack_id,
                  s.crack.c_str(), s.s_mm, s.p_world.x(), s.p_world.y(), s.p_world.z(), s.n_world.x(), s.n_world.y(),
                  s.n_world.z(), s.width_mm, s.depth_mm);
    os << buf;
  }
  writeFileAtomically(path, os.str());
}

void writeStationsJson(const std::vector<ReferenceStation>& stations, const std::string& path) {
  nlohmann::json j;
  j["units"] = {{"p", "m (world)"}, {"s", "mm"}, {"width", "mm"}, {"depth", "mm"}};
  j["stations"] = nlohmann::json::array();
  for (const auto& s : stations)
    j["stations"].push_back({{"id", s.id}, {"crack_id", s.crack_id}, {"crack", s.crack}, {"s_mm", s.s_mm},
                             {"p", vec(s.p_world)}, {"n", vec(s.n_world)}, {"width_mm", s.width_mm},
                             {"depth_mm", s.depth_mm}});
  writeFileAtomically(path, j.dump(1) + "\n");
}

void writeObjectJson(const SceneSpec& spec, const std::string& path) {
  nlohmann::json j;
  j["scene"] = spec.name;
  j["objects"] = nlohmann::json::array();
  j["primitives"] = nlohmann::json::array();
  for (const auto& p : spec.primitives) {
    nlohmann::json e{{"name", p.name}, {"type", primitiveTypeName(p.type)},
                     {"center", vec(p.T_world_local.translation())},
                     {"material", spec.materials[p.material].name},
                     {"concrete", spec.materials[p.material].is_concrete}};
    const Eigen::Matrix3d R = p.T_world_local.linear();
    e["rotation"] = {vec(R.row(0)), vec(R.row(1)), vec(R.row(2))};
    if (p.type == PrimitiveType::kCylinder) {
      e["radius_mm"] = p.radius * 1000;
      e["height_mm"] = p.height * 1000;
    } else {
      e["size_mm"] = vec(p.size * 1000);
    }
    j["primitives"].push_back(e);
    if (!p.is_object) continue;
    if (p.type == PrimitiveType::kBox) {
      std::vector<double> ext{p.size.x() * 1000, p.size.y() * 1000, p.size.z() * 1000};
      std::sort(ext.begin(), ext.end());
      e["length_mm"] = ext[2];
      e["width_mm"] = ext[1];
      e["thickness_mm"] = ext[0];
    } else if (p.type == PrimitiveType::kCylinder) {
      e["diameter_mm"] = 2000 * p.radius;
    }
    j["objects"].push_back(e);
  }
  writeFileAtomically(path, j.dump(1) + "\n");
}

}  // namespace crackscan::sim
