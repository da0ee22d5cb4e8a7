#include "cloud/cloud_eval.h"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace crackscan::cloud {
namespace {

constexpr double kPi = 3.14159265358979323846;

Vec3 vec3At(const nlohmann::json& j, const std::string& what) {
  if (!j.is_array() || j.size() != 3) throw std::runtime_error(what + ": expected 3 numbers");
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

}  // namespace

double GtPrimitive::distance(const Vec3& p_world) const {
  const Vec3 q = T_world_local.inverse() * p_world;
  switch (type) {
    case Type::kBox: {
      const Vec3 d = q.cwiseAbs() - 0.5 * size;
      const double outside = d.cwiseMax(0.0).norm();
      return outside > 0 ? outside : -d.maxCoeff();
    }
    case Type::kPlane: {
      const double dx = std::max(0.0, std::abs(q.x()) - 0.5 * size.x());
      const double dy = std::max(0.0, std::abs(q.y()) - 0.5 * size.y());
      return std::sqrt(dx * dx + dy * dy + q.z() * q.z());
    }
    case Type::kCylinder: {
      const double dr = std::hypot(q.x(), q.y()) - radius, dz = std::abs(q.z()) - 0.5 * height;
      const double outside = std::hypot(std::max(dr, 0.0), std::max(dz, 0.0));
      return outside > 0 ? outside : -std::max(dr, dz);
    }
  }
  return std::numeric_limits<double>::infinity();
}

std::vector<GtPrimitive> readGtPrimitives(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot open " + path);
  nlohmann::json j;
  try {
    f >> j;
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not JSON (" + e.what() + ")");
  }
  if (!j.contains("primitives") || !j["primitives"].is_array())
    throw std::runtime_error(path + ": no 'primitives' array");
  std::vector<std::string> objects;
  if (j.contains("objects"))
    for (const auto& o : j["objects"]) objects.push_back(o.value("name", ""));
  std::vector<GtPrimitive> out;
  for (std::size_t i = 0; i < j["primitives"].size(); ++i) {
    const auto& e = j["primitives"][i];
    const std::string where = path + ": primitives[" + std::to_string(i) + "]";
    try {
      GtPrimitive p;
      p.name = e.at("name").get<std::string>();
      const std::string type = e.at("type").get<std::string>();
      Mat3 R = Mat3::Identity();
      if (e.contains("rotation"))
        for (int r = 0; r < 3; ++r) R.row(r) = vec3At(e["rotation"][r], "rotation").transpose();
      p.T_world_local = makePose(R, vec3At(e.at("center"), "center"));
      if (type == "box" || type == "plane") {
        p.type = type == "box" ? GtPrimitive::Type::kBox : GtPrimitive::Type::kPlane;
        const auto& s = e.at("size_mm");
        if (!s.is_array() || s.size() < 2) throw std::runtime_error("size_mm: expected 2 or 3 numbers");
        p.size = Vec3(s[0].get<double>(), s[1].get<double>(), s.size() > 2 ? s[2].get<double>() : 0.0) * 1e-3;
      } else if (type == "cylinder") {
        p.type = GtPrimitive::Type::kCylinder;
        p.radius = e.at("radius_mm").get<double>() * 1e-3;
        p.height = e.at("height_mm").get<double>() * 1e-3;
      } else {
        throw std::runtime_error("unknown type '" + type + "'");
      }
      p.object = std::find(objects.begin(), objects.end(), p.name) != objects.end();
      out.push_back(p);
    } catch (const std::exception& ex) {
      throw std::runtime_error(where + ": " + ex.what());
    }
  }
  return out;
}

void CloudEvalOptions::check() const {
  if (!(density_radius_m > 0)) throw std::invalid_argument("CloudEvalOptions.density_radius_m must be > 0");
  if (!(roughness_radius_m > 0)) throw std::invalid_argument("CloudEvalOptions.roughness_radius_m must be > 0");
  if (roughness_min_neighbors < 3) throw std::invalid_argument("CloudEvalOptions.roughness_min_neighbors must be >= 3");
  if (!(object_band_m > 0)) throw std::invalid_argument("CloudEvalOptions.object_band_m must be > 0");
  if (!(face_band_m > 0)) throw std::invalid_argument("CloudEvalOptions.face_band_m must be > 0");
  if (face_margin_m < 0) throw std::invalid_argument("CloudEvalOptions.face_margin_m must be >= 0");
  if (face_min_points < 3) throw std::invalid_argument("CloudEvalOptions.face_min_points must be >= 3");
}

Distribution distributionOf(std::vector<double> v) {
  Distribution d;
  d.n = v.size();
  if (v.empty()) return d;
  std::sort(v.begin(), v.end());
  double s = 0, s2 = 0;
  for (double x : v) {
    s += x;
    s2 += x * x;
  }
  d.mean = s / v.size();
  d.rms = std::sqrt(s2 / v.size());
  d.median = v[v.size() / 2];
  d.p95 = v[std::min(v.size() - 1, static_cast<std::size_t>(0.95 * v.size()))];
  d.max = v.back();
  return d;
}

bool fitPlanePca(const std::vector<Vec3>& points, Vec3* n, double* d, double* rms, int rounds) {
  std::vector<Vec3> cur = points;
  for (int round = 0; round <= rounds; ++round) {
    if (cur.size() < 3) return false;
    Vec3 mean = Vec3::Zero();
    for (const auto& p : cur) mean += p;
    mean /= static_cast<double>(cur.size());
    Mat3 cov = Mat3::Zero();
    for (const auto& p : cur) cov += (p - mean) * (p - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Mat3> es(cov);
    *n = es.eigenvectors().col(0).normalized();
    *d = -n->dot(mean);
    double s2 = 0;
    for (const auto& p : cur) s2 += std::pow(n->dot(p) + *d, 2);
    *rms = std::sqrt(s2 / cur.size());
    if (round == rounds) break;
    std::vector<Vec3> keep;
    for (const auto& p : cur)
      if (std::abs(n->dot(p) + *d) <= 3.0 * *rms) keep.push_back(p);
    if (keep.size() == cur.size()) break;
    cur.swap(keep);
  }
  return true;
}

namespace {

// The box's three dimensions, each between its two opposite faces.
void measureBox(const std::vector<Eigen::Vector3f>& xyz, const GtPrimitive& box, const CloudEvalOptions& o,
                std::vector<DimensionResult>* out) {
  const Pose T_inv = box.T_world_local.inverse();
  const Vec3 h = 0.5 * box.size;
  std::vector<std::vector<Vec3>> face(6);  // +x -x +y -y +z -z
  for (const auto& pf : xyz) {
    const Vec3 p = pf.cast<double>();
    const Vec3 q = T_inv * p;
    for (int a = 0; a < 3; ++a) {
      bool inside = true;
      for (int b = 0; b < 3 && inside; ++b)
        if (b != a && std::abs(q(b)) > h(b) - o.face_margin_m) inside = false;
      if (!inside) continue;
      if (std::abs(q(a) - h(a)) < o.face_band_m) face[2 * a].push_back(p);
      if (std::abs(q(a) + h(a)) < o.face_band_m) face[2 * a + 1].push_back(p);
    }
  }
  // Axis names by extent: largest = length, middle = width, smallest = thickness.
  std::array<int, 3> order{0, 1, 2};
  std::sort(order.begin(), order.end(), [&](int a, int b) { return box.size(a) > box.size(b); });
  const char* names[3] = {"length", "width", "thickness"};
  for (int rank = 0; rank < 3; ++rank) {
    const int a = order[rank];
    DimensionResult r;
    r.primitive = box.name;
    r.axis = names[rank];
    r.true_m = box.size(a);
    r.points_a = face[2 * a].size();
    r.points_b = face[2 * a + 1].size();
    r.measured_m = r.error_m = std::numeric_limits<double>::quiet_NaN();
    Vec3 na, nb;
    double da, db;
    if (r.points_a < static_cast<std::size_t>(o.face_min_points) ||
        r.points_b < static_cast<std::size_t>(o.face_min_points) || !fitPlanePca(face[2 * a], &na, &da, &r.rms_a_m) ||
        !fitPlanePca(face[2 * a + 1], &nb, &db, &r.rms_b_m)) {
      out->push_back(r);  // not measured: a face is not (well enough) sampled
      continue;
    }
    auto centroid = [](const std::vector<Vec3>& v) {
      Vec3 c = Vec3::Zero();
      for (const auto& p : v) c += p;
      return Vec3(c / static_cast<double>(v.size()));
    };
    const Vec3 ca = centroid(face[2 * a]), cb = centroid(face[2 * a + 1]);
    // Centroid separation along the point-count-weighted mean normal: a sparsely sampled face whose
    // fitted plane tilts does not get its tilt multiplied by the other face's lever arm.
    if (na.dot(nb) < 0) nb = -nb;
    const Vec3 n = (static_cast<double>(r.points_a) * na + static_cast<double>(r.points_b) * nb).normalized();
    r.measured_m = std::abs((ca - cb).dot(n));
    r.measured = true;
    r.error_m = r.measured_m - r.true_m;
    r.normal_angle_deg = std::acos(std::min(1.0, std::abs(na.dot(nb)))) * 180.0 / kPi;
    out->push_back(r);
  }
}

}  // namespace

CloudMetrics evaluateCloud(const std::vector<Eigen::Vector3f>& xyz, const std::vector<GtPrimitive>& gt,
                           const CloudEvalOptions& o) {
  o.check();
  CloudMetrics m;
  m.points = xyz.size();
  if (xyz.empty()) return m;

  // Ground-truth distances; object points.
  std::vector<char> is_object(xyz.size(), gt.empty() ? 1 : 0);
  bool any_object = false;
  for (const auto& p : gt) any_object |= p.object;
  if (!gt.empty()) {
    std::vector<double> dist(xyz.size()), dist_obj;
    for (std::size_t i = 0; i < xyz.size(); ++i) {
      const Vec3 p = xyz[i].cast<double>();
      double best = std::numeric_limits<double>::infinity(), best_obj = best;
      for (const auto& g : gt) {
        const double d = g.distance(p);
        best = std::min(best, d);
        if (g.object) best_obj = std::min(best_obj, d);
      }
      dist[i] = best;
      if (best_obj <= o.object_band_m) {
        is_object[i] = 1;
        dist_obj.push_back(best);
      }
    }
    m.gt_distance_m = distributionOf(dist);
    if (any_object) m.gt_distance_object_m = distributionOf(dist_obj);
    else std::fill(is_object.begin(), is_object.end(), 1);
  }
  std::vector<std::size_t> queries;
  for (std::size_t i = 0; i < xyz.size(); ++i)
    if (is_object[i]) queries.push_back(i);
  m.object_points = queries.size();
  if (o.max_queries > 0 && queries.size() > o.max_queries) {
    std::vector<std::size_t> sub;
    const double stride = static_cast<double>(queries.size()) / o.max_queries;
    for (std::size_t k = 0; k < o.max_queries; ++k) sub.push_back(queries[static_cast<std::size_t>(k * stride)]);
    queries.swap(sub);
  }

  // Density and roughness from radius neighbourhoods in the whole cloud.
  auto pc = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  pc->resize(xyz.size());
  for (std::size_t i = 0; i < xyz.size(); ++i) (*pc)[i] = pcl::PointXYZ(xyz[i].x(), xyz[i].y(), xyz[i].z());
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(pc);
  std::vector<double> density, rough;
  std::vector<int> idx;
  std::vector<float> d2;
  std::vector<Vec3> nb;
  const double area = kPi * o.density_radius_m * o.density_radius_m;
  for (std::size_t qi : queries) {
    const pcl::PointXYZ& q = (*pc)[qi];
    const int n = tree.radiusSearch(q, o.density_radius_m, idx, d2);
    density.push_back(n / area);  // the query point counts (CloudCompare's convention)
    if (o.roughness_radius_m != o.density_radius_m) tree.radiusSearch(q, o.roughness_radius_m, idx, d2);
    nb.clear();
    for (int j : idx)
      if (static_cast<std::size_t>(j) != qi) nb.push_back(xyz[static_cast<std::size_t>(j)].cast<double>());
    if (static_cast<int>(nb.size()) < o.roughness_min_neighbors) continue;
    Vec3 normal;
    double dd, rms;
    if (!fitPlanePca(nb, &normal, &dd, &rms, 0)) continue;
    rough.push_back(std::abs(normal.dot(xyz[qi].cast<double>()) + dd));
  }
  m.density_per_m2 = distributionOf(density);
  m.roughness_m = distributionOf(rough);

  for (const auto& g : gt)
    if (g.object && g.type == GtPrimitive::Type::kBox) measureBox(xyz, g, o, &m.dimensions);
  return m;
}

}  // namespace crackscan::cloud
