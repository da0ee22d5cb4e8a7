// The crack inventory's files: cracks.json (write and read back), cracks.csv and cracks.geojson.
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"
#include "core/pose_json.h"
#include "core/time.h"
#include "measure/inventory.h"

namespace crackscan::measure {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

nlohmann::json vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
nlohmann::json vec(const Vec2& v) { return {v.x(), v.y()}; }
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

double readNum(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || j[key].is_null()) return kNaN;
  return j[key].get<double>();
}
Vec3 readVec3(const nlohmann::json& j) { return Vec3(j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()); }
Vec2 readVec2(const nlohmann::json& j) { return Vec2(j.at(0).get<double>(), j.at(1).get<double>()); }

/// The width estimates a Station and a StationView share (null = NaN = not measured).
template <class W>
void readWidths(const nlohmann::json& j, W& w) {
  w.width_mm = readNum(j, "width_mm");
  w.width_mask_mm = readNum(j, "width_mask_mm");
  w.width_profile_mm = readNum(j, "width_profile_mm");
}

}  // namespace

void writeInventoryJson(const CrackInventory& inv, const std::string& path, const RunFrames& frames) {
  nlohmann::json j;
  j["units"] = {{"positions", "m (world)"}, {"widths", "mm"}, {"s", "mm"}, {"length", "mm"}, {"pixels", "px"},
                {"footprint", "mm/px"}, {"angles", "deg"}, {"stamp", "s (camera clock)"}};
  j["frame"] = frameStatementJson(frames, false);
  j["width_method"] = inv.width_method;
  j["spacing_mm"] = inv.spacing_mm;
  j["summary"] = {{"cracks", inv.cracks.size()}, {"stations", inv.stations()}, {"stations_measured", inv.stationsMeasured()}};
  nlohmann::json vs = nlohmann::json::array();
  for (const auto& v : inv.views) {
    vs.push_back({{"index", v.index}, {"stamp", formatStampSeconds6(v.stamp)}, {"stamp_ns", v.stamp},
                  {"image", v.image}, {"mask", v.mask}, {"samples", v.samples}, {"good_samples", v.good_samples},
                  {"T_world_camera", poseToJson(v.T_world_camera)}});
  }
  j["views"] = std::move(vs);
  nlohmann::json cs = nlohmann::json::array();
  for (const auto& c : inv.cracks) {
    nlohmann::json jc{{"id", c.id}, {"length_mm", c.length_mm}, {"max_width_mm", c.max_width_mm},
                      {"mean_width_mm", c.mean_width_mm}, {"stations_measured", c.stations_measured},
                      {"views", c.views}};
    nlohmann::json pl = nlohmann::json::array();
    for (const Vec3& p : c.polyline) pl.push_back(vec(p));
    jc["polyline"] = std::move(pl);
    nlohmann::json ss = nlohmann::json::array();
    for (const auto& s : c.stations) {
      nlohmann::json js{{"id", s.id}, {"s_mm", s.s_mm}, {"p", vec(s.p_world)}, {"n", vec(s.n_world)},
                        {"tangent", vec(s.tangent)}, {"width_mm", num(s.width_mm)},
                        {"uncertainty_mm", num(s.uncertainty_mm)}, {"width_mask_mm", num(s.width_mask_mm)},
                        {"width_profile_mm", num(s.width_profile_mm)},
                        {"best_footprint_mm_per_px", s.best_footprint_mm_per_px}, {"views_used", s.views_used},
                        {"views_seen", s.views_seen}, {"status", s.status}};
      nlohmann::json jv = nlohmann::json::array();
      for (const auto& v : s.views)
        jv.push_back({{"view", v.view}, {"pixel", vec(v.pixel)}, {"edge_left_px", vec(v.edge_left_px)},
                      {"edge_right_px", vec(v.edge_right_px)}, {"width_mm", num(v.width_mm)},
                      {"width_mask_mm", num(v.width_mask_mm)}, {"width_profile_mm", num(v.width_profile_mm)},
                      {"footprint_mm_per_px", v.footprint_mm_per_px}, {"view_angle_deg", v.view_angle_deg},
                      {"range_m", v.range_m}, {"weight", v.weight}, {"used", v.used}, {"status", v.status}});
      js["views"] = std::move(jv);
      ss.push_back(std::move(js));
    }
    jc["stations"] = std::move(ss);
    cs.push_back(std::move(jc));
  }
  j["cracks"] = std::move(cs);
  writeFileAtomically(path, j.dump(1) + "\n");
}

CrackInventory readInventoryJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open crack inventory");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not valid JSON (" + e.what() + ")");
  }
  CrackInventory inv;
  std::string where = path;
  try {
    inv.width_method = j.value("width_method", std::string("profile"));
    inv.spacing_mm = j.value("spacing_mm", 10.0);
    if (j.contains("views"))
      for (std::size_t k = 0; k < j["views"].size(); ++k) {
        where = path + ": views[" + std::to_string(k) + "]";
        const auto& jv = j["views"][k];
        ViewInfo v;
        v.index = jv.at("index").get<int>();
        v.stamp = jv.at("stamp_ns").get<TimeNs>();
        v.image = jv.value("image", std::string());
        v.mask = jv.value("mask", std::string());
        v.samples = jv.value("samples", std::size_t{0});
        v.good_samples = jv.value("good_samples", std::size_t{0});
        v.T_world_camera = poseFromJson(jv.at("T_world_camera"), where + ".T_world_camera");
        inv.views.push_back(v);
      }
    if (!j.contains("cracks") || !j["cracks"].is_array()) throw std::runtime_error(path + ": no 'cracks' array");
    for (std::size_t ci = 0; ci < j["cracks"].size(); ++ci) {
      where = path + ": cracks[" + std::to_string(ci) + "]";
      const auto& jc = j["cracks"][ci];
      Crack c;
      c.id = jc.at("id").get<int>();
      c.length_mm = jc.at("length_mm").get<double>();
      c.max_width_mm = jc.value("max_width_mm", 0.0);
      c.mean_width_mm = jc.value("mean_width_mm", 0.0);
      c.stations_measured = jc.value("stations_measured", std::size_t{0});
      c.views = jc.value("views", std::vector<int>{});
      for (const auto& p : jc.at("polyline")) c.polyline.push_back(readVec3(p));
      for (std::size_t si = 0; si < jc.at("stations").size(); ++si) {
        where = path + ": cracks[" + std::to_string(ci) + "].stations[" + std::to_string(si) + "]";
        const auto& js = jc["stations"][si];
        Station s;
        s.id = js.at("id").get<int>();
        s.crack_id = c.id;
        s.s_mm = js.at("s_mm").get<double>();
        s.p_world = readVec3(js.at("p"));
        s.n_world = readVec3(js.at("n"));
        s.tangent = readVec3(js.at("tangent"));
        readWidths(js, s);
        s.uncertainty_mm = readNum(js, "uncertainty_mm");
        s.best_footprint_mm_per_px = js.value("best_footprint_mm_per_px", 0.0);
        s.views_used = js.value("views_used", std::size_t{0});
        s.views_seen = js.value("views_seen", std::size_t{0});
        s.status = js.at("status").get<std::string>();
        for (const auto& jv : js.value("views", nlohmann::json::array())) {
          StationView v;
          v.view = jv.at("view").get<int>();
          v.pixel = readVec2(jv.at("pixel"));
          v.edge_left_px = readVec2(jv.at("edge_left_px"));
          v.edge_right_px = readVec2(jv.at("edge_right_px"));
          readWidths(jv, v);
          v.footprint_mm_per_px = jv.value("footprint_mm_per_px", 0.0);
          v.view_angle_deg = jv.value("view_angle_deg", 0.0);
          v.range_m = jv.value("range_m", 0.0);
          v.weight = jv.value("weight", 0.0);
          v.used = jv.value("used", false);
          v.status = jv.value("status", std::string());
          s.views.push_back(v);
        }
        c.stations.push_back(std::move(s));
      }
      inv.cracks.push_back(std::move(c));
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(where + ": " + e.what());
  }
  return inv;
}

void writeInventoryCsv(const CrackInventory& inv, const std::string& path) {
  std::ostringstream os;
  os << "crack_id,station_id,s_mm,x,y,z,width_mm,uncertainty_mm,width_mask_mm,width_profile_mm,views_used,"
        "views_seen,best_footprint_mm_per_px,status\n";
  char buf[512];
  auto f = [](double v) { return std::isfinite(v) ? v : std::nan(""); };
  for (const auto& c : inv.cracks)
    for (const auto& s : c.stations) {
      std::snprintf(buf, sizeof(buf), "%d,%d,%.2f,%.6f,%.6f,%.6f,%.4f,%.4f,%.4f,%.4f,%zu,%zu,%.4f,%s\n", c.id, s.id,
                    s.s_mm, s.p_world.x(), s.p_world.y(), s.p_world.z(), f(s.width_mm), f(s.uncertainty_mm),
                    f(s.width_mask_mm), f(s.width_profile_mm), s.views_used, s.views_seen, s.best_footprint_mm_per_px,
                    s.status.c_str());
      os << buf;
    }
  writeFileAtomically(path, os.str());
}

std::string widthClassLabel(double max_width_mm, std::size_t stations_measured) {
  if (stations_measured == 0 || !std::isfinite(max_width_mm)) return "unmeasured";
  static const double edges[] = {0.1, 0.2, 0.3, 0.5, 1.0};
  static const char* const labels[] = {"<0.1", "0.1-0.2", "0.2-0.3", "0.3-0.5", "0.5-1.0", ">1.0"};
  std::size_t k = 0;
  while (k < 5 && max_width_mm >= edges[k]) ++k;
  return labels[k];
}

void writeInventoryGeojson(const CrackInventory& inv, const std::string& path, const RunFrames& frames) {
  const OutputFrame& f = frames.exports;
  // 0.01 mm: below the 0.1 mm LAS grid, and short text.
  const double grid = 1e5 / f.unitsPerMetre();  // steps per file unit
  auto position = [&](const Vec3& p_world) {
    const Vec3 p = f.fromWorld(p_world);
    return nlohmann::json{std::round(p.x() * grid) / grid, std::round(p.y() * grid) / grid,
                          std::round(p.z() * grid) / grid};
  };
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  nlohmann::json features = nlohmann::json::array();
  for (const auto& c : inv.cracks) {
    nlohmann::json coords = nlohmann::json::array();
    for (const Vec3& p : c.polyline) {
      coords.push_back(position(p));
      const Vec3 q = f.fromWorld(p);
      lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
    }
    nlohmann::json geometry;  // null: a crack without a centre line
    if (coords.size() >= 2) geometry = {{"type", "LineString"}, {"coordinates", coords}};
    else if (coords.size() == 1) geometry = {{"type", "Point"}, {"coordinates", coords[0]}};
    features.push_back({{"type", "Feature"},
                        {"id", c.id},
                        {"geometry", geometry},
                        {"properties",
                         {{"id", c.id},
                          {"length_mm", c.length_mm},
                          {"max_width_mm", c.max_width_mm},
                          {"mean_width_mm", c.mean_width_mm},
                          {"stations", c.stations.size()},
                          {"stations_measured", c.stations_measured},
                          {"width_class", widthClassLabel(c.max_width_mm, c.stations_measured)},
                          {"views", c.views.size()}}}});
  }
  nlohmann::json j{{"type", "FeatureCollection"}};
  if (lo.allFinite()) j["bbox"] = {lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()};
  // RFC 7946 positions are WGS84 lon/lat unless agreed otherwise (section 4): these are not; the
  // foreign member "frame" says what they are.
  j["frame"] = frameStatementJson(frames, true);
  j["units"] = {{"coordinates", f.units}, {"length", "mm"}, {"widths", "mm"}};
  j["width_method"] = inv.width_method;
  j["features"] = std::move(features);
  writeFileAtomically(path, j.dump(1) + "\n");
}

}  // namespace crackscan::measure
