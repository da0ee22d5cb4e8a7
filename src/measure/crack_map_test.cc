// Crack maps on a synthetic member: a slab (box) on a narrow support, a pier (cylinder) on the
// ground and, separately, a tunnel lining, as point clouds with exact normals and known cracks.
#include "measure/crack_map.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>

#include "measure/crack_map_eval.h"
#include "measure/dxf.h"

namespace crackscan::measure {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

struct CloudBuilder {
  io::PointCloud cloud;
  std::vector<double> nx, ny, nz, label;
  std::mt19937 rng{5};
  std::normal_distribution<double> noise{0.0, 0.3e-3};  // [m] 0.3 mm range noise
  void add(const Vec3& p, const Vec3& n, bool crack = false) {
    const Vec3 q = p + noise(rng) * n;
    cloud.xyz.push_back(q.cast<float>());
    nx.push_back(n.x());
    ny.push_back(n.y());
    nz.push_back(n.z());
    label.push_back(crack ? 1.0 : 0.0);
  }
  // Rectangle centre c, half extents a (along ea) and b (along eb), outward normal n; `skip`
  // leaves out hidden points.
  template <class Skip>
  void rect(const Vec3& c, const Vec3& ea, double a, const Vec3& eb, double b, const Vec3& n, double step, Skip skip) {
    for (double s = -a + 0.5 * step; s < a; s += step)
      for (double t = -b + 0.5 * step; t < b; t += step) {
        const Vec3 p = c + s * ea + t * eb;
        if (!skip(p)) add(p, n);
      }
  }
  void rect(const Vec3& c, const Vec3& ea, double a, const Vec3& eb, double b, const Vec3& n, double step) {
    rect(c, ea, a, eb, b, n, step, [](const Vec3&) { return false; });
  }
  io::PointCloud done() {
    cloud.setField("nx", nx);
    cloud.setField("ny", ny);
    cloud.setField("nz", nz);
    cloud.setField("crack_label", label);
    return cloud;
  }
};

// The slab: x in [-0.4, 0.4], y in [-0.15, 0.15], z in [0.52, 0.60]; a support under it (x in
// [0.22, 0.30], y in [-0.1, 0.1], z in [0, 0.52]); the pier: axis (1.2, 0, z), R 0.25, z in
// [0, 1]; the ground z = 0 around them.
constexpr double kStep = 0.005;
const Vec3 kPierAxis(1.2, 0.0, 0.0);
constexpr double kPierR = 0.25;

void addMember(CloudBuilder& b) {
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  b.rect({0, 0, 0.60}, X, 0.4, Y, 0.15, Z, kStep);
  b.rect({0, 0, 0.52}, X, 0.4, Y, 0.15, -Z, kStep,
         [](const Vec3& p) { return p.x() > 0.22 && p.x() < 0.30 && std::abs(p.y()) < 0.1; });
  b.rect({0, 0.15, 0.56}, X, 0.4, Z, 0.04, Y, kStep);
  b.rect({0, -0.15, 0.56}, X, 0.4, Z, 0.04, -Y, kStep);
  b.rect({0.4, 0, 0.56}, Y, 0.15, Z, 0.04, X, kStep);
  b.rect({-0.4, 0, 0.56}, Y, 0.15, Z, 0.04, -X, kStep);
  // Support sides.
  b.rect({0.30, 0, 0.26}, Y, 0.1, Z, 0.26, X, kStep);
  b.rect({0.22, 0, 0.26}, Y, 0.1, Z, 0.26, -X, kStep);
  b.rect({0.26, 0.1, 0.26}, X, 0.04, Z, 0.26, Y, kStep);
  b.rect({0.26, -0.1, 0.26}, X, 0.04, Z, 0.26, -Y, kStep);
  // Pier side.
  for (double z = 0.5 * kStep; z < 1.0; z += kStep)
    for (double t = 0; t < 2 * kPi; t += kStep / kPierR) {
      const Vec3 r(std::cos(t), std::sin(t), 0);
      b.add(kPierAxis + Vec3(0, 0, z) + kPierR * r, r);
    }
  // Ground, 10 mm grid, not under the slab's support or inside the pier.
  for (double x = -0.8; x < 1.8; x += 0.01)
    for (double y = -0.6; y < 0.6; y += 0.01) {
      const Vec3 p(x, y, 0);
      if ((p - kPierAxis).norm() < kPierR + 0.01) continue;
      if (x > 0.22 && x < 0.30 && std::abs(y) < 0.1) continue;
      b.add(p, Z);
    }
}

// True crack A: across the top at x ~ -0.1 (meandering in x), down the +y side, along the bottom.
std::vector<Vec3> crackA() {
  std::vector<Vec3> p;
  auto x = [](double s) { return -0.1 + 0.003 * std::sin(s / 0.02); };
  for (double y = -0.1; y < 0.15; y += 0.001) p.emplace_back(x(y), y, 0.60);
  for (double z = 0.60; z > 0.52; z -= 0.001) p.emplace_back(x(0.15 + 0.60 - z), 0.15, z);
  for (double y = 0.15; y > 0.0; y -= 0.001) p.emplace_back(x(0.23 + 0.15 - y), y, 0.52);
  return p;
}
// True crack B: on the pier, theta 30 -> 120 deg while z rises 0.45 -> 0.55.
std::vector<Vec3> crackB() {
  std::vector<Vec3> p;
  for (int k = 0; k <= 450; ++k) {  // 0.2 deg steps (an integer count: the last vertex is at 120 deg)
    const double t = 30 + 0.2 * k, th = t * kPi / 180;
    p.push_back(kPierAxis + Vec3(kPierR * std::cos(th), kPierR * std::sin(th), 0.45 + 0.1 * (t - 30) / 90));
  }
  return p;
}

Crack inventoryCrack(int id, const std::vector<Vec3>& line, const std::function<double(double)>& width_at) {
  Crack c;
  c.id = id;
  c.polyline = line;
  double s = 0;
  for (std::size_t i = 1; i < line.size(); ++i) s += 1e3 * (line[i] - line[i - 1]).norm();
  c.length_mm = s;
  for (double st = 0; st <= s; st += 10) {
    Station x;
    x.crack_id = id;
    x.s_mm = st;
    x.width_mm = width_at(st);
    x.status = "measured";
    c.stations.push_back(x);
    c.max_width_mm = std::max(c.max_width_mm, x.width_mm);
  }
  c.stations_measured = c.stations.size();
  return c;
}

std::vector<Vec3> shifted(const std::vector<Vec3>& line, const Vec3& d) {
  std::vector<Vec3> out = line;
  for (auto& p : out) p += d;
  return out;
}

struct Scene {
  io::PointCloud cloud;
  CrackInventory inv;
  Scene() {
    CloudBuilder b;
    addMember(b);
    // Crack-labelled points on the cracks and a pen line on the top (x = 0.2) that is no crack.
    for (const Vec3& p : crackA()) b.add(p, Vec3::UnitZ(), true);
    for (double y = -0.1; y < 0.1; y += 0.002) b.add({0.2, y, 0.60}, Vec3::UnitZ(), true);
    cloud = b.done();
    // The drawn cracks: A 1 mm off the truth along x (in all three of its faces), B 1.5 mm up.
    inv.cracks.push_back(inventoryCrack(0, shifted(crackA(), {0.001, 0, 0}), [](double s) {
      return s < 240 ? 0.15 : s < 330 ? 0.4 : 1.2;
    }));
    inv.cracks.push_back(inventoryCrack(1, shifted(crackB(), {0, 0, 0.0015}), [](double) { return 0.05; }));
  }
};

const Scene& scene() {
  static const Scene s;
  return s;
}

const CrackMaps& maps() {
  static const CrackMaps m = buildCrackMaps(scene().cloud, scene().inv, CrackMapOptions{});
  return m;
}

const FaceMap* findMap(const CrackMaps& m, const std::function<bool(const Face&)>& pred) {
  for (const auto& fm : m.maps)
    if (pred(fm.face)) return &fm;
  return nullptr;
}
const FaceMap* planeMap(const CrackMaps& m, const Vec3& n, double offset) {
  return findMap(m, [&](const Face& f) {
    return f.kind == FaceKind::kPlane && f.e_n.dot(n) > 0.999 && std::abs(f.origin.dot(n) - offset) < 0.005;
  });
}

TEST(CrackMapFaces, FindsTheSlabFacesThePierAndTheGroundToSubMillimetre) {
  CrackMapOptions o;
  o.draw = "all";
  const CrackMaps all = buildCrackMaps(scene().cloud, scene().inv, o);
  struct Want {
    Vec3 n;
    double offset;
  };
  const std::vector<Want> planes = {{Vec3::UnitZ(), 0.60}, {-Vec3::UnitZ(), -0.52}, {Vec3::UnitY(), 0.15},
                                    {-Vec3::UnitY(), 0.15}, {Vec3::UnitX(), 0.4},   {-Vec3::UnitX(), 0.4},
                                    {Vec3::UnitZ(), 0.0},  {Vec3::UnitX(), 0.30},  {-Vec3::UnitX(), -0.22}};
  for (const auto& w : planes) {
    const FaceMap* m = planeMap(all, w.n, w.offset);
    ASSERT_NE(m, nullptr) << "plane n=" << w.n.transpose() << " d=" << w.offset;
    EXPECT_NEAR(std::acos(std::min(1.0, m->face.e_n.dot(w.n))) * 180 / kPi, 0.0, 0.1) << m->face.name;
    EXPECT_NEAR(m->face.origin.dot(w.n), w.offset, 0.5e-3) << m->face.name;
    // Seen from outside, not mirrored.
    EXPECT_GT(m->face.e_u.cross(m->face.e_v).dot(m->face.e_n), 0.999);
  }
  const FaceMap* pier = findMap(all, [](const Face& f) { return f.kind == FaceKind::kCylinder; });
  ASSERT_NE(pier, nullptr);
  const Face& f = pier->face;
  EXPECT_NEAR(f.radius_m, kPierR, 0.5e-3);
  EXPECT_GT(f.e_v.z(), std::cos(0.1 * kPi / 180));  // axis up
  const Vec3 d = f.origin - kPierAxis;
  EXPECT_LT((d - d.dot(f.e_v) * f.e_v).norm(), 0.5e-3);
  EXPECT_GT(f.arc_deg, 350.0);
  EXPECT_NEAR(f.v_max_mm - f.v_min_mm, 1000.0, 15.0);
  EXPECT_NEAR(wrapMm(f), 2e3 * kPi * kPierR, 3.0);
  // Slab top: u along the slab's length (x), 800 x 300 mm.
  const FaceMap* top = planeMap(all, Vec3::UnitZ(), 0.60);
  EXPECT_GT(std::abs(top->face.e_u.x()), 0.999);
  EXPECT_NEAR(top->face.u_max_mm - top->face.u_min_mm, 800.0, 10.0);
  EXPECT_NEAR(top->face.v_max_mm - top->face.v_min_mm, 300.0, 10.0);
  // A vertical face: v up.
  const FaceMap* side = planeMap(all, Vec3::UnitY(), 0.15);
  EXPECT_GT(side->face.e_v.z(), 0.999);
  EXPECT_EQ(side->face.label, "side");
}

TEST(CrackMapFaces, MemberFacesAreTheCrackedOnesAndTheirConvexNeighbours) {
  const CrackMaps& m = maps();
  // The slab's six faces and the pier; not the ground nor the support.
  EXPECT_EQ(m.maps.size(), 7u);
  for (const Vec3& n : std::vector<Vec3>{Vec3::UnitZ(), -Vec3::UnitZ(), Vec3::UnitY(), -Vec3::UnitY(), Vec3::UnitX(),
                                        -Vec3::UnitX()})
    EXPECT_TRUE(findMap(m, [&](const Face& f) {
      return f.kind == FaceKind::kPlane && f.e_n.dot(n) > 0.999 && std::abs(f.origin.z() - 0.56) < 0.05;
    })) << n.transpose();
  EXPECT_TRUE(findMap(m, [](const Face& f) { return f.kind == FaceKind::kCylinder; }));
  EXPECT_FALSE(planeMap(m, Vec3::UnitZ(), 0.0));   // ground
  EXPECT_FALSE(planeMap(m, Vec3::UnitX(), 0.30));  // support
  EXPECT_TRUE(m.cracks_not_drawn.empty());
}

TEST(CrackMapPieces, AWrappingCrackIsSplitAcrossFacesInItsWidthClasses) {
  const CrackMaps& m = maps();
  const FaceMap* top = planeMap(m, Vec3::UnitZ(), 0.60);
  const FaceMap* side = planeMap(m, Vec3::UnitY(), 0.15);
  const FaceMap* bottom = planeMap(m, -Vec3::UnitZ(), -0.52);
  ASSERT_TRUE(top && side && bottom);
  auto classesOn = [&](const FaceMap* f) {
    std::map<std::string, double> len;
    for (const auto& p : f->pieces) {
      if (p.crack_id != 0) continue;
      for (std::size_t i = 1; i < p.uv_mm.size(); ++i) len[m.classes[p.width_class].name] += (p.uv_mm[i] - p.uv_mm[i - 1]).norm();
    }
    return len;
  };
  // Top: 250 mm at 0.15 mm; side: 80 mm at 0.4 mm (its start, s < 330, then > 1); bottom at 1.2 mm.
  EXPECT_GT(classesOn(top)["0.1-0.2"], 230.0);
  EXPECT_GT(classesOn(side)["0.3-0.5"], 60.0);
  EXPECT_GT(classesOn(bottom)[">1"], 130.0);
  for (const FaceMap* f : {top, side, bottom}) {
    EXPECT_EQ(f->cracks, std::vector<int>{0}) << f->face.name;
    ASSERT_EQ(f->labels.size(), 1u);
    EXPECT_EQ(f->labels[0].text, "C0 1.20 mm");
  }
  // Look-alikes: the pen line on the top, none from the cracks themselves.
  EXPECT_GE(top->lookalikes.size(), 50u);
  for (const Vec2& q : top->lookalikes) EXPECT_NEAR(fromMap(top->face, q).x(), 0.2, 0.002);
  EXPECT_TRUE(side->lookalikes.empty());
}

TEST(CrackMapPieces, PlanesKeepAndCylindersUnrollLengthsToSubMillimetre) {
  const CrackMaps& m = maps();
  const FaceMap* pier = findMap(m, [](const Face& f) { return f.kind == FaceKind::kCylinder; });
  ASSERT_NE(pier, nullptr);
  std::vector<Vec2> uv;
  for (const auto& p : pier->pieces) uv.insert(uv.end(), p.uv_mm.begin(), p.uv_mm.end());
  ASSERT_GT(uv.size(), 100u);
  // Crack B goes 90 deg round: R pi / 2 along u, 100 mm along v.
  double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
  for (const Vec2& q : uv) umin = std::min(umin, q.x()), umax = std::max(umax, q.x()), vmin = std::min(vmin, q.y()), vmax = std::max(vmax, q.y());
  EXPECT_NEAR(umax - umin, 1e3 * kPierR * kPi / 2, 0.5);
  EXPECT_NEAR(vmax - vmin, 100.0, 0.5);
  // The seam is away from the crack: one piece, u increasing from outside (counter-clockwise seen from above).
  EXPECT_EQ(pier->pieces.size(), 1u);
  // fromMap inverts toMap on the surface.
  for (const Vec3& p : crackB()) EXPECT_LT((fromMap(pier->face, toMap(pier->face, p)) - p).norm(), 0.5e-3);
  // Map length of crack A on the top = its 3D length there.
  const FaceMap* top = planeMap(m, Vec3::UnitZ(), 0.60);
  double map_len = 0, true_len = 0;
  for (const auto& p : top->pieces)
    for (std::size_t i = 1; i < p.uv_mm.size(); ++i) map_len += (p.uv_mm[i] - p.uv_mm[i - 1]).norm();
  const auto a = crackA();
  for (std::size_t i = 1; i < a.size(); ++i)
    if (a[i].z() > 0.599 && a[i - 1].z() > 0.599) true_len += 1e3 * (a[i] - a[i - 1]).norm();
  EXPECT_NEAR(map_len, true_len, 1.5);  // the run ends within a vertex (1 mm) of the edge
}

TEST(CrackMapEval, MeasuresTheKnownOffsetOfEachCrackOnTheMap) {
  std::vector<GtCrack> truth(2);
  truth[0].name = "A";
  truth[0].polyline = crackA();
  truth[1].name = "B";
  truth[1].polyline = crackB();
  const CrackMapEvaluation e = evaluateCrackMaps(maps(), truth);
  ASSERT_EQ(e.cracks.size(), 2u);
  // A is drawn 1 mm off (along the edge, in all its faces), B 1.5 mm off along the axis.
  EXPECT_NEAR(e.cracks[0].distance.median_mm, 1.0, 0.1);
  EXPECT_LT(e.cracks[0].distance.p95_mm, 1.4);
  EXPECT_NEAR(e.cracks[1].distance.median_mm, 1.5, 0.1);
  EXPECT_LT(e.cracks[1].distance.max_mm, 1.6);
  EXPECT_NEAR(e.cracks[0].true_to_drawn.median_mm, 1.0, 0.1);
  EXPECT_NEAR(e.cracks[1].true_to_drawn.median_mm, 1.5, 0.1);
  EXPECT_LT(e.cracks[1].true_to_drawn.max_mm, 1.6);
  EXPECT_EQ(e.cracks[0].faces.size(), 3u);
  EXPECT_GT(e.cracks[0].share_drawn, 0.97);
  EXPECT_GT(e.cracks[1].share_drawn, 0.97);
  EXPECT_GT(e.distance.share_within_tolerance, 0.97);
  EXPECT_NEAR(e.off_crack_length_mm, 0.0, 2.0);
  // A 3 mm offset is out of the 2 mm tolerance.
  std::vector<GtCrack> far = truth;
  far[1].polyline = shifted(crackB(), {0, 0, -0.0015});
  const CrackMapEvaluation e3 = evaluateCrackMaps(maps(), far);
  EXPECT_NEAR(e3.cracks[1].distance.median_mm, 3.0, 0.1);
  EXPECT_LT(e3.cracks[1].share_drawn_within_tolerance, 0.05);
  EXPECT_GT(e3.cracks[1].share_drawn, 0.97);
}

// A slab on a support wider than the slab: the support cuts the bottom in two, its top shows
// beside the slab (coplanar with the bottom, facing up), and it reaches out in front of the slab's
// sides. The bottom is one face (its parts merged), the support is no member face.
TEST(CrackMapFaces, MergesABottomCutByASupportAndLeavesTheSupportOut) {
  CloudBuilder b;
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  b.rect({0, 0, 0.60}, X, 0.4, Y, 0.15, Z, kStep);
  b.rect({0, 0, 0.52}, X, 0.4, Y, 0.15, -Z, kStep, [](const Vec3& p) { return std::abs(p.x() - 0.1) < 0.05; });
  b.rect({0, 0.15, 0.56}, X, 0.4, Z, 0.04, Y, kStep);
  b.rect({0, -0.15, 0.56}, X, 0.4, Z, 0.04, -Y, kStep);
  b.rect({0.4, 0, 0.56}, Y, 0.15, Z, 0.04, X, kStep);
  b.rect({-0.4, 0, 0.56}, Y, 0.15, Z, 0.04, -X, kStep);
  // Support x in [0.05, 0.15], y in [-0.2, 0.2], z in [0, 0.52]; its top beside the slab.
  b.rect({0.15, 0, 0.26}, Y, 0.2, Z, 0.26, X, kStep);
  b.rect({0.05, 0, 0.26}, Y, 0.2, Z, 0.26, -X, kStep);
  b.rect({0.1, 0.2, 0.26}, X, 0.05, Z, 0.26, Y, kStep);
  b.rect({0.1, -0.2, 0.26}, X, 0.05, Z, 0.26, -Y, kStep);
  b.rect({0.1, 0.175, 0.52}, X, 0.05, Y, 0.025, Z, kStep);
  b.rect({0.1, -0.175, 0.52}, X, 0.05, Y, 0.025, Z, kStep);
  const io::PointCloud cloud = b.done();
  CrackInventory inv;
  std::vector<Vec3> line;
  for (double y = -0.1; y <= 0.1; y += 0.001) line.emplace_back(-0.2, y, 0.60);
  inv.cracks.push_back(inventoryCrack(0, line, [](double) { return 0.3; }));
  CrackMapOptions o;
  o.faces.oriented_normals = true;
  const CrackMaps m = buildCrackMaps(cloud, inv, o);
  const FaceMap* bottom = planeMap(m, -Z, -0.52);
  ASSERT_NE(bottom, nullptr);
  // One bottom face over both parts, 800 x 300 mm (not widened by the support's top).
  EXPECT_NEAR(bottom->face.u_max_mm - bottom->face.u_min_mm, 800.0, 15.0);
  EXPECT_NEAR(bottom->face.v_max_mm - bottom->face.v_min_mm, 300.0, 25.0);  // the support top would make it 350
  EXPECT_EQ(m.maps.size(), 6u);  // top, bottom, two sides, two ends
  for (const auto& fm : m.maps) EXPECT_LT(std::abs(fm.face.origin.z() - 0.56), 0.05) << fm.face.name;
}

TEST(CrackMapFaces, UnrollsATunnelLiningSeenFromInside) {
  CloudBuilder b;
  b.noise = std::normal_distribution<double>(0.0, 0.3e-3);
  const double R = 2.5;
  // Axis along x at height 1.2 m; lining from -20 deg (below the spring line) over the crown to 200 deg.
  for (double x = -0.8; x < 0.8; x += 0.02)
    for (double t = -20; t <= 200; t += 0.02 / R * 180 / kPi) {
      const double th = t * kPi / 180;
      const Vec3 r(0, std::cos(th), std::sin(th));
      b.add(Vec3(x, 0, 1.2) + R * r, -r);
    }
  const io::PointCloud cloud = b.done();
  CrackInventory inv;
  std::vector<Vec3> line;  // along the crown, 400 mm along the axis
  for (double x = -0.2; x <= 0.2; x += 0.001) line.emplace_back(x, 0.0, 1.2 + R);
  inv.cracks.push_back(inventoryCrack(0, line, [](double) { return 0.6; }));
  const CrackMaps m = buildCrackMaps(cloud, inv, CrackMapOptions{});
  ASSERT_EQ(m.maps.size(), 1u);
  const Face& f = m.maps[0].face;
  EXPECT_EQ(f.kind, FaceKind::kTunnel);
  EXPECT_NEAR(f.radius_m, R, 1e-3);
  EXPECT_NEAR(f.arc_deg, 220.0, 1.0);
  EXPECT_NEAR(std::abs(f.e_v.x()), 1.0, 1e-4);
  // Seen from inside (outward = towards the axis), not mirrored.
  const Vec3 at = line[line.size() / 2];
  EXPECT_LT(f.e_u.cross(f.e_v).dot(f.e_n), -0.999);  // e_u x e_v = -e_n: the outward side at the seam
  const Vec2 uv = toMap(f, at);
  const Vec3 n_in = normalAt(f, at);
  EXPECT_GT(n_in.dot(-Vec3::UnitZ()), 0.999);  // outward at the crown points down, into the tunnel
  // A step along u moves along e_v x n_in (right, seen from the axis).
  const Vec3 right = f.e_v.cross(n_in);
  const Vec2 du = toMap(f, at + 0.01 * right) - uv;
  EXPECT_NEAR(du.x(), 10.0, 0.05);
  EXPECT_NEAR(du.y(), 0.0, 0.05);
  // The crown crack maps to a 400 mm line along v.
  ASSERT_FALSE(m.maps[0].pieces.empty());
  const auto& p = m.maps[0].pieces[0].uv_mm;
  EXPECT_NEAR(std::abs(p.back().y() - p.front().y()), 400.0, 1.0);
  EXPECT_NEAR(p.back().x(), p.front().x(), 0.5);
}

TEST(CrackMapFiles, SvgJsonAndDxfHoldTheDrawing) {
  const CrackMaps& m = maps();
  const CrackMapOptions o;
  const fs::path dir = fs::temp_directory_path() / ("crackmap_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const auto files = writeCrackMaps(m, o, dir.string());
  EXPECT_EQ(files.size(), m.maps.size() + 2);
  // SVG: one polyline per piece, look-alikes hidden, a scale bar and grid.
  const FaceMap* top = planeMap(m, Vec3::UnitZ(), 0.60);
  std::ifstream in(dir / top->svg);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string svg = ss.str();
  std::size_t polylines = 0;
  for (std::size_t at = svg.find("<polyline"); at != std::string::npos; at = svg.find("<polyline", at + 1)) ++polylines;
  EXPECT_EQ(polylines, top->pieces.size());
  // Well-formed enough for a browser: every '<' opens a tag (class names such as "<0.1" are escaped).
  for (const FaceMap& fm : m.maps) {
    std::ifstream f(dir / fm.svg);
    std::stringstream t;
    t << f.rdbuf();
    const std::string text = t.str();
    for (std::size_t at = text.find('<'); at != std::string::npos; at = text.find('<', at + 1)) {
      const char next = at + 1 < text.size() ? text[at + 1] : ' ';
      ASSERT_TRUE(std::isalpha(static_cast<unsigned char>(next)) || next == '/' || next == '?' || next == '!')
          << fm.svg << " at " << at << ": " << text.substr(at, 40);
    }
  }
  const FaceMap* pier = findMap(m, [](const Face& f) { return f.kind == FaceKind::kCylinder; });
  ASSERT_NE(pier, nullptr);
  {
    std::ifstream f(dir / pier->svg);
    std::stringstream t;
    t << f.rdbuf();
    EXPECT_NE(t.str().find("id=\"crack_lt0.1\""), std::string::npos);
    EXPECT_NE(t.str().find("&lt;0.1 mm"), std::string::npos);
  }
  EXPECT_NE(svg.find("id=\"lookalikes\" inkscape:groupmode=\"layer\" inkscape:label=\"look-alikes (rejected)\" style=\"display:none\""),
            std::string::npos);
  EXPECT_NE(svg.find("id=\"scale\""), std::string::npos);
  EXPECT_NE(svg.find("data-scale=\"1:"), std::string::npos);
  // JSON round trip.
  const CrackMaps back = readCrackMapsJson((dir / "crackmaps.json").string());
  ASSERT_EQ(back.maps.size(), m.maps.size());
  for (std::size_t i = 0; i < m.maps.size(); ++i) {
    EXPECT_EQ(back.maps[i].face.name, m.maps[i].face.name);
    EXPECT_EQ(back.maps[i].svg, m.maps[i].svg);
    ASSERT_EQ(back.maps[i].pieces.size(), m.maps[i].pieces.size());
    for (std::size_t k = 0; k < m.maps[i].pieces.size(); ++k) {
      ASSERT_EQ(back.maps[i].pieces[k].uv_mm.size(), m.maps[i].pieces[k].uv_mm.size());
      EXPECT_LT((back.maps[i].pieces[k].uv_mm.back() - m.maps[i].pieces[k].uv_mm.back()).norm(), 1e-3);
    }
    const Vec3 p = fromMap(m.maps[i].face, Vec2(123, 45));
    EXPECT_LT((toMap(back.maps[i].face, p) - Vec2(123, 45)).norm(), 1e-3);
  }
  // DXF read back: same entities per layer, same coordinates.
  const DxfDrawing want = crackMapsDxf(m, o);
  const DxfDrawing got = readDxf((dir / "crackmaps.dxf").string());
  EXPECT_EQ(got.insunits, 4);
  ASSERT_EQ(got.polylines.size(), want.polylines.size());
  ASSERT_EQ(got.texts.size(), want.texts.size());
  ASSERT_EQ(got.points.size(), want.points.size());
  for (std::size_t i = 0; i < want.polylines.size(); ++i) {
    ASSERT_EQ(got.polylines[i].layer, want.polylines[i].layer);
    ASSERT_EQ(got.polylines[i].points.size(), want.polylines[i].points.size());
    for (std::size_t k = 0; k < want.polylines[i].points.size(); ++k)
      ASSERT_LT((got.polylines[i].points[k] - want.polylines[i].points[k]).norm(), 1e-6);
  }
  ASSERT_NE(got.layer("LOOKALIKE"), nullptr);
  EXPECT_TRUE(got.layer("LOOKALIKE")->off);
  ASSERT_NE(got.layer("CRACK_GT1"), nullptr);
  EXPECT_FALSE(got.layer("CRACK_GT1")->off);
  EXPECT_EQ(got.layer("CRACK_GT1")->lineweight, 70);
  fs::remove_all(dir);
}

TEST(CrackMapFiles, BadInputsAndOptionsAreNamed) {
  io::PointCloud bare;
  bare.xyz.push_back(Eigen::Vector3f::Zero());
  EXPECT_THROW(buildCrackMaps(bare, {}, CrackMapOptions{}), std::invalid_argument);
  CrackMapOptions o;
  o.draw = "some";
  try {
    o.check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("draw"), std::string::npos);
  }
  o = {};
  o.width_class_edges_mm = {0.2, 0.1};
  EXPECT_THROW(o.check(), std::invalid_argument);
  o = {};
  o.faces.normal_deg = 95;
  EXPECT_THROW(o.check(), std::invalid_argument);
  // An empty cloud with normals: no face, no crack drawn, a warning.
  io::PointCloud empty;
  for (const char* f : {"nx", "ny", "nz"}) empty.setField(f, {});
  const CrackMaps m = buildCrackMaps(empty, scene().inv, CrackMapOptions{});
  EXPECT_TRUE(m.maps.empty());
  EXPECT_EQ(m.cracks_not_drawn.size(), 2u);
  EXPECT_FALSE(m.warnings.empty());
  EXPECT_THROW(readCrackMapsJson("/nonexistent/crackmaps.json"), std::runtime_error);
}

}  // namespace
}  // namespace crackscan::measure
