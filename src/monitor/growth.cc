#include "monitor/growth.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace crackscan::monitor {
namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  const double hi = v[m];
  if (v.size() % 2) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + m));
}

double polylineLength(const std::vector<Vec3>& p) {
  double L = 0;
  for (std::size_t i = 1; i < p.size(); ++i) L += (p[i] - p[i - 1]).norm();
  return L;
}

bool measured(const GrowthStation& s) { return s.measured && std::isfinite(s.width_mm); }

/// B's width at p: projected onto the chain of B's station positions, interpolated between the two
/// stations of that segment (or the one measured of them when near enough). False when none.
bool widthOnB(const GrowthCrack& b, const Vec3& p, const GrowthOptions& o, double* w, double* u) {
  const auto& st = b.stations;
  if (st.empty()) return false;
  const double gap = o.interpolate_gap_mm * 1e-3;
  if (st.size() == 1) {
    if (!measured(st[0]) || (p - st[0].p).norm() > 0.5 * gap) return false;
    *w = st[0].width_mm;
    *u = st[0].uncertainty_mm;
    return true;
  }
  double best = std::numeric_limits<double>::infinity();
  std::size_t seg = 0;
  double tb = 0;
  for (std::size_t i = 0; i + 1 < st.size(); ++i) {
    const Vec3 d = st[i + 1].p - st[i].p;
    const double L2 = d.squaredNorm();
    const double t = L2 > 0 ? std::clamp((p - st[i].p).dot(d) / L2, 0.0, 1.0) : 0.0;
    const double dist = (p - (st[i].p + t * d)).norm();
    if (dist < best) {
      best = dist;
      seg = i;
      tb = t;
    }
  }
  const GrowthStation &s0 = st[seg], &s1 = st[seg + 1];
  const double len = (s1.p - s0.p).norm();
  if (measured(s0) && measured(s1) && len <= gap) {
    *w = (1 - tb) * s0.width_mm + tb * s1.width_mm;
    *u = (1 - tb) * s0.uncertainty_mm + tb * s1.uncertainty_mm;
    return true;
  }
  // One side only: the nearer measured station, when within half the gap.
  const GrowthStation* near = nullptr;
  if (measured(s0) && tb * len <= 0.5 * gap) near = &s0;
  if (measured(s1) && (1 - tb) * len <= 0.5 * gap && (!near || tb > 0.5)) near = &s1;
  if (!near) return false;
  *w = near->width_mm;
  *u = near->uncertainty_mm;
  return true;
}

struct Sampled {
  std::vector<Vec3> p;
  double length = 0;
};

/// Change at one end of A's crack `a` against B's lines. Growth: A's end is projected onto each B
/// line passing within end_max_gap_mm of it, and B is walked outwards (away from A's inside) until
/// it ends or comes back onto a crack of A (another one of the group: a merge; or A's own line far
/// from this end: a ring closing). Else B stops short: minus A's arc at that end that no B covers.
EndChange endChange(const GrowthCrack& a, const Sampled& sa, const std::vector<Sampled>& sb,
                    const std::vector<const Sampled*>& others, bool at_start, const GrowthOptions& o) {
  EndChange e;
  e.a_crack = a.id;
  e.at_start = at_start;
  e.end_a = at_start ? sa.p.front() : sa.p.back();
  e.end_b = e.end_a;
  e.sigma_mm = std::sqrt(2.0) * o.end_sigma_mm;
  const double step = o.sample_mm * 1e-3, near = o.end_max_gap_mm * 1e-3;
  const double pair = o.pair_distance_mm * 1e-3, rejoin = o.rejoin_mm * 1e-3;
  // A's point 10 mm (or half its length) inside from this end gives the inward direction on B.
  const double inset = std::min(0.01, 0.5 * sa.length);
  const std::size_t n_in = std::min(sa.p.size() - 1, static_cast<std::size_t>(std::lround(inset / step)));
  const Vec3 inside = at_start ? sa.p[n_in] : sa.p[sa.p.size() - 1 - n_in];
  const double s_end = at_start ? 0.0 : sa.length;
  double beyond_best = -1;
  double covered_from_end = std::numeric_limits<double>::infinity();  // [m] arc of A from this end to B's nearest cover
  for (const Sampled& b : sb) {
    if (b.p.size() < 2) continue;
    for (const Vec3& q : b.p) {
      const Projection pr = projectOnto(sa.p, q);
      if (pr.distance <= pair) covered_from_end = std::min(covered_from_end, std::abs(pr.s - s_end));
    }
    // A's end on B: the sample of B nearest to it within reach of where A's inside lies on B (a
    // ring crack can pass A's end twice, once as its own line and once as the growth of its other end).
    const Projection pin = projectOnto(b.p, inside);
    if (pin.distance > near) continue;
    const std::size_t n = b.p.size();
    const long reach = static_cast<long>(std::lround((inset + near) / step)) + 2;
    long ke = -1;
    double de = near;
    for (long k = std::max(0L, static_cast<long>(pin.segment) - reach);
         k <= std::min(static_cast<long>(n) - 1, static_cast<long>(pin.segment) + 1 + reach); ++k) {
      const double d = (b.p[static_cast<std::size_t>(k)] - e.end_a).norm();
      if (d <= de) de = d, ke = k;
    }
    if (ke < 0) continue;
    if (std::abs(ke - static_cast<long>(pin.segment)) < 0.25 * inset / step) continue;  // B runs across A here
    const int dir = ke > static_cast<long>(pin.segment) ? 1 : -1;
    // Walk B's samples from the one after A's end outwards.
    long k = ke + dir;
    Vec3 prev = b.p[static_cast<std::size_t>(ke)];
    double arc = 0;
    Vec3 last = prev;
    for (; k >= 0 && k < static_cast<long>(n); k += dir) {
      const Vec3& q = b.p[static_cast<std::size_t>(k)];
      const Projection own = projectOnto(sa.p, q);
      if (own.distance <= rejoin && std::abs(own.s - s_end) > 3 * pair) break;  // back on A's own line
      bool merged = false;
      for (const Sampled* x : others) merged = merged || projectOnto(x->p, q).distance <= rejoin;
      if (merged) break;
      arc += (q - prev).norm();
      prev = q;
      last = q;
    }
    if (arc > beyond_best) {
      beyond_best = arc;
      e.end_b = last;
    }
  }
  // Less than a sample beyond: a shared end; B stopping short is measured on A's arc.
  if (beyond_best > step) {
    e.change_mm = 1e3 * beyond_best;
  } else if (std::isfinite(covered_from_end)) {
    e.change_mm = -1e3 * covered_from_end;
    const double s = at_start ? covered_from_end : sa.length - covered_from_end;
    // A's point where B's cover begins.
    double acc = 0;
    e.end_b = sa.p.back();
    for (std::size_t i = 1; i < sa.p.size(); ++i) {
      acc += (sa.p[i] - sa.p[i - 1]).norm();
      if (acc >= s) {
        e.end_b = sa.p[i];
        break;
      }
    }
    if (s <= 0) e.end_b = sa.p.front();
  }
  e.significant = std::abs(e.change_mm) > o.sigmas * e.sigma_mm;
  return e;
}

}  // namespace

void GrowthOptions::check() const {
  auto bad = [](const char* f, const char* why) { throw std::invalid_argument(std::string(f) + ": " + why); };
  if (!(pair_distance_mm > 0)) bad("pair_distance_mm", "must be positive");
  if (!(end_pair_mm >= 0)) bad("end_pair_mm", "must not be negative");
  if (!(rejoin_mm > 0)) bad("rejoin_mm", "must be positive");
  if (!(interpolate_gap_mm > 0)) bad("interpolate_gap_mm", "must be positive");
  if (!(width_sigma_floor_mm >= 0)) bad("width_sigma_floor_mm", "must not be negative");
  if (!(sigmas > 0)) bad("sigmas", "must be positive");
  if (!(end_sigma_mm >= 0)) bad("end_sigma_mm", "must not be negative");
  if (!(end_max_gap_mm > 0)) bad("end_max_gap_mm", "must be positive");
  if (!(sample_mm > 0)) bad("sample_mm", "must be positive");
  if (!(station_correlation >= 1)) bad("station_correlation", "must be at least 1");
}

GroupGrowth groupGrowth(const std::vector<const GrowthCrack*>& a, const std::vector<const GrowthCrack*>& b,
                        const GrowthOptions& o) {
  o.check();
  GroupGrowth g;
  std::vector<Sampled> sb;
  for (const GrowthCrack* c : b) {
    // Lengths of the resampled lines: projections onto them clamp at exactly these.
    const auto p = resample(c->polyline, o.sample_mm * 1e-3);
    sb.push_back({p, polylineLength(p)});
    g.length_b_mm += 1e3 * polylineLength(c->polyline);
  }
  std::vector<double> changes, sigmas;
  const double floor2 = o.width_sigma_floor_mm * o.width_sigma_floor_mm;
  std::vector<Sampled> sa_all;
  for (const GrowthCrack* ca : a) {
    const auto p = resample(ca->polyline, o.sample_mm * 1e-3);
    sa_all.push_back({p, polylineLength(p)});
  }
  for (std::size_t ia = 0; ia < a.size(); ++ia) {
    const GrowthCrack* ca = a[ia];
    const Sampled& sa = sa_all[ia];
    g.length_a_mm += 1e3 * polylineLength(ca->polyline);
    for (const GrowthStation& s : ca->stations) {
      if (!measured(s)) continue;
      StationChange c;
      c.a_crack = ca->id;
      c.a_station = s.id;
      c.s_mm = s.s_mm;
      c.p = s.p;
      c.width_a_mm = s.width_mm;
      c.sigma_a_mm = std::sqrt(s.uncertainty_mm * s.uncertainty_mm + floor2);
      // B's crack nearest to the station, then its width there.
      // A station past B's end (its projection clamps there, more than end_pair_mm off) has no
      // B width: B's end width is not carried beyond B's line.
      double best = std::numeric_limits<double>::infinity();
      const GrowthCrack* on = nullptr;
      for (std::size_t k = 0; k < b.size(); ++k) {
        const Projection pr = projectOnto(sb[k].p, s.p);
        const bool clamped = pr.s <= 1e-9 || pr.s >= sb[k].length - 1e-6;
        if (clamped && pr.distance > o.end_pair_mm * 1e-3) continue;
        if (pr.distance < best) {
          best = pr.distance;
          on = b[k];
        }
      }
      double w = 0, u = 0;
      if (on && best <= o.pair_distance_mm * 1e-3 && widthOnB(*on, s.p, o, &w, &u)) {
        c.b_crack = on->id;
        c.distance_mm = 1e3 * best;
        c.width_b_mm = w;
        c.sigma_b_mm = std::sqrt(u * u + floor2);
        c.change_mm = w - s.width_mm;
        c.sigma_mm = std::hypot(c.sigma_a_mm, c.sigma_b_mm);
        c.significant = std::abs(c.change_mm) > o.sigmas * c.sigma_mm;
        changes.push_back(c.change_mm);
        sigmas.push_back(c.sigma_mm);
        ++g.pairs;
        if (c.significant) {
          ++g.significant_pairs;
          if (std::abs(c.change_mm) > std::abs(g.max_change_mm)) g.max_change_mm = c.change_mm;
        }
      }
      g.stations.push_back(c);
    }
    if (sa.p.size() >= 2) {
      std::vector<const Sampled*> others;
      for (std::size_t k = 0; k < sa_all.size(); ++k)
        if (a[k] != ca) others.push_back(&sa_all[k]);
      for (const bool at_start : {true, false}) {
        g.ends.push_back(endChange(*ca, sa, sb, others, at_start, o));
        g.length_significant = g.length_significant || g.ends.back().significant;
      }
    }
  }
  if (!changes.empty()) {
    g.median_change_mm = median(changes);
    double sum = 0;
    for (double c : changes) sum += c;
    g.mean_change_mm = sum / changes.size();
    g.median_sigma_mm = median(sigmas);
    // Standard error of a median: 1.2533 sigma / sqrt(n), with n the independent pairs.
    const double n_eff = std::max(1.0, changes.size() / o.station_correlation);
    g.median_sigma_of_median_mm = 1.2533 * g.median_sigma_mm / std::sqrt(n_eff);
    const double limit = o.sigmas * std::max(g.median_sigma_of_median_mm, o.width_sigma_floor_mm);
    if (std::abs(g.median_change_mm) > limit) {
      g.width_significant = true;
      g.width_trend = g.median_change_mm > 0 ? "widened" : "narrowed";
    }
  }
  return g;
}

}  // namespace crackscan::monitor
