#include "measure/faces.h"

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>
#include <unordered_map>

#include "core/voxel_key.h"

namespace crackscan::measure {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A voxel sample: centroid and unit mean normal (sign as the majority of its points).
struct Sample {
  Vec3 p;
  Vec3 n;
};

// A surface model during the search (no map frame yet).
struct Model {
  bool cylinder = false;
  Vec3 point = Vec3::Zero();  // plane: a point on it; cylinder: a point on the axis
  Vec3 dir = Vec3::UnitZ();   // plane: unit normal; cylinder: unit axis
  double radius = 0;
};

double distanceTo(const Model& m, const Vec3& p) {
  if (!m.cylinder) return std::abs(m.dir.dot(p - m.point));
  const Vec3 d = p - m.point;
  return std::abs((d - d.dot(m.dir) * m.dir).norm() - m.radius);
}

// |cos| of the angle between a sample normal and the model normal at p (normals of either sign).
double normalAgreement(const Model& m, const Vec3& p, const Vec3& n) {
  if (!m.cylinder) return std::abs(m.dir.dot(n));
  const Vec3 d = p - m.point;
  const Vec3 r = d - d.dot(m.dir) * m.dir;
  const double rn = r.norm();
  return rn > 0 ? std::abs(r.dot(n)) / rn : 0.0;
}

// With oriented normals a plane's inliers face its way (the top of a support, coplanar with the
// bottom of the slab on it, is no part of that bottom).
bool isInlier(const Model& m, const Sample& s, double eps, double cos_max, bool oriented) {
  if (distanceTo(m, s.p) >= eps) return false;
  if (oriented && !m.cylinder) return m.dir.dot(s.n) > cos_max;
  return normalAgreement(m, s.p, s.n) > cos_max;
}

// Cylinder through two oriented points: axis n_i x n_j, centre where the two normal lines cross
// in the plane across the axis.
bool cylinderFromPair(const Sample& a, const Sample& b, Model& m) {
  Vec3 axis = a.n.cross(b.n);
  if (axis.norm() < std::sin(2.0 * kPi / 180.0)) return false;
  axis.normalize();
  const Vec3 na = (a.n - a.n.dot(axis) * axis).normalized(), nb = (b.n - b.n.dot(axis) * axis).normalized();
  Vec3 d = b.p - a.p;
  d -= d.dot(axis) * axis;
  // s na - t nb = d (least squares, 2 unknowns).
  Eigen::Matrix<double, 3, 2> A;
  A.col(0) = na;
  A.col(1) = -nb;
  const Eigen::Vector2d st = (A.transpose() * A).ldlt().solve(A.transpose() * d);
  const double ra = std::abs(st(0)), rb = std::abs(st(1));
  if (std::abs(ra - rb) > 0.1 * std::max(ra, rb)) return false;
  m.cylinder = true;
  m.dir = axis;
  m.point = a.p + st(0) * na;
  m.radius = 0.5 * (ra + rb);
  return true;
}

// Least-squares plane (centroid, smallest principal direction).
Model fitPlane(const std::vector<Sample>& s, const std::vector<int>& idx) {
  Vec3 c = Vec3::Zero();
  for (int i : idx) c += s[i].p;
  c /= static_cast<double>(idx.size());
  Mat3 C = Mat3::Zero();
  for (int i : idx) C += (s[i].p - c) * (s[i].p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Mat3> es(C);
  Model m;
  m.point = c;
  m.dir = es.eigenvectors().col(0).normalized();
  double side = 0;  // the samples' side (oriented normals keep the face's)
  for (int i : idx) side += m.dir.dot(s[i].n);
  if (side < 0) m.dir = -m.dir;
  return m;
}

// Least-squares cylinder: the axis is the direction the normals are orthogonal to (smallest
// eigenvector of sum n n^T), then a circle fit across it (algebraic fit, Gauss-Newton on the
// geometric distance).
bool fitCylinder(const std::vector<Sample>& s, const std::vector<int>& idx, Model& m) {
  Mat3 N = Mat3::Zero();
  for (int i : idx) N += s[i].n * s[i].n.transpose();
  Eigen::SelfAdjointEigenSolver<Mat3> es(N);
  Vec3 axis = es.eigenvectors().col(0).normalized();
  if (axis.dot(m.dir) < 0) axis = -axis;
  const Vec3 b1 = axis.unitOrthogonal(), b2 = axis.cross(b1);
  std::vector<Vec2> q;
  q.reserve(idx.size());
  for (int i : idx) q.emplace_back(s[i].p.dot(b1), s[i].p.dot(b2));
  // Kasa: x^2 + y^2 + D x + E y + F = 0.
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
  Vec2 mean = Vec2::Zero();
  for (const Vec2& p : q) mean += p;
  mean /= static_cast<double>(q.size());
  for (const Vec2& p0 : q) {
    const Vec2 p = p0 - mean;
    const Eigen::Vector3d row(p.x(), p.y(), 1.0);
    AtA += row * row.transpose();
    Atb -= row * p.squaredNorm();
  }
  const Eigen::Vector3d def = AtA.ldlt().solve(Atb);
  Vec2 c(-0.5 * def(0), -0.5 * def(1));
  double r2 = c.squaredNorm() - def(2);
  if (!(r2 > 0)) return false;
  double r = std::sqrt(r2);
  c += mean;
  for (int it = 0; it < 10; ++it) {
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
    for (const Vec2& p : q) {
      const Vec2 d = p - c;
      const double dn = d.norm();
      if (dn < 1e-12) continue;
      const Eigen::Vector3d J(-d.x() / dn, -d.y() / dn, -1.0);
      const double res = dn - r;
      JtJ += J * J.transpose();
      Jtr += J * res;
    }
    const Eigen::Vector3d step = JtJ.ldlt().solve(-Jtr);
    c += step.head<2>();
    r += step(2);
    if (step.norm() < 1e-9) break;
  }
  if (!(r > 0) || !std::isfinite(r)) return false;
  m.cylinder = true;
  m.dir = axis;
  m.point = c.x() * b1 + c.y() * b2;
  m.radius = r;
  return true;
}

// Largest 26-connected part of `idx` on a voxel grid of `cell`.
std::vector<int> largestComponent(const std::vector<Sample>& s, const std::vector<int>& idx, double cell) {
  if (idx.empty()) return {};
  std::unordered_map<std::uint64_t, int> cell_of;  // key -> cell number
  std::vector<std::uint64_t> keys;
  std::vector<int> cell_idx(idx.size());
  for (std::size_t k = 0; k < idx.size(); ++k) {
    const std::uint64_t key = voxelKeyOf(s[idx[k]].p, cell);
    auto it = cell_of.find(key);
    if (it == cell_of.end()) {
      it = cell_of.emplace(key, static_cast<int>(keys.size())).first;
      keys.push_back(key);
    }
    cell_idx[k] = it->second;
  }
  std::vector<Eigen::Vector3i> coords(keys.size());
  for (std::size_t k = 0; k < idx.size(); ++k) {
    const Vec3& p = s[idx[k]].p;
    coords[cell_idx[k]] = Eigen::Vector3i(static_cast<int>(voxelIndex(p.x(), cell)),
                                          static_cast<int>(voxelIndex(p.y(), cell)),
                                          static_cast<int>(voxelIndex(p.z(), cell)));
  }
  std::vector<int> comp(keys.size(), -1), size;
  for (std::size_t c0 = 0; c0 < keys.size(); ++c0) {
    if (comp[c0] >= 0) continue;
    const int id = static_cast<int>(size.size());
    size.push_back(0);
    std::vector<int> stack{static_cast<int>(c0)};
    comp[c0] = id;
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      ++size[id];
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const Eigen::Vector3i q = coords[c] + Eigen::Vector3i(dx, dy, dz);
            const auto it = cell_of.find(packVoxelKey(q.x(), q.y(), q.z()));
            if (it != cell_of.end() && comp[it->second] < 0) {
              comp[it->second] = id;
              stack.push_back(it->second);
            }
          }
    }
  }
  // The component with the most samples (cells weighted by their samples).
  std::vector<std::size_t> weight(size.size(), 0);
  for (std::size_t k = 0; k < idx.size(); ++k) ++weight[comp[cell_idx[k]]];
  const int best = static_cast<int>(std::max_element(weight.begin(), weight.end()) - weight.begin());
  std::vector<int> out;
  for (std::size_t k = 0; k < idx.size(); ++k)
    if (comp[cell_idx[k]] == best) out.push_back(idx[k]);
  return out;
}

// Angles [rad, 0..2pi) of points about a cylinder's axis, from e_n towards e_u.
double angleOf(const Face& f, const Vec3& p) {
  const Vec3 d = p - f.origin;
  double t = std::atan2(d.dot(f.e_u), d.dot(f.e_n));
  if (t < 0) t += 2 * kPi;
  return t;
}

// Largest gap of a set of angles: (start angle of the gap, gap width) [rad].
std::pair<double, double> largestGap(std::vector<double> a) {
  if (a.empty()) return {0.0, 2 * kPi};
  std::sort(a.begin(), a.end());
  double best = a.front() + 2 * kPi - a.back(), start = a.back();
  for (std::size_t i = 1; i < a.size(); ++i)
    if (a[i] - a[i - 1] > best) best = a[i] - a[i - 1], start = a[i - 1];
  return {start, best};
}

// Whether some point of a lies within `gap` [m] of some point of b.
bool withinGap(const std::vector<Vec3>& a, const std::vector<Vec3>& b, double gap) {
  std::unordered_map<std::uint64_t, std::vector<int>> grid;
  for (std::size_t j = 0; j < b.size(); ++j) grid[voxelKeyOf(b[j], gap)].push_back(static_cast<int>(j));
  for (const Vec3& p : a)
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find(voxelKeyOf(p, gap, dx, dy, dz));
          if (it == grid.end()) continue;
          for (int j : it->second)
            if ((b[j] - p).norm() <= gap) return true;
        }
  return false;
}

bool pointInPolygon(const std::vector<Vec2>& poly, const Vec2& p) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

double segmentDistance2d(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

// Sets the map frame of a face found as model `m` from its samples.
Face makeFace(const Model& m, const std::vector<Sample>& s, const std::vector<int>& idx, const Vec3& up) {
  Face f;
  f.samples = idx.size();
  for (int i : idx) f.points.push_back(s[i].p);
  double sign_sum = 0;
  if (!m.cylinder) {
    for (int i : idx) sign_sum += m.dir.dot(s[i].n);
    f.kind = FaceKind::kPlane;
    f.e_n = sign_sum >= 0 ? m.dir : Vec3(-m.dir);
    const double c = f.e_n.dot(up);
    if (std::abs(c) > std::cos(30.0 * kPi / 180.0)) {
      f.label = c > 0 ? "top" : "bottom";
      // u along the longest extent of the samples.
      Vec3 mean = Vec3::Zero();
      for (const Vec3& p : f.points) mean += p;
      mean /= static_cast<double>(f.points.size());
      Mat3 C = Mat3::Zero();
      for (const Vec3& p : f.points) {
        const Vec3 d = p - mean - (p - mean).dot(f.e_n) * f.e_n;
        C += d * d.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Mat3> es(C);
      f.e_u = es.eigenvectors().col(2);
      f.e_u = (f.e_u - f.e_u.dot(f.e_n) * f.e_n).normalized();
      int k = 0;
      f.e_u.cwiseAbs().maxCoeff(&k);
      if (f.e_u(k) < 0) f.e_u = -f.e_u;
      f.e_v = f.e_n.cross(f.e_u);
    } else {
      f.label = "side";
      f.e_v = (up - up.dot(f.e_n) * f.e_n).normalized();
      f.e_u = f.e_v.cross(f.e_n);
    }
    double umin = 1e300, vmin = 1e300;
    for (const Vec3& p : f.points) {
      umin = std::min(umin, (p - m.point).dot(f.e_u));
      vmin = std::min(vmin, (p - m.point).dot(f.e_v));
    }
    f.origin = m.point + umin * f.e_u + vmin * f.e_v;
    double ss = 0;
    for (const Vec3& p : f.points) ss += std::pow(f.e_n.dot(p - f.origin), 2);
    f.rms_mm = 1e3 * std::sqrt(ss / static_cast<double>(f.points.size()));
    return f;
  }
  f.radius_m = m.radius;
  f.e_v = m.dir;
  if (std::abs(f.e_v.dot(up)) > 0.5) {
    if (f.e_v.dot(up) < 0) f.e_v = -f.e_v;
  } else {
    int k = 0;
    f.e_v.cwiseAbs().maxCoeff(&k);
    if (f.e_v(k) < 0) f.e_v = -f.e_v;
  }
  for (int i : idx) {
    const Vec3 d = s[i].p - m.point;
    const Vec3 r = d - d.dot(f.e_v) * f.e_v;
    if (r.norm() > 0) sign_sum += r.normalized().dot(s[i].n);
  }
  f.kind = sign_sum >= 0 ? FaceKind::kCylinder : FaceKind::kTunnel;
  f.label = toString(f.kind);
  f.origin = m.point;
  f.e_n = f.e_v.unitOrthogonal();
  f.e_u = f.kind == FaceKind::kCylinder ? f.e_v.cross(f.e_n) : f.e_n.cross(f.e_v);
  // Seam in the middle of the largest gap of the samples' angles.
  std::vector<double> ang;
  for (const Vec3& p : f.points) ang.push_back(angleOf(f, p));
  const auto [start, gap] = largestGap(ang);
  f.arc_deg = (2 * kPi - gap) * 180.0 / kPi;
  const double seam = start + 0.5 * gap;
  const Vec3 en = std::cos(seam) * f.e_n + std::sin(seam) * f.e_u;
  f.e_n = en.normalized();
  f.e_u = f.kind == FaceKind::kCylinder ? f.e_v.cross(f.e_n) : f.e_n.cross(f.e_v);
  double vmin = 1e300;
  for (const Vec3& p : f.points) vmin = std::min(vmin, (p - m.point).dot(f.e_v));
  f.origin = m.point + vmin * f.e_v;
  double ss = 0;
  for (const Vec3& p : f.points) ss += std::pow(offSurface(f, p), 2);
  f.rms_mm = 1e3 * std::sqrt(ss / static_cast<double>(f.points.size()));
  return f;
}

}  // namespace

void FaceOptions::check() const {
  auto req = [](bool ok, const char* field, const char* why) {
    if (!ok) throw std::invalid_argument(std::string(field) + ": " + why);
  };
  req(sample_mm > 0, "sample_mm", "must be > 0 [mm]");
  req(distance_mm > 0, "distance_mm", "must be > 0 [mm]");
  req(normal_deg > 0 && normal_deg < 90, "normal_deg", "must be in (0, 90) [deg]");
  req(connect_mm >= sample_mm, "connect_mm", "must be >= sample_mm [mm]");
  req(min_area_m2 > 0, "min_area_m2", "must be > 0 [m^2]");
  req(min_width_mm >= 0, "min_width_mm", "must be >= 0 [mm]");
  req(merge_gap_mm >= 0, "merge_gap_mm", "must be >= 0 [mm]");
  req(min_radius_m > 0 && max_radius_m > min_radius_m, "max_radius_m", "need 0 < min_radius_m < max_radius_m [m]");
  req(min_arc_deg > 0 && min_arc_deg <= 360, "min_arc_deg", "must be in (0, 360] [deg]");
  req(pair_max_m > 0, "pair_max_m", "must be > 0 [m]");
  req(candidates >= 1, "candidates", "must be >= 1");
  req(max_faces >= 1, "max_faces", "must be >= 1");
}

std::string toString(FaceKind k) {
  switch (k) {
    case FaceKind::kPlane: return "plane";
    case FaceKind::kCylinder: return "cylinder";
    case FaceKind::kTunnel: return "tunnel";
  }
  return "plane";
}

FaceKind faceKindFromString(const std::string& s) {
  if (s == "plane") return FaceKind::kPlane;
  if (s == "cylinder") return FaceKind::kCylinder;
  if (s == "tunnel") return FaceKind::kTunnel;
  throw std::invalid_argument("face kind '" + s + "': expected plane, cylinder or tunnel");
}

double wrapMm(const Face& f) { return f.kind == FaceKind::kPlane ? 0.0 : 2e3 * kPi * f.radius_m; }

Vec2 toMap(const Face& f, const Vec3& p) {
  const Vec3 d = p - f.origin;
  if (f.kind == FaceKind::kPlane) return 1e3 * Vec2(d.dot(f.e_u), d.dot(f.e_v));
  return Vec2(1e3 * f.radius_m * angleOf(f, p), 1e3 * d.dot(f.e_v));
}

double offSurface(const Face& f, const Vec3& p) {
  const Vec3 d = p - f.origin;
  if (f.kind == FaceKind::kPlane) return d.dot(f.e_n);
  const double rho = (d - d.dot(f.e_v) * f.e_v).norm();
  return f.kind == FaceKind::kCylinder ? rho - f.radius_m : f.radius_m - rho;
}

Vec3 normalAt(const Face& f, const Vec3& p) {
  if (f.kind == FaceKind::kPlane) return f.e_n;
  const Vec3 d = p - f.origin;
  Vec3 r = d - d.dot(f.e_v) * f.e_v;
  if (r.norm() < 1e-12) r = f.e_n;
  r.normalize();
  return f.kind == FaceKind::kCylinder ? r : Vec3(-r);
}

Vec3 fromMap(const Face& f, const Vec2& uv, double w) {
  if (f.kind == FaceKind::kPlane) return f.origin + 1e-3 * (uv.x() * f.e_u + uv.y() * f.e_v) + w * f.e_n;
  const double theta = uv.x() * 1e-3 / f.radius_m;
  const Vec3 radial = std::cos(theta) * f.e_n + std::sin(theta) * f.e_u;
  const double rho = f.kind == FaceKind::kCylinder ? f.radius_m + w : f.radius_m - w;
  return f.origin + 1e-3 * uv.y() * f.e_v + rho * radial;
}

bool nearOutline(const Face& f, const Vec2& uv, double margin_mm) {
  if (f.outline_mm.size() < 3) return false;
  const double wrap = wrapMm(f);
  for (int k = -1; k <= 1; ++k) {
    if (k != 0 && wrap <= 0) continue;
    const Vec2 q = uv + Vec2(k * wrap, 0);
    if (q.x() < f.u_min_mm - margin_mm || q.x() > f.u_max_mm + margin_mm || q.y() < f.v_min_mm - margin_mm ||
        q.y() > f.v_max_mm + margin_mm)
      continue;
    if (pointInPolygon(f.outline_mm, q)) return true;
    for (std::size_t i = 0; i < f.outline_mm.size(); ++i)
      if (segmentDistance2d(q, f.outline_mm[i], f.outline_mm[(i + 1) % f.outline_mm.size()]) <= margin_mm) return true;
  }
  return false;
}

void computeOutline(Face& f, double cell_mm) {
  f.outline_mm.clear();
  f.area_m2 = 0;
  if (f.points.empty()) return;
  std::vector<Vec2> uv;
  uv.reserve(f.points.size());
  Vec2 lo(1e300, 1e300), hi(-1e300, -1e300);
  for (const Vec3& p : f.points) {
    uv.push_back(toMap(f, p));
    lo = lo.cwiseMin(uv.back());
    hi = hi.cwiseMax(uv.back());
  }
  // Keep the raster at most ~2000 cells a side.
  const double cell = std::max(cell_mm, std::max(hi.x() - lo.x(), hi.y() - lo.y()) / 2000.0);
  const double wrap = wrapMm(f);
  const bool full_circle = wrap > 0 && f.arc_deg >= 360.0 - 2.0 * cell / (1e3 * f.radius_m) * 180.0 / kPi;
  if (full_circle) lo.x() = 0, hi.x() = wrap;
  const int W = static_cast<int>(std::ceil((hi.x() - lo.x()) / cell)) + 3;
  const int H = static_cast<int>(std::ceil((hi.y() - lo.y()) / cell)) + 3;
  cv::Mat occ(H, W, CV_8U, cv::Scalar(0));
  auto px = [&](const Vec2& q) {
    return cv::Point(std::clamp(static_cast<int>(std::floor((q.x() - lo.x()) / cell)) + 1, 0, W - 1),
                     std::clamp(static_cast<int>(std::floor((q.y() - lo.y()) / cell)) + 1, 0, H - 1));
  };
  for (const Vec2& q : uv) occ.at<std::uint8_t>(px(q)) = 255;
  f.area_m2 = static_cast<double>(cv::countNonZero(occ)) * cell * cell * 1e-6;
  if (full_circle) {
    double vmin = 1e300, vmax = -1e300;
    for (const Vec2& q : uv) vmin = std::min(vmin, q.y()), vmax = std::max(vmax, q.y());
    f.outline_mm = {{0, vmin}, {wrap, vmin}, {wrap, vmax}, {0, vmax}};
  } else {
    cv::Mat closed;
    cv::morphologyEx(occ, closed, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(closed, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    if (contours.empty()) return;
    std::size_t best = 0;
    for (std::size_t i = 1; i < contours.size(); ++i)
      if (cv::contourArea(contours[i]) > cv::contourArea(contours[best])) best = i;
    std::vector<cv::Point> poly;
    // A face seen in parts (a slab's bottom between and beyond its supports, merged in findFaces):
    // the convex hull of its larger parts, the face running on behind what hides it.
    std::vector<cv::Point> parts;
    const double best_area = cv::contourArea(contours[best]);
    int n_parts = 0;
    for (const auto& c : contours)
      if (cv::contourArea(c) >= 0.05 * best_area) parts.insert(parts.end(), c.begin(), c.end()), ++n_parts;
    if (n_parts > 1) cv::convexHull(parts, poly);
    else cv::approxPolyDP(contours[best], poly, 1.0, true);
    // Pixel centres of the boundary cells, pushed half a cell outwards (to the cells' outer edges)
    // from the polygon's centroid direction: the samples reach the face's edge.
    for (const cv::Point& c : poly) f.outline_mm.emplace_back(lo.x() + (c.x - 0.5) * cell, lo.y() + (c.y - 0.5) * cell);
    Vec2 mid = Vec2::Zero();
    for (const Vec2& q : f.outline_mm) mid += q;
    mid /= static_cast<double>(f.outline_mm.size());
    for (Vec2& q : f.outline_mm) {
      const Vec2 d = q - mid;
      q += Vec2(d.x() > 0 ? 0.5 * cell : -0.5 * cell, d.y() > 0 ? 0.5 * cell : -0.5 * cell);
    }
  }
  f.u_min_mm = f.v_min_mm = 1e300;
  f.u_max_mm = f.v_max_mm = -1e300;
  for (const Vec2& q : f.outline_mm) {
    f.u_min_mm = std::min(f.u_min_mm, q.x());
    f.u_max_mm = std::max(f.u_max_mm, q.x());
    f.v_min_mm = std::min(f.v_min_mm, q.y());
    f.v_max_mm = std::max(f.v_max_mm, q.y());
  }
}

void moveSeam(Face& f, double theta, double cell_mm) {
  if (f.kind == FaceKind::kPlane) return;
  const Vec3 en = (std::cos(theta) * f.e_n + std::sin(theta) * f.e_u).normalized();
  f.e_n = en;
  f.e_u = f.kind == FaceKind::kCylinder ? f.e_v.cross(f.e_n) : f.e_n.cross(f.e_v);
  computeOutline(f, cell_mm);
}

FaceSearch findFaces(const std::vector<Eigen::Vector3f>& xyz, const std::vector<Eigen::Vector3f>& normals,
                     const FaceOptions& o, const Vec3& up_in, double outline_cell_mm) {
  o.check();
  if (normals.size() != xyz.size())
    throw std::invalid_argument("findFaces: " + std::to_string(normals.size()) + " normals for " +
                                std::to_string(xyz.size()) + " points");
  const auto t0 = std::chrono::steady_clock::now();
  const Vec3 up = up_in.norm() > 0 ? up_in.normalized() : Vec3::UnitZ();
  const double cell = o.sample_mm * 1e-3, eps = o.distance_mm * 1e-3;
  const double cos_max = std::cos(o.normal_deg * kPi / 180.0);

  // 1. Voxel samples; normals of a voxel turned to its first point's side, then averaged.
  struct Acc {
    Vec3 p = Vec3::Zero(), n = Vec3::Zero(), n0 = Vec3::Zero();
    int count = 0;
  };
  std::unordered_map<std::uint64_t, Acc> vox;
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    const Vec3 p = xyz[i].cast<double>(), n = normals[i].cast<double>();
    if (!p.allFinite() || !n.allFinite() || n.norm() < 0.5) continue;
    Acc& a = vox[voxelKeyOf(p, cell)];
    if (a.count == 0) a.n0 = n;
    a.p += p;
    a.n += n.dot(a.n0) >= 0 ? n : Vec3(-n);
    ++a.count;
  }
  std::vector<Sample> s;
  s.reserve(vox.size());
  for (const auto& [key, a] : vox) {
    if (a.n.norm() < 0.7 * a.count) continue;  // normals disagree: an edge or noise
    s.push_back({a.p / a.count, a.n.normalized()});
  }
  // Deterministic order (the hash map's is not).
  std::sort(s.begin(), s.end(), [](const Sample& a, const Sample& b) {
    return std::tie(a.p.x(), a.p.y(), a.p.z()) < std::tie(b.p.x(), b.p.y(), b.p.z());
  });
  FaceSearch out;
  out.samples = s.size();
  std::vector<char> alive(s.size(), 1);
  std::mt19937_64 rng(o.seed);
  const std::size_t min_samples =
      std::max<std::size_t>(10, static_cast<std::size_t>(0.5 * o.min_area_m2 / (cell * cell)));
  int failures = 0;
  const double pair_cell = o.pair_max_m;

  while (static_cast<int>(out.faces.size()) < o.max_faces && failures < 40) {
    std::vector<int> rem;
    for (std::size_t i = 0; i < s.size(); ++i)
      if (alive[i]) rem.push_back(static_cast<int>(i));
    if (rem.size() < min_samples) break;
    // Scoring subset and a coarse grid for choosing cylinder point pairs close together.
    std::vector<int> subset = rem;
    std::shuffle(subset.begin(), subset.end(), rng);
    if (subset.size() > 4000) subset.resize(4000);
    std::unordered_map<std::uint64_t, std::vector<int>> coarse;
    for (int i : rem) coarse[voxelKeyOf(s[i].p, pair_cell)].push_back(i);
    std::uniform_int_distribution<std::size_t> pick(0, rem.size() - 1);
    auto score = [&](const Model& m) {
      int c = 0;
      for (int i : subset) c += isInlier(m, s[i], eps, cos_max, o.oriented_normals);
      return c;
    };
    Model best_plane, best_cyl;
    int plane_score = -1, cyl_score = -1;
    for (int k = 0; k < o.candidates; ++k) {
      const Sample& a = s[rem[pick(rng)]];
      Model m;
      m.point = a.p;
      m.dir = a.n;
      const int sc = score(m);
      if (sc > plane_score) plane_score = sc, best_plane = m;
    }
    for (int k = 0; k < o.candidates; ++k) {
      const Sample& a = s[rem[pick(rng)]];
      const auto& bucket = coarse[voxelKeyOf(a.p, pair_cell)];
      if (bucket.size() < 2) continue;
      std::uniform_int_distribution<std::size_t> pb(0, bucket.size() - 1);
      const Sample& b = s[bucket[pb(rng)]];
      const double dist = (b.p - a.p).norm();
      if (dist < 2 * cell || dist > o.pair_max_m) continue;
      Model m;
      if (!cylinderFromPair(a, b, m) || m.radius < o.min_radius_m || m.radius > o.max_radius_m) continue;
      const int sc = score(m);
      if (sc > cyl_score) cyl_score = sc, best_cyl = m;
    }
    if (std::max(plane_score, cyl_score) <= 0) break;
    // A very flat cylinder also fits a plane: the plane wins unless the cylinder is clearly better.
    // A cylinder that is no face (e.g. too short an arc: a narrow flat face bent into a cylinder
    // along its short side, with the edges of its neighbours) gives way to the round's plane and
    // keeps its samples in the search.
    std::vector<Model> tries;
    if (cyl_score > 1.1 * plane_score) tries.push_back(best_cyl);
    if (plane_score > 0) tries.push_back(best_plane);

    // 2. Inliers among the remaining samples, largest connected part, refit (twice).
    auto fit = [&](Model& m, std::vector<int>& comp) {
      for (int iter = 0; iter < 3; ++iter) {
        std::vector<int> in;
        for (int i : rem)
          if (isInlier(m, s[i], eps, cos_max, o.oriented_normals)) in.push_back(i);
        comp = largestComponent(s, in, o.connect_mm * 1e-3);
        if (comp.size() < 10) return false;
        if (iter == 2) break;
        if (m.cylinder) {
          Model c = m;
          if (!fitCylinder(s, comp, c) || c.radius < o.min_radius_m || c.radius > o.max_radius_m) return false;
          m = c;
        } else {
          m = fitPlane(s, comp);
        }
      }
      return true;
    };
    bool found = false;
    Model m;
    Face f;
    std::vector<int> comp;
    for (std::size_t t = 0; t < tries.size() && !found; ++t) {
      m = tries[t];
      const bool more = t + 1 < tries.size();
      if (!fit(m, comp)) {
        if (!more)
          for (int i : comp) alive[i] = 0;
        continue;
      }
      f = makeFace(m, s, comp, up);
      computeOutline(f, std::max(outline_cell_mm, o.sample_mm));
      const double longest_mm = std::max(f.u_max_mm - f.u_min_mm, f.v_max_mm - f.v_min_mm);
      const bool too_small = f.area_m2 < o.min_area_m2 || 1e6 * f.area_m2 < o.min_width_mm * longest_mm;
      const bool short_arc = m.cylinder && f.arc_deg < o.min_arc_deg;
      if (!too_small && !short_arc) {
        found = true;
      } else if (!more) {
        // Not a face: take its samples out of the search so the next round looks elsewhere.
        for (int i : comp) alive[i] = 0;
      }
    }
    if (!found) {
      ++failures;
      continue;
    }
    failures = 0;
    // 3. Take the face's samples out, and the samples near its surface in its cells (edge noise
    // of the same face, whatever their normals).
    std::unordered_map<std::uint64_t, char> cells;
    for (int i : comp) cells[voxelKeyOf(s[i].p, o.connect_mm * 1e-3)] = 1;
    for (int i : comp) alive[i] = 0;
    for (int i : rem)
      if (alive[i] && distanceTo(m, s[i].p) < 0.5 * eps && cells.count(voxelKeyOf(s[i].p, o.connect_mm * 1e-3)))
        alive[i] = 0;
    out.faces.push_back(std::move(f));
  }
  // 4. Planes seen in parts (a slab's bottom cut by its supports): coplanar faces whose samples
  // come within merge_gap_mm of each other are one face, in the larger one's frame.
  const double cos_merge = std::cos(0.25 * o.normal_deg * kPi / 180.0), gap = o.merge_gap_mm * 1e-3;
  for (bool merged = true; merged && gap > 0;) {
    merged = false;
    for (std::size_t i = 0; i < out.faces.size() && !merged; ++i)
      for (std::size_t j = 0; j < out.faces.size() && !merged; ++j) {
        Face &a = out.faces[i], &b = out.faces[j];
        if (i == j || a.kind != FaceKind::kPlane || b.kind != FaceKind::kPlane || a.samples < b.samples) continue;
        if (a.e_n.dot(b.e_n) < cos_merge) continue;
        double off = 0;  // mean distance of b's samples from a's plane
        for (const Vec3& p : b.points) off += std::abs(offSurface(a, p));
        if (off > eps * static_cast<double>(b.points.size())) continue;
        if (!withinGap(a.points, b.points, gap)) continue;
        const double ss = std::pow(1e-3 * a.rms_mm, 2) * a.samples + std::pow(1e-3 * b.rms_mm, 2) * b.samples;
        a.points.insert(a.points.end(), b.points.begin(), b.points.end());
        a.samples += b.samples;
        a.rms_mm = 1e3 * std::sqrt(ss / static_cast<double>(a.samples));
        // Map origin at the lower-left of the union (the frame's axes are a's).
        double umin = 1e300, vmin = 1e300;
        for (const Vec3& p : a.points) umin = std::min(umin, (p - a.origin).dot(a.e_u)), vmin = std::min(vmin, (p - a.origin).dot(a.e_v));
        a.origin += umin * a.e_u + vmin * a.e_v;
        computeOutline(a, std::max(outline_cell_mm, o.sample_mm));
        out.faces.erase(out.faces.begin() + static_cast<long>(j));
        merged = true;
      }
  }
  // Largest first, then number them.
  std::stable_sort(out.faces.begin(), out.faces.end(), [](const Face& a, const Face& b) { return a.area_m2 > b.area_m2; });
  std::size_t on_faces = 0;
  for (std::size_t i = 0; i < out.faces.size(); ++i) {
    out.faces[i].id = static_cast<int>(i);
    out.faces[i].name = "face" + std::to_string(i) + "-" + toString(out.faces[i].kind);
    on_faces += out.faces[i].samples;
  }
  out.unassigned = s.size() - on_faces;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

int assignFace(const std::vector<Face>& faces, const Vec3& p, double max_distance_m, double margin_mm) {
  int best = -1;
  double best_d = max_distance_m;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const double d = std::abs(offSurface(faces[i], p));
    if (d > best_d) continue;
    if (!nearOutline(faces[i], toMap(faces[i], p), margin_mm)) continue;
    best = static_cast<int>(i);
    best_d = d;
  }
  return best;
}

bool convexNeighbours(const Face& a, const Face& b, double gap_m) {
  if (a.points.empty() || b.points.empty()) return false;
  std::unordered_map<std::uint64_t, std::vector<int>> grid;
  for (std::size_t j = 0; j < b.points.size(); ++j) grid[voxelKeyOf(b.points[j], gap_m)].push_back(static_cast<int>(j));
  std::vector<double> s_ab, s_ba;
  const std::size_t step = std::max<std::size_t>(1, a.points.size() / 4000);
  for (std::size_t i = 0; i < a.points.size(); i += step) {
    const Vec3& pa = a.points[i];
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find(voxelKeyOf(pa, gap_m, dx, dy, dz));
          if (it == grid.end()) continue;
          for (int j : it->second) {
            const Vec3 d = b.points[j] - pa;
            const double dn = d.norm();
            if (dn > gap_m || dn < 0.25 * gap_m) continue;
            s_ab.push_back(normalAt(a, pa).dot(d) / dn);
            s_ba.push_back(-normalAt(b, b.points[j]).dot(d) / dn);
          }
        }
  }
  if (s_ab.size() < 5) return false;
  auto median = [](std::vector<double>& v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  if (!(median(s_ab) < -0.2 && median(s_ba) < -0.2)) return false;
  // Faces of one convex solid lie behind each other's surface; a support wider than the slab on
  // it, or the ground, reaches out in front of it.
  auto behind = [&](const Face& f, const Face& g) {
    std::size_t out = 0, n = 0;
    const std::size_t stride = std::max<std::size_t>(1, g.points.size() / 2000);
    for (std::size_t j = 0; j < g.points.size(); j += stride, ++n) out += offSurface(f, g.points[j]) > 0.25 * gap_m;
    return out <= n / 20;
  };
  return behind(a, b) && behind(b, a);
}

}  // namespace crackscan::measure
