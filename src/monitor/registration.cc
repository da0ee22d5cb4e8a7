#include "monitor/registration.h"

#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/sample_consensus_prerejective.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <unordered_map>

#include "core/voxel_key.h"

namespace crackscan::monitor {
namespace {

using CloudXYZ = pcl::PointCloud<pcl::PointXYZ>;
using CloudPN = pcl::PointCloud<pcl::PointNormal>;

/// PCL works in float: points are shifted by `origin` (the region's centre) so that millimetres
/// keep their digits far from the frame's origin.
CloudXYZ::Ptr toPcl(const std::vector<Vec3>& pts, const Vec3& origin) {
  auto c = pcl::make_shared<CloudXYZ>();
  c->reserve(pts.size());
  for (const Vec3& p : pts) {
    const Vec3 q = p - origin;
    c->push_back(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())));
  }
  return c;
}

/// Pose in the shifted frame -> pose in the original: T = Sh(o) T' Sh(-o).
Pose unshift(const Eigen::Matrix4f& M, const Vec3& origin) {
  Pose T = Pose::Identity();
  T.linear() = M.topLeftCorner<3, 3>().cast<double>();
  T.translation() = M.topRightCorner<3, 1>().cast<double>() + origin - T.linear() * origin;
  // Re-orthonormalise the float rotation.
  Eigen::JacobiSVD<Mat3> svd(T.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  T.linear() = svd.matrixU() * svd.matrixV().transpose();
  return T;
}
Eigen::Matrix4f shift(const Pose& T, const Vec3& origin) {
  Eigen::Matrix4f M = Eigen::Matrix4f::Identity();
  M.topLeftCorner<3, 3>() = T.linear().cast<float>();
  M.topRightCorner<3, 1>() = (T.linear() * origin + T.translation() - origin).cast<float>();
  return M;
}

std::vector<Vec3> transformed(const std::vector<Vec3>& pts, const Pose& T) {
  std::vector<Vec3> out;
  out.reserve(pts.size());
  for (const Vec3& p : pts) out.push_back(T * p);
  return out;
}

Vec3 centroid(const std::vector<Vec3>& pts) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : pts) c += p;
  return pts.empty() ? c : Vec3(c / static_cast<double>(pts.size()));
}

/// Candidate starts from the principal axes: R maps B's axes onto A's (4 proper sign choices).
std::vector<Pose> principalAxesStarts(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  auto axes = [](const std::vector<Vec3>& p, Vec3* c) {
    *c = centroid(p);
    Mat3 C = Mat3::Zero();
    for (const Vec3& q : p) C += (q - *c) * (q - *c).transpose();
    Eigen::SelfAdjointEigenSolver<Mat3> es(C);
    Mat3 E = es.eigenvectors();
    if (E.determinant() < 0) E.col(0) = -E.col(0);
    return E;
  };
  Vec3 ca, cb;
  const Mat3 Ea = axes(a, &ca), Eb = axes(b, &cb);
  std::vector<Pose> out;
  for (const Vec3 s : {Vec3(1, 1, 1), Vec3(-1, -1, 1), Vec3(-1, 1, -1), Vec3(1, -1, -1)}) {
    Pose T = Pose::Identity();
    T.linear() = Ea * s.asDiagonal() * Eb.transpose();
    T.translation() = ca - T.linear() * cb;
    out.push_back(T);
  }
  return out;
}

/// Short point-to-point ICP from `start`, then the share of B points within `inlier` of A.
double scoreStart(const CloudXYZ::Ptr& a, const CloudXYZ::Ptr& b, const pcl::KdTreeFLANN<pcl::PointXYZ>& tree_a,
                  const Vec3& origin, Pose* T, double voxel) {
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setInputSource(b);
  icp.setInputTarget(a);
  CloudXYZ out;
  for (const double d : {6.0 * voxel, 2.5 * voxel}) {
    icp.setMaxCorrespondenceDistance(d);
    icp.setMaximumIterations(30);
    icp.setTransformationEpsilon(1e-10);
    icp.align(out, shift(*T, origin));
    *T = unshift(icp.getFinalTransformation(), origin);
  }
  std::size_t in = 0;
  pcl::Indices nn(1);
  std::vector<float> d2(1);
  for (const auto& p : out.points)
    if (tree_a.nearestKSearch(p, 1, nn, d2) > 0 && d2[0] < static_cast<float>(1.5 * voxel * 1.5 * voxel)) ++in;
  return out.empty() ? 0.0 : static_cast<double>(in) / out.size();
}

CloudPN::Ptr withFeatures(const CloudXYZ::Ptr& c, const RegistrationOptions& o,
                          pcl::PointCloud<pcl::FPFHSignature33>::Ptr* features) {
  auto normals = pcl::make_shared<pcl::PointCloud<pcl::Normal>>();
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(c);
  ne.setRadiusSearch(o.normal_radius_m);
  ne.setViewPoint(0, 0, 0);
  ne.compute(*normals);
  auto pn = pcl::make_shared<CloudPN>();
  pn->resize(c->size());
  for (std::size_t i = 0; i < c->size(); ++i) {
    auto& q = (*pn)[i];
    q.x = (*c)[i].x;
    q.y = (*c)[i].y;
    q.z = (*c)[i].z;
    q.normal_x = (*normals)[i].normal_x;
    q.normal_y = (*normals)[i].normal_y;
    q.normal_z = (*normals)[i].normal_z;
  }
  *features = pcl::make_shared<pcl::PointCloud<pcl::FPFHSignature33>>();
  pcl::FPFHEstimationOMP<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> fe;
  fe.setInputCloud(pn);
  fe.setInputNormals(pn);
  fe.setRadiusSearch(o.feature_radius_m);
  fe.compute(**features);
  // Points without a normal (isolated) have NaN features: drop them from both.
  auto keep = pcl::make_shared<CloudPN>();
  auto fk = pcl::make_shared<pcl::PointCloud<pcl::FPFHSignature33>>();
  for (std::size_t i = 0; i < pn->size(); ++i) {
    bool ok = std::isfinite((*pn)[i].normal_x);
    for (float v : (**features)[i].histogram) ok = ok && std::isfinite(v);
    if (!ok) continue;
    keep->push_back((*pn)[i]);
    fk->push_back((**features)[i]);
  }
  *features = fk;
  return keep;
}

struct FineResult {
  Pose T;
  bool converged = false;
  double rms = 0, median = 0, overlap = 0, condition = 0;
  std::size_t na = 0, nb = 0;
};

/// GICP of B's region points onto A's, then residual, overlap and the conditioning of the
/// point-to-plane problem (eigenvalues of sum J^T J, J = [((p - c) x n) / L, n], L the radius).
FineResult fine(const std::vector<Vec3>& a, const std::vector<Vec3>& normals_a, const std::vector<Vec3>& b,
                const Box& region, const Pose& start, const RegistrationOptions& o) {
  FineResult r;
  r.T = start;
  // A's normals are re-estimated on the thinned cloud (voxel centroids have none of their own).
  std::vector<Vec3> ar, br;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (region.contains(a[i])) ar.push_back(a[i]);
  const Box loose = region.expanded(0.05);
  for (const Vec3& p : b)
    if (loose.contains(start * p)) br.push_back(p);
  ar = voxelThin(ar, o.fine_voxel_m);
  br = voxelThin(br, o.fine_voxel_m);
  // GICP's cost grows with the points; a stride keeps the spread over the whole region.
  auto stride = [&](std::vector<Vec3>& v) {
    const std::size_t k = (v.size() + o.fine_max_points - 1) / o.fine_max_points;
    if (k <= 1) return;
    std::vector<Vec3> t;
    for (std::size_t i = 0; i < v.size(); i += k) t.push_back(v[i]);
    v.swap(t);
  };
  stride(ar);
  stride(br);
  r.na = ar.size();
  r.nb = br.size();
  if (ar.size() < 50 || br.size() < 50) return r;
  const Vec3 origin = centroid(ar);
  auto pa = toPcl(ar, origin), pb = toPcl(br, origin);
  pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
  gicp.setInputSource(pb);
  gicp.setInputTarget(pa);
  gicp.setMaximumIterations(o.fine_iterations);
  gicp.setTransformationEpsilon(1e-12);
  gicp.setEuclideanFitnessEpsilon(1e-12);
  CloudXYZ out;
  Pose T = start;
  for (const double d : {2.5 * o.fine_max_distance_m, o.fine_max_distance_m}) {
    gicp.setMaxCorrespondenceDistance(d);
    gicp.align(out, shift(T, origin));
    if (!gicp.hasConverged()) break;
    T = unshift(gicp.getFinalTransformation(), origin);
    r.converged = true;
  }
  r.T = T;
  // Residual: point-to-plane distances to the plane fitted to A's nearest points.
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(pa);
  std::vector<double> dist;
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  double L = 0;
  for (const Vec3& p : ar) L = std::max(L, (p - origin).norm());
  L = std::max(L, 0.05);
  pcl::Indices nn;
  std::vector<float> d2;
  for (const Vec3& p : br) {
    const Vec3 q = T * p - origin;
    if (tree.nearestKSearch(pcl::PointXYZ(q.x(), q.y(), q.z()), 12, nn, d2) < 6) continue;
    if (d2[0] > o.fine_max_distance_m * o.fine_max_distance_m) continue;
    Vec3 c = Vec3::Zero();
    for (int k : nn) c += Vec3((*pa)[k].x, (*pa)[k].y, (*pa)[k].z);
    c /= nn.size();
    Mat3 C = Mat3::Zero();
    for (int k : nn) {
      const Vec3 e = Vec3((*pa)[k].x, (*pa)[k].y, (*pa)[k].z) - c;
      C += e * e.transpose();
    }
    const Vec3 n = Eigen::SelfAdjointEigenSolver<Mat3>(C).eigenvectors().col(0);
    const double d = std::abs(n.dot(q - c));  // to the plane of A's 12 neighbours
    if (d > o.residual_inlier_m) continue;
    dist.push_back(d);
    Eigen::Matrix<double, 6, 1> J;
    J.head<3>() = q.cross(n) / L;
    J.tail<3>() = n;
    H += J * J.transpose();
  }
  r.overlap = static_cast<double>(dist.size()) / br.size();
  if (dist.empty()) return r;
  double ss = 0;
  for (double d : dist) ss += d * d;
  r.rms = std::sqrt(ss / dist.size());
  std::nth_element(dist.begin(), dist.begin() + dist.size() / 2, dist.end());
  r.median = dist[dist.size() / 2];
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(H);
  r.condition = es.eigenvalues()(5) > 0 ? es.eigenvalues()(0) / es.eigenvalues()(5) : 0.0;
  return r;
}

}  // namespace

void RegistrationOptions::check() const {
  auto bad = [](const char* f, const char* why) { throw std::invalid_argument(std::string(f) + ": " + why); };
  if (!(coarse_voxel_m > 0)) bad("coarse_voxel_m", "must be positive");
  if (!(normal_radius_m > coarse_voxel_m)) bad("normal_radius_m", "must exceed coarse_voxel_m");
  if (!(feature_radius_m > normal_radius_m)) bad("feature_radius_m", "must exceed normal_radius_m");
  if (ransac_iterations < 0) bad("ransac_iterations", "must not be negative");
  if (!(ransac_inlier_m > 0)) bad("ransac_inlier_m", "must be positive");
  if (!(ransac_inlier_fraction > 0 && ransac_inlier_fraction <= 1)) bad("ransac_inlier_fraction", "must be in (0, 1]");
  if (!(fine_voxel_m > 0)) bad("fine_voxel_m", "must be positive");
  if (fine_max_points < 100) bad("fine_max_points", "must be at least 100");
  if (!(fine_max_distance_m > 0)) bad("fine_max_distance_m", "must be positive");
  if (fine_iterations < 1) bad("fine_iterations", "must be at least 1");
  if (!(member_margin_m >= 0)) bad("member_margin_m", "must not be negative");
  if (region_growth_steps < 0) bad("region_growth_steps", "must not be negative");
  if (!(min_condition >= 0 && min_condition < 1)) bad("min_condition", "must be in [0, 1)");
  if (!(residual_inlier_m > 0)) bad("residual_inlier_m", "must be positive");
  if (!(good_rms_m > 0)) bad("good_rms_m", "must be positive");
  if (!(good_overlap > 0 && good_overlap <= 1)) bad("good_overlap", "must be in (0, 1]");
  if (!(symmetry_tolerance >= 0 && symmetry_tolerance < 1)) bad("symmetry_tolerance", "must be in [0, 1)");
  if (!(mark_distance_m > 0)) bad("mark_distance_m", "must be positive");
}

std::vector<Vec3> voxelThin(const std::vector<Vec3>& points, double voxel_m) {
  if (!(voxel_m > 0)) throw std::invalid_argument("voxelThin: voxel_m must be positive");
  std::unordered_map<std::uint64_t, std::pair<Vec3, int>> cells;
  std::vector<std::uint64_t> order;
  for (const Vec3& p : points) {
    if (!p.allFinite()) continue;
    const std::uint64_t k = voxelKeyOf(p, voxel_m);
    auto [it, fresh] = cells.try_emplace(k, Vec3::Zero(), 0);
    if (fresh) order.push_back(k);
    it->second.first += p;
    ++it->second.second;
  }
  std::vector<Vec3> out;
  out.reserve(order.size());
  for (const auto& k : order) {
    const auto& c = cells[k];
    out.push_back(c.first / c.second);
  }
  return out;
}

RegistrationResult registerClouds(const std::vector<Vec3>& a, const std::vector<Vec3>& normals_a,
                                  const std::vector<Vec3>& b, const Box& member, const RegistrationOptions& o,
                                  const std::vector<Vec3>& marks_a, const std::vector<Vec3>& marks_b) {
  o.check();
  if (!normals_a.empty() && normals_a.size() != a.size())
    throw std::invalid_argument("registerClouds: normals_a must be empty or one per point of a");
  RegistrationResult res;
  const std::vector<Vec3> ac = voxelThin(a, o.coarse_voxel_m), bc = voxelThin(b, o.coarse_voxel_m);
  if (ac.size() < 30 || bc.size() < 30) {
    res.notes.push_back("too few points for registration (A " + std::to_string(ac.size()) + ", B " +
                        std::to_string(bc.size()) + " coarse voxels)");
    return res;
  }
  const Vec3 origin = centroid(ac);
  auto pa = toPcl(ac, origin), pb = toPcl(bc, origin);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree_a;
  tree_a.setInputCloud(pa);

  // Rival starts, each refined by a short ICP and scored by the share of B points on A.
  struct Start {
    Pose T;
    std::string method;
  };
  std::vector<Start> starts;
  if (o.ransac_iterations > 0) {
    pcl::PointCloud<pcl::FPFHSignature33>::Ptr fa, fb;
    auto na = withFeatures(pa, o, &fa), nb = withFeatures(pb, o, &fb);
    if (na->size() >= 10 && nb->size() >= 10) {
      pcl::SampleConsensusPrerejective<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> sac;
      sac.setInputSource(nb);
      sac.setSourceFeatures(fb);
      sac.setInputTarget(na);
      sac.setTargetFeatures(fa);
      sac.setMaximumIterations(o.ransac_iterations);
      sac.setNumberOfSamples(3);
      sac.setCorrespondenceRandomness(5);
      sac.setSimilarityThreshold(0.9f);
      sac.setMaxCorrespondenceDistance(o.ransac_inlier_m);
      sac.setInlierFraction(static_cast<float>(o.ransac_inlier_fraction));
      std::srand(o.seed);  // PCL samples with rand(): a fixed seed makes the result repeatable
      CloudPN aligned;
      sac.align(aligned);
      if (sac.hasConverged()) {
        res.ransac_found = true;
        starts.push_back({unshift(sac.getFinalTransformation(), origin), "fpfh-ransac"});
      }
    }
  }
  for (const Pose& T : principalAxesStarts(ac, bc)) starts.push_back({T, "principal-axes"});
  starts.push_back({Pose::Identity(), "identity"});
  // Each start refined and scored by geometry; a symmetric member (a slab on two supports) fits
  // as well turned by 180 deg, so starts within symmetry_tolerance of the best geometric score
  // are told apart by the crack marks: the share of B's marks that land on A's.
  struct Scored {
    Pose T;
    std::string method;
    double score = 0, marks = -1;
  };
  std::vector<Scored> scored;
  double best = -1;
  for (Start& s : starts) {
    Pose T = s.T;
    const double score = scoreStart(pa, pb, tree_a, origin, &T, o.coarse_voxel_m);
    scored.push_back({T, s.method, score});
    best = std::max(best, score);
  }
  std::vector<Vec3> marks_a_thin;
  if (!marks_a.empty() && !marks_b.empty()) marks_a_thin = voxelThin(marks_a, 0.25 * o.mark_distance_m);
  const std::vector<Vec3> marks_b_thin = marks_b.empty() ? marks_b : voxelThin(marks_b, 0.25 * o.mark_distance_m);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree_marks;
  if (!marks_a_thin.empty()) tree_marks.setInputCloud(toPcl(marks_a_thin, origin));
  const Scored* pick = nullptr;
  for (Scored& c : scored) {
    if (c.score < best - o.symmetry_tolerance) continue;
    if (!marks_a_thin.empty()) {
      std::size_t on = 0;
      pcl::Indices nn(1);
      std::vector<float> d2(1);
      for (const Vec3& m : marks_b_thin) {
        const Vec3 q = c.T * m - origin;
        if (tree_marks.nearestKSearch(pcl::PointXYZ(q.x(), q.y(), q.z()), 1, nn, d2) > 0 &&
            d2[0] <= o.mark_distance_m * o.mark_distance_m)
          ++on;
      }
      c.marks = static_cast<double>(on) / marks_b_thin.size();
    }
    if (!pick || c.marks > pick->marks + 1e-9 || (std::abs(c.marks - pick->marks) <= 1e-9 && c.score > pick->score + 1e-9))
      pick = &c;
  }
  res.T_a_b_coarse = pick->T;
  res.coarse_method = pick->method;
  res.coarse_marks = pick->marks;
  for (const Scored& c : scored)
    if (c.score >= best - o.symmetry_tolerance && (c.T.translation() - pick->T.translation()).norm() > 0.05 &&
        c.marks < pick->marks - 1e-9) {
      res.notes.push_back("a start fitting the geometry as well (" + c.method + ", marks " + std::to_string(c.marks) +
                          ") was rejected by the crack marks (" + std::to_string(pick->marks) + ")");
      break;
    }
  best = pick->score;
  res.coarse_score = best;

  // Fine on the member region; grown while the geometry leaves a direction unconstrained.
  double margin = o.member_margin_m;
  FineResult f;
  for (int step = 0; step <= o.region_growth_steps + 1; ++step) {
    const bool whole = !member.bounded() || step > o.region_growth_steps;
    res.region = whole ? Box{} : member.expanded(margin);
    f = fine(a, normals_a, b, res.region, res.T_a_b_coarse, o);
    if (whole || (f.converged && f.condition >= o.min_condition)) break;
    res.notes.push_back("member region with margin " + std::to_string(margin) + " m: condition " +
                        std::to_string(f.condition) + " below " + std::to_string(o.min_condition) + ", region grown");
    margin *= 2;
  }
  res.T_a_b = f.converged ? f.T : res.T_a_b_coarse;
  res.converged = f.converged;
  res.rms_m = f.rms;
  res.median_m = f.median;
  res.overlap = f.overlap;
  res.condition = f.condition;
  res.region_points_a = f.na;
  res.region_points_b = f.nb;
  const bool good = f.converged && f.rms <= o.good_rms_m && f.overlap >= o.good_overlap && f.condition >= o.min_condition;
  const bool fair = f.converged && f.rms <= 2 * o.good_rms_m && f.overlap >= 0.5 * o.good_overlap &&
                    f.condition >= 0.25 * o.min_condition;
  res.quality = good ? "good" : fair ? "fair" : "poor";
  if (!f.converged) res.notes.push_back("fine registration did not converge");
  if (f.rms > o.good_rms_m) res.notes.push_back("residual RMS " + std::to_string(f.rms * 1000) + " mm above " +
                                                std::to_string(o.good_rms_m * 1000) + " mm");
  if (f.overlap < o.good_overlap) res.notes.push_back("overlap " + std::to_string(f.overlap) + " below " +
                                                      std::to_string(o.good_overlap));
  if (f.condition < o.min_condition) res.notes.push_back("geometry leaves a direction weakly constrained (condition " +
                                                         std::to_string(f.condition) + ")");
  return res;
}

}  // namespace crackscan::monitor
