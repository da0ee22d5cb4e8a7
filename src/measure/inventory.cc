// The crack inventory algorithm: linking the view pieces in 3D, centre lines, stations and the
// multi-view width combination (its JSON/CSV I/O is in inventory_io.cc).
#include "measure/inventory.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <queue>
#include <set>
#include <stdexcept>
#include <unordered_map>

#include "core/voxel_key.h"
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

std::int64_t cellKey(const Vec3& p, double cell) { return static_cast<std::int64_t>(voxelKeyOf(p, cell)); }
// Shifts a packVoxelKey key by whole voxels (no axis may leave the key's range).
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
  // The spread of the views about that median, unweighted: with one view carrying more than half
  // the weight a weighted MAD is 0 however much the others disagree (two views at 0.41 and
  // 0.30 mm gave 0.30 +- 0.00 mm).
  st.uncertainty_mm = used.size() > 1 ? weightedMad(w, std::vector<double>(w.size(), 1.0), st.width_mm) : 0.0;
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

}  // namespace crackscan::measure
