#include "sim/epoch.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>

#include "sim/motion.h"
#include "sim/noise.h"

namespace crackscan::sim {
namespace {

// Stream tags (SplitMix64::mix) so the drawn change and the recording never share numbers.
constexpr std::uint64_t kChangeStream = 0xE90C0001ULL;
constexpr std::uint64_t kRecordingStream = 0xE90C0002ULL;
constexpr std::uint64_t kSensorStream = 0xE90C0003ULL;

struct Draw {
  SplitMix64 g;
  explicit Draw(std::uint64_t seed) : g(seed) {}
  double uniform(double a, double b) { return a + (b - a) * g.uniform(); }
  double sym(double a) { return uniform(-a, a); }
  int index(std::size_t n) { return std::min(static_cast<int>(n) - 1, static_cast<int>(g.uniform() * n)); }
};

nlohmann::json vec(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

double segmentDistance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  const double L2 = d.squaredNorm();
  const double t = L2 > 0 ? std::clamp((p - a).dot(d) / L2, 0.0, 1.0) : 0.0;
  return (p - (a + t * d)).norm();
}

/// [m] from p to the nearest crack footprint or look-alike line of the scene (markers: centres).
double clearance(const Scene& scene, const Vec3& p) {
  double best = 1e9;
  for (std::size_t i = 0; i < scene.cracks().size(); ++i)
    best = std::min(best, scene.signedDistanceToCrack(p, static_cast<int>(i)));
  for (const auto& d : scene.spec().distractors) {
    if (d.points.size() == 1) best = std::min(best, (p - d.points[0]).norm() - 0.5e-3 * d.width_mm);
    for (std::size_t j = 0; j + 1 < d.points.size(); ++j)
      best = std::min(best, segmentDistance(p, d.points[j], d.points[j + 1]) - 0.5e-3 * d.width_mm);
  }
  return best;
}

/// Camera positions the recording passes: the waypoints, or the ellipse at its lowest, mean and
/// highest height (the height cycle's phase along the loop is not assumed).
std::vector<Vec3> pathSamples(const TrajectorySpec& t) {
  std::vector<Vec3> out;
  for (const auto& w : t.waypoints) out.push_back(w.position);
  if (!t.waypoints.empty()) return out;
  for (int i = 0; i < 72; ++i) {
    const double phi = 2 * M_PI * i / 72;
    for (const double dz : {-t.height_amplitude, 0.0, t.height_amplitude})
      out.emplace_back(t.center.x() + t.radius_x * std::cos(phi), t.center.y() + t.radius_y * std::sin(phi),
                       t.height + dz);
  }
  return out;
}

/// True when some path sample within max_range_m sees p (outward normal n) at most
/// max_view_angle_deg off the normal: the new line will be imaged, not hidden under the member.
bool seenFromPath(const Vec3& p, const Vec3& n, const std::vector<Vec3>& path, const EpochOptions& o) {
  const double cmin = std::cos(o.max_view_angle_deg * M_PI / 180.0);
  for (const Vec3& c : path) {
    const Vec3 d = c - p;
    const double L = d.norm();
    if (L > 1e-6 && L <= o.max_view_range_m && n.dot(d) >= cmin * L) return true;
  }
  return path.empty();
}

/// A line of `length_mm` on the surface beside a crack of `scene` (drawn), as control points every
/// ~10 mm, seen from the path; empty when the draw found no free place. `placed` are lines placed
/// before in this epoch.
std::vector<Vec3> placeLine(const Scene& scene, Draw& r, double length_mm, const EpochOptions& o,
                            const std::vector<std::vector<Vec3>>& placed, int* host) {
  const std::vector<Vec3> path = pathSamples(scene.spec().trajectory);
  std::vector<int> anchors;
  for (const auto& g : scene.cracks())
    if (g.length_mm() >= 40 && g.points.size() >= 3) anchors.push_back(g.id);
  if (anchors.empty()) return {};
  for (int attempt = 0; attempt < 60; ++attempt) {
    const CrackGeometry& g = scene.cracks()[anchors[r.index(anchors.size())]];
    const double s = r.uniform(0.2, 0.8) * g.length_mm();
    std::size_t j = 1;
    while (j + 2 < g.points.size() && g.arc_mm[j] < s) ++j;
    const Vec3 n = g.normals[j];
    const Vec3 t = (g.points[j + 1] - g.points[j - 1]).normalized();
    const Vec3 lateral = n.cross(t).normalized() * (r.uniform(0, 1) < 0.5 ? -1.0 : 1.0);
    const auto side = scene.walkOnSurface(g.host, g.points[j], lateral, r.uniform(o.offset_min_mm, o.offset_max_mm));
    if (side.empty()) continue;
    const Vec3 centre = side.back();
    const double turn = r.sym(35.0) * M_PI / 180.0;
    const Vec3 dir = Eigen::AngleAxisd(turn, n) * t;
    std::vector<Vec3> n_fwd, n_back;
    const auto fwd = scene.walkOnSurface(g.host, centre, dir, 0.5 * length_mm, &n_fwd);
    const auto back = scene.walkOnSurface(g.host, centre, -dir, 0.5 * length_mm, &n_back);
    if (fwd.size() < 0.4 * length_mm || back.size() < 0.4 * length_mm) continue;  // ran off the surface
    bool seen = true;
    for (std::size_t i = 0; seen && i < fwd.size(); i += 10) seen = seenFromPath(fwd[i], n_fwd[i], path, o);
    for (std::size_t i = 0; seen && i < back.size(); i += 10) seen = seenFromPath(back[i], n_back[i], path, o);
    if (!seen || !seenFromPath(fwd.back(), n_fwd.back(), path, o) || !seenFromPath(back.back(), n_back.back(), path, o))
      continue;
    std::vector<Vec3> line;
    for (std::size_t i = back.size(); i-- > 0;)
      if (i % 10 == 9 || i + 1 == back.size()) line.push_back(back[i]);
    line.push_back(centre);
    for (std::size_t i = 0; i < fwd.size(); ++i)
      if (i % 10 == 9 || i + 1 == fwd.size()) line.push_back(fwd[i]);
    bool free = true;
    for (const Vec3& p : line) {
      if (clearance(scene, p) < o.clearance_mm * 1e-3) free = false;
      for (const auto& other : placed)
        for (std::size_t k = 0; free && k + 1 < other.size(); ++k)
          if (segmentDistance(p, other[k], other[k + 1]) < o.clearance_mm * 1e-3) free = false;
      if (!free) break;
    }
    if (!free) continue;
    *host = g.host;
    return line;
  }
  return {};
}

CrackSpec* findCrack(SceneSpec& s, const std::string& name) {
  for (auto& k : s.cracks)
    if (k.name == name) return &k;
  return nullptr;
}

/// True when the first (at_start) or last point of crack `id` lies on another crack: a node of a
/// crack network, which does not grow on its own.
bool endIsNode(const Scene& scene, int id, bool at_start, double distance_mm) {
  const CrackGeometry& g = scene.cracks()[id];
  const Vec3 p = at_start ? g.points.front() : g.points.back();
  for (std::size_t i = 0; i < scene.cracks().size(); ++i)
    if (static_cast<int>(i) != id && scene.signedDistanceToCrack(p, static_cast<int>(i)) < distance_mm * 1e-3)
      return true;
  return false;
}

std::string crackStatusName(bool present_base, bool present_now, bool changed) {
  if (!present_now) return "removed";
  if (!present_base) return "new";
  return changed ? "grown" : "unchanged";
}

}  // namespace

void EpochOptions::check() const {
  auto bad = [](const char* f, const char* why) { throw std::invalid_argument(std::string(f) + ": " + why); };
  if (!(width_add_min_mm >= 0 && width_add_max_mm >= width_add_min_mm)) bad("width_add_*_mm", "need 0 <= min <= max");
  if (!(extend_min_mm >= 0 && extend_max_mm >= extend_min_mm)) bad("extend_*_mm", "need 0 <= min <= max");
  if (new_cracks < 0) bad("new_cracks", "must not be negative");
  if (new_pen_lines < 0) bad("new_pen_lines", "must not be negative");
  if (!(new_width_min_mm > 0 && new_width_max_mm >= new_width_min_mm)) bad("new_width_*_mm", "need 0 < min <= max");
  if (!(new_length_min_mm >= 20 && new_length_max_mm >= new_length_min_mm)) bad("new_length_*_mm", "need 20 <= min <= max");
  if (!(clearance_mm >= 0)) bad("clearance_mm", "must not be negative");
  if (!(offset_min_mm > 0 && offset_max_mm >= offset_min_mm)) bad("offset_*_mm", "need 0 < min <= max");
  if (!(max_view_angle_deg > 0 && max_view_angle_deg < 90)) bad("max_view_angle_deg", "must be in (0, 90)");
  if (!(max_view_range_m > 0)) bad("max_view_range_m", "must be positive");
  if (!(path_offset_m >= 0 && look_at_offset_m >= 0)) bad("path_offset_m", "must not be negative");
  if (!(path_radius_rel >= 0 && path_radius_rel < 0.5)) bad("path_radius_rel", "must be in [0, 0.5)");
  if (!(light_intensity_rel >= 0 && light_intensity_rel < 1)) bad("light_intensity_rel", "must be in [0, 1)");
}

EpochSpec defaultEpoch(const SceneSpec& previous, int epoch, const EpochOptions& o) {
  o.check();
  if (epoch < 1) throw std::invalid_argument("epoch: must be >= 1, got " + std::to_string(epoch));
  Draw r(SplitMix64::mix(SplitMix64::mix(previous.geometry_seed, kChangeStream), static_cast<std::uint64_t>(epoch)));
  const Scene scene(std::make_shared<const SceneSpec>(previous));
  EpochSpec e;
  e.epoch = epoch;
  const int n = static_cast<int>(previous.cracks.size());
  const int unchanged = n >= o.unchanged_min_cracks ? r.index(n) : -1;
  for (int i = 0; i < n; ++i) {
    CrackChangeSpec c;
    c.crack = previous.cracks[i].name;
    // Drawn for every crack, so leaving one unchanged does not shift the others' numbers.
    c.width_add_mm = r.uniform(o.width_add_min_mm, o.width_add_max_mm);
    c.extend_start_mm = r.uniform(o.extend_min_mm, o.extend_max_mm);
    c.extend_end_mm = r.uniform(o.extend_min_mm, o.extend_max_mm);
    if (i == unchanged) continue;
    if (endIsNode(scene, i, true, o.node_distance_mm)) c.extend_start_mm = 0;
    if (endIsNode(scene, i, false, o.node_distance_mm)) c.extend_end_mm = 0;
    e.cracks.push_back(c);
  }
  // New lines keep clear of the growth drawn above too (its path along the end directions).
  std::vector<std::vector<Vec3>> placed;
  for (const auto& c : e.cracks) {
    const CrackGeometry* g = nullptr;
    for (const auto& k : scene.cracks())
      if (k.name == c.crack) g = &k;
    if (!g || g->points.size() < 3) continue;
    const std::size_t m = g->points.size(), q = std::min<std::size_t>(15, m - 1);
    for (const bool at_start : {true, false}) {
      const double len = at_start ? c.extend_start_mm : c.extend_end_mm;
      if (len <= 0) continue;
      const Vec3 end = at_start ? g->points.front() : g->points.back();
      const Vec3 dir = at_start ? Vec3(g->points[0] - g->points[q]) : Vec3(g->points[m - 1] - g->points[m - 1 - q]);
      auto path = scene.walkOnSurface(g->host, end, dir, len);
      path.insert(path.begin(), end);
      placed.push_back(std::move(path));
    }
  }
  for (int i = 0; i < o.new_cracks; ++i) {
    int host = 0;
    const auto line = placeLine(scene, r, r.uniform(o.new_length_min_mm, o.new_length_max_mm), o, placed, &host);
    if (line.size() < 2) continue;
    placed.push_back(line);
    CrackSpec k;
    k.name = "E" + std::to_string(epoch) + "-N" + std::to_string(i + 1);
    k.host = host;
    k.points = line;
    const double peak = r.uniform(o.new_width_min_mm, o.new_width_max_mm);
    for (std::size_t j = 0; j < line.size(); ++j) {
      const double u = line.size() > 1 ? static_cast<double>(j) / (line.size() - 1) : 0.5;
      k.width_mm.push_back(peak * (0.6 + 0.4 * std::sin(M_PI * u)));  // tapers to 60 % at the tips
      k.depth_mm.push_back(8.0 * k.width_mm.back());
    }
    k.meander_mm = 1.5;
    k.meander_wavelength_mm = 50.0;
    e.new_cracks.push_back(std::move(k));
  }
  // Pen marks come and go: the ones an earlier drawn epoch added are gone.
  const std::string own = "E" + std::to_string(epoch - 1) + "-P";
  for (const auto& d : previous.distractors)
    if (epoch > 1 && d.name.rfind(own, 0) == 0) e.removed_distractors.push_back(d.name);
  for (int i = 0; i < o.new_pen_lines; ++i) {
    int host = 0;
    const auto line = placeLine(scene, r, r.uniform(60.0, 120.0), o, placed, &host);
    if (line.size() < 2) continue;
    placed.push_back(line);
    DistractorSpec d;
    d.name = "E" + std::to_string(epoch) + "-P" + std::to_string(i + 1);
    d.type = DistractorType::kPen;
    d.host = host;
    d.points = {line.front(), line.back()};  // a ruled line
    if (line.size() > 2) d.points.insert(d.points.begin() + 1, line[line.size() / 2]);
    d.width_mm = 0.7;
    d.color_rgb = Vec3(0.05, 0.08, 0.3);
    d.lidar_reflectivity = -1;
    e.new_distractors.push_back(std::move(d));
  }
  return e;
}

SceneSpec applyEpoch(const SceneSpec& scene, const EpochSpec& e) {
  SceneSpec s = scene;
  s.epochs.clear();
  const std::string w = "epochs[" + std::to_string(e.epoch - 1) + "]";
  for (std::size_t j = 0; j < e.removed_cracks.size(); ++j) {
    auto it = std::find_if(s.cracks.begin(), s.cracks.end(), [&](const CrackSpec& k) { return k.name == e.removed_cracks[j]; });
    if (it == s.cracks.end())
      throw std::invalid_argument(w + ".removed_cracks[" + std::to_string(j) + "]: no crack '" + e.removed_cracks[j] + "'");
    s.cracks.erase(it);
  }
  for (std::size_t j = 0; j < e.cracks.size(); ++j) {
    const CrackChangeSpec& c = e.cracks[j];
    CrackSpec* k = findCrack(s, c.crack);
    if (!k) throw std::invalid_argument(w + ".cracks[" + std::to_string(j) + "].crack: no crack '" + c.crack + "'");
    for (std::size_t i = 0; i < k->width_mm.size(); ++i) {
      const double w0 = k->width_mm[i];
      const double w1 = std::clamp(w0 * c.width_scale + c.width_add_mm, 0.01, 50.0);
      k->width_mm[i] = w1;
      k->depth_mm[i] *= w1 / w0;  // a wider crack is as dark: depth / width kept
    }
    k->extend_start_mm += c.extend_start_mm;
    k->extend_end_mm += c.extend_end_mm;
  }
  for (const auto& k : e.new_cracks) {
    if (findCrack(s, k.name)) throw std::invalid_argument(w + ".new_cracks: a crack '" + k.name + "' exists already");
    s.cracks.push_back(k);
  }
  for (std::size_t j = 0; j < e.removed_distractors.size(); ++j) {
    auto it = std::find_if(s.distractors.begin(), s.distractors.end(),
                           [&](const DistractorSpec& d) { return d.name == e.removed_distractors[j]; });
    if (it == s.distractors.end())
      throw std::invalid_argument(w + ".removed_distractors[" + std::to_string(j) + "]: no look-alike '" +
                                  e.removed_distractors[j] + "'");
    s.distractors.erase(it);
  }
  for (const auto& d : e.new_distractors) s.distractors.push_back(d);
  s.check();
  return s;
}

void varyRecording(SceneSpec& s, int epoch, std::uint64_t seed, const EpochOptions& o) {
  o.check();
  if (epoch < 1) return;
  Draw r(SplitMix64::mix(SplitMix64::mix(seed, kRecordingStream), static_cast<std::uint64_t>(epoch)));
  auto jitter = [&](double a) { return Vec3(r.sym(a), r.sym(a), r.sym(a)); };
  TrajectorySpec& t = s.trajectory;
  if (!t.waypoints.empty()) {
    for (auto& w : t.waypoints) {
      w.position += jitter(o.path_offset_m);
      w.look_at += jitter(o.look_at_offset_m);
    }
  } else {
    t.center.x() += r.sym(o.path_offset_m);
    t.center.y() += r.sym(o.path_offset_m);
    t.radius_x *= 1.0 + r.sym(o.path_radius_rel);
    t.radius_y *= 1.0 + r.sym(o.path_radius_rel);
    t.height += r.sym(o.path_offset_m);
    t.look_at += jitter(o.look_at_offset_m);
  }
  LightSpec& l = s.light;
  l.direction = (Eigen::AngleAxisd(r.sym(o.light_azimuth_deg) * M_PI / 180.0, Vec3::UnitZ()) * l.direction).normalized();
  l.intensity *= 1.0 + r.sym(o.light_intensity_rel);
  l.ambient *= 1.0 + r.sym(o.light_intensity_rel);
}

std::uint64_t epochSensorSeed(std::uint64_t seed, int epoch) {
  if (epoch <= 0) return seed;
  return SplitMix64::mix(SplitMix64::mix(seed, kSensorStream), static_cast<std::uint64_t>(epoch));
}

SceneSpec sceneAtEpoch(const SceneSpec& scene, int epoch, std::uint64_t seed, const EpochOptions& o,
                       std::vector<EpochSpec>* applied) {
  if (epoch < 0) throw std::invalid_argument("epoch: must not be negative, got " + std::to_string(epoch));
  SceneSpec s = scene;
  s.epochs.clear();
  std::vector<EpochSpec> used;
  for (int k = 1; k <= epoch; ++k) {
    const EpochSpec e = k <= static_cast<int>(scene.epochs.size()) ? scene.epochs[k - 1] : defaultEpoch(s, k, o);
    s = applyEpoch(s, e);
    used.push_back(e);
  }
  varyRecording(s, epoch, seed, o);
  if (applied) *applied = used;
  return s;
}

nlohmann::json toJson(const EpochSpec& e, const SceneSpec& scene) {
  auto host = [&](int i) { return i >= 0 && i < static_cast<int>(scene.primitives.size()) ? scene.primitives[i].name : ""; };
  nlohmann::json j{{"epoch", e.epoch}, {"removed_cracks", e.removed_cracks}, {"removed_distractors", e.removed_distractors}};
  j["cracks"] = nlohmann::json::array();
  for (const auto& c : e.cracks)
    j["cracks"].push_back({{"crack", c.crack}, {"width_scale", c.width_scale}, {"width_add_mm", c.width_add_mm},
                           {"extend_start_mm", c.extend_start_mm}, {"extend_end_mm", c.extend_end_mm}});
  j["new_cracks"] = nlohmann::json::array();
  for (const auto& k : e.new_cracks) {
    nlohmann::json pts = nlohmann::json::array();
    for (const auto& p : k.points) pts.push_back(vec(p));
    j["new_cracks"].push_back({{"name", k.name}, {"host", host(k.host)}, {"points", pts}, {"width_mm", k.width_mm},
                               {"depth_mm", k.depth_mm}, {"meander_mm", k.meander_mm}});
  }
  j["new_distractors"] = nlohmann::json::array();
  static const char* kinds[] = {"joint", "pen", "shadow", "marker"};
  for (const auto& d : e.new_distractors) {
    nlohmann::json pts = nlohmann::json::array();
    for (const auto& p : d.points) pts.push_back(vec(p));
    j["new_distractors"].push_back({{"name", d.name}, {"type", kinds[static_cast<int>(d.type)]}, {"host", host(d.host)},
                                    {"points", pts}, {"width_mm", d.width_mm}});
  }
  return j;
}

nlohmann::json changeTruthJson(const SceneSpec& base, const SceneSpec& current, int epoch, std::uint64_t seed,
                               const std::vector<EpochSpec>& applied) {
  SceneSpec b = base;
  b.epochs.clear();
  const Scene scene_base(std::make_shared<const SceneSpec>(b));
  const Scene scene_now(std::make_shared<const SceneSpec>(current));
  // Width law since epoch 0 (or since the crack appeared): w = w_0 * scale + add.
  std::map<std::string, std::pair<double, double>> law;
  for (const auto& e : applied)
    for (const auto& c : e.cracks) {
      auto& [scale, add] = law.try_emplace(c.crack, 1.0, 0.0).first->second;
      scale *= c.width_scale;
      add = add * c.width_scale + c.width_add_mm;
    }
  std::map<std::string, const CrackGeometry*> before, now;
  for (const auto& g : scene_base.cracks()) before[g.name] = &g;
  for (const auto& g : scene_now.cracks()) now[g.name] = &g;
  std::set<std::string> names;
  for (const auto& kv : before) names.insert(kv.first);
  for (const auto& kv : now) names.insert(kv.first);

  nlohmann::json j;
  j["format"] = "crackscan-change-truth/1";
  j["epoch"] = epoch;
  j["base_epoch"] = 0;
  j["seed"] = seed;
  j["sensor_seed"] = epochSensorSeed(seed, epoch);
  j["units"] = {{"points", "m (world)"}, {"width", "mm"}, {"extension", "mm (arc length along the surface)"}};
  j["cracks"] = nlohmann::json::array();
  for (const auto& name : names) {
    const CrackGeometry* g0 = before.count(name) ? before[name] : nullptr;
    const CrackGeometry* g1 = now.count(name) ? now[name] : nullptr;
    const auto it = law.find(name);
    const double scale = it == law.end() ? 1.0 : it->second.first, add = it == law.end() ? 0.0 : it->second.second;
    const CrackGeometry* g = g1 ? g1 : g0;
    // Growth since epoch 0 (a new crack: since it appeared, i.e. the growth it was given since).
    double ext_start = g1 ? g1->extension_start_mm - (g0 ? g0->extension_start_mm : 0.0) : 0.0;
    double ext_end = g1 ? g1->extension_end_mm - (g0 ? g0->extension_end_mm : 0.0) : 0.0;
    if (g1 && !g0) {
      ext_start = g1->extension_start_mm;
      ext_end = g1->extension_end_mm;
    }
    const bool changed = scale != 1.0 || add != 0.0 || ext_start > 1e-9 || ext_end > 1e-9;
    nlohmann::json c{{"name", name},
                     {"status", crackStatusName(g0 != nullptr, g1 != nullptr, changed)},
                     {"width_scale", scale},
                     {"width_add_mm", add},
                     {"extension_start_mm", ext_start},
                     {"extension_end_mm", ext_end},
                     {"host", current.primitives[g->host].name}};
    if (g1) {
      c["length_mm"] = g1->length_mm();
      c["width_max_mm"] = *std::max_element(g1->width_mm.begin(), g1->width_mm.end());
      c["start"] = vec(g1->points.front());
      c["end"] = vec(g1->points.back());
    }
    if (g0) {
      c["length_base_mm"] = g0->length_mm();
      c["width_max_base_mm"] = *std::max_element(g0->width_mm.begin(), g0->width_mm.end());
      c["start_base"] = vec(g0->points.front());
      c["end_base"] = vec(g0->points.back());
    }
    j["cracks"].push_back(std::move(c));
  }
  static const char* kinds[] = {"joint", "pen", "shadow", "marker"};
  j["distractors"] = nlohmann::json::array();
  std::set<std::string> base_d, now_d;
  for (const auto& d : base.distractors) base_d.insert(d.name);
  for (const auto& d : current.distractors) now_d.insert(d.name);
  auto addDistractor = [&](const DistractorSpec& d, const char* status) {
    nlohmann::json pts = nlohmann::json::array();
    for (const auto& p : d.points) pts.push_back(vec(p));
    j["distractors"].push_back({{"name", d.name}, {"type", kinds[static_cast<int>(d.type)]}, {"status", status},
                                {"points", pts}, {"width_mm", d.width_mm}});
  };
  for (const auto& d : current.distractors) addDistractor(d, base_d.count(d.name) ? "unchanged" : "new");
  for (const auto& d : base.distractors)
    if (!now_d.count(d.name)) addDistractor(d, "removed");
  j["epochs"] = nlohmann::json::array();
  for (const auto& e : applied) j["epochs"].push_back(toJson(e, current));
  const TrajectorySpec& t = current.trajectory;
  j["recording"] = {{"light_direction", vec(current.light.direction)},
                    {"light_intensity", current.light.intensity},
                    {"light_ambient", current.light.ambient},
                    {"path_center", vec(t.center)},
                    {"path_radius", {t.radius_x, t.radius_y}},
                    {"waypoints", t.waypoints.size()},
                    {"first_position", t.waypoints.empty() ? vec(t.center) : vec(t.waypoints.front().position)}};
  return j;
}

}  // namespace crackscan::sim
