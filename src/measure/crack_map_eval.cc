#include "measure/crack_map_eval.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>
#include <unordered_map>

#include "core/voxel_key.h"

namespace crackscan::measure {
namespace {

struct Segment {
  Vec2 a, b;
  int owner;           // true crack index, or drawn crack id
  bool a_end = false;  // a is the first point of its line
  bool b_end = false;  // b is the last point of its line
};

struct Nearest {
  double d = std::numeric_limits<double>::infinity();
  int owner = -1;
  bool past_end = false;  // the foot lies beyond an end of its line (the query is past that end)
};

Nearest footOn(const Vec2& p, const Segment& s) {
  const Vec2 ab = s.b - s.a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? (p - s.a).dot(ab) / l2 : 0.0;
  Nearest n;
  n.d = (p - (s.a + std::clamp(t, 0.0, 1.0) * ab)).norm();
  n.owner = s.owner;
  n.past_end = (t < 0 && s.a_end) || (t > 1 && s.b_end) || (l2 == 0 && (s.a_end || s.b_end));
  return n;
}

// Segments of one face on a grid of `cell` [mm] (each in the cell of its midpoint; segments are
// at most step_mm long, and queries look one cell around).
class SegmentGrid {
 public:
  explicit SegmentGrid(double cell) : cell_(cell) {}
  void add(const Segment& s) {
    const Vec2 m = 0.5 * (s.a + s.b);
    grid_[key(m, 0, 0)].push_back(segs_.size());
    segs_.push_back(s);
  }
  /// Nearest segment within the reach of the grid (owner -1 when none); of equally near ones, a
  /// foot inside its line wins over one past an end.
  Nearest nearest(const Vec2& p) const {
    Nearest best;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) {
        const auto it = grid_.find(key(p, dx, dy));
        if (it == grid_.end()) continue;
        for (std::size_t k : it->second) {
          const Nearest n = footOn(p, segs_[k]);
          if (n.d < best.d - 1e-9 || (n.d <= best.d + 1e-9 && best.past_end && !n.past_end)) best = n;
        }
      }
    return best;
  }

 private:
  std::uint64_t key(const Vec2& p, int dx, int dy) const {
    return packVoxelKey(voxelIndex(p.x(), cell_) + dx, voxelIndex(p.y(), cell_) + dy, 0);
  }
  double cell_;
  std::vector<Segment> segs_;
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> grid_;
};

// Points every `step` along a 2D polyline (its vertices' first and last included).
std::vector<Vec2> resample(const std::vector<Vec2>& line, double step) {
  std::vector<Vec2> out;
  if (line.empty()) return out;
  out.push_back(line.front());
  for (std::size_t i = 1; i < line.size(); ++i) {
    const Vec2 a = line[i - 1], b = line[i];
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
    for (int k = 1; k <= n; ++k) out.push_back(a + (b - a) * (static_cast<double>(k) / n));
  }
  return out;
}

// Resamples a 3D polyline every `step` [m].
std::vector<Vec3> resample3(const std::vector<Vec3>& line, double step) {
  std::vector<Vec3> out;
  if (line.empty()) return out;
  out.push_back(line.front());
  for (std::size_t i = 1; i < line.size(); ++i) {
    const Vec3 a = line[i - 1], b = line[i];
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
    for (int k = 1; k <= n; ++k) out.push_back(a + (b - a) * (static_cast<double>(k) / n));
  }
  return out;
}

DistanceStats stats(std::vector<double> d, double tol) {
  DistanceStats s;
  s.n = d.size();
  if (d.empty()) return s;
  std::sort(d.begin(), d.end());
  auto q = [&](double f) {
    const double x = f * static_cast<double>(d.size() - 1);
    const std::size_t i = static_cast<std::size_t>(std::floor(x));
    const std::size_t j = std::min(i + 1, d.size() - 1);
    return d[i] + (x - static_cast<double>(i)) * (d[j] - d[i]);
  };
  s.median_mm = q(0.5);
  s.p95_mm = q(0.95);
  s.max_mm = d.back();
  s.share_within_tolerance =
      static_cast<double>(std::upper_bound(d.begin(), d.end(), tol) - d.begin()) / static_cast<double>(d.size());
  return s;
}

nlohmann::json statsJson(const DistanceStats& s) {
  return {{"points", s.n}, {"median_mm", s.median_mm}, {"p95_mm", s.p95_mm}, {"max_mm", s.max_mm},
          {"share_within_tolerance", s.share_within_tolerance}};
}

}  // namespace

void CrackMapEvalOptions::check() const {
  if (!(tolerance_mm > 0)) throw std::invalid_argument("CrackMapEvalOptions.tolerance_mm must be > 0 [mm]");
  if (!(match_radius_mm >= tolerance_mm))
    throw std::invalid_argument("CrackMapEvalOptions.match_radius_mm must be >= tolerance_mm [mm]");
  if (!(cover_radius_mm > 0)) throw std::invalid_argument("CrackMapEvalOptions.cover_radius_mm must be > 0 [mm]");
  if (!(step_mm > 0 && step_mm <= tolerance_mm))
    throw std::invalid_argument("CrackMapEvalOptions.step_mm must be in (0, tolerance_mm] [mm]");
}

CrackMapEvaluation evaluateCrackMaps(const CrackMaps& maps, const std::vector<GtCrack>& truth,
                                     const CrackMapEvalOptions& o) {
  o.check();
  CrackMapEvaluation ev;
  ev.tolerance_mm = o.tolerance_mm;
  ev.cover_radius_mm = o.cover_radius_mm;
  ev.match_radius_mm = o.match_radius_mm;
  std::vector<Face> faces;
  for (const auto& m : maps.maps) faces.push_back(m.face);
  const std::size_t nf = faces.size();
  const double reach = std::max(o.match_radius_mm, o.cover_radius_mm) + o.step_mm;
  std::vector<SegmentGrid> true_grid(nf, SegmentGrid(reach)), drawn_grid(nf, SegmentGrid(reach));
  // True samples on the map: (face, uv, crack).
  struct TruePoint {
    int face;
    Vec2 uv;
    int crack;
    double len_mm;  // true length this sample stands for
  };
  std::vector<TruePoint> tpts;
  ev.cracks.resize(truth.size());
  for (std::size_t c = 0; c < truth.size(); ++c) {
    CrackMapCrackEval& ce = ev.cracks[c];
    ce.name = truth[c].name;
    const std::vector<Vec3> pts = resample3(truth[c].polyline, 1e-3 * o.step_mm);
    std::set<std::string> on;
    int prev_face = -1;
    Vec2 prev_uv = Vec2::Zero();
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const double len = i ? 1e3 * (pts[i] - pts[i - 1]).norm() : 0.0;
      ce.length_mm += len;
      const int f = assignFace(faces, pts[i], 1e-3 * maps.assign_distance_mm, maps.outline_margin_mm);
      if (f < 0) {
        prev_face = -1;
        continue;
      }
      const Vec2 uv = toMap(faces[f], pts[i]);
      on.insert(faces[f].name);
      ce.length_on_faces_mm += len;
      tpts.push_back({f, uv, static_cast<int>(c), len});
      const double wrap = wrapMm(faces[f]);
      if (prev_face == f && !(wrap > 0 && std::abs(uv.x() - prev_uv.x()) > 0.5 * wrap))
        true_grid[f].add({prev_uv, uv, static_cast<int>(c)});
      else
        true_grid[f].add({uv, uv, static_cast<int>(c)});
      prev_face = f;
      prev_uv = uv;
    }
    ce.faces.assign(on.begin(), on.end());
  }
  // Drawn points -> nearest true crack on the same face.
  std::vector<std::vector<double>> per_crack(truth.size());
  std::vector<std::set<int>> drawn_ids(truth.size());
  std::vector<double> all;
  for (std::size_t f = 0; f < nf; ++f) {
    for (const auto& p : maps.maps[f].pieces) {
      const std::vector<Vec2> pts = resample(p.uv_mm, o.step_mm);
      for (std::size_t i = 0; i < pts.size(); ++i) {
        if (i) drawn_grid[f].add({pts[i - 1], pts[i], p.crack_id, i == 1, i + 1 == pts.size()});
        const double len = i ? (pts[i] - pts[i - 1]).norm() : 0.0;
        ++ev.drawn_points;
        ev.drawn_length_mm += len;
        const Nearest nt = true_grid[f].nearest(pts[i]);
        const double d = nt.d;
        const int owner = nt.owner;
        if (owner < 0 || d > o.match_radius_mm) {
          ev.off_crack_length_mm += len;
          continue;
        }
        per_crack[owner].push_back(d);
        drawn_ids[owner].insert(p.crack_id);
        all.push_back(d);
      }
    }
  }
  // True points -> nearest drawn line on the same face.
  std::vector<double> drawn_len(truth.size(), 0.0), tol_len(truth.size(), 0.0);
  std::vector<std::vector<double>> t2d(truth.size());
  std::vector<double> t2d_all;
  for (const TruePoint& t : tpts) {
    // A true point beyond the end of the drawn line is not drawn (its distance to the line's end
    // point is no position error).
    const Nearest nd = drawn_grid[t.face].nearest(t.uv);
    const double d = nd.d;
    if (d <= o.cover_radius_mm && !nd.past_end) {
      drawn_len[t.crack] += t.len_mm;
      t2d[t.crack].push_back(d);
      t2d_all.push_back(d);
    }
    if (d <= o.tolerance_mm && !nd.past_end) tol_len[t.crack] += t.len_mm;
  }
  double tol_total = 0;
  for (std::size_t c = 0; c < truth.size(); ++c) {
    CrackMapCrackEval& ce = ev.cracks[c];
    ce.distance = stats(per_crack[c], o.tolerance_mm);
    ce.true_to_drawn = stats(t2d[c], o.tolerance_mm);
    ce.drawn_cracks.assign(drawn_ids[c].begin(), drawn_ids[c].end());
    ce.drawn_length_mm = drawn_len[c];
    ce.share_drawn = ce.length_mm > 0 ? drawn_len[c] / ce.length_mm : 0.0;
    ce.share_drawn_within_tolerance = ce.length_mm > 0 ? tol_len[c] / ce.length_mm : 0.0;
    ev.true_length_mm += ce.length_mm;
    ev.true_length_on_faces_mm += ce.length_on_faces_mm;
    ev.true_drawn_length_mm += drawn_len[c];
    tol_total += tol_len[c];
  }
  ev.distance = stats(all, o.tolerance_mm);
  ev.true_to_drawn = stats(t2d_all, o.tolerance_mm);
  ev.share_drawn = ev.true_length_mm > 0 ? ev.true_drawn_length_mm / ev.true_length_mm : 0.0;
  ev.share_drawn_within_tolerance = ev.true_length_mm > 0 ? tol_total / ev.true_length_mm : 0.0;
  return ev;
}

nlohmann::json toJson(const CrackMapEvaluation& e) {
  nlohmann::json j;
  j["units"] = "mm";
  j["tolerance_mm"] = e.tolerance_mm;
  j["match_radius_mm"] = e.match_radius_mm;
  j["cover_radius_mm"] = e.cover_radius_mm;
  j["distance"] = statsJson(e.distance);
  j["true_to_drawn"] = statsJson(e.true_to_drawn);
  j["drawn_points"] = e.drawn_points;
  j["drawn_length_mm"] = e.drawn_length_mm;
  j["off_crack_length_mm"] = e.off_crack_length_mm;
  j["true_length_mm"] = e.true_length_mm;
  j["true_length_on_faces_mm"] = e.true_length_on_faces_mm;
  j["true_drawn_length_mm"] = e.true_drawn_length_mm;
  j["share_drawn"] = e.share_drawn;
  j["share_drawn_within_tolerance"] = e.share_drawn_within_tolerance;
  j["cracks"] = nlohmann::json::array();
  for (const auto& c : e.cracks)
    j["cracks"].push_back({{"name", c.name},
                           {"length_mm", c.length_mm},
                           {"length_on_faces_mm", c.length_on_faces_mm},
                           {"faces", c.faces},
                           {"drawn_cracks", c.drawn_cracks},
                           {"distance", statsJson(c.distance)},
                           {"true_to_drawn", statsJson(c.true_to_drawn)},
                           {"drawn_length_mm", c.drawn_length_mm},
                           {"share_drawn", c.share_drawn},
                           {"share_drawn_within_tolerance", c.share_drawn_within_tolerance}});
  return j;
}

}  // namespace crackscan::measure
