#include "cloud/clean.h"

#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <stdexcept>
#include <thread>
#include <unordered_map>

namespace crackscan::cloud {
namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr toPcl(const io::PointCloud& c) {
  auto out = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  out->resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) (*out)[i] = pcl::PointXYZ(c.xyz[i].x(), c.xyz[i].y(), c.xyz[i].z());
  return out;
}

}  // namespace

void CleanOptions::check() const {
  if (crop_box && (crop_box->min.array() > crop_box->max.array()).any())
    throw std::invalid_argument("CleanOptions.crop_box: min must not exceed max");
  if (!crop_path.empty() && !(crop_path_radius > 0))
    throw std::invalid_argument("CleanOptions.crop_path_radius must be > 0");
  if (sor_k < 0) throw std::invalid_argument("CleanOptions.sor_k must be >= 0 (0 = off)");
  if (!(sor_std_ratio > 0)) throw std::invalid_argument("CleanOptions.sor_std_ratio must be > 0");
  if (mls && !(mls_radius > 0)) throw std::invalid_argument("CleanOptions.mls_radius must be > 0");
  if (mls && (mls_order < 0 || mls_order > 4)) throw std::invalid_argument("CleanOptions.mls_order must be in 0..4");
  if (voxel_size < 0) throw std::invalid_argument("CleanOptions.voxel_size must be >= 0");
  if (normal_k < 3) throw std::invalid_argument("CleanOptions.normal_k must be >= 3");
  if (threads < 0) throw std::invalid_argument("CleanOptions.threads must be >= 0 (0 = all cores)");
}

io::PointCloud selectPoints(const io::PointCloud& c, const std::vector<int>& idx) {
  io::PointCloud out;
  out.types = c.types;
  out.xyz.reserve(idx.size());
  for (int i : idx) out.xyz.push_back(c.xyz.at(static_cast<std::size_t>(i)));
  for (const auto& [name, values] : c.fields) {
    std::vector<double> v;
    v.reserve(idx.size());
    for (int i : idx) v.push_back(values[static_cast<std::size_t>(i)]);
    out.fields[name] = std::move(v);
  }
  return out;
}

CleanResult cleanCloud(const io::PointCloud& input, const CleanOptions& o) {
  o.check();
  const auto t0 = std::chrono::steady_clock::now();
  CleanResult r;
  r.input_points = input.size();

  // 1. Crop (box, then distance to the camera/rig path, via a kd-tree over the path samples).
  std::vector<int> keep;
  keep.reserve(input.size());
  pcl::KdTreeFLANN<pcl::PointXYZ> path_tree;
  if (!o.crop_path.empty()) {
    auto path = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& p : o.crop_path) path->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    path_tree.setInputCloud(path);
  }
  std::vector<int> nn(1);
  std::vector<float> nd(1);
  for (std::size_t i = 0; i < input.size(); ++i) {
    const auto& p = input.xyz[i];
    if (!p.allFinite()) continue;
    if (o.crop_box && ((p.cast<double>().array() < o.crop_box->min.array()).any() ||
                       (p.cast<double>().array() > o.crop_box->max.array()).any()))
      continue;
    if (!o.crop_path.empty()) {
      path_tree.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), 1, nn, nd);
      if (nd[0] > o.crop_path_radius * o.crop_path_radius) continue;
    }
    keep.push_back(static_cast<int>(i));
  }
  io::PointCloud cur = selectPoints(input, keep);
  r.after_crop = cur.size();

  // 2. Statistical Outlier Removal.
  if (o.sor_k > 0 && cur.size() > static_cast<std::size_t>(o.sor_k)) {
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(toPcl(cur));
    sor.setMeanK(o.sor_k);
    sor.setStddevMulThresh(o.sor_std_ratio);
    pcl::Indices inliers;
    sor.filter(inliers);
    cur = selectPoints(cur, std::vector<int>(inliers.begin(), inliers.end()));
  }
  r.after_sor = cur.size();

  // 3. MLS: fit a local polynomial and project every point onto it; normals come with it.
  std::vector<double> nx, ny, nz;
  if (o.mls && cur.size() > 10) {
    pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal> mls;
    auto src = toPcl(cur);
    mls.setInputCloud(src);
    mls.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    mls.setSearchRadius(o.mls_radius);
    mls.setPolynomialOrder(o.mls_order);
    mls.setComputeNormals(true);
    mls.setProjectionMethod(pcl::MLSResult::ORTHOGONAL);
    mls.setUpsamplingMethod(pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal>::NONE);
    mls.setNumberOfThreads(o.threads > 0 ? static_cast<unsigned>(o.threads)
                                         : std::max(1u, std::thread::hardware_concurrency()));
    pcl::PointCloud<pcl::PointNormal> smoothed;
    mls.process(smoothed);
    const auto corr = mls.getCorrespondingIndices();
    // With several threads MLS appends its results in thread order; putting them back in input
    // order makes the cleaned cloud (and every later stage) the same from run to run.
    std::vector<std::size_t> order(smoothed.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return corr->indices[a] < corr->indices[b]; });
    std::vector<int> idx;
    idx.reserve(order.size());
    for (std::size_t i : order) idx.push_back(corr->indices[i]);
    io::PointCloud out = selectPoints(cur, idx);
    for (std::size_t k = 0; k < order.size(); ++k) {
      const auto& q = smoothed[order[k]];
      out.xyz[k] = q.getVector3fMap();
      nx.push_back(q.normal_x);
      ny.push_back(q.normal_y);
      nz.push_back(q.normal_z);
    }
    cur = std::move(out);
  } else if (cur.size() >= static_cast<std::size_t>(o.normal_k)) {
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne;
    ne.setInputCloud(toPcl(cur));
    ne.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    ne.setKSearch(o.normal_k);
    pcl::PointCloud<pcl::Normal> normals;
    ne.compute(normals);
    for (const auto& n : normals) {
      nx.push_back(n.normal_x);
      ny.push_back(n.normal_y);
      nz.push_back(n.normal_z);
    }
  }
  r.after_mls = cur.size();

  // 4. Voxel thinning: keep the point closest to each voxel's centroid (so fields stay real samples).
  if (o.voxel_size > 0 && cur.size() > 0) {
    struct Cell { Eigen::Vector3d sum = Eigen::Vector3d::Zero(); int n = 0; std::vector<int> members; };
    std::unordered_map<std::uint64_t, Cell> cells;
    auto key = [&](const Eigen::Vector3f& p) {
      const auto q = (p.cast<double>() / o.voxel_size).array().floor().cast<std::int64_t>();
      return (static_cast<std::uint64_t>(q.x() & 0x1FFFFF) << 42) | (static_cast<std::uint64_t>(q.y() & 0x1FFFFF) << 21) |
             static_cast<std::uint64_t>(q.z() & 0x1FFFFF);
    };
    for (std::size_t i = 0; i < cur.size(); ++i) {
      auto& c = cells[key(cur.xyz[i])];
      c.sum += cur.xyz[i].cast<double>();
      ++c.n;
      c.members.push_back(static_cast<int>(i));
    }
    std::vector<int> idx;
    for (auto& [k, c] : cells) {
      const Eigen::Vector3d mean = c.sum / c.n;
      int best = c.members.front();
      double bd = 1e30;
      for (int m : c.members) {
        const double d = (cur.xyz[m].cast<double>() - mean).squaredNorm();
        if (d < bd) { bd = d; best = m; }
      }
      idx.push_back(best);
    }
    std::sort(idx.begin(), idx.end());
    if (!nx.empty()) {
      std::vector<double> a, b, c;
      for (int i : idx) { a.push_back(nx[i]); b.push_back(ny[i]); c.push_back(nz[i]); }
      nx.swap(a); ny.swap(b); nz.swap(c);
    }
    cur = selectPoints(cur, idx);
  }
  r.after_voxel = cur.size();
  if (nx.size() == cur.size() && !nx.empty()) {
    cur.setField("nx", nx);
    cur.setField("ny", ny);
    cur.setField("nz", nz);
  }
  r.cloud = std::move(cur);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace crackscan::cloud
