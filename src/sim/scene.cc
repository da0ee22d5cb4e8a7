#include "sim/scene.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <opencv2/imgproc.hpp>
#include <limits>
#include <stdexcept>

#include "sim/noise.h"
#include "sim/scene_spec.h"

namespace crackscan::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDrapeStepMm = 1.0;  // dense crack polyline step
constexpr double kCellM = 0.008;      // face grid cell size

struct Segment {
  Vec3 a, b;
  double hw_a = 0, hw_b = 0;  // [m] half-widths
  double d_a = 0, d_b = 0;    // [mm] depths
  MarkingKind kind = MarkingKind::kNone;
  int owner = -1;             // crack or distractor index
};

/// Point-segment distance and the parameter of the closest point.
inline double segDistance(const Segment& s, const Vec3& p, double* t_out) {
  const Vec3 ab = s.b - s.a;
  const double l2 = ab.squaredNorm();
  double t = l2 > 0 ? (p - s.a).dot(ab) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  *t_out = t;
  return (p - (s.a + t * ab)).norm();
}

struct FaceGrid {
  double u0 = 0, v0 = 0;
  int nu = 0, nv = 0;
  double period_u = 0;  // cylinder side: 2 pi r (u wraps)
  std::vector<int> start;  // CSR: cell -> items
  std::vector<int> items;
  double max_hw = 0;
  bool empty() const { return nu == 0; }
};

struct Prim {
  Mat3 R_local_world;
  Vec3 t_local_world;
  Mat3 R_world_local;
  Vec3 aabb_min, aabb_max;
  bool bounded = true;
  Vec3 half;  // box half extents / plane half extents (0 = unbounded)
  double r = 0, hh = 0;  // cylinder radius, half height
  PrimitiveType type;
  int faces = 1;
  bool inside = false;  // cylinder lining seen from inside: normal to the axis, open caps
};

}  // namespace

struct Scene::Impl {
  std::vector<Prim> prims;
  std::vector<Segment> segs;
  std::vector<std::vector<FaceGrid>> grids;  // [primitive][face]
  std::vector<CrackGeometry> cracks;
  std::vector<cv::Mat> textures;  // per material (empty unless image), CV_32FC3 linear RGB
  double max_hw = 0;

  Vec2 faceUv(int prim, int face, const Vec3& p_local) const {
    const Prim& P = prims[prim];
    if (P.type == PrimitiveType::kBox) {
      const int a = face / 2;
      return {p_local[(a + 1) % 3], p_local[(a + 2) % 3]};
    }
    if (P.type == PrimitiveType::kCylinder && face == 0)
      return {P.r * std::atan2(p_local.y(), p_local.x()), p_local.z()};
    return {p_local.x(), p_local.y()};
  }
  Vec3 toLocal(int prim, const Vec3& p) const { return prims[prim].R_local_world * p + prims[prim].t_local_world; }
};

namespace {

Prim makePrim(const PrimitiveSpec& s) {
  Prim P;
  P.type = s.type;
  P.inside = s.inside && s.type == PrimitiveType::kCylinder;
  P.R_world_local = s.T_world_local.linear();
  P.R_local_world = P.R_world_local.transpose();
  P.t_local_world = -P.R_local_world * s.T_world_local.translation();
  Vec3 corner_half;
  if (s.type == PrimitiveType::kBox) {
    P.half = s.size / 2;
    corner_half = P.half;
    P.faces = 6;
  } else if (s.type == PrimitiveType::kPlane) {
    P.half = Vec3(s.size.x() / 2, s.size.y() / 2, 0);
    P.bounded = s.size.x() > 0 && s.size.y() > 0;
    corner_half = P.half;
    P.faces = 1;
  } else {
    P.r = s.radius;
    P.hh = s.height / 2;
    corner_half = Vec3(P.r, P.r, P.hh);
    P.faces = 3;
  }
  // World AABB of the local box [-h, h]: |R| * h around the centre.
  const Vec3 ext = P.R_world_local.cwiseAbs() * corner_half + Vec3::Constant(1e-9);
  P.aabb_min = s.T_world_local.translation() - ext;
  P.aabb_max = s.T_world_local.translation() + ext;
  return P;
}

bool aabbHit(const Vec3& mn, const Vec3& mx, const Vec3& o, const Vec3& inv_d, double t0, double t1) {
  for (int i = 0; i < 3; ++i) {
    double ta = (mn[i] - o[i]) * inv_d[i];
    double tb = (mx[i] - o[i]) * inv_d[i];
    if (ta > tb) std::swap(ta, tb);
    if (std::isnan(ta)) ta = -kInf;  // 0 * inf: origin on the slab plane
    if (std::isnan(tb)) tb = kInf;
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

/// Intersection in the primitive's local frame; returns t and local normal/face.
bool intersectLocal(const Prim& P, const Vec3& o, const Vec3& d, double t_min, double t_max, double* t_hit,
                    Vec3* n_local, int* face) {
  if (P.type == PrimitiveType::kBox) {
    double t0 = -kInf, t1 = kInf;
    int f0 = -1, f1 = -1;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(d[a]) < 1e-15) {
        if (o[a] < -P.half[a] || o[a] > P.half[a]) return false;
        continue;
      }
      const double inv = 1.0 / d[a];
      double ta = (-P.half[a] - o[a]) * inv, tb = (P.half[a] - o[a]) * inv;
      int fa = 2 * a + 1, fb = 2 * a;  // entering -side first when d > 0
      if (ta > tb) {
        std::swap(ta, tb);
        std::swap(fa, fb);
      }
      if (ta > t0) { t0 = ta; f0 = fa; }
      if (tb < t1) { t1 = tb; f1 = fb; }
      if (t0 > t1) return false;
    }
    double t;
    int f;
    if (t0 >= t_min && t0 <= t_max) {
      t = t0;
      f = f0;
    } else if (t1 >= t_min && t1 <= t_max) {
      t = t1;  // origin inside the box
      f = f1;
    } else {
      return false;
    }
    if (f < 0) return false;
    *t_hit = t;
    *face = f;
    Vec3 n = Vec3::Zero();
    n[f / 2] = (f % 2 == 0) ? 1.0 : -1.0;
    *n_local = n;
    return true;
  }
  if (P.type == PrimitiveType::kPlane) {
    if (std::abs(d.z()) < 1e-15) return false;
    const double t = -o.z() / d.z();
    if (t < t_min || t > t_max) return false;
    if (P.bounded) {
      const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
      if (std::abs(x) > P.half.x() || std::abs(y) > P.half.y()) return false;
    }
    *t_hit = t;
    *face = 0;
    *n_local = Vec3::UnitZ();
    return true;
  }
  // Cylinder about local z: side (x^2 + y^2 = r^2, |z| <= hh) and two caps.
  double best = kInf;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-18) {
    const double b = 2 * (o.x() * d.x() + o.y() * d.y());
    const double c = o.x() * o.x() + o.y() * o.y() - P.r * P.r;
    const double disc = b * b - 4 * a * c;
    if (disc >= 0) {
      const double sq = std::sqrt(disc);
      const double q = b < 0 ? -0.5 * (b - sq) : -0.5 * (b + sq);  // stable roots
      double r1 = q / a, r2 = q != 0 ? c / q : r1;
      if (r1 > r2) std::swap(r1, r2);
      for (double t : {r1, r2}) {
        if (t < t_min || t > t_max || t >= best) continue;
        const double z = o.z() + t * d.z();
        if (std::abs(z) > P.hh) continue;
        best = t;
        *face = 0;
        const Vec3 p = o + t * d;
        *n_local = Vec3(p.x(), p.y(), 0).normalized();
        if (P.inside) *n_local = -*n_local;
        break;
      }
    }
  }
  if (std::abs(d.z()) > 1e-15 && !P.inside) {  // a lining's caps are open
    for (int s : {1, 2}) {
      const double zc = s == 1 ? P.hh : -P.hh;
      const double t = (zc - o.z()) / d.z();
      if (t < t_min || t > t_max || t >= best) continue;
      const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
      if (x * x + y * y > P.r * P.r) continue;
      best = t;
      *face = s;
      *n_local = Vec3(0, 0, s == 1 ? 1.0 : -1.0);
    }
  }
  if (best == kInf) return false;
  *t_hit = best;
  return true;
}

/// Closest point on a primitive's surface, in local coordinates.
Vec3 closestLocal(const Prim& P, const Vec3& q, int* face) {
  if (P.type == PrimitiveType::kBox) {
    const Vec3 c = q.cwiseMax(-P.half).cwiseMin(P.half);
    const bool inside = (q.array().abs() <= P.half.array()).all();
    if (!inside) {
      // Face of the clamped point with the largest relative excursion.
      int best = 0;
      double ex = -kInf;
      for (int a = 0; a < 3; ++a) {
        const double e = std::abs(q[a]) - P.half[a];
        if (e > ex) { ex = e; best = a; }
      }
      *face = 2 * best + (q[best] >= 0 ? 0 : 1);
      return c;
    }
    int best = 0;
    double gap = kInf;
    for (int a = 0; a < 3; ++a) {
      const double g = P.half[a] - std::abs(q[a]);
      if (g < gap) { gap = g; best = a; }
    }
    Vec3 out = q;
    out[best] = q[best] >= 0 ? P.half[best] : -P.half[best];
    *face = 2 * best + (q[best] >= 0 ? 0 : 1);
    return out;
  }
  if (P.type == PrimitiveType::kPlane) {
    *face = 0;
    Vec3 out(q.x(), q.y(), 0);
    if (P.bounded) {
      out.x() = std::clamp(out.x(), -P.half.x(), P.half.x());
      out.y() = std::clamp(out.y(), -P.half.y(), P.half.y());
    }
    return out;
  }
  const double rho = std::hypot(q.x(), q.y());
  const Vec2 dir = rho > 1e-12 ? Vec2(q.x() / rho, q.y() / rho) : Vec2(1, 0);
  const Vec3 side(P.r * dir.x(), P.r * dir.y(), std::clamp(q.z(), -P.hh, P.hh));
  const double rc = std::min(rho, P.r);
  const Vec3 top(rc * dir.x(), rc * dir.y(), P.hh), bot(rc * dir.x(), rc * dir.y(), -P.hh);
  const double ds = (q - side).norm(), dt = (q - top).norm(), db = (q - bot).norm();
  if (P.inside || (ds <= dt && ds <= db)) { *face = 0; return side; }
  if (dt <= db) { *face = 1; return top; }
  *face = 2;
  return bot;
}

Vec3 normalLocal(const Prim& P, const Vec3& p, int face) {
  if (P.type == PrimitiveType::kBox) {
    Vec3 n = Vec3::Zero();
    n[face / 2] = face % 2 == 0 ? 1.0 : -1.0;
    return n;
  }
  if (P.type == PrimitiveType::kPlane) return Vec3::UnitZ();
  if (face == 0) return (P.inside ? -1.0 : 1.0) * Vec3(p.x(), p.y(), 0).normalized();
  return Vec3(0, 0, face == 1 ? 1.0 : -1.0);
}

/// Distance from a local point to face `f`'s surface region (for assigning segments to faces).
double distanceToFace(const Prim& P, const Vec3& q, int f) {
  if (P.type == PrimitiveType::kBox) {
    const int a = f / 2;
    Vec3 c = q.cwiseMax(-P.half).cwiseMin(P.half);
    c[a] = f % 2 == 0 ? P.half[a] : -P.half[a];
    return (q - c).norm();
  }
  if (P.type == PrimitiveType::kPlane) {
    int face;
    return (q - closestLocal(P, q, &face)).norm();
  }
  const double rho = std::hypot(q.x(), q.y());
  if (f == 0) {
    const double dz = std::max(0.0, std::abs(q.z()) - P.hh);
    return std::hypot(rho - P.r, dz);
  }
  if (P.inside) return kInf;  // open caps carry no markings
  const double zc = f == 1 ? P.hh : -P.hh;
  return std::hypot(q.z() - zc, std::max(0.0, rho - P.r));
}

/// Walks `length_mm` on the host's surface from p0 (normal n0) along the tangent t0 in 1 mm steps:
/// each step is snapped back onto the surface and the direction carried over to the new normal
/// (parallel transport: rotated about the edge where the walk crosses one). Stops early where
/// the surface ends. Returns the points after p0 and their normals.
void walkOnSurface(const Scene& scene, const Prim& P, int host, Vec3 p, Vec3 n, Vec3 t, double length_mm,
                   std::vector<Vec3>* pts, std::vector<Vec3>* normals) {
  t = (t - t.dot(n) * n);
  if (t.norm() < 1e-9) return;
  t.normalize();
  double walked = 0;
  int stuck = 0;
  while (walked < length_mm - 1e-6 && stuck < 4) {
    const double h = std::min(kDrapeStepMm, length_mm - walked) * 1e-3;
    int face = 0;
    const Vec3 p1 = scene.closestSurfacePoint(host, p + h * t, &face);
    const Vec3 n1 = P.R_world_local * normalLocal(P, P.R_local_world * p1 + P.t_local_world, face);
    if ((n1 - n).norm() > 1e-12) t = Eigen::Quaterniond::FromTwoVectors(n, n1) * t;
    t = t - t.dot(n1) * n1;
    if (t.norm() < 1e-9) return;
    t.normalize();
    n = n1;
    const double d = (p1 - p).norm();
    if (d < 0.2 * h) {  // at an edge: the turned direction leads onto the next face
      ++stuck;
      continue;
    }
    stuck = 0;
    walked += d * 1000.0;
    p = p1;
    pts->push_back(p1);
    normals->push_back(n1);
  }
}

/// Continues a draped line beyond its first and last point along the surface (crack growth), with
/// the end's width and depth, in the direction of its last ~15 mm.
void extendDraped(const Scene& scene, const Prim& P, int host, double start_mm, double end_mm, CrackGeometry& g) {
  if (g.points.size() < 2 || (start_mm <= 0 && end_mm <= 0)) return;
  auto direction = [&](bool at_start) {
    const std::size_t n = g.points.size();
    const double L = g.length_mm();
    std::size_t j = at_start ? 0 : n - 1;
    if (at_start) {
      while (j + 1 < n && g.arc_mm[j] < std::min(15.0, 0.5 * L)) ++j;
      return Vec3(g.points[0] - g.points[j]);
    }
    while (j > 0 && g.arc_mm[j] > L - std::min(15.0, 0.5 * L)) --j;
    return Vec3(g.points[n - 1] - g.points[j]);
  };
  std::vector<Vec3> ps, ns, pe, ne;
  if (start_mm > 0) walkOnSurface(scene, P, host, g.points.front(), g.normals.front(), direction(true), start_mm, &ps, &ns);
  if (end_mm > 0) walkOnSurface(scene, P, host, g.points.back(), g.normals.back(), direction(false), end_mm, &pe, &ne);
  CrackGeometry out = g;
  out.points.clear();
  out.normals.clear();
  out.width_mm.clear();
  out.depth_mm.clear();
  out.arc_mm.clear();
  auto add = [&](const Vec3& p, const Vec3& n, double w, double d) {
    out.arc_mm.push_back(out.points.empty() ? 0.0 : out.arc_mm.back() + (p - out.points.back()).norm() * 1000.0);
    out.points.push_back(p);
    out.normals.push_back(n);
    out.width_mm.push_back(w);
    out.depth_mm.push_back(d);
  };
  for (std::size_t i = ps.size(); i-- > 0;) add(ps[i], ns[i], g.width_mm.front(), g.depth_mm.front());
  for (std::size_t i = 0; i < g.points.size(); ++i) add(g.points[i], g.normals[i], g.width_mm[i], g.depth_mm[i]);
  out.extension_start_mm = out.arc_mm[ps.size()];
  for (std::size_t i = 0; i < pe.size(); ++i) add(pe[i], ne[i], g.width_mm.back(), g.depth_mm.back());
  out.extension_end_mm = out.arc_mm.back() - out.arc_mm[ps.size() + g.points.size() - 1];
  g = std::move(out);
}

/// Drapes a raw polyline onto the host: resample, meander sideways, snap, split across edges.
CrackGeometry drape(const Scene& scene, const Scene::Impl& impl, int host, const std::vector<Vec3>& pts,
                    const std::vector<double>& width, const std::vector<double>& depth, double meander_mm,
                    double wavelength_mm, std::uint64_t seed) {
  (void)impl;
  CrackGeometry g;
  g.host = host;
  const Prim P = makePrim(scene.spec().primitives[host]);
  // Resample the raw polyline at ~1 mm along its own arc length.
  struct Sample { Vec3 p; double w, d, s; };
  std::vector<Sample> raw;
  double s_acc = 0;
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    const double len = (pts[i + 1] - pts[i]).norm() * 1000.0;
    const int n = std::max(1, static_cast<int>(std::ceil(len / kDrapeStepMm)));
    for (int k = 0; k < n; ++k) {
      const double a = static_cast<double>(k) / n;
      raw.push_back({pts[i] + a * (pts[i + 1] - pts[i]), width[i] + a * (width[i + 1] - width[i]),
                     depth[i] + a * (depth[i + 1] - depth[i]), s_acc + a * len});
    }
    s_acc += len;
  }
  raw.push_back({pts.back(), width.back(), depth.back(), s_acc});
  // Meander: sum of sines in arc length with seeded phases, applied along tangent x normal.
  const double ph1 = 2 * M_PI * hashUnit(seed, 1), ph2 = 2 * M_PI * hashUnit(seed, 2), ph3 = 2 * M_PI * hashUnit(seed, 3);
  std::vector<Sample> snapped;
  std::vector<int> faces;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    int face = 0;
    Vec3 p = scene.closestSurfacePoint(host, raw[i].p, &face);
    if (meander_mm > 0) {
      const Vec3 tangent = (raw[std::min(i + 1, raw.size() - 1)].p - raw[i == 0 ? 0 : i - 1].p).normalized();
      const Vec3 n = P.R_world_local * normalLocal(P, P.R_local_world * p + P.t_local_world, face);
      Vec3 lateral = tangent.cross(n);
      if (lateral.norm() > 1e-9) {
        lateral.normalize();
        const double s = raw[i].s / wavelength_mm * 2 * M_PI;
        const double off = meander_mm * (0.65 * std::sin(s + ph1) + 0.25 * std::sin(2.7 * s + ph2) +
                                         0.10 * std::sin(7.3 * s + ph3));
        p = scene.closestSurfacePoint(host, p + lateral * off * 1e-3, &face);
      }
    }
    snapped.push_back({p, raw[i].w, raw[i].d, raw[i].s});
    faces.push_back(face);
  }
  // Where neighbours lie on different faces, insert snapped midpoints so the line hugs the edge.
  std::vector<Sample> out;
  std::vector<int> out_faces;
  std::function<void(const Sample&, int, const Sample&, int, int)> refine = [&](const Sample& a, int fa,
                                                                               const Sample& b, int fb, int level) {
    if (fa == fb || level == 0 || (a.p - b.p).norm() < 2e-5) return;
    Sample m{0.5 * (a.p + b.p), 0.5 * (a.w + b.w), 0.5 * (a.d + b.d), 0.5 * (a.s + b.s)};
    int fm = 0;
    m.p = scene.closestSurfacePoint(host, m.p, &fm);
    refine(a, fa, m, fm, level - 1);
    out.push_back(m);
    out_faces.push_back(fm);
    refine(m, fm, b, fb, level - 1);
  };
  for (std::size_t i = 0; i < snapped.size(); ++i) {
    if (i > 0) refine(snapped[i - 1], faces[i - 1], snapped[i], faces[i], 8);
    out.push_back(snapped[i]);
    out_faces.push_back(faces[i]);
  }
  double arc = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (i > 0) arc += (out[i].p - out[i - 1].p).norm() * 1000.0;
    if (i > 0 && (out[i].p - out[i - 1].p).norm() < 1e-7) continue;  // duplicate
    g.points.push_back(out[i].p);
    const Vec3 q = P.R_local_world * out[i].p + P.t_local_world;
    g.normals.push_back(P.R_world_local * normalLocal(P, q, out_faces[i]));
    g.width_mm.push_back(out[i].w);
    g.depth_mm.push_back(out[i].d);
    g.arc_mm.push_back(arc);
  }
  return g;
}

}  // namespace

Scene::Scene(std::shared_ptr<const SceneSpec> spec) : spec_(std::move(spec)) {
  if (!spec_) throw std::invalid_argument("Scene: null spec");
  spec_->check();
  auto impl = std::make_shared<Impl>();
  for (const auto& p : spec_->primitives) impl->prims.push_back(makePrim(p));
  impl_ = impl;  // closestSurfacePoint() needs the primitives while draping

  for (const auto& m : spec_->materials) {
    cv::Mat tex;
    if (m.type == MaterialType::kImage) {
      cv::Mat img = cv::imread(m.image_path, cv::IMREAD_COLOR);
      if (img.empty()) throw std::runtime_error("material '" + m.name + "': cannot read image " + m.image_path);
      img.convertTo(tex, CV_32FC3, 1.0 / 255.0);
      // BGR sRGB -> RGB linear (gamma 2.2 approximation).
      cv::Mat rgb;
      cv::cvtColor(tex, rgb, cv::COLOR_BGR2RGB);
      cv::pow(rgb, 2.2, tex);
    }
    impl->textures.push_back(tex);
  }

  // Marking segments: draped cracks and distractor lines; markers are zero-length segments.
  for (std::size_t i = 0; i < spec_->cracks.size(); ++i) {
    const auto& k = spec_->cracks[i];
    CrackGeometry g = drape(*this, *impl, k.host, k.points, k.width_mm, k.depth_mm, k.meander_mm,
                            k.meander_wavelength_mm, hashCombine(spec_->geometry_seed, 1000 + i));
    extendDraped(*this, impl->prims[k.host], k.host, k.extend_start_mm, k.extend_end_mm, g);
    g.id = static_cast<int>(i);
    g.name = k.name;
    for (std::size_t j = 0; j + 1 < g.points.size(); ++j) {
      Segment s;
      s.a = g.points[j];
      s.b = g.points[j + 1];
      s.hw_a = g.width_mm[j] * 0.5e-3;
      s.hw_b = g.width_mm[j + 1] * 0.5e-3;
      s.d_a = g.depth_mm[j];
      s.d_b = g.depth_mm[j + 1];
      s.kind = MarkingKind::kCrack;
      s.owner = static_cast<int>(i);
      impl->segs.push_back(s);
    }
    impl->cracks.push_back(std::move(g));
  }
  for (std::size_t i = 0; i < spec_->distractors.size(); ++i) {
    const auto& d = spec_->distractors[i];
    const MarkingKind kind = d.type == DistractorType::kJoint    ? MarkingKind::kJoint
                             : d.type == DistractorType::kPen    ? MarkingKind::kPen
                             : d.type == DistractorType::kShadow ? MarkingKind::kShadow
                                                                 : MarkingKind::kMarker;
    if (kind == MarkingKind::kMarker) {
      Segment s;
      s.a = s.b = closestSurfacePoint(d.host, d.points[0]);
      s.hw_a = s.hw_b = d.width_mm * 0.5e-3;
      s.kind = kind;
      s.owner = static_cast<int>(i);
      impl->segs.push_back(s);
      continue;
    }
    const std::vector<double> w(d.points.size(), d.width_mm), dep(d.points.size(), d.depth_mm);
    const CrackGeometry g = drape(*this, *impl, d.host, d.points, w, dep, 0.0, 1.0, 0);
    for (std::size_t j = 0; j + 1 < g.points.size(); ++j) {
      Segment s;
      s.a = g.points[j];
      s.b = g.points[j + 1];
      s.hw_a = s.hw_b = d.width_mm * 0.5e-3;
      s.d_a = s.d_b = d.depth_mm;
      s.kind = kind;
      s.owner = static_cast<int>(i);
      impl->segs.push_back(s);
    }
  }

  // Per-face 2D grids over the face's (u, v) coordinates.
  const int np = static_cast<int>(spec_->primitives.size());
  impl->grids.resize(np);
  struct Entry { int seg; double u0, u1, v0, v1; };
  std::vector<std::vector<std::vector<Entry>>> entries(np);
  for (int p = 0; p < np; ++p) {
    impl->grids[p].resize(impl->prims[p].faces);
    entries[p].resize(impl->prims[p].faces);
  }
  auto hostOf = [&](const Segment& s) {
    return s.kind == MarkingKind::kCrack ? spec_->cracks[s.owner].host : spec_->distractors[s.owner].host;
  };
  for (std::size_t si = 0; si < impl->segs.size(); ++si) {
    const Segment& s = impl->segs[si];
    const int p = hostOf(s);
    const Prim& P = impl->prims[p];
    const double hw = std::max(s.hw_a, s.hw_b);
    impl->max_hw = std::max(impl->max_hw, hw);
    const Vec3 qa = impl->toLocal(p, s.a), qb = impl->toLocal(p, s.b), qm = 0.5 * (qa + qb);
    for (int f = 0; f < P.faces; ++f) {
      const double dist = std::min({distanceToFace(P, qa, f), distanceToFace(P, qb, f), distanceToFace(P, qm, f)});
      if (dist > hw + 1e-3) continue;
      Vec2 ua = impl->faceUv(p, f, qa), ub = impl->faceUv(p, f, qb);
      const double period = (P.type == PrimitiveType::kCylinder && f == 0) ? 2 * M_PI * P.r : 0.0;
      if (period > 0 && std::abs(ub.x() - ua.x()) > period / 2) ub.x() += ub.x() < ua.x() ? period : -period;
      const double m = hw + 1e-4;
      entries[p][f].push_back({static_cast<int>(si), std::min(ua.x(), ub.x()) - m, std::max(ua.x(), ub.x()) + m,
                               std::min(ua.y(), ub.y()) - m, std::max(ua.y(), ub.y()) + m});
      impl->grids[p][f].period_u = period;
    }
  }
  for (int p = 0; p < np; ++p) {
    for (int f = 0; f < impl->prims[p].faces; ++f) {
      auto& E = entries[p][f];
      FaceGrid& G = impl->grids[p][f];
      if (E.empty()) continue;
      double umin = kInf, umax = -kInf, vmin = kInf, vmax = -kInf;
      for (const auto& e : E) {
        umin = std::min(umin, e.u0); umax = std::max(umax, e.u1);
        vmin = std::min(vmin, e.v0); vmax = std::max(vmax, e.v1);
        G.max_hw = std::max(G.max_hw, std::max(impl->segs[e.seg].hw_a, impl->segs[e.seg].hw_b));
      }
      G.u0 = umin;
      G.v0 = vmin;
      G.nu = std::max(1, static_cast<int>(std::ceil((umax - umin) / kCellM)));
      G.nv = std::max(1, static_cast<int>(std::ceil((vmax - vmin) / kCellM)));
      std::vector<int> count(static_cast<std::size_t>(G.nu) * G.nv + 1, 0);
      auto cellRange = [&](const Entry& e, int* iu0, int* iu1, int* iv0, int* iv1) {
        *iu0 = std::clamp(static_cast<int>((e.u0 - G.u0) / kCellM), 0, G.nu - 1);
        *iu1 = std::clamp(static_cast<int>((e.u1 - G.u0) / kCellM), 0, G.nu - 1);
        *iv0 = std::clamp(static_cast<int>((e.v0 - G.v0) / kCellM), 0, G.nv - 1);
        *iv1 = std::clamp(static_cast<int>((e.v1 - G.v0) / kCellM), 0, G.nv - 1);
      };
      for (const auto& e : E) {
        int a, b, c, d;
        cellRange(e, &a, &b, &c, &d);
        for (int v = c; v <= d; ++v)
          for (int u = a; u <= b; ++u) ++count[static_cast<std::size_t>(v) * G.nu + u + 1];
      }
      for (std::size_t i = 1; i < count.size(); ++i) count[i] += count[i - 1];
      G.start = count;
      G.items.resize(count.back());
      std::vector<int> fill(count.begin(), count.end() - 1);
      for (const auto& e : E) {
        int a, b, c, d;
        cellRange(e, &a, &b, &c, &d);
        for (int v = c; v <= d; ++v)
          for (int u = a; u <= b; ++u) G.items[fill[static_cast<std::size_t>(v) * G.nu + u]++] = e.seg;
      }
    }
  }
}

const RigSpec& Scene::rig() const { return spec_->rig; }
const TrajectorySpec& Scene::trajectory() const { return spec_->trajectory; }
const std::vector<CrackGeometry>& Scene::cracks() const { return impl_->cracks; }

std::optional<SurfaceHit> Scene::raycast(const Ray& ray, double t_min, double t_max) const {
  const Impl& I = *impl_;
  const Vec3 inv_d(1.0 / ray.direction.x(), 1.0 / ray.direction.y(), 1.0 / ray.direction.z());
  SurfaceHit best;
  best.t = t_max;
  bool found = false;
  for (std::size_t i = 0; i < I.prims.size(); ++i) {
    const Prim& P = I.prims[i];
    if (P.bounded && !aabbHit(P.aabb_min, P.aabb_max, ray.origin, inv_d, t_min, best.t)) continue;
    const Vec3 o = P.R_local_world * ray.origin + P.t_local_world;
    const Vec3 d = P.R_local_world * ray.direction;
    double t;
    Vec3 n;
    int face;
    if (!intersectLocal(P, o, d, t_min, best.t, &t, &n, &face)) continue;
    best.t = t;
    best.n_world = P.R_world_local * n;
    best.primitive = static_cast<int>(i);
    best.face = face;
    found = true;
  }
  if (!found) return std::nullopt;
  best.p_world = ray.origin + best.t * ray.direction;
  return best;
}

Vec3 Scene::closestSurfacePoint(int primitive, const Vec3& p, int* face) const {
  const Prim& P = impl_->prims.at(primitive);
  int f = 0;
  const Vec3 q = closestLocal(P, P.R_local_world * p + P.t_local_world, &f);
  if (face) *face = f;
  return P.R_world_local * (q - P.t_local_world);
}

std::vector<Vec3> Scene::walkOnSurface(int primitive, const Vec3& p, const Vec3& direction, double length_mm,
                                       std::vector<Vec3>* normals) const {
  const Prim& P = impl_->prims.at(primitive);
  int face = 0;
  const Vec3 p0 = closestSurfacePoint(primitive, p, &face);
  const Vec3 n0 = P.R_world_local * normalLocal(P, P.R_local_world * p0 + P.t_local_world, face);
  std::vector<Vec3> pts, ns;
  sim::walkOnSurface(*this, P, primitive, p0, n0, direction, length_mm, &pts, &ns);
  if (normals) *normals = std::move(ns);
  return pts;
}

namespace {

/// Calls fn(segment) for every segment listed in the grid cells within `radius` of the hit.
template <typename Fn>
void forCandidates(const Scene::Impl& I, const SurfaceHit& hit, double radius, Fn&& fn) {
  if (hit.primitive < 0 || hit.primitive >= static_cast<int>(I.grids.size())) return;
  const auto& faces = I.grids[hit.primitive];
  if (hit.face < 0 || hit.face >= static_cast<int>(faces.size())) return;
  const FaceGrid& G = faces[hit.face];
  if (G.empty()) return;
  const Vec2 uv = I.faceUv(hit.primitive, hit.face, I.toLocal(hit.primitive, hit.p_world));
  const int copies = G.period_u > 0 ? 3 : 1;
  for (int c = 0; c < copies; ++c) {
    const double u = uv.x() + (c == 0 ? 0.0 : c == 1 ? G.period_u : -G.period_u);
    const int iu0 = static_cast<int>(std::floor((u - radius - G.u0) / kCellM));
    const int iu1 = static_cast<int>(std::floor((u + radius - G.u0) / kCellM));
    const int iv0 = static_cast<int>(std::floor((uv.y() - radius - G.v0) / kCellM));
    const int iv1 = static_cast<int>(std::floor((uv.y() + radius - G.v0) / kCellM));
    if (iu1 < 0 || iv1 < 0 || iu0 >= G.nu || iv0 >= G.nv) continue;
    const bool single = iu0 == iu1 && iv0 == iv1;
    for (int v = std::max(0, iv0); v <= std::min(G.nv - 1, iv1); ++v)
      for (int uu = std::max(0, iu0); uu <= std::min(G.nu - 1, iu1); ++uu) {
        const std::size_t cell = static_cast<std::size_t>(v) * G.nu + uu;
        for (int k = G.start[cell]; k < G.start[cell + 1]; ++k) {
          if (fn(I.segs[G.items[k]], single)) return;
        }
      }
  }
}

}  // namespace

bool Scene::featureNear(const SurfaceHit& hit, double radius) const {
  bool near = false;
  forCandidates(*impl_, hit, radius, [&](const Segment& s, bool) {
    double t;
    const double d = segDistance(s, hit.p_world, &t);
    if (d <= s.hw_a + t * (s.hw_b - s.hw_a) + radius) near = true;
    return near;
  });
  return near;
}

double Scene::signedDistanceToCrack(const Vec3& p, int id) const {
  const CrackGeometry& g = impl_->cracks.at(id);
  double best = kInf;
  for (std::size_t j = 0; j + 1 < g.points.size(); ++j) {
    Segment s;
    s.a = g.points[j];
    s.b = g.points[j + 1];
    double t;
    const double d = segDistance(s, p, &t);
    const double hw = 0.5e-3 * (g.width_mm[j] + t * (g.width_mm[j + 1] - g.width_mm[j]));
    best = std::min(best, d - hw);
  }
  return best;
}

Appearance Scene::appearance(const SurfaceHit& hit) const {
  const Impl& I = *impl_;
  Appearance a;
  if (hit.primitive < 0 || hit.primitive >= static_cast<int>(spec_->primitives.size())) return a;
  const PrimitiveSpec& ps = spec_->primitives[hit.primitive];
  const MaterialSpec& m = spec_->materials[ps.material];
  a.is_concrete = m.is_concrete;
  a.lidar_reflectivity = m.lidar_reflectivity;
  const Vec3 p_mm = hit.p_world * 1000.0;
  const std::uint64_t seed = hashCombine(spec_->geometry_seed, static_cast<std::uint64_t>(ps.material) + 17);
  double shade = 1.0;
  Vec3 albedo = m.albedo_rgb;
  if (m.type == MaterialType::kConcrete) {
    // Grain (two octaves), low-frequency stains, and dark air pores (random spheres per cell).
    const double g = 0.65 * valueNoise3(p_mm / m.grain_mm, seed) + 0.35 * valueNoise3(p_mm / (m.grain_mm * 0.43), seed + 1);
    shade *= 1.0 + m.grain * 2.0 * (g - 0.5);
    const double st = 0.6 * valueNoise3(p_mm / m.stain_mm, seed + 2) + 0.4 * valueNoise3(p_mm / (m.stain_mm * 0.37), seed + 3);
    shade *= 1.0 - m.stains * smoothstep(0.35, 0.85, st);
    if (m.pores > 0) {
      // Lattice shifted by an odd fraction so that faces at round coordinates still cut pores.
      const double cell = 3.0 * m.pore_mm;
      const Vec3 shift = Vec3(0.318, 0.527, 0.713) * cell;
      const Vec3 c = ((p_mm + shift) / cell).array().floor();
      const std::uint64_t h = hash3i(static_cast<std::int64_t>(c.x()), static_cast<std::int64_t>(c.y()),
                                     static_cast<std::int64_t>(c.z()), seed + 4);
      if (unitFromHash(h) < std::min(1.0, m.pores * 12.0)) {
        const double r = 0.5 * m.pore_mm;
        const Vec3 centre = (c + Vec3(0.2 + 0.6 * unitFromHash(h * 3 + 1), 0.2 + 0.6 * unitFromHash(h * 5 + 2),
                                      0.2 + 0.6 * unitFromHash(h * 7 + 3))) * cell;
        if ((p_mm + shift - centre).norm() < r) shade *= 0.35;
      }
    }
    albedo *= shade;
  } else if (m.type == MaterialType::kImage) {
    const cv::Mat& tex = I.textures[ps.material];
    const Vec2 uv = I.faceUv(hit.primitive, hit.face, I.toLocal(hit.primitive, hit.p_world)) * 1000.0 / m.image_mm_per_px;
    int x = static_cast<int>(std::floor(uv.x())) % tex.cols, y = static_cast<int>(std::floor(uv.y())) % tex.rows;
    if (x < 0) x += tex.cols;
    if (y < 0) y += tex.rows;
    const cv::Vec3f v = tex.at<cv::Vec3f>(y, x);
    albedo = Vec3(v[0], v[1], v[2]).cwiseProduct(m.albedo_rgb * 2.0).cwiseMin(1.0);  // albedo 0.5 = neutral
  }
  a.lidar_reflectivity *= 0.8 + 0.4 * std::clamp(shade - 0.5, 0.0, 1.0);

  // Markings: darkest crack groove wins; markers and pen paint over the material.
  double crack_factor = 1.0, shadow_factor = 1.0;
  const Vec3 base = albedo;
  forCandidates(I, hit, 0.0, [&](const Segment& s, bool) {
    double t;
    const double d = segDistance(s, hit.p_world, &t);
    const double hw = s.hw_a + t * (s.hw_b - s.hw_a);
    if (d > hw) return false;
    const double rel = hw > 0 ? d / hw : 0.0;  // 0 centre .. 1 edge
    switch (s.kind) {
      case MarkingKind::kCrack:
      case MarkingKind::kJoint: {
        // V-shaped groove: local depth falls to 0 at the edges; a deep, narrow slot sees little sky,
        // so the radiance drops roughly as width / (width + 1.5 depth) (inter-reflection floor 0.06).
        const double w_mm = 2000.0 * hw;
        const double depth = (s.d_a + t * (s.d_b - s.d_a)) * (1.0 - rel);
        const double f = 0.06 + 0.94 / (1.0 + 1.5 * depth / std::max(w_mm, 1e-3));
        if (f < crack_factor) crack_factor = f;
        if (s.kind == MarkingKind::kCrack) {
          a.is_crack = true;
          if (a.crack_id < 0) a.crack_id = s.owner;
          a.marking = MarkingKind::kCrack;
        } else if (a.marking != MarkingKind::kCrack) {
          a.marking = MarkingKind::kJoint;
        }
        break;
      }
      case MarkingKind::kPen: {
        const Vec3 ink = spec_->distractors[s.owner].color_rgb;
        albedo = 0.15 * base + 0.85 * ink;
        if (a.marking == MarkingKind::kNone || a.marking == MarkingKind::kShadow) a.marking = MarkingKind::kPen;
        break;
      }
      case MarkingKind::kShadow: {
        const double dark = spec_->distractors[s.owner].darkening;
        shadow_factor = std::min(shadow_factor, 1.0 - (1.0 - dark) * (0.5 + 0.5 * std::cos(M_PI * rel)));
        if (a.marking == MarkingKind::kNone) a.marking = MarkingKind::kShadow;
        break;
      }
      case MarkingKind::kMarker: {
        const auto& dsp = spec_->distractors[s.owner];
        albedo = dsp.color_rgb;
        a.lidar_reflectivity = dsp.lidar_reflectivity;
        if (a.marking != MarkingKind::kCrack) a.marking = MarkingKind::kMarker;
        break;
      }
      default:
        break;
    }
    return false;
  });
  if (a.is_crack) a.lidar_reflectivity *= 0.5;
  a.albedo_rgb = (albedo * crack_factor * shadow_factor).cwiseMax(0.0).cwiseMin(1.0);
  if (m.lidar_albedo > 0 && a.marking != MarkingKind::kMarker) {
    // Reflectivity follows the surface's brightness (the painted shadows are light, not surface).
    auto luminance = [](const Vec3& c) { return 0.2126 * c.x() + 0.7152 * c.y() + 0.0722 * c.z(); };
    const double base_l = std::max(1e-6, luminance(m.albedo_rgb));
    const double rel = luminance((albedo * crack_factor).cwiseMax(0.0).cwiseMin(1.0)) / base_l;
    const double follow = m.lidar_reflectivity * rel;
    a.lidar_reflectivity = std::clamp((1.0 - m.lidar_albedo) * a.lidar_reflectivity + m.lidar_albedo * follow, 0.0, 1.0);
  }
  return a;
}

}  // namespace crackscan::sim
