#include "measure/inventory.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <queue>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "core/atomic_file.h"
#include "measure/skeleton.h"

namespace crackscan::measure {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

struct UnionFind {
  std::vector<int> p;
  explicit UnionFind(std::size_t n) : p(n) { std::iota(p.begin(), p.end(), 0); }
  int find(int a) {
    while (p[a] != a) a = p[a] = p[p[a]];
    return a;
  }
  void unite(int a, int b) {
    a = find(a), b = find(b);
    if (a != b) p[std::max(a, b)] = std::min(a, b);
  }
};

std::int64_t cellKey(const Vec3& p, double cell) {
  const auto m = [&](double v) {
    return static_cast<std::int64_t>(static_cast<long>(std::floor(v / cell)) + (1 << 20)) & ((1 << 21) - 1);
  };
  return (m(p.x()) << 42) | (m(p.y()) << 21) | m(p.z());
}
std::int64_t offsetKey(std::int64_t k, int dx, int dy, int dz) {
  return k + (static_cast<std::int64_t>(dx) << 42) + (static_cast<std::int64_t>(dy) << 21) + dz;
}

bool hasPosition(const ViewSample& s, const InventoryOptions& o) {
  return (s.status == "ok" || s.status == "coarse" || s.status == "oblique") &&
         s.footprint_mm_per_px <= o.locate_max_footprint_mm_per_px && s.view_angle_deg <= o.locate_max_angle_deg;
}

/// A sample of the run, flattened.
struct Flat {
  Vec3 p;
  int gpiece;
  int view;
  const ViewSample* s;
};

/// Longest path (by length) in a forest restricted to `alive` nodes, starting in the component of
/// `seed`; returns node ids in order.
std::vector<int> treeDiameter(const std::vector<std::vector<std::pair<int, double>>>& adj,
                              const std::vector<char>& alive, int seed) {
  auto farthest = [&](int src, std::vector<int>* parent) {
    std::vector<double> dist(adj.size(), -1);
    parent->assign(adj.size(), -1);
    std::vector<int> stack{src};
    dist[src] = 0;
    int best = src;
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      if (dist[u] > dist[best]) best = u;
      for (const auto& [v, w] : adj[u])
        if (alive[v] && dist[v] < 0) {
          dist[v] = dist[u] + w;
          (*parent)[v] = u;
          stack.push_back(v);
        }
    }
    return best;
  };
  std::vector<int> parent;
  const int a = farthest(seed, &parent);
  const int b = farthest(a, &parent);
  std::vector<int> path;
  for (int v = b; v >= 0; v = parent[v]) path.push_back(v);
  return path;
}

/// Moving average by arc length (half window h), then resampling at `step`.
std::vector<Vec3> smoothPolyline(const std::vector<Vec3>& pts, double h, double step) {
  if (pts.size() < 2) return pts;
  std::vector<double> s(pts.size(), 0.0);
  for (std::size_t i = 1; i < pts.size(); ++i) s[i] = s[i - 1] + (pts[i] - pts[i - 1]).norm();
  std::vector<Vec3> sm(pts.size());
  std::size_t lo = 0, hi = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    // Shrink the window near the ends so the end points stay put.
    const double hh = std::min({h, s[i], s.back() - s[i]});
    while (s[lo] < s[i] - hh - 1e-12) ++lo;
    while (hi + 1 < pts.size() && s[hi + 1] <= s[i] + hh + 1e-12) ++hi;
    Vec3 acc = Vec3::Zero();
    for (std::size_t k = lo; k <= hi; ++k) acc += pts[k];
    sm[i] = acc / static_cast<double>(hi - lo + 1);
  }
  std::vector<Vec3> out;
  for (const auto& st : stationsAlongPolyline(sm, step)) out.push_back(st.p);
  const double total = polylineLength(sm);
  if (out.empty() || (out.back() - sm.back()).norm() > 1e-9 * std::max(total, 1.0)) out.push_back(sm.back());
  return out;
}

nlohmann::json vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
nlohmann::json vec(const Vec2& v) { return {v.x(), v.y()}; }
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

double readNum(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || j[key].is_null()) return kNaN;
  return j[key].get<double>();
}
Vec3 readVec3(const nlohmann::json& j) { return Vec3(j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()); }
Vec2 readVec2(const nlohmann::json& j) { return Vec2(j.at(0).get<double>(), j.at(1).get<double>()); }

}  // namespace

void InventoryOptions::check() const {
  auto req = [](bool ok, const char* f) {
    if (!ok) throw std::invalid_argument(std::string("InventoryOptions.") + f + " must be positive");
  };
  req(link_distance_mm > 0, "link_distance_mm");
  req(gap_distance_mm >= 0, "gap_distance_mm");
  req(voxel_mm > 0, "voxel_mm");
  req(graph_radius_mm > 0, "graph_radius_mm");
  req(smooth_mm >= 0, "smooth_mm");
  req(min_length_mm >= 0, "min_length_mm");
  req(locate_max_footprint_mm_per_px > 0, "locate_max_footprint_mm_per_px");
  req(locate_max_angle_deg > 0, "locate_max_angle_deg");
}

std::size_t CrackInventory::stations() const {
  std::size_t n = 0;
  for (const auto& c : cracks) n += c.stations.size();
  return n;
}
std::size_t CrackInventory::stationsMeasured() const {
  std::size_t n = 0;
  for (const auto& c : cracks)
    for (const auto& s : c.stations) n += s.measured();
  return n;
}

void combineStationViews(Station& st, const StationOptions& o) {
  st.views_seen = st.views.size();
  std::vector<StationView*> used;
  for (auto& v : st.views) {
    v.used = v.status == "ok";
    v.weight = 0;
    if (v.used) {
      // Resolution weight: a view with half the footprint counts four times (pixel area), times
      // the cosine of the viewing angle.
      const double fp = std::max(v.footprint_mm_per_px, 1e-3);
      v.weight = std::cos(v.view_angle_deg * kPi / 180.0) / (fp * fp);
      used.push_back(&v);
    }
  }
  std::sort(used.begin(), used.end(), [](const StationView* a, const StationView* b) { return a->weight > b->weight; });
  if (used.size() > o.max_views) {
    for (std::size_t k = o.max_views; k < used.size(); ++k) used[k]->used = false, used[k]->weight = 0;
    used.resize(o.max_views);
  }
  st.views_used = used.size();
  st.best_footprint_mm_per_px = 0;
  for (const auto& v : st.views)
    if (v.footprint_mm_per_px > 0 && (st.best_footprint_mm_per_px == 0 || v.footprint_mm_per_px < st.best_footprint_mm_per_px))
      st.best_footprint_mm_per_px = v.footprint_mm_per_px;
  if (used.empty()) {
    st.width_mm = st.width_mask_mm = st.width_profile_mm = kNaN;
    st.uncertainty_mm = kNaN;
    bool any_position = false;
    for (const auto& v : st.views) any_position |= v.status == "coarse" || v.status == "oblique";
    st.status = st.views.empty() ? "not-seen" : any_position ? "too-coarse" : "no-cloud";
    return;
  }
  std::vector<double> w, wm, wp, wt;
  for (const auto* v : used) {
    w.push_back(v->width_mm);
    wm.push_back(v->width_mask_mm);
    wp.push_back(v->width_profile_mm);
    wt.push_back(v->weight);
  }
  st.width_mm = weightedMedian(w, wt);
  st.width_mask_mm = weightedMedian(wm, wt);
  st.width_profile_mm = weightedMedian(wp, wt);
  st.uncertainty_mm = used.size() > 1 ? weightedMad(w, wt, st.width_mm) : 0.0;
  st.status = "measured";
}

CrackInventory buildInventory(const std::vector<ViewMeasurement>& views, const StationOptions& so,
                              const InventoryOptions& o) {
  so.check();
  o.check();
  CrackInventory inv;
  inv.width_method = toString(so.method);
  inv.spacing_mm = so.spacing_mm;
  // 1. Flatten samples with a 3D position; global piece ids.
  std::vector<Flat> flat;
  std::vector<std::pair<int, int>> piece_of;  // gpiece -> (view, piece)
  for (std::size_t v = 0; v < views.size(); ++v)
    for (std::size_t p = 0; p < views[v].pieces.size(); ++p) {
      const int g = static_cast<int>(piece_of.size());
      piece_of.emplace_back(static_cast<int>(v), static_cast<int>(p));
      for (int si : views[v].pieces[p]) {
        const ViewSample& s = views[v].samples[si];
        if (hasPosition(s, o)) flat.push_back({s.p_world, g, static_cast<int>(v), &s});
      }
    }
  if (flat.empty()) return inv;
  // 2. Link pieces: samples sharing a cell (or neighbouring cells) of link_distance size; piece
  //    ends within gap_distance.
  UnionFind uf(piece_of.size());
  {
    const double cell = o.link_distance_mm * 1e-3;
    std::unordered_map<std::int64_t, std::vector<int>> cells;
    for (const Flat& f : flat) {
      auto& c = cells[cellKey(f.p, cell)];
      if (std::find(c.begin(), c.end(), f.gpiece) == c.end()) c.push_back(f.gpiece);
    }
    for (const auto& [k, c] : cells) {
      for (std::size_t i = 1; i < c.size(); ++i) uf.unite(c[0], c[i]);
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            if (!dx && !dy && !dz) continue;
            const auto it = cells.find(offsetKey(k, dx, dy, dz));
            if (it != cells.end()) uf.unite(c[0], it->second[0]);
          }
    }
  }
  if (o.gap_distance_mm > 0) {
    std::vector<std::pair<Vec3, int>> ends;
    std::vector<int> first(piece_of.size(), -1), last(piece_of.size(), -1);
    for (std::size_t i = 0; i < flat.size(); ++i) {
      if (first[flat[i].gpiece] < 0) first[flat[i].gpiece] = static_cast<int>(i);
      last[flat[i].gpiece] = static_cast<int>(i);
    }
    for (std::size_t g = 0; g < piece_of.size(); ++g)
      if (first[g] >= 0) {
        ends.emplace_back(flat[first[g]].p, static_cast<int>(g));
        ends.emplace_back(flat[last[g]].p, static_cast<int>(g));
      }
    const double gap = o.gap_distance_mm * 1e-3;
    std::unordered_map<std::int64_t, std::vector<int>> cells;
    for (std::size_t i = 0; i < ends.size(); ++i) cells[cellKey(ends[i].first, gap)].push_back(static_cast<int>(i));
    for (const auto& e : ends) {
      const std::int64_t k = cellKey(e.first, gap);
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const auto it = cells.find(offsetKey(k, dx, dy, dz));
            if (it == cells.end()) continue;
            for (int j : it->second)
              if (ends[j].second != e.second && (ends[j].first - e.first).norm() <= gap) uf.unite(e.second, ends[j].second);
          }
    }
  }
  // 3. Instances.
  std::map<int, std::vector<int>> inst;  // root -> flat indices
  for (std::size_t i = 0; i < flat.size(); ++i) inst[uf.find(flat[i].gpiece)].push_back(static_cast<int>(i));

  int next_station = 0;
  for (const auto& [root, members] : inst) {
    // 3a. Voxel centroids.
    const double vx = o.voxel_mm * 1e-3;
    std::unordered_map<std::int64_t, int> vid;
    std::vector<Vec3> vsum;
    std::vector<int> vcount;
    for (int i : members) {
      const auto k = cellKey(flat[i].p, vx);
      auto it = vid.find(k);
      if (it == vid.end()) {
        it = vid.emplace(k, static_cast<int>(vsum.size())).first;
        vsum.push_back(Vec3::Zero());
        vcount.push_back(0);
      }
      vsum[it->second] += flat[i].p;
      ++vcount[it->second];
    }
    const int nv = static_cast<int>(vsum.size());
    std::vector<Vec3> node(nv);
    for (int i = 0; i < nv; ++i) node[i] = vsum[i] / vcount[i];
    // 3b. MST over neighbours within gap distance (at least the graph radius).
    const double R = std::max(o.graph_radius_mm, o.gap_distance_mm) * 1e-3;
    std::unordered_map<std::int64_t, std::vector<int>> grid;
    for (int i = 0; i < nv; ++i) grid[cellKey(node[i], R)].push_back(i);
    std::vector<std::tuple<double, int, int>> edges;
    for (int i = 0; i < nv; ++i) {
      const auto k = cellKey(node[i], R);
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const auto it = grid.find(offsetKey(k, dx, dy, dz));
            if (it == grid.end()) continue;
            for (int j : it->second)
              if (j > i) {
                const double d = (node[i] - node[j]).norm();
                if (d <= R) edges.emplace_back(d, i, j);
              }
          }
    }
    std::sort(edges.begin(), edges.end());
    UnionFind tf(nv);
    std::vector<std::vector<std::pair<int, double>>> adj(nv);
    for (const auto& [d, i, j] : edges)
      if (tf.find(i) != tf.find(j)) {
        tf.unite(i, j);
        adj[i].emplace_back(j, d);
        adj[j].emplace_back(i, d);
      }
    // 3c. Repeatedly take the longest path of the remaining tree parts as a crack.
    std::vector<char> alive(nv, 1);
    for (;;) {
      int seed = -1;
      for (int i = 0; i < nv && seed < 0; ++i)
        if (alive[i]) seed = i;
      if (seed < 0) break;
      const std::vector<int> path = treeDiameter(adj, alive, seed);
      std::vector<Vec3> pts;
      for (int v : path) pts.push_back(node[v]);
      const double len = polylineLength(pts);
      // Retire the path's neighbourhood (its band) and, when too short, its whole component.
      const double clear = std::max(2.0 * o.graph_radius_mm, 2.0) * 1e-3;
      if (len * 1e3 < o.min_length_mm) {
        std::vector<int> stack{seed};
        alive[seed] = 0;
        while (!stack.empty()) {
          const int u = stack.back();
          stack.pop_back();
          for (const auto& [v, w] : adj[u])
            if (alive[v]) alive[v] = 0, stack.push_back(v);
        }
        continue;
      }
      {
        std::unordered_map<std::int64_t, std::vector<int>> pg;
        for (const Vec3& p : pts) pg[cellKey(p, clear)].push_back(0);
        std::vector<Vec3> dense = smoothPolyline(pts, 0.0, 0.5 * clear);
        std::unordered_map<std::int64_t, std::vector<Vec3>> dg;
        for (const Vec3& p : dense) dg[cellKey(p, clear)].push_back(p);
        for (int i = 0; i < nv; ++i) {
          if (!alive[i]) continue;
          const auto k = cellKey(node[i], clear);
          bool near = false;
          for (int dx = -1; dx <= 1 && !near; ++dx)
            for (int dy = -1; dy <= 1 && !near; ++dy)
              for (int dz = -1; dz <= 1 && !near; ++dz) {
                const auto it = dg.find(offsetKey(k, dx, dy, dz));
                if (it == dg.end()) continue;
                for (const Vec3& q : it->second)
                  if ((q - node[i]).norm() <= clear) {
                    near = true;
                    break;
                  }
              }
          if (near) alive[i] = 0;
        }
        for (int v : path) alive[v] = 0;
      }
      Crack c;
      c.id = static_cast<int>(inv.cracks.size());
      c.polyline = smoothPolyline(pts, o.smooth_mm * 1e-3, o.voxel_mm * 1e-3);
      c.length_mm = polylineLength(c.polyline) * 1e3;
      inv.cracks.push_back(std::move(c));
    }
  }

  // 4. Stations along each crack, measured by the samples of every view near them.
  const double mr = so.match_radius_mm * 1e-3;
  std::unordered_map<std::int64_t, std::vector<int>> sgrid;
  for (std::size_t i = 0; i < flat.size(); ++i) sgrid[cellKey(flat[i].p, mr)].push_back(static_cast<int>(i));
  for (Crack& c : inv.cracks) {
    std::set<int> crack_views;
    for (const auto& ps : stationsAlongPolyline(c.polyline, so.spacing_mm * 1e-3)) {
      Station st;
      st.id = next_station++;
      st.crack_id = c.id;
      st.s_mm = ps.s_m * 1e3;
      st.p_world = ps.p;
      st.tangent = ps.tangent;
      // Per view: the samples within the match radius.
      std::map<int, std::vector<int>> by_view;
      const auto k = cellKey(ps.p, mr);
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const auto it = sgrid.find(offsetKey(k, dx, dy, dz));
            if (it == sgrid.end()) continue;
            for (int i : it->second)
              if ((flat[i].p - ps.p).norm() <= mr) by_view[flat[i].view].push_back(i);
          }
      double best_w = -1;
      for (const auto& [v, idx] : by_view) {
        int nearest = idx[0];
        int nearest_good = -1;
        std::vector<double> w, wm, wp;
        for (int i : idx) {
          if ((flat[i].p - ps.p).norm() < (flat[nearest].p - ps.p).norm()) nearest = i;
          if (flat[i].s->good()) {
            if (nearest_good < 0 || (flat[i].p - ps.p).norm() < (flat[nearest_good].p - ps.p).norm()) nearest_good = i;
            w.push_back(flat[i].s->width_mm);
            wm.push_back(flat[i].s->width_mask_mm);
            wp.push_back(flat[i].s->width_profile_mm);
          }
        }
        const ViewSample& s = *flat[nearest_good >= 0 ? nearest_good : nearest].s;
        StationView sv;
        sv.view = v;
        sv.pixel = s.pixel;
        sv.edge_left_px = s.edge_left_px;
        sv.edge_right_px = s.edge_right_px;
        sv.footprint_mm_per_px = s.footprint_mm_per_px;
        sv.view_angle_deg = s.view_angle_deg;
        sv.range_m = s.range_m;
        sv.status = s.status;
        if (!w.empty()) {
          const std::vector<double> ones(w.size(), 1.0);
          sv.width_mm = weightedMedian(w, ones);
          sv.width_mask_mm = weightedMedian(wm, ones);
          sv.width_profile_mm = weightedMedian(wp, ones);
        } else {
          sv.width_mm = s.width_mm;
          sv.width_mask_mm = s.width_mask_mm;
          sv.width_profile_mm = s.width_profile_mm;
        }
        const double q = s.footprint_mm_per_px > 0 ? 1.0 / s.footprint_mm_per_px : 0.0;
        if (q > best_w) {
          best_w = q;
          st.n_world = s.n_world;
        }
        st.views.push_back(sv);
        crack_views.insert(v);
      }
      combineStationViews(st, so);
      c.stations.push_back(std::move(st));
    }
    c.views.assign(crack_views.begin(), crack_views.end());
    double sum = 0;
    c.stations_measured = 0;
    c.max_width_mm = 0;
    for (const auto& st : c.stations)
      if (st.measured()) {
        ++c.stations_measured;
        sum += st.width_mm;
        c.max_width_mm = std::max(c.max_width_mm, st.width_mm);
      }
    c.mean_width_mm = c.stations_measured ? sum / c.stations_measured : 0.0;
  }
  return inv;
}

void writeInventoryJson(const CrackInventory& inv, const std::string& path) {
  nlohmann::json j;
  j["units"] = {{"positions", "m (world)"}, {"widths", "mm"}, {"s", "mm"}, {"length", "mm"}, {"pixels", "px"},
                {"footprint", "mm/px"}, {"angles", "deg"}, {"stamp", "s (camera clock)"}};
  j["width_method"] = inv.width_method;
  j["spacing_mm"] = inv.spacing_mm;
  j["summary"] = {{"cracks", inv.cracks.size()}, {"stations", inv.stations()}, {"stations_measured", inv.stationsMeasured()}};
  nlohmann::json vs = nlohmann::json::array();
  for (const auto& v : inv.views) {
    const Quat q(v.T_world_camera.linear());
    vs.push_back({{"index", v.index}, {"stamp", formatStampSeconds6(v.stamp)}, {"stamp_ns", v.stamp},
                  {"image", v.image}, {"mask", v.mask}, {"samples", v.samples}, {"good_samples", v.good_samples},
                  {"T_world_camera", {{"t", vec(Vec3(v.T_world_camera.translation()))},
                                      {"q_xyzw", {q.x(), q.y(), q.z(), q.w()}}}}});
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
        const auto& T = jv.at("T_world_camera");
        const auto& q = T.at("q_xyzw");
        v.T_world_camera = makePose(Quat(q.at(3).get<double>(), q.at(0).get<double>(), q.at(1).get<double>(),
                                         q.at(2).get<double>()).normalized(),
                                    readVec3(T.at("t")));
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
        s.width_mm = readNum(js, "width_mm");
        s.uncertainty_mm = readNum(js, "uncertainty_mm");
        s.width_mask_mm = readNum(js, "width_mask_mm");
        s.width_profile_mm = readNum(js, "width_profile_mm");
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
          v.width_mm = readNum(jv, "width_mm");
          v.width_mask_mm = readNum(jv, "width_mask_mm");
          v.width_profile_mm = readNum(jv, "width_profile_mm");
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

}  // namespace crackscan::measure
