#include "monitor/matching.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <stdexcept>

namespace crackscan::monitor {
namespace {

struct Sampled {
  int id = 0;
  std::vector<Vec3> p;      ///< samples
  std::vector<Vec3> t;      ///< unit tangents
  Vec3 lo, hi;              ///< bounding box
  double step = 0;          ///< [m] actual sample spacing
};

Sampled sample(const CrackLine& c, double step) {
  Sampled s;
  s.id = c.id;
  s.p = resample(c.points, step);
  const std::size_t n = s.p.size();
  s.t.resize(n, Vec3::UnitX());
  for (std::size_t i = 0; i < n && n > 1; ++i) {
    const Vec3 d = s.p[std::min(i + 2, n - 1)] - s.p[i >= 2 ? i - 2 : 0];
    if (d.norm() > 0) s.t[i] = d.normalized();
  }
  s.lo = s.hi = n ? s.p[0] : Vec3::Zero();
  for (const Vec3& q : s.p) {
    s.lo = s.lo.cwiseMin(q);
    s.hi = s.hi.cwiseMax(q);
  }
  s.step = step;
  return s;
}

double polylineLength(const std::vector<Vec3>& p) {
  double L = 0;
  for (std::size_t i = 1; i < p.size(); ++i) L += (p[i] - p[i - 1]).norm();
  return L;
}

/// Length [m] of `x` lying on `y` (distance and direction), and the mean distance of those samples.
double sharedLength(const Sampled& x, const Sampled& y, const MatchOptions& o, double* mean_distance) {
  const double dmax = o.max_distance_mm * 1e-3, cmin = std::cos(o.max_angle_deg * M_PI / 180.0);
  double shared = 0, dsum = 0;
  int n = 0;
  for (std::size_t i = 0; i < x.p.size(); ++i) {
    const Projection pr = projectOnto(y.p, x.p[i]);
    if (pr.distance > dmax || std::abs(pr.tangent.dot(x.t[i])) < cmin) continue;
    // Each sample stands for the half steps to its neighbours.
    const double before = i > 0 ? 0.5 * (x.p[i] - x.p[i - 1]).norm() : 0.0;
    const double after = i + 1 < x.p.size() ? 0.5 * (x.p[i + 1] - x.p[i]).norm() : 0.0;
    shared += before + after;
    dsum += pr.distance;
    ++n;
  }
  *mean_distance = n ? dsum / n : 0.0;
  return shared;
}

}  // namespace

void MatchOptions::check() const {
  auto bad = [](const char* f, const char* why) { throw std::invalid_argument(std::string(f) + ": " + why); };
  if (!(max_distance_mm > 0)) bad("max_distance_mm", "must be positive");
  if (!(max_angle_deg > 0 && max_angle_deg <= 90)) bad("max_angle_deg", "must be in (0, 90]");
  if (!(min_shared_mm >= 0)) bad("min_shared_mm", "must not be negative");
  if (!(min_shared_fraction >= 0 && min_shared_fraction <= 1)) bad("min_shared_fraction", "must be in [0, 1]");
  if (!(sample_mm > 0)) bad("sample_mm", "must be positive");
}

std::vector<Vec3> resample(const std::vector<Vec3>& points, double step) {
  if (!(step > 0)) throw std::invalid_argument("resample: step must be positive");
  if (points.size() < 2) return points;
  std::vector<Vec3> out{points.front()};
  double carry = 0;  // arc since the last sample
  for (std::size_t i = 1; i < points.size(); ++i) {
    const Vec3 a = points[i - 1], d = points[i] - points[i - 1];
    const double len = d.norm();
    double s = step - carry;
    while (s <= len) {
      out.push_back(a + d * (s / len));
      s += step;
    }
    carry = len - (s - step);
  }
  if ((out.back() - points.back()).norm() > 1e-9 * step) {
    if ((out.back() - points.back()).norm() < 0.25 * step && out.size() > 1) out.back() = points.back();
    else out.push_back(points.back());
  }
  return out;
}

Projection projectOnto(const std::vector<Vec3>& poly, const Vec3& p) {
  Projection best;
  if (poly.empty()) return best;
  if (poly.size() == 1) {
    best.distance = (p - poly[0]).norm();
    best.point = poly[0];
    return best;
  }
  double s0 = 0;
  for (std::size_t i = 0; i + 1 < poly.size(); ++i) {
    const Vec3 d = poly[i + 1] - poly[i];
    const double L = d.norm();
    const double t = L > 0 ? std::clamp((p - poly[i]).dot(d) / (L * L), 0.0, 1.0) : 0.0;
    const Vec3 q = poly[i] + t * d;
    const double dist = (p - q).norm();
    if (dist < best.distance) {
      best.distance = dist;
      best.s = s0 + t * L;
      best.point = q;
      best.tangent = L > 0 ? Vec3(d / L) : best.tangent;
      best.segment = i;
    }
    s0 += L;
  }
  return best;
}

MatchResult matchCracks(const std::vector<CrackLine>& a, const std::vector<CrackLine>& b, const MatchOptions& o) {
  o.check();
  auto unique = [](const std::vector<CrackLine>& v, const char* name) {
    std::set<int> ids;
    for (const auto& c : v)
      if (!ids.insert(c.id).second)
        throw std::invalid_argument(std::string("matchCracks: duplicate crack id ") + std::to_string(c.id) + " in " + name);
  };
  unique(a, "a");
  unique(b, "b");
  const double step = o.sample_mm * 1e-3, reach = o.max_distance_mm * 1e-3;
  std::vector<Sampled> sa, sb;
  for (const auto& c : a) sa.push_back(sample(c, step));
  for (const auto& c : b) sb.push_back(sample(c, step));
  MatchResult res;
  // Union-find over A (0..na-1) and B (na..na+nb-1).
  const std::size_t na = a.size(), nb = b.size();
  std::vector<std::size_t> parent(na + nb);
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = i;
  std::function<std::size_t(std::size_t)> root = [&](std::size_t i) {
    return parent[i] == i ? i : parent[i] = root(parent[i]);
  };
  for (std::size_t i = 0; i < na; ++i)
    for (std::size_t j = 0; j < nb; ++j) {
      const Sampled &x = sa[i], &y = sb[j];
      if (x.p.empty() || y.p.empty()) continue;
      if (((x.lo.array() - reach) > y.hi.array()).any() || ((y.lo.array() - reach) > x.hi.array()).any()) continue;
      PairOverlap po;
      po.a = x.id;
      po.b = y.id;
      double da = 0, db = 0;
      po.shared_a_mm = 1e3 * sharedLength(x, y, o, &da);
      po.shared_b_mm = 1e3 * sharedLength(y, x, o, &db);
      if (po.shared_a_mm <= 0 && po.shared_b_mm <= 0) continue;
      po.mean_distance_mm = 1e3 * 0.5 * (da + db);
      const double shorter = 1e3 * std::min(polylineLength(a[i].points), polylineLength(b[j].points));
      const double shared = std::min(po.shared_a_mm, po.shared_b_mm);
      // A crack shorter than min_shared_mm links when half of it is shared.
      po.linked = shared >= std::min(o.min_shared_mm, 0.5 * shorter) && shared >= o.min_shared_fraction * shorter;
      if (po.linked) parent[root(i)] = root(na + j);
      res.pairs.push_back(po);
    }
  std::map<std::size_t, MatchGroup> groups;
  for (std::size_t i = 0; i < na; ++i) groups[root(i)].a.push_back(a[i].id);
  for (std::size_t j = 0; j < nb; ++j) groups[root(na + j)].b.push_back(b[j].id);
  for (auto& kv : groups) {
    MatchGroup g = kv.second;
    std::sort(g.a.begin(), g.a.end());
    std::sort(g.b.begin(), g.b.end());
    if (g.b.empty()) g.kind = "vanished";
    else if (g.a.empty()) g.kind = "new";
    else if (g.a.size() == 1 && g.b.size() == 1) g.kind = "matched";
    else if (g.a.size() == 1) g.kind = "split";
    else if (g.b.size() == 1) g.kind = "merged";
    else g.kind = "split-merged";
    res.groups.push_back(std::move(g));
  }
  // Stable order: by the first crack of A, then B-only groups by their first crack of B.
  std::sort(res.groups.begin(), res.groups.end(), [](const MatchGroup& x, const MatchGroup& y) {
    if (x.a.empty() != y.a.empty()) return !x.a.empty();
    return x.a.empty() ? x.b.front() < y.b.front() : x.a.front() < y.a.front();
  });
  return res;
}

}  // namespace crackscan::monitor
