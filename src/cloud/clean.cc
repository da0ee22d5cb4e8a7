#include "cloud/clean.h"

#include <pcl/features/normal_3d_omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <unordered_map>

#include "cloud/crop.h"
#include "cloud/mls.h"
#include "cloud/voxel.h"
#include "core/profile.h"
#include "core/voxel_key.h"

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
  auto require = [](bool ok, const char* field, const std::string& why) {
    if (!ok) throw std::invalid_argument(std::string(field) + ": " + why);
  };
  require(crop == "none" || crop == "view" || crop == "path" || crop == "box", "crop",
          "must be view, path, box or none, got '" + crop + "'");
  require(view_max_depth_m > 0.1, "view_max_depth_m", "must be > 0.1 [m]");
  require(crop_path_radius_m > 0, "crop_path_radius_m", "must be > 0 [m]");
  if (crop == "box") {
    require(crop_box.size() == 6, "crop_box", "needs 6 numbers xmin ymin zmin xmax ymax zmax [m]");
    for (int i = 0; i < 3; ++i) require(crop_box[i] <= crop_box[i + 3], "crop_box", "min must not exceed max");
  }
  require(pre_voxel_m >= 0, "pre_voxel_m", "must be >= 0 [m] (0 = off)");
  require(sor_k >= 0, "sor_k", "must be >= 0 (0 = off)");
  require(sor_std_ratio > 0, "sor_std_ratio", "must be > 0");
  require(!mls || mls_radius_m > 0, "mls_radius_m", "must be > 0 [m]");
  require(!mls || (mls_order >= 0 && mls_order <= 4), "mls_order", "must be in 0..4");
  require(voxel_m >= 0, "voxel_m", "must be >= 0 [m]");
  require(normal_k >= 3, "normal_k", "must be >= 3");
  require(threads >= 0, "threads", "must be >= 0 (0 = all cores)");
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

namespace {
CleanResult cleanCloudOnThisArena(const io::PointCloud& input, const CleanOptions& o, const CameraTrack* track);
}  // namespace

std::vector<int> statisticalInliers(const io::PointCloud& cloud, int k, double std_ratio) {
  if (k < 1) throw std::invalid_argument("statisticalInliers: k must be >= 1");
  const std::size_t n = cloud.size();
  if (n <= static_cast<std::size_t>(k)) {
    std::vector<int> all(n);
    for (std::size_t i = 0; i < n; ++i) all[i] = static_cast<int>(i);
    return all;
  }
  pcl::search::KdTree<pcl::PointXYZ> tree(false);
  const auto pc = toPcl(cloud);
  tree.setInputCloud(pc);
  // Mean distance to the k nearest neighbours (the point itself, found first, left out), per point
  // on every core; a point whose search fails gets none and is neither counted nor kept.
  std::vector<float> mean_d(n, 0.0f);
  std::vector<char> found(n, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
    pcl::Indices nn(static_cast<std::size_t>(k) + 1);
    std::vector<float> d2(static_cast<std::size_t>(k) + 1);
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      if (!std::isfinite((*pc)[i].x) || !std::isfinite((*pc)[i].y) || !std::isfinite((*pc)[i].z)) continue;
      if (tree.nearestKSearch((*pc)[i], k + 1, nn, d2) == 0) continue;
      double sum = 0.0;
      for (int j = 1; j <= k; ++j) sum += std::sqrt(d2[static_cast<std::size_t>(j)]);
      mean_d[i] = static_cast<float>(sum / k);
      found[i] = 1;
    }
  });
  // Keep a point when its mean distance is at most mean + std_ratio * stddev over all points
  // (Rusu et al. 2008); the sums run in point order, so the threshold does not depend on threads.
  double sum = 0.0, sq_sum = 0.0;
  std::size_t valid = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!found[i]) continue;
    sum += mean_d[i];
    sq_sum += mean_d[i] * mean_d[i];
    ++valid;
  }
  std::vector<int> keep;
  if (valid < 2) return keep;
  const double mean = sum / static_cast<double>(valid);
  const double variance = (sq_sum - sum * sum / static_cast<double>(valid)) / (static_cast<double>(valid) - 1);
  const double threshold = mean + std_ratio * std::sqrt(variance);
  keep.reserve(valid);
  for (std::size_t i = 0; i < n; ++i)
    if (found[i] && mean_d[i] <= threshold) keep.push_back(static_cast<int>(i));
  return keep;
}

CleanResult cleanCloud(const io::PointCloud& input, const CleanOptions& o, const CameraTrack* track) {
  o.check();
  if (o.threads > 0) {
    tbb::task_arena arena(o.threads);
    return arena.execute([&] { return cleanCloudOnThisArena(input, o, track); });
  }
  return cleanCloudOnThisArena(input, o, track);
}

namespace {

CleanResult cleanCloudOnThisArena(const io::PointCloud& input, const CleanOptions& o, const CameraTrack* track) {
  if (o.needsTrajectory() && !track)
    throw std::invalid_argument("crop: " + o.crop + " needs the trajectory and the calibration (or crop none / box)");
  using Clock = std::chrono::steady_clock;
  const auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  auto t0 = Clock::now();
  CleanResult r;
  r.input_points = input.size();

  // 1. The view crop first (cheap per point), so the voxel thinning runs on what is kept.
  io::PointCloud cur;
  {
    ScopedStep step("cleaning/view crop");
    cur = o.crop == "view" ? cropToView(input, track->T_world_imu, track->calibration, o.view_max_depth_m) : input;
  }
  r.after_view_crop = cur.size();
  if (o.pre_voxel_m > 0) {
    ScopedStep step("cleaning/pre-voxel");
    cur = voxelThin(cur, o.pre_voxel_m);
  }
  r.after_pre_voxel = cur.size();
  r.crop_voxel_s = since(t0);
  t0 = Clock::now();

  // 2. Box, or distance to the camera path (a kd-tree over the path samples).
  std::vector<Vec3> crop_path;
  if (o.crop == "path") crop_path = cameraPath(track->T_world_imu, track->calibration);
  const bool box = o.crop == "box";
  const Eigen::Vector3d box_min = box ? Eigen::Vector3d(o.crop_box[0], o.crop_box[1], o.crop_box[2]) : Eigen::Vector3d::Zero();
  const Eigen::Vector3d box_max = box ? Eigen::Vector3d(o.crop_box[3], o.crop_box[4], o.crop_box[5]) : Eigen::Vector3d::Zero();
  std::vector<int> keep;
  keep.reserve(cur.size());
  pcl::KdTreeFLANN<pcl::PointXYZ> path_tree;
  if (!crop_path.empty()) {
    auto path = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& p : crop_path) path->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    path_tree.setInputCloud(path);
  }
  std::vector<int> nn(1);
  std::vector<float> nd(1);
  for (std::size_t i = 0; i < cur.size(); ++i) {
    const auto& p = cur.xyz[i];
    if (!p.allFinite()) continue;
    if (box && ((p.cast<double>().array() < box_min.array()).any() || (p.cast<double>().array() > box_max.array()).any()))
      continue;
    if (!crop_path.empty()) {
      path_tree.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), 1, nn, nd);
      if (nd[0] > o.crop_path_radius_m * o.crop_path_radius_m) continue;
    }
    keep.push_back(static_cast<int>(i));
  }
  cur = selectPoints(cur, keep);
  r.after_crop = cur.size();

  // 2. Statistical Outlier Removal.
  if (o.sor_k > 0 && cur.size() > static_cast<std::size_t>(o.sor_k)) {
    ScopedStep step("cleaning/SOR");
    cur = selectPoints(cur, statisticalInliers(cur, o.sor_k, o.sor_std_ratio));
  }
  r.after_sor = cur.size();

  // 3. MLS: fit a local polynomial and project every point onto it; normals come with it.
  std::vector<double> nx, ny, nz;
  if (o.mls && cur.size() > 10) {
    ScopedStep step("cleaning/MLS");
    MlsOptions mo;
    mo.radius_m = o.mls_radius_m;
    mo.order = o.mls_order;
    const MlsResult m = movingLeastSquares(cur.xyz, mo);
    io::PointCloud out = selectPoints(cur, std::vector<int>(m.kept.begin(), m.kept.end()));
    for (std::size_t k = 0; k < m.kept.size(); ++k) {
      out.xyz[k] = m.points[k];
      nx.push_back(m.normals[k].x());
      ny.push_back(m.normals[k].y());
      nz.push_back(m.normals[k].z());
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
  if (o.voxel_m > 0 && cur.size() > 0) {
    struct Cell { Eigen::Vector3d sum = Eigen::Vector3d::Zero(); int n = 0; std::vector<int> members; };
    std::unordered_map<std::uint64_t, Cell> cells;
    for (std::size_t i = 0; i < cur.size(); ++i) {
      auto& c = cells[voxelKeyOf(cur.xyz[i].cast<double>(), o.voxel_m)];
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
  r.seconds = since(t0);
  return r;
}

}  // namespace

}  // namespace crackscan::cloud
