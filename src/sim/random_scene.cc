#include "sim/random_scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <stdexcept>

#include "sim/motion.h"
#include "sim/paths.h"
#include "sim/scene_writer.h"

namespace crackscan::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Stream tags: one SplitMix64 stream per part of the scene.
enum Stream : std::uint64_t {
  kGeometry = 1, kLook, kLight, kCracks, kLookAlikes, kSurroundings, kPath, kRig
};

/// Decimal quantisation: keeps the YAML short (0.1234, not 0.12340000000000001) and exact.
double qd(double x, double per_unit) { return std::round(x * per_unit) / per_unit; }
Vec3 qv(const Vec3& v, double per_unit = 1e4) { return {qd(v.x(), per_unit), qd(v.y(), per_unit), qd(v.z(), per_unit)}; }
/// Yaw in (-180, 180] at 0.1 deg: the range the writer reads back, so rotations round-trip exactly.
double yawDeg(double deg) { return qd(std::remainder(deg, 360.0), 10); }

struct Rng {
  SplitMix64 g;
  Rng(std::uint64_t seed, Stream s) : g(SplitMix64::mix(seed, s)) {}
  double uniform(double a, double b) { return a + (b - a) * g.uniform(); }
  int integer(int lo, int hi) { return lo + static_cast<int>(g.next() % static_cast<std::uint64_t>(hi - lo + 1)); }
  bool chance(double p) { return g.uniform() < p; }
  double gauss() { return g.gaussian(); }
  double sign() { return chance(0.5) ? 1.0 : -1.0; }
};

/// Member frame: x along the member, z up; the member sits at a random place and heading.
struct Frame {
  Mat3 R = Mat3::Identity();
  Vec3 o = Vec3::Zero();
  double yaw_deg = 0;
  Vec3 p(const Vec3& local) const { return o + R * local; }
};

/// A region of a member surface in 2D coordinates (u, v) [m]. Flat: p = o + u eu + v ev.
/// Cylindrical: p = c + v axis + r (cos(u/r) e1 + sin(u/r) e2) (u = arc length). Member frame.
struct Patch {
  int host = 0;
  bool cylindrical = false;
  Vec3 o = Vec3::Zero(), eu = Vec3::UnitX(), ev = Vec3::UnitZ();
  Vec3 c = Vec3::Zero(), axis = Vec3::UnitZ(), e1 = Vec3::UnitX(), e2 = Vec3::UnitY();
  double r = 1;
  double u0 = 0, u1 = 1, v0 = 0, v1 = 1;      ///< where the camera looks (cracks go here)
  double fu0 = 0, fu1 = 1, fv0 = 0, fv1 = 1;  ///< whole face (long look-alikes run across it)
  bool periodic = false;                      ///< u wraps (pier)
  double along_deg = 0;                       ///< (u, v) heading of the member's long direction
  bool vertical = true;                       ///< v is up (efflorescence runs down -v)
  Vec3 local(const Vec2& uv) const {
    if (!cylindrical) return o + uv.x() * eu + uv.y() * ev;
    return c + uv.y() * axis + r * (std::cos(uv.x() / r) * e1 + std::sin(uv.x() / r) * e2);
  }
  bool inside(const Vec2& uv, double margin = 0) const {
    return (periodic || (uv.x() >= fu0 + margin && uv.x() <= fu1 - margin)) && uv.y() >= fv0 + margin &&
           uv.y() <= fv1 - margin;
  }
  Vec2 focusPoint(Rng& g, double inner = 0.8) const {
    const double a = 0.5 * (1 - inner);
    return {u0 + (u1 - u0) * g.uniform(a, 1 - a), v0 + (v1 - v0) * g.uniform(a, 1 - a)};
  }
};

struct Built {
  SceneSpec s;
  Frame F;
  std::vector<Patch> patches;       ///< where the camera looks
  std::vector<Vec3> camera_path;    ///< member-frame camera positions (clutter keeps clear)
  std::vector<Vec3> look_path;      ///< member-frame look-at point of each camera_path entry
  Vec3 aabb_min, aabb_max;          ///< member-frame footprint of the member
  double standoff = 0.75;           ///< [m] median camera-to-surface distance
  bool linear_path = true;          ///< waypoints along a face (clutter goes behind the camera)
  Vec3 behind = Vec3::UnitY();      ///< member-frame direction from the member to behind the camera
  int concrete = 0;                 ///< member material index
  bool under_deck = false;          ///< the camera works under a deck (mostly dark)
};

int addMaterial(Built& b, MaterialSpec m) {
  b.s.materials.push_back(std::move(m));
  return static_cast<int>(b.s.materials.size()) - 1;
}

int addPrimitive(Built& b, PrimitiveSpec p) {
  b.s.primitives.push_back(std::move(p));
  return static_cast<int>(b.s.primitives.size()) - 1;
}

/// Box centred at `c` (member frame) turned by `yaw_deg` about z relative to the member.
int addBox(Built& b, const std::string& name, const Vec3& c, const Vec3& size, int material, bool object = false,
           double yaw_deg = 0) {
  PrimitiveSpec p;
  p.name = name;
  p.type = PrimitiveType::kBox;
  p.T_world_local = makePose(rotationFromRpyDeg(Vec3(0, 0, yawDeg(b.F.yaw_deg + yaw_deg))), qv(b.F.p(c)));
  p.size = qv(size);
  p.material = material;
  p.is_object = object;
  return addPrimitive(b, p);
}

int addVerticalCylinder(Built& b, const std::string& name, const Vec3& c, double radius, double height,
                        int material, bool object = false) {
  PrimitiveSpec p;
  p.name = name;
  p.type = PrimitiveType::kCylinder;
  p.T_world_local = makePose(Mat3::Identity(), qv(b.F.p(c)));
  p.radius = qd(radius, 1e4);
  p.height = qd(height, 1e4);
  p.material = material;
  p.is_object = object;
  return addPrimitive(b, p);
}

double luminance(const Vec3& c) { return 0.2126 * c.x() + 0.7152 * c.y() + 0.0722 * c.z(); }

MaterialSpec concreteLook(Rng& g, const std::string& name) {
  MaterialSpec m;
  m.name = name;
  const double grey = g.uniform(0.38, 0.68);
  m.albedo_rgb = qv(Vec3(grey * (1 + g.uniform(-0.04, 0.06)), grey, grey * (1 + g.uniform(-0.08, 0.03))), 1e3)
                     .cwiseMax(0.0).cwiseMin(1.0);
  m.grain = qd(g.uniform(0.03, 0.12), 1e3);
  m.grain_mm = qd(g.uniform(0.8, 2.5), 100);
  m.stains = qd(g.uniform(0.04, 0.35), 1e3);
  m.stain_mm = qd(g.uniform(80, 400), 1);
  m.pores = qd(g.chance(0.2) ? 0.0 : g.uniform(0.005, 0.05), 1e3);
  m.pore_mm = qd(g.uniform(0.5, 1.4), 100);
  m.lidar_reflectivity = qd(g.uniform(0.2, 0.45), 1e3);
  m.lidar_albedo = g.chance(0.5) ? 1.0 : qd(g.uniform(0, 1), 100);
  return m;
}

MaterialSpec clutterLook(const std::string& name, const Vec3& albedo, double grain, double grain_mm,
                         double reflectivity, MaterialType type = MaterialType::kConcrete) {
  MaterialSpec m;
  m.name = name;
  m.type = type;
  m.albedo_rgb = albedo;
  m.grain = grain;
  m.grain_mm = grain_mm;
  m.stains = 0.2;
  m.stain_mm = 400;
  m.pores = 0;
  m.lidar_reflectivity = reflectivity;
  m.lidar_albedo = 1;
  m.is_concrete = false;
  return m;
}

MaterialSpec groundLook(Rng& g) {
  switch (g.integer(0, 2)) {
    case 0: return clutterLook("ground", qv(Vec3::Constant(g.uniform(0.12, 0.2)), 1e3), 0.25, 4.0, 0.12);  // asphalt
    case 1: return clutterLook("ground", qv(Vec3(0.42, 0.39, 0.34) * g.uniform(0.8, 1.1), 1e3), 0.3, 6.0, 0.25);  // gravel
    default: return clutterLook("ground", qv(Vec3(0.33, 0.27, 0.2) * g.uniform(0.8, 1.1), 1e3), 0.2, 10.0, 0.2);  // soil
  }
}

// ---------------------------------------------------------------------------------------------
// Members. Each sets the primitives, the patches the camera looks at and the path's geometry.

/// One pass of a lawnmower path: the camera at stand-off d looks at the surface point of
/// parameter u (arc length along the pass) with the view elevation of the row.
struct Row {
  double height = 1.2;  ///< [m] camera height (member frame z)
  double elev_deg = 0;  ///< [deg] view elevation
};
struct View {
  Vec3 camera, look;
};
using ViewFn = std::function<View(double u, const Row& row, double d)>;

struct PathPlan {
  bool ellipse = false;
  // Ellipse (member frame centre; radii along the member's x/y, the member yaw is a multiple of 90).
  Vec3 center = Vec3::Zero();
  double rx = 1, ry = 1, height = 1, amplitude = 0.1;
  Vec3 look_at = Vec3::Zero();
  // Lawnmower.
  ViewFn view;
  double u_start = 0, u_end = 1;
  std::vector<Row> rows;
  double standoff = 0.75;
};

double drawStandoff(Rng& g) {
  const double x = g.uniform(0, 1);
  if (x < 0.1) return g.uniform(0.35, 0.5);
  if (x < 0.9) return g.uniform(0.5, 1.0);
  return g.uniform(1.0, 1.5);
}

/// Two (reduced) rows of a lawnmower at hand height, looking slightly down then slightly up.
std::vector<Row> drawRows(Rng& g, double max_height) {
  Row a{g.uniform(0.8, 1.1), g.uniform(-8, 0)};
  Row b{std::min(a.height + g.uniform(0.3, 0.45), max_height), g.uniform(0, 10)};
  return {a, b};
}

/// Flat face view: the face passes through o with horizontal direction eu and outward normal n.
ViewFn flatView(const Vec3& o, const Vec3& eu, const Vec3& n) {
  return [o, eu, n](double u, const Row& row, double d) {
    const Vec3 dir = (-n * std::cos(row.elev_deg * kDeg) + Vec3::UnitZ() * std::sin(row.elev_deg * kDeg));
    // Surface point seen at height row.height + d sin(elev).
    const Vec3 look = o + u * eu + Vec3::UnitZ() * (row.height + d * std::sin(row.elev_deg * kDeg) - o.z());
    return View{look - d * dir, look};
  };
}

/// Focus patch of a flat face for a set of rows over [u_a, u_b].
void flatFocus(Patch& P, const PathPlan& plan, double d) {
  const double half_w = d * std::tan(20 * kDeg), half_h = d * std::tan(14 * kDeg);
  double z_lo = 1e9, z_hi = -1e9;
  for (const auto& r : plan.rows) {
    const double z = r.height + d * std::sin(r.elev_deg * kDeg);
    z_lo = std::min(z_lo, z - half_h);
    z_hi = std::max(z_hi, z + half_h);
  }
  P.u0 = std::max(P.fu0, std::min(plan.u_start, plan.u_end) - 0.3 * half_w);
  P.u1 = std::min(P.fu1, std::max(plan.u_start, plan.u_end) + 0.3 * half_w);
  P.v0 = std::max(P.fv0, z_lo - P.o.z());
  P.v1 = std::min(P.fv1, z_hi - P.o.z());
}

/// A deck slab overhead on two walls; the rig walks an arc beneath it, looking up at the soffit.
/// Two rows along a vertical face of `host` in the plane y = 0, seen from +y (u = x in [-L/2, L/2],
/// v = z in [0, H]): rows up to `row_top` [m], a path span of 1.2-2.2 m (at most `max_span`) at least
/// `end_margin` [m] from either end; adds the focus patch.
PathPlan planAlongXzFace(Built& b, Rng& g, int host, double L, double H, double standoff, double row_top,
                         double max_span, double end_margin) {
  PathPlan plan;
  plan.standoff = standoff;
  plan.rows = drawRows(g, row_top);
  plan.view = flatView(Vec3(0, 0, 0), Vec3::UnitX(), Vec3::UnitY());
  const double span = std::min(g.uniform(1.2, 2.2), max_span);
  plan.u_start = g.uniform(-L / 2 + end_margin, L / 2 - end_margin - span);
  plan.u_end = plan.u_start + span;
  Patch P;
  P.host = host;
  P.eu = Vec3::UnitX();
  P.ev = Vec3::UnitZ();
  P.fu0 = -L / 2; P.fu1 = L / 2; P.fv0 = 0; P.fv1 = H;
  flatFocus(P, plan, plan.standoff);
  b.patches.push_back(P);
  return plan;
}

PathPlan buildDeckSoffit(Built& b, Rng& g) {
  const double L = g.uniform(6, 8), W = g.uniform(3, 5), T = g.uniform(0.25, 0.4), hs = g.uniform(2.3, 2.8);
  const int deck = addBox(b, "deck", Vec3(0, 0, hs + T / 2), Vec3(L, W, T), b.concrete, true);
  for (int side : {-1, 1})
    addBox(b, side < 0 ? "support-wall-a" : "support-wall-b", Vec3(side * (L / 2 - 0.3), 0, hs / 2), Vec3(0.4, W, hs),
           b.concrete);
  b.aabb_min = Vec3(-L / 2, -W / 2, 0);
  b.aabb_max = Vec3(L / 2, W / 2, hs + T);
  b.under_deck = true;
  b.linear_path = false;  // clutter goes round the outside, not "behind" one face
  const double elev = g.uniform(45, 60), h = std::clamp(hs - g.uniform(0.6, 1.0), 1.2, 1.8);
  const double d = (hs - h) / std::sin(elev * kDeg);
  // Camera on a circle of radius ra looking inwards and up: the look points lie 0.2-0.9 m from the
  // centre, well inside the soffit, and the support walls (>= 2.5 m away) stay behind the camera.
  const double ra = d * std::cos(elev * kDeg) + g.uniform(0.2, 0.9), theta0 = g.uniform(0, 2 * M_PI);
  const double sweep = g.uniform(90, 150) * kDeg;
  PathPlan plan;
  plan.standoff = d;
  plan.rows = {Row{h, elev}};
  plan.view = [ra, theta0](double u, const Row& row, double dist) {
    const double th = theta0 + u / ra;
    const Vec3 radial(std::cos(th), std::sin(th), 0);
    const Vec3 camera = ra * radial + Vec3(0, 0, row.height);
    const Vec3 dir = -std::cos(row.elev_deg * kDeg) * radial + std::sin(row.elev_deg * kDeg) * Vec3::UnitZ();
    return View{camera, camera + dist * dir};
  };
  plan.u_start = 0;
  plan.u_end = ra * sweep;
  Patch P;
  P.host = deck;
  P.o = Vec3(0, 0, hs);
  P.eu = Vec3::UnitX();
  P.ev = Vec3::UnitY();
  P.fu0 = -L / 2; P.fu1 = L / 2; P.fv0 = -W / 2; P.fv1 = W / 2;
  P.u0 = P.v0 = 1e9;
  P.u1 = P.v1 = -1e9;
  const double half = d * std::tan(14 * kDeg);
  for (double u = 0; u <= plan.u_end + 1e-9; u += plan.u_end / 16) {
    const Vec3 look = plan.view(u, plan.rows[0], d).look;
    P.u0 = std::min(P.u0, look.x() - half);
    P.u1 = std::max(P.u1, look.x() + half);
    P.v0 = std::min(P.v0, look.y() - half);
    P.v1 = std::max(P.v1, look.y() + half);
  }
  P.vertical = false;
  b.patches.push_back(P);
  return plan;
}

PathPlan buildSlab(Built& b, Rng& g) {
  if (g.chance(0.3)) return buildDeckSoffit(b, g);
  const bool beam = g.chance(0.4);
  const double L = beam ? g.uniform(1.0, 1.8) : g.uniform(0.8, 1.6);
  const double W = beam ? g.uniform(0.15, 0.3) : g.uniform(0.3, 0.7);
  const double T = beam ? g.uniform(0.2, 0.4) : g.uniform(0.08, 0.2);
  const double z_support = g.uniform(0.35, 0.65);
  const double zc = z_support + T / 2;
  const int steel = addMaterial(b, clutterLook("steel", Vec3(0.35, 0.36, 0.38), 0, 1, 0.5, MaterialType::kPlain));
  const int slab = addBox(b, beam ? "beam" : "slab", Vec3(0, 0, zc), Vec3(L, W, T), b.concrete, true);
  const double sx = L / 2 - g.uniform(0.08, 0.18), sw = g.uniform(0.06, 0.12);
  addBox(b, "support-a", Vec3(-sx, 0, z_support / 2), Vec3(sw, W + 0.06, z_support), steel);
  addBox(b, "support-b", Vec3(sx, 0, z_support / 2), Vec3(sw, W + 0.06, z_support), steel);
  b.aabb_min = Vec3(-L / 2 - 0.1, -W / 2 - 0.1, 0);
  b.aabb_max = Vec3(L / 2 + 0.1, W / 2 + 0.1, zc + T / 2);

  const double focus = std::min(L / 2 - 0.02, 0.45);  // the view from the long sides covers about this
  Patch top;
  top.host = slab;
  top.o = Vec3(0, 0, zc + T / 2);
  top.eu = Vec3::UnitX();
  top.ev = Vec3::UnitY();
  top.fu0 = -L / 2; top.fu1 = L / 2; top.fv0 = -W / 2; top.fv1 = W / 2;
  top.u0 = -focus; top.u1 = focus; top.v0 = -W / 2; top.v1 = W / 2;
  top.vertical = false;
  b.patches.push_back(top);
  for (int side : {-1, 1}) {
    Patch P;
    P.host = slab;
    P.o = Vec3(0, side * W / 2, zc);
    P.eu = Vec3::UnitX() * side;  // u runs so that (eu, ev) face outwards
    P.ev = Vec3::UnitZ();
    P.fu0 = -L / 2; P.fu1 = L / 2; P.fv0 = -T / 2; P.fv1 = T / 2;
    P.u0 = -focus; P.u1 = focus; P.v0 = -T / 2; P.v1 = T / 2;
    b.patches.push_back(P);
  }

  PathPlan plan;
  plan.ellipse = true;
  const double d = std::max(0.45, drawStandoff(g));
  plan.standoff = d + 0.15;
  plan.center = Vec3(0, 0, 0);
  plan.rx = L / 2 + d;
  plan.ry = W / 2 + d;
  plan.height = std::clamp(zc + T / 2 + g.uniform(0.2, 0.5), 0.7, 1.6);
  plan.amplitude = g.uniform(0.05, 0.2);
  plan.look_at = Vec3(0, 0, zc + T / 2 - g.uniform(0.0, 0.5) * T);
  return plan;
}

PathPlan buildWall(Built& b, Rng& g) {
  const double L = g.uniform(2.5, 6.0), t = g.uniform(0.15, 0.3), H = g.uniform(1.8, 3.0);
  const int wall = addBox(b, "wall", Vec3(0, -t / 2, H / 2), Vec3(L, t, H), b.concrete, true);
  b.aabb_min = Vec3(-L / 2, -t, 0);
  b.aabb_max = Vec3(L / 2, 0, H);
  const double standoff = drawStandoff(g);
  return planAlongXzFace(b, g, wall, L, H, standoff, std::min(1.9, H - 0.4), L - 1.0, 0.5);
}

PathPlan buildPier(Built& b, Rng& g, bool sparse) {
  const double r = g.uniform(0.15, 0.6), H = g.uniform(2.5, 5.0);
  const int pier = addVerticalCylinder(b, "pier", Vec3(0, 0, H / 2), r, H, b.concrete, true);
  if (!sparse && g.chance(0.6)) {
    // Deck on the pier: structure overhead for the LiDAR (and under-deck light, see drawLight).
    addBox(b, "deck", Vec3(g.uniform(-1, 1), g.uniform(-0.5, 0.5), H + 0.2), Vec3(g.uniform(5, 8), g.uniform(3, 5), 0.4),
           b.concrete);
  }
  b.aabb_min = Vec3(-r, -r, 0);
  b.aabb_max = Vec3(r, r, H);
  PathPlan plan;
  plan.ellipse = true;
  const double d = std::max(0.4, drawStandoff(g));
  plan.standoff = d;
  plan.rx = plan.ry = r + d;
  plan.height = g.uniform(0.9, 1.6);
  plan.amplitude = g.uniform(0.05, 0.2);
  plan.look_at = Vec3(0, 0, plan.height + g.uniform(-0.1, 0.1));
  Patch P;
  P.host = pier;
  P.cylindrical = true;
  P.periodic = true;
  P.c = Vec3::Zero();
  P.r = r;
  P.fu0 = 0; P.fu1 = 2 * M_PI * r; P.fv0 = 0; P.fv1 = H;
  const double half_h = d * std::tan(12 * kDeg);
  P.u0 = 0; P.u1 = 2 * M_PI * r;
  P.v0 = std::max(0.05, plan.height - plan.amplitude - half_h);
  P.v1 = std::min(H - 0.05, plan.height + plan.amplitude + half_h);
  P.along_deg = 90;  // the column axis is v
  b.patches.push_back(P);
  return plan;
}

PathPlan buildGirderWeb(Built& b, Rng& g, bool sparse) {
  // Inside a box-girder cell: the bottom slab is the floor, the web (the member) on one side, the
  // deck overhead and (unless sparse) the opposite web and the end diaphragms.
  const double L = g.uniform(5, 8), hw = g.uniform(1.9, 2.6), tw = g.uniform(0.25, 0.4);
  const double B = g.uniform(2.5, 4.0), tb = g.uniform(0.2, 0.3), td = g.uniform(0.22, 0.3);
  addBox(b, "bottom-slab", Vec3(0, B / 2, -tb / 2), Vec3(L, B + 2 * tw, tb), b.concrete);
  const int web = addBox(b, "web", Vec3(0, -tw / 2, hw / 2), Vec3(L, tw, hw), b.concrete, true);
  addBox(b, "deck", Vec3(0, B / 2, hw + td / 2), Vec3(L, B + 2 * tw + 2 * g.uniform(0.5, 1.5), td), b.concrete);
  if (!sparse) {
    addBox(b, "web-opposite", Vec3(0, B + tw / 2, hw / 2), Vec3(L, tw, hw), b.concrete);
    addBox(b, "diaphragm-a", Vec3(-L / 2 - 0.15, B / 2, hw / 2), Vec3(0.3, B, hw), b.concrete);
    if (g.chance(0.5)) addBox(b, "diaphragm-b", Vec3(L / 2 + 0.15, B / 2, hw / 2), Vec3(0.3, B, hw), b.concrete);
  }
  b.aabb_min = Vec3(-L / 2, -tw, -tb);
  b.aabb_max = Vec3(L / 2, B + tw, hw + td);
  const double standoff = std::min(drawStandoff(g), B - 1.2);
  return planAlongXzFace(b, g, web, L, hw, standoff, std::min(1.9, hw - 0.3), L - 1.5, 0.7);
}

PathPlan buildTunnel(Built& b, Rng& g, bool sparse) {
  // A lining seen from inside: cylinder about the member x axis, the ground plane is the floor.
  const double R = g.uniform(2.4, 3.8), zc = R * g.uniform(0.35, 0.55), Lt = g.uniform(12, 20);
  PrimitiveSpec p;
  p.name = "lining";
  p.type = PrimitiveType::kCylinder;
  // R = Rz(yaw + 90) Rx(90) turns the local z axis onto the member x axis (no gimbal lock).
  p.T_world_local = makePose(rotationFromRpyDeg(Vec3(90, 0, yawDeg(b.F.yaw_deg + 90))), qv(b.F.p(Vec3(0, 0, zc))));
  p.radius = qd(R, 1e4);
  p.height = qd(Lt, 1e4);
  p.material = b.concrete;
  p.is_object = true;
  p.inside = true;
  const int lining = addPrimitive(b, p);
  if (!sparse) {
    const int steel = addMaterial(b, clutterLook("steel", Vec3(0.3, 0.31, 0.33), 0, 1, 0.5, MaterialType::kPlain));
    // Cable tray and a walkway kerb on the far (-y) side, lamps under the crown.
    const double ytray = -std::sqrt(R * R - std::pow(1.9 - zc, 2)) + 0.25;
    addBox(b, "cable-tray", Vec3(0, ytray, 1.9), Vec3(Lt - 1, 0.3, 0.12), steel);
    addBox(b, "kerb", Vec3(0, -R * 0.55, 0.1), Vec3(Lt - 1, 0.5, 0.2), b.concrete);
    for (int i = 0; i < 3; ++i)
      addBox(b, "lamp-" + std::to_string(i), Vec3(-4 + 4 * i, -0.3, zc + R - 0.15), Vec3(0.6, 0.15, 0.1), steel);
  }
  b.aabb_min = Vec3(-Lt / 2, -R, 0);
  b.aabb_max = Vec3(Lt / 2, R, zc + R);
  b.linear_path = false;  // everything around is the lining: no clutter placement
  PathPlan plan;
  plan.standoff = drawStandoff(g);
  Row a{g.uniform(1.0, 1.3), g.uniform(-5, 5)};
  Row c{a.height + g.uniform(0.2, 0.4), g.uniform(15, 30)};
  plan.rows = {a, c};
  plan.view = [R, zc](double u, const Row& row, double d) {
    const double e = row.elev_deg * kDeg;
    const double wz = row.height + d * std::sin(e);
    const double wy = std::sqrt(std::max(0.0, R * R - (wz - zc) * (wz - zc)));
    const Vec3 look(u, wy, wz);
    return View{look - d * Vec3(0, std::cos(e), std::sin(e)), look};
  };
  const double span = g.uniform(1.5, 2.8);
  plan.u_start = g.uniform(-2, 2 - span);
  plan.u_end = plan.u_start + span;
  Patch P;
  P.host = lining;
  P.cylindrical = true;
  P.c = Vec3(0, 0, zc);
  P.axis = Vec3::UnitX();
  P.e1 = Vec3::UnitY();
  P.e2 = Vec3::UnitZ();
  P.r = R;
  // u = R phi, phi from the +y spring line towards the crown; v along the axis.
  const double phi_floor = std::asin(-zc / R);
  P.fu0 = R * phi_floor; P.fu1 = R * (M_PI - phi_floor); P.fv0 = -Lt / 2; P.fv1 = Lt / 2;
  double phi_lo = 1e9, phi_hi = -1e9;
  for (const auto& row : plan.rows) {
    const View v = plan.view(0, row, plan.standoff);
    const double phi = std::atan2(v.look.z() - zc, v.look.y());
    phi_lo = std::min(phi_lo, phi);
    phi_hi = std::max(phi_hi, phi);
  }
  const double half_h = plan.standoff * std::tan(14 * kDeg), half_w = plan.standoff * std::tan(20 * kDeg);
  P.u0 = std::max(P.fu0, R * phi_lo - half_h);
  P.u1 = R * phi_hi + half_h;
  P.v0 = plan.u_start - 0.3 * half_w;
  P.v1 = plan.u_end + 0.3 * half_w;
  P.along_deg = 90;  // the tunnel axis is v
  P.vertical = false;
  b.patches.push_back(P);
  return plan;
}

PathPlan buildAbutment(Built& b, Rng& g, bool sparse) {
  const double L = g.uniform(5, 9), T = g.uniform(0.8, 1.4), H = g.uniform(2.2, 4.0);
  const double Lw = g.uniform(2.5, 4.5), tw = g.uniform(0.4, 0.7), alpha = qd(g.uniform(25, 55), 10);
  const int front = addBox(b, "abutment", Vec3(0, -T / 2, H / 2), Vec3(L, T, H), b.concrete, true);
  const Vec3 corner(L / 2, 0, 0);
  const Vec3 u_w(std::cos(alpha * kDeg), std::sin(alpha * kDeg), 0), n_w(-std::sin(alpha * kDeg), std::cos(alpha * kDeg), 0);
  const int wing = addBox(b, "wing-wall", corner + u_w * (Lw / 2) - n_w * (tw / 2) + Vec3(0, 0, H / 2),
                          Vec3(Lw, tw, H), b.concrete, true, alpha);
  if (!sparse && g.chance(0.6))
    addBox(b, "deck", Vec3(0, -T / 2 + 1.0, H + 0.2), Vec3(L + 1, T + 2.0, 0.4), b.concrete);
  b.aabb_min = Vec3(-L / 2, -T, 0);
  b.aabb_max = Vec3(L / 2 + Lw, Lw, H);
  PathPlan plan;
  plan.standoff = std::min(drawStandoff(g), 1.2);
  plan.rows = drawRows(g, std::min(1.9, H - 0.4));
  const double front_len = g.uniform(0.8, 1.5), wing_len = std::min(g.uniform(0.8, 1.5), Lw - 0.4);
  // u: arc length along the front face (ending at the corner), then along the wing wall.
  const ViewFn front_view = flatView(Vec3(0, 0, 0), Vec3::UnitX(), Vec3::UnitY());
  const ViewFn wing_view = flatView(corner, u_w, n_w);
  plan.view = [front_view, wing_view, front_len, corner](double u, const Row& row, double d) {
    if (u <= front_len) return front_view(corner.x() - front_len + u, row, d);
    return wing_view(u - front_len, row, d);
  };
  plan.u_start = 0;
  plan.u_end = front_len + wing_len;
  Patch P;
  P.host = front;
  P.eu = Vec3::UnitX();
  P.ev = Vec3::UnitZ();
  P.fu0 = -L / 2; P.fu1 = L / 2; P.fv0 = 0; P.fv1 = H;
  PathPlan sub = plan;
  sub.u_start = corner.x() - front_len;
  sub.u_end = corner.x();
  flatFocus(P, sub, plan.standoff);
  b.patches.push_back(P);
  Patch Q = P;
  Q.host = wing;
  Q.o = corner;
  Q.eu = u_w;
  Q.fu0 = 0; Q.fu1 = Lw;
  sub.u_start = 0;
  sub.u_end = wing_len;
  flatFocus(Q, sub, plan.standoff);
  b.patches.push_back(Q);
  return plan;
}

// ---------------------------------------------------------------------------------------------
// Cracks.

/// Random walk in (u, v) from `start` with mean heading `heading_deg`; stops after `length` or
/// at the patch border.
std::vector<Vec2> walk(Rng& g, const Patch& P, const Vec2& start, double heading_deg, double length,
                       double wiggle_deg = 10) {
  std::vector<Vec2> pts{start};
  double h = heading_deg, s = 0;
  while (s < length) {
    const double step = std::min(g.uniform(0.025, 0.06), length - s + 1e-9);
    h += wiggle_deg * g.gauss() + 0.3 * (heading_deg - h);  // drifts, but keeps its course
    const Vec2 next = pts.back() + step * Vec2(std::cos(h * kDeg), std::sin(h * kDeg));
    if (!P.inside(next, 0.003)) break;
    pts.push_back(next);
    s += step;
  }
  if (pts.size() < 2) pts.push_back(start + 0.01 * Vec2(std::cos(heading_deg * kDeg), std::sin(heading_deg * kDeg)));
  return pts;
}

/// Walks both ways from a centre point, so the crack is centred where the camera looks.
std::vector<Vec2> centredWalk(Rng& g, const Patch& P, const Vec2& centre, double heading_deg, double length,
                              double wiggle_deg = 10) {
  std::vector<Vec2> back = walk(g, P, centre, heading_deg + 180, length / 2, wiggle_deg);
  const std::vector<Vec2> fwd = walk(g, P, centre, heading_deg, length / 2, wiggle_deg);
  std::reverse(back.begin(), back.end());
  back.insert(back.end(), fwd.begin() + 1, fwd.end());
  return back;
}

double drawMainWidth(Rng& g) { return g.chance(0.15) ? g.uniform(1.0, 3.0) : g.uniform(0.3, 1.0); }
double drawMinorWidth(Rng& g) { return g.chance(0.5) ? g.uniform(0.06, 0.2) : g.uniform(0.2, 0.8); }

/// Widths along a polyline: tapering tips (or widest at the start), noisy, max = w_max.
std::vector<double> widthProfile(Rng& g, std::size_t n, double w_max, bool widest_at_start = false) {
  std::vector<double> w(n);
  double peak = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double s = n > 1 ? static_cast<double>(i) / (n - 1) : 0.5;
    const double shape = widest_at_start ? 1.0 - 0.75 * s : 0.25 + 0.75 * std::pow(std::sin(M_PI * s), 0.7);
    w[i] = shape * std::max(0.5, 1.0 + 0.15 * g.gauss());
    peak = std::max(peak, w[i]);
  }
  for (auto& x : w) x = std::max(0.05, qd(x / peak * w_max, 1e3));
  return w;
}

struct CrackMaker {
  Built& b;
  Rng& g;
  int count = 0;

  /// Adds a crack from (u, v) points; returns its index.
  int add(const Patch& P, const std::vector<Vec2>& uv, const std::vector<double>& width, const std::string& family) {
    CrackSpec k;
    k.name = family + "-" + std::to_string(count++);
    k.host = P.host;
    // Dense enough that chords follow a curved surface (the loader snaps every 1 mm sample).
    for (std::size_t i = 0; i < uv.size(); ++i) {
      const int sub = i + 1 < uv.size() ? std::max(1, static_cast<int>(std::ceil((uv[i + 1] - uv[i]).norm() / 0.05))) : 1;
      for (int j = 0; j < sub; ++j) {
        if (i + 1 == uv.size() && j > 0) break;
        const double a = static_cast<double>(j) / sub;
        const Vec2 q = i + 1 < uv.size() ? uv[i] + a * (uv[i + 1] - uv[i]) : uv[i];
        const double wv = i + 1 < uv.size() ? width[i] + a * (width[i + 1] - width[i]) : width[i];
        const Vec3 p = qv(b.F.p(P.local(q)));
        if (!k.points.empty() && (p - k.points.back()).norm() < 1e-4) continue;
        k.points.push_back(p);
        k.width_mm.push_back(std::max(0.05, qd(wv, 1e3)));
      }
    }
    if (k.points.size() < 2) return -1;
    const double depth_ratio = g.uniform(4, 15);
    for (double w : k.width_mm) k.depth_mm.push_back(std::clamp(qd(w * depth_ratio, 100), 0.3, 40.0));
    const double w_max = *std::max_element(k.width_mm.begin(), k.width_mm.end());
    k.meander_mm = qd(g.uniform(0.5, 3.0) * (w_max > 1 ? 1.5 : 1.0), 100);
    k.meander_wavelength_mm = qd(g.uniform(25, 100), 1);
    b.s.cracks.push_back(k);
    return static_cast<int>(b.s.cracks.size()) - 1;
  }

  /// A single crack of a family through the focus region.
  std::vector<Vec2> line(const Patch& P, const std::string& family, const Vec2& centre, double length) {
    double heading = P.along_deg;
    if (family == "transverse" || family == "flexural") heading += 90;
    if (family == "diagonal") heading += g.sign() * g.uniform(30, 60);
    heading += g.uniform(-8, 8);
    return centredWalk(g, P, centre, heading, length);
  }

  void family(const Patch& P, const std::string& fam, double w_max) {
    const Vec2 centre = P.focusPoint(g);
    const double span = std::max(P.u1 - P.u0, P.v1 - P.v0);
    if (fam == "ring") {  // around a column at one height (part or all of the way)
      const double frac = g.chance(0.4) ? 1.0 : g.uniform(0.4, 0.9);
      const auto uv = walk(g, P, Vec2(g.uniform(0, 2 * M_PI * P.r), centre.y()), 0, frac * 2 * M_PI * P.r, 3);
      add(P, uv, widthProfile(g, uv.size(), w_max), "ring");
      return;
    }
    if (fam == "map") {  // a net of short cracks sharing their nodes
      const int n = g.integer(3, 4);
      const double cell = g.uniform(0.05, 0.11);
      std::vector<Vec2> nodes(n * n);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
          nodes[i * n + j] = centre + cell * Vec2(i - 0.5 * (n - 1) + 0.3 * g.uniform(-1, 1),
                                                  j - 0.5 * (n - 1) + 0.3 * g.uniform(-1, 1));
      for (int dir = 0; dir < 2; ++dir)
        for (int i = 0; i < n; ++i) {
          std::vector<Vec2> uv;
          for (int j = 0; j < n; ++j) {
            const Vec2 q = dir == 0 ? nodes[i * n + j] : nodes[j * n + i];
            if (P.inside(q, 0.003)) uv.push_back(q);
          }
          if (uv.size() >= 2) add(P, uv, widthProfile(g, uv.size(), std::min(w_max, g.uniform(0.05, 0.25))), "map");
        }
      return;
    }
    const double length = std::clamp(g.uniform(0.3, 1.0) * span, 0.12, 0.9);
    const std::string base = fam == "branching" || fam == "crossing" ? (g.chance(0.5) ? "transverse" : "diagonal") : fam;
    const auto uv = line(P, base, centre, length);
    add(P, uv, widthProfile(g, uv.size(), w_max), base);
    if (fam == "branching" && uv.size() >= 4) {
      const std::size_t k = uv.size() / 3 + g.g.next() % (uv.size() / 3);
      const Vec2 dir = (uv[std::min(k + 1, uv.size() - 1)] - uv[k]).normalized();
      const double heading = std::atan2(dir.y(), dir.x()) / kDeg + g.sign() * g.uniform(25, 60);
      const auto br = walk(g, P, uv[k], heading, g.uniform(0.3, 0.6) * length);
      add(P, br, widthProfile(g, br.size(), g.uniform(0.4, 0.8) * w_max, true), "branch");
    }
    if (fam == "crossing" && uv.size() >= 3) {
      const Vec2 mid = uv[uv.size() / 2];
      const Vec2 dir = (uv.back() - uv.front()).normalized();
      const double heading = std::atan2(dir.y(), dir.x()) / kDeg + g.sign() * g.uniform(40, 90);
      const auto cr = centredWalk(g, P, mid, heading, g.uniform(0.5, 1.0) * length);
      add(P, cr, widthProfile(g, cr.size(), drawMinorWidth(g)), "crossing");
    }
  }

  /// Slab/beam flexural crack: up a side face from the bottom edge, over the top, maybe down the
  /// other side (the loader drapes it over the edges); widest at the tension face.
  void slabFlexural(double w_max) {
    const Patch& top = b.patches[0];
    const Patch& side_a = b.patches[1];  // -y side, eu = -x
    const Patch& side_b = b.patches[2];  // +y side, eu = +x
    const double x = g.uniform(top.u0, top.u1);
    std::vector<Vec3> pts;
    auto push = [&](const Patch& P, const std::vector<Vec2>& uv) {
      for (const auto& q : uv) pts.push_back(P.local(q));
    };
    push(side_a, walk(g, side_a, Vec2(-x, side_a.fv0 + 0.004), 90 + g.uniform(-5, 5), side_a.fv1 - side_a.fv0, 6));
    const auto over = walk(g, top, Vec2(pts.back().x(), top.fv0 + 0.004), 90 + g.uniform(-10, 10),
                           g.chance(0.6) ? 10.0 : g.uniform(0.4, 0.9) * (top.fv1 - top.fv0), 8);
    push(top, over);
    if (over.back().y() > top.fv1 - 0.01)
      push(side_b, walk(g, side_b, Vec2(over.back().x(), side_b.fv1 - 0.004), -90 + g.uniform(-5, 5),
                        g.uniform(0.3, 0.9) * (side_b.fv1 - side_b.fv0), 6));
    // Express the 3D chain in top-face (u, v) only for the widths; points go in directly.
    CrackSpec k;
    k.name = "flexural-" + std::to_string(count++);
    k.host = top.host;
    for (const auto& p : pts) {
      const Vec3 q = qv(b.F.p(p));
      if (k.points.empty() || (q - k.points.back()).norm() >= 1e-4) k.points.push_back(q);
    }
    if (k.points.size() < 2) return;
    k.width_mm = widthProfile(g, k.points.size(), w_max, true);
    const double depth_ratio = g.uniform(6, 15);
    for (double w : k.width_mm) k.depth_mm.push_back(std::clamp(qd(w * depth_ratio, 100), 0.3, 40.0));
    k.meander_mm = qd(g.uniform(0.5, 2.5), 100);
    k.meander_wavelength_mm = qd(g.uniform(25, 90), 1);
    b.s.cracks.push_back(k);
  }
};

void addCracks(Built& b, MemberType type, Rng& g) {
  CrackMaker m{b, g};
  auto patch = [&]() -> const Patch& { return b.patches[g.g.next() % b.patches.size()]; };
  // Two cracks >= 0.3 mm where the camera looks, then minor ones of the member's families.
  std::vector<std::string> fams, mains;
  switch (type) {
    case MemberType::kSlab: fams = {"transverse", "longitudinal", "diagonal", "map", "branching", "crossing"}; break;
    case MemberType::kWall: fams = {"transverse", "diagonal", "longitudinal", "map", "branching", "crossing"}; break;
    case MemberType::kPier: fams = {"ring", "longitudinal", "map", "branching", "diagonal"}; break;
    case MemberType::kGirderWeb: fams = {"flexural", "diagonal", "diagonal", "map", "branching", "crossing"}; break;
    case MemberType::kTunnel: fams = {"longitudinal", "transverse", "diagonal", "map", "branching", "crossing"}; break;
    case MemberType::kAbutment: fams = {"transverse", "diagonal", "map", "branching", "crossing"}; break;
  }
  switch (type) {
    case MemberType::kPier: mains = {"ring", "longitudinal", "diagonal"}; break;
    case MemberType::kGirderWeb: mains = {"flexural", "diagonal", "diagonal"}; break;
    case MemberType::kTunnel: mains = {"longitudinal", "transverse", "diagonal"}; break;
    default: mains = {"transverse", "diagonal", "longitudinal"}; break;
  }
  if (type == MemberType::kSlab && b.patches.size() == 3) {  // element on supports (not a deck soffit)
    m.slabFlexural(drawMainWidth(g));
    // A beam's side faces are tall enough for their own cracks; a slab's top takes the second.
    const Patch& P = b.patches[0];
    const auto uv = m.line(P, g.chance(0.5) ? "longitudinal" : "diagonal", P.focusPoint(g, 0.6), g.uniform(0.15, 0.4));
    m.add(P, uv, widthProfile(g, uv.size(), drawMainWidth(g)), "main");
  } else {
    for (int i = 0; i < 2; ++i) {
      const Patch& P = b.patches[i % b.patches.size()];
      const std::string fam = mains[g.g.next() % mains.size()];
      const double w = drawMainWidth(g);
      if (fam == "ring") {
        m.family(P, "ring", w);
      } else {
        const auto uv = m.line(P, fam, P.focusPoint(g, 0.6), std::clamp(g.uniform(0.25, 0.7), 0.15, 0.9));
        m.add(P, uv, widthProfile(g, uv.size(), w), fam);
      }
    }
  }
  {  // one hairline (< 0.2 mm) where the camera looks: the hardest width class
    const Patch& P = b.patches[g.g.next() % b.patches.size()];
    const std::string fam = mains[g.g.next() % mains.size()];
    if (fam == "ring") {
      m.family(P, "ring", g.uniform(0.06, 0.19));
    } else {
      const auto uv = m.line(P, fam, P.focusPoint(g, 0.7), g.uniform(0.1, 0.4));
      m.add(P, uv, widthProfile(g, uv.size(), g.uniform(0.06, 0.19)), "hairline");
    }
  }
  const int minor = g.integer(1, 4);
  for (int i = 0; i < minor; ++i) {
    const std::string fam = fams[g.g.next() % fams.size()];
    m.family(patch(), fam, fam == "branching" || fam == "crossing" ? drawMainWidth(g) : drawMinorWidth(g));
  }
}

// ---------------------------------------------------------------------------------------------
// Look-alikes: formwork seams and board marks, saw cuts, pen and chalk lines, efflorescence,
// cable shadows, wet patches, stain edges, markers, tie holes.

void addLookAlikes(Built& b, MemberType type, Rng& g) {
  const double concrete_refl = b.s.materials[b.concrete].lidar_reflectivity;
  auto line = [&](const Patch& P, std::vector<Vec2> uv, DistractorType t, double width, const std::string& name) {
    DistractorSpec d;
    d.name = name + "-" + std::to_string(b.s.distractors.size());
    d.type = t;
    d.host = P.host;
    d.width_mm = qd(width, 100);
    d.depth_mm = 0;
    d.lidar_reflectivity = -1;
    for (std::size_t i = 0; i + 1 < uv.size(); ++i) {
      const int sub = std::max(1, static_cast<int>(std::ceil((uv[i + 1] - uv[i]).norm() / 0.05)));
      for (int j = 0; j < sub; ++j) d.points.push_back(qv(b.F.p(P.local(uv[i] + (uv[i + 1] - uv[i]) * (double(j) / sub)))));
    }
    d.points.push_back(qv(b.F.p(P.local(uv.back()))));
    b.s.distractors.push_back(d);
    return &b.s.distractors.back();
  };
  auto clampUv = [](const Patch& P, Vec2 q) {
    if (!P.periodic) q.x() = std::clamp(q.x(), P.fu0 + 0.002, P.fu1 - 0.002);
    q.y() = std::clamp(q.y(), P.fv0 + 0.002, P.fv1 - 0.002);
    return q;
  };
  const int n = g.integer(3, 7);
  for (int i = 0; i < n; ++i) {
    const Patch& P = b.patches[g.g.next() % b.patches.size()];
    const Vec2 c = P.focusPoint(g, 0.9);
    const int kind = g.integer(0, 9);
    if (kind == 0) {  // formwork seam: a straight groove across the face
      const bool horizontal = g.chance(0.6);
      const std::vector<Vec2> uv = horizontal ? std::vector<Vec2>{clampUv(P, {P.u0 - 1, c.y()}), clampUv(P, {P.u1 + 1, c.y()})}
                                              : std::vector<Vec2>{clampUv(P, {c.x(), P.fv0}), clampUv(P, {c.x(), P.fv1})};
      auto* d = line(P, uv, DistractorType::kJoint, g.uniform(2, 6), "formwork-seam");
      d->depth_mm = qd(g.uniform(1, 4), 100);
    } else if (kind == 1) {  // board marks: shallow parallel grooves
      const int k = g.integer(2, 4);
      const double gap = g.uniform(0.08, 0.2);
      for (int j = 0; j < k; ++j) {
        const double v = c.y() + (j - 0.5 * (k - 1)) * gap;
        if (v <= P.fv0 + 0.01 || v >= P.fv1 - 0.01) continue;
        auto* d = line(P, {clampUv(P, {P.u0 - 1, v}), clampUv(P, {P.u1 + 1, v})}, DistractorType::kJoint,
                       g.uniform(0.8, 1.5), "board-mark");
        d->depth_mm = qd(g.uniform(0.2, 0.6), 100);
      }
    } else if (kind == 2) {  // saw cut: narrow deep groove
      const double heading = P.along_deg + 90;
      const Vec2 dir(std::cos(heading * kDeg), std::sin(heading * kDeg));
      auto* d = line(P, {clampUv(P, c - 2 * dir), clampUv(P, c + 2 * dir)}, DistractorType::kJoint, g.uniform(3, 5),
                     "saw-cut");
      d->depth_mm = qd(g.uniform(15, 30), 100);
    } else if (kind == 3) {  // pen line: inspector's ink next to a crack
      const double h = g.uniform(0, 360), len = g.uniform(0.05, 0.3);
      const Vec2 dir(std::cos(h * kDeg), std::sin(h * kDeg)), nrm(-dir.y(), dir.x());
      std::vector<Vec2> uv{c, c + 0.5 * len * dir + g.uniform(-0.01, 0.01) * nrm, c + len * dir};
      for (auto& q : uv) q = clampUv(P, q);
      auto* d = line(P, uv, DistractorType::kPen, g.uniform(0.5, 1.2), "pen");
      const Vec3 inks[] = {{0.05, 0.08, 0.3}, {0.03, 0.03, 0.03}, {0.45, 0.04, 0.04}};
      d->color_rgb = inks[g.integer(0, 2)];
    } else if (kind == 4) {  // chalk: a light loop around an area, or a tally line
      const double rad = g.uniform(0.03, 0.1);
      std::vector<Vec2> uv;
      for (int j = 0; j <= 10; ++j)
        uv.push_back(clampUv(P, c + rad * Vec2(std::cos(j * 0.6) * 1.3, std::sin(j * 0.6))));
      auto* d = line(P, uv, DistractorType::kPen, g.uniform(2, 5), "chalk");
      d->color_rgb = qv(Vec3::Constant(g.uniform(0.85, 0.95)), 1e3);
    } else if (kind == 5 && P.vertical) {  // efflorescence streak running down
      auto* d = line(P, {c, clampUv(P, c - Vec2(g.uniform(-0.01, 0.01), g.uniform(0.1, 0.3)))}, DistractorType::kPen,
                     g.uniform(10, 30), "efflorescence");
      d->color_rgb = qv(Vec3(0.86, 0.86, 0.83) * g.uniform(0.9, 1.0), 1e3);
    } else if (kind == 6) {  // cable shadow: a long sagging dark band
      const double h = g.uniform(-20, 20);
      const Vec2 dir(std::cos(h * kDeg), std::sin(h * kDeg)), nrm(-dir.y(), dir.x());
      const double half = 0.5 * std::max(P.u1 - P.u0, 0.4), sag = g.uniform(0, 0.05);
      std::vector<Vec2> uv;
      for (int j = -2; j <= 2; ++j) uv.push_back(clampUv(P, c + j * 0.5 * half * dir - sag * (1 - j * j / 4.0) * nrm));
      auto* d = line(P, uv, DistractorType::kShadow, g.uniform(6, 20), "cable-shadow");
      d->darkening = qd(g.uniform(0.45, 0.75), 100);
    } else if (kind == 7) {  // wet patch or stain edge
      const bool wet = g.chance(0.5);
      const double h = g.uniform(0, 360), len = g.uniform(0.1, 0.4);
      const Vec2 dir(std::cos(h * kDeg), std::sin(h * kDeg));
      auto* d = line(P, {clampUv(P, c), clampUv(P, c + len * dir)}, DistractorType::kShadow,
                     wet ? g.uniform(60, 150) : g.uniform(20, 40), wet ? "wet-patch" : "stain-edge");
      d->darkening = qd(wet ? g.uniform(0.65, 0.85) : g.uniform(0.75, 0.9), 100);
    } else if (kind == 8 && P.vertical && type != MemberType::kPier) {  // tie holes on a grid
      const double gap = g.uniform(0.5, 0.9);
      for (int j = -1; j <= 1; ++j) {
        const Vec2 q = c + Vec2(j * gap, 0);
        if (!P.inside(q, 0.05)) continue;
        DistractorSpec d;
        d.name = "tie-hole-" + std::to_string(b.s.distractors.size());
        d.type = DistractorType::kMarker;
        d.host = P.host;
        d.points = {qv(b.F.p(P.local(q)))};
        d.width_mm = qd(g.uniform(20, 30), 10);
        d.color_rgb = qv(Vec3::Constant(g.uniform(0.12, 0.25)), 1e3);
        d.lidar_reflectivity = qd(0.6 * concrete_refl, 1e3);
        b.s.distractors.push_back(d);
      }
    } else {  // retro-reflective survey marker
      DistractorSpec d;
      d.name = "marker-" + std::to_string(b.s.distractors.size());
      d.type = DistractorType::kMarker;
      d.host = P.host;
      d.points = {qv(b.F.p(P.local(c)))};
      d.width_mm = qd(g.uniform(20, 35), 10);
      d.color_rgb = g.chance(0.7) ? Vec3(0.95, 0.8, 0.05) : Vec3(0.92, 0.92, 0.92);
      d.lidar_reflectivity = 0.95;
      b.s.distractors.push_back(d);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Surroundings: posts, crates, barriers, a column; placed clear of the path and the member.

void addSurroundings(Built& b, Rng& g) {
  if (!b.linear_path && b.camera_path.empty()) return;
  const int steel = addMaterial(b, clutterLook("steel-clutter", Vec3(0.35, 0.36, 0.38), 0, 1, 0.5, MaterialType::kPlain));
  const int timber = addMaterial(b, clutterLook("timber", qv(Vec3(0.45, 0.33, 0.2) * g.uniform(0.8, 1.1), 1e3), 0.15, 6, 0.3));
  const int n = g.integer(2, 6);
  const Vec3 mid = 0.5 * (b.aabb_min + b.aabb_max);
  int placed = 0;
  for (int tries = 0; tries < 40 && placed < n; ++tries) {
    // Candidate: behind the camera for a path along a face, else outside the ellipse, 1-6 m away.
    Vec3 c;
    if (b.linear_path) {
      const double ymax = std::max_element(b.camera_path.begin(), b.camera_path.end(),
                                           [](const Vec3& a, const Vec3& q) { return a.y() < q.y(); })->y();
      c = Vec3(g.uniform(b.aabb_min.x() - 3, b.aabb_max.x() + 3), g.uniform(ymax + 1.0, ymax + 6.0), 0);
    } else {
      const double a = g.uniform(0, 2 * M_PI), rr = g.uniform(1.0, 6.0);
      double rmax = 0;
      for (const auto& p : b.camera_path) rmax = std::max(rmax, (p - mid).head<2>().norm());
      c = Vec3(mid.x() + (rmax + rr) * std::cos(a), mid.y() + (rmax + rr) * std::sin(a), 0);
    }
    const int kind = g.integer(0, 3);
    const double half = kind == 0 ? 0.15 : kind == 1 ? 0.6 : kind == 2 ? 1.1 : 0.35;
    bool clear = true;
    for (std::size_t i = 0; i < b.camera_path.size(); ++i) {
      // Clear of the operator and of every line of sight (2D distance to the segment camera-look).
      const Vec2 a = b.camera_path[i].head<2>(), ab = b.look_path[i].head<2>() - a, q = c.head<2>();
      const double s = std::clamp((q - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
      if ((q - a).norm() < 1.0 + half || (q - a - s * ab).norm() < 0.3 + half) clear = false;
    }
    if (c.x() > b.aabb_min.x() - half - 0.5 && c.x() < b.aabb_max.x() + half + 0.5 &&
        c.y() > b.aabb_min.y() - half - 0.5 && c.y() < b.aabb_max.y() + half + 0.5)
      clear = false;
    if (!clear) continue;
    const std::string name = "clutter-" + std::to_string(placed++);
    if (kind == 0) {
      const double h = g.uniform(1.0, 3.0);
      addVerticalCylinder(b, name, c + Vec3(0, 0, h / 2), g.uniform(0.04, 0.12), h, steel);
    } else if (kind == 1) {
      const Vec3 size(g.uniform(0.4, 1.2), g.uniform(0.4, 1.2), g.uniform(0.3, 1.0));
      addBox(b, name, c + Vec3(0, 0, size.z() / 2), size, timber, false, qd(g.uniform(0, 90), 10));
    } else if (kind == 2) {
      addBox(b, name, c + Vec3(0, 0, 0.45), Vec3(2.0, 0.2, 0.9), b.concrete, false, qd(g.uniform(0, 180), 10));
    } else {
      const double h = g.uniform(2.5, 4.0);
      addVerticalCylinder(b, name, c + Vec3(0, 0, h / 2), g.uniform(0.2, 0.35), h, b.concrete);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Light: sun, overcast, or dark (under a deck / inside: low ambient, strong head light).

void drawLight(Built& b, MemberType type, Rng& g) {
  const bool enclosed = type == MemberType::kTunnel || type == MemberType::kGirderWeb || b.under_deck;
  const double x = g.uniform(0, 1);
  const int mode = enclosed ? (x < 0.8 ? 2 : 1) : (x < 0.45 ? 0 : x < 0.8 ? 1 : 2);
  LightSpec& l = b.s.light;
  double elev;
  if (mode == 0) {  // sun
    elev = g.uniform(20, 70);
    l.intensity = qd(g.uniform(0.5, 0.9), 100);
    l.ambient = qd(g.uniform(0.15, 0.35), 100);
    l.headlight = qd(g.uniform(0.02, 0.08), 1000);
  } else if (mode == 1) {  // overcast
    elev = g.uniform(50, 85);
    l.intensity = qd(g.uniform(0.05, 0.2), 100);
    l.ambient = qd(g.uniform(0.5, 0.8), 100);
    l.headlight = qd(g.uniform(0.02, 0.06), 1000);
  } else {  // dark: under a deck or inside, the rig's light does most of the work
    elev = g.uniform(50, 85);
    l.intensity = qd(g.uniform(0, 0.05), 100);
    l.ambient = qd(g.uniform(0.03, 0.12), 100);
    l.headlight = qd(g.uniform(0.15, 0.45), 1000);
  }
  const double az = g.uniform(0, 360) * kDeg;
  Vec3 dir = -Vec3(std::cos(elev * kDeg) * std::cos(az), std::cos(elev * kDeg) * std::sin(az), std::sin(elev * kDeg));
  // The loader normalises again; iterate to a fixed point so the file reads back to these bits.
  for (int i = 0; i < 4 && dir != dir.normalized(); ++i) dir.normalize();
  l.direction = dir;
  const double d = b.standoff;
  const double irradiance = l.ambient + 0.5 * l.intensity + l.headlight / (d * d);
  const double albedo = luminance(b.s.materials[b.concrete].albedo_rgb);
  l.exposure = qd(std::clamp(0.35 / (irradiance * albedo), 0.3, 5.0), 100);  // mid-grey member
}

// ---------------------------------------------------------------------------------------------
// Path.

void buildPath(Built& b, const PathPlan& plan, const RandomSceneOptions& o, Rng& g) {
  TrajectorySpec& t = b.s.trajectory;
  const double x = g.uniform(0, 1);
  t.static_start_s = x < 0.75 ? 2.0 : x < 0.9 ? 0.0 : 1.0;
  t.tremor_amplitude_m = qd(g.uniform(0.0015, 0.004), 1e4);
  t.tremor_amplitude_deg = qd(g.uniform(0.15, 0.4), 100);
  const double target = g.uniform(o.reduced_min_duration_s + 2, o.reduced_max_duration_s - 2);  // [s] reduced
  const double speed_cap = 0.9 * o.max_speed_m_s, turn_cap = 0.9 * o.max_turn_deg_s;
  if (plan.ellipse) {
    // Axis-aligned in the world: the member yaw is a multiple of 90 deg for these members.
    const bool swap = std::abs(std::remainder(b.F.yaw_deg, 180.0)) > 45;
    t.center = qv(b.F.p(plan.center));
    t.radius_x = qd(swap ? plan.ry : plan.rx, 1e4);
    t.radius_y = qd(swap ? plan.rx : plan.ry, 1e4);
    t.height = qd(plan.height, 1e4);
    t.height_amplitude = qd(plan.amplitude, 1e4);
    t.look_at = qv(b.F.p(plan.look_at));
    // Polar rate w = 2 pi loops / (t_move - ramp / 2); speed <= w max(r) (+ the vertical bob),
    // view turn rate <= w max(rx/ry, ry/rx). The reduced recording is one loop (part of one for a
    // big ellipse); full mode walks it twice at the same pace.
    const double rmax = std::max(t.radius_x, t.radius_y), ratio = rmax / std::min(t.radius_x, t.radius_y);
    const double w_cap = std::min(speed_cap / (rmax + 2 * t.height_amplitude), turn_cap * kDeg / ratio);
    const double ramp = 3.0;  // BodyTrajectoryOptions::ramp_s (shortened only for short paths)
    const double loop_s = 2 * M_PI / w_cap;  // one loop at the caps, ramp aside
    const double budget = o.reduced_max_duration_s - t.static_start_s - 0.5 * ramp;
    double loops = loop_s > budget ? std::floor(100.0 * budget / loop_s) / 100.0 : 1.0;
    const double moving = std::max(target - t.static_start_s, loops * loop_s + 0.5 * ramp);
    t.loops = o.reduced ? loops : 2 * loops;
    t.duration_s = qd(t.static_start_s + moving * (o.reduced ? 1.0 : 2.0), 10);
    for (int i = 0; i < 72; ++i) {
      const double a = 2 * M_PI * i / 72;
      b.camera_path.push_back(plan.center + Vec3(plan.rx * std::cos(a), plan.ry * std::sin(a), plan.height));
      b.look_path.push_back(plan.look_at);
    }
    b.linear_path = false;
    return;
  }
  // Lawnmower: rows back and forth, a waypoint every ~0.4 m, the stand-off and height wavering.
  std::vector<TrajectoryWaypoint> w;
  for (std::size_t r = 0; r < plan.rows.size(); ++r) {
    const bool forward = r % 2 == 0;
    const double len = std::abs(plan.u_end - plan.u_start);
    const int steps = std::max(2, static_cast<int>(std::ceil(len / 0.4)));
    for (int i = 0; i <= steps; ++i) {
      const double a = static_cast<double>(i) / steps;
      const double u = forward ? plan.u_start + a * (plan.u_end - plan.u_start) : plan.u_end + a * (plan.u_start - plan.u_end);
      Row row = plan.rows[r];
      row.height += g.uniform(-0.03, 0.03);
      const double d = std::clamp(plan.standoff + g.uniform(-0.05, 0.05), 0.35, 1.5);
      const View v = plan.view(u, row, d);
      TrajectoryWaypoint wp;
      wp.position = v.camera;
      wp.look_at = v.look;
      w.push_back(wp);
      b.camera_path.push_back(v.camera);
      b.look_path.push_back(v.look);
    }
  }
  for (auto& wp : w) {
    wp.position = qv(b.F.p(wp.position));
    wp.look_at = qv(b.F.p(wp.look_at));
  }
  PathLimits limits;
  limits.max_speed_m_s = std::min(speed_cap, g.uniform(0.2, 0.4));
  limits.max_turn_deg_s = std::min(turn_cap, 35.0);
  w = retimeWaypoints(w, limits);
  // Stretch (never compress past the caps) to the drawn duration; a time scale keeps the shape
  // and divides speeds and turn rates by the factor.
  double f = (target - t.static_start_s) / w.back().time_s;
  f = std::max(f, limits.max_speed_m_s / speed_cap);
  f = std::max(f, limits.max_turn_deg_s / turn_cap);
  if (!o.reduced) f *= 2.2;
  for (std::size_t i = 0; i < w.size(); ++i) {
    w[i].time_s = qd(w[i].time_s * f, 1e3);
    if (i > 0 && w[i].time_s <= w[i - 1].time_s) w[i].time_s = w[i - 1].time_s + 1e-3;
  }
  t.waypoints = w;
  t.duration_s = qd(t.static_start_s + w.back().time_s, 1e3);
  while (t.duration_s < t.static_start_s + w.back().time_s)  // rounding must not cut the last waypoint
    t.duration_s = std::nextafter(t.duration_s, 1e9);
  // The ellipse fields are ignored; centre them on the path so the file reads sensibly.
  t.center = w[w.size() / 2].position;
  t.look_at = w[w.size() / 2].look_at;
  t.height = w[w.size() / 2].position.z();
  t.height_amplitude = 0;
}

}  // namespace

std::string toString(MemberType type) {
  switch (type) {
    case MemberType::kSlab: return "slab";
    case MemberType::kWall: return "wall";
    case MemberType::kPier: return "pier";
    case MemberType::kGirderWeb: return "girder-web";
    case MemberType::kTunnel: return "tunnel";
    case MemberType::kAbutment: return "abutment";
  }
  return "?";
}

std::vector<MemberType> allMemberTypes() {
  return {MemberType::kSlab, MemberType::kWall, MemberType::kPier, MemberType::kGirderWeb, MemberType::kTunnel,
          MemberType::kAbutment};
}

MemberType parseMemberType(const std::string& name) {
  std::string list;
  for (MemberType t : allMemberTypes()) {
    if (toString(t) == name) return t;
    list += (list.empty() ? "" : ", ") + toString(t);
  }
  throw std::invalid_argument("unknown member type '" + name + "' (expected one of: " + list + ")");
}

MemberType memberTypeForSeed(std::uint64_t seed) { return allMemberTypes()[seed % kMemberTypeCount]; }

void RandomSceneOptions::check() const {
  auto bad = [](const std::string& f, const std::string& why) {
    throw std::invalid_argument("RandomSceneOptions: " + f + " " + why);
  };
  if (!(max_mm_per_px > 0)) bad("max_mm_per_px", "must be positive");
  if (!(reduced_min_duration_s >= 8)) bad("reduced_min_duration_s", "must be at least 8 s");
  if (!(reduced_max_duration_s >= reduced_min_duration_s + 4))
    bad("reduced_max_duration_s", "must exceed reduced_min_duration_s by at least 4 s");
  if (!(max_speed_m_s >= 0.1)) bad("max_speed_m_s", "must be at least 0.1 m/s");
  if (!(max_turn_deg_s >= 10)) bad("max_turn_deg_s", "must be at least 10 deg/s");
}

SceneSpec randomScene(std::uint64_t seed, const RandomSceneOptions& options) {
  options.check();
  const MemberType type = options.member ? *options.member : memberTypeForSeed(seed);
  Built b;
  Rng geo(seed, kGeometry), look(seed, kLook), light(seed, kLight), cracks(seed, kCracks), alikes(seed, kLookAlikes),
      around(seed, kSurroundings), path(seed, kPath), rig(seed, kRig);
  b.s.name = "random-" + toString(type) + "-" + std::to_string(seed);
  b.s.geometry_seed = SplitMix64::mix(seed, 0x67656f) % 2147483647ULL;
  const bool sparse = geo.chance(0.25);  // little structure: ground + member only
  // Members walked around on an ellipse keep a world-axis-aligned footprint.
  const bool ellipse = type == MemberType::kSlab || type == MemberType::kPier;
  b.F.yaw_deg = ellipse ? 90.0 * geo.integer(0, 3) : qd(geo.uniform(0, 360), 10);
  b.F.R = rotationFromRpyDeg(Vec3(0, 0, b.F.yaw_deg));
  b.F.o = qv(Vec3(geo.uniform(-3, 3), geo.uniform(-3, 3), 0), 100);

  b.concrete = addMaterial(b, concreteLook(look, "concrete"));
  const int ground = addMaterial(b, groundLook(look));
  PathPlan plan;
  switch (type) {
    case MemberType::kSlab: plan = buildSlab(b, geo); break;
    case MemberType::kWall: plan = buildWall(b, geo); break;
    case MemberType::kPier: plan = buildPier(b, geo, sparse); break;
    case MemberType::kGirderWeb: plan = buildGirderWeb(b, geo, sparse); break;
    case MemberType::kTunnel: plan = buildTunnel(b, geo, sparse); break;
    case MemberType::kAbutment: plan = buildAbutment(b, geo, sparse); break;
  }
  b.standoff = plan.standoff;
  {
    PrimitiveSpec p;
    p.name = "ground";
    p.type = PrimitiveType::kPlane;
    const double z = type == MemberType::kGirderWeb ? -0.3 : 0.0;  // under the bottom slab
    p.T_world_local = makePose(Mat3::Identity(), qv(b.F.p(Vec3(0, 0, z))));
    p.size = Vec3(60, 60, 0);
    p.material = ground;
    addPrimitive(b, p);
  }
  buildPath(b, plan, options, path);
  addCracks(b, type, cracks);
  addLookAlikes(b, type, alikes);
  if (!sparse && type != MemberType::kTunnel && type != MemberType::kGirderWeb) addSurroundings(b, around);
  drawLight(b, type, light);

  RigSpec& r = b.s.rig;
  if (options.reduced) {
    r.camera_rate_hz = std::array<double, 3>{1.0, 1.5, 2.0}[rig.integer(0, 2)];
    // Pixel footprint d / (fx s) <= max_mm_per_px at the median stand-off, rounded up to 0.01.
    const double fx = r.calibration.camera.fx;
    r.image_scale = std::clamp(std::ceil(100.0 * b.standoff * 1000.0 / (fx * options.max_mm_per_px)) / 100.0, 0.05, 1.0);
  } else {
    rig.integer(0, 2);  // same draws either way
  }
  b.s.check();
  return b.s;
}

}  // namespace crackscan::sim
