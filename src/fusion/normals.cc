#include "fusion/normals.h"

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace crackscan::fusion {
namespace {

constexpr std::int64_t kBits = 21;
constexpr std::int64_t kOffset = std::int64_t(1) << (kBits - 1);

std::int64_t cellCoord(float v, double cell) { return static_cast<std::int64_t>(std::floor(v / cell)); }

}  // namespace

std::int64_t VoxelNeighbours::key(std::int64_t x, std::int64_t y, std::int64_t z) const {
  const std::int64_t mask = (std::int64_t(1) << kBits) - 1;
  return (((x + kOffset) & mask) << (2 * kBits)) | (((y + kOffset) & mask) << kBits) | ((z + kOffset) & mask);
}

std::int64_t VoxelNeighbours::key(const Eigen::Vector3f& p) const {
  return key(cellCoord(p.x(), cell_), cellCoord(p.y(), cell_), cellCoord(p.z(), cell_));
}

VoxelNeighbours::VoxelNeighbours(const std::vector<Eigen::Vector3f>& points, int k, double cell_m) : points_(points) {
  if (points.empty()) return;
  if (cell_m <= 0) {
    // Start from the extent of the central 98 % of the points (robust to far outliers), then refine.
    std::vector<float> c[3];
    const std::size_t stride = std::max<std::size_t>(1, points.size() / 20000);
    for (std::size_t i = 0; i < points.size(); i += stride)
      if (points[i].allFinite())
        for (int a = 0; a < 3; ++a) c[a].push_back(points[i][a]);
    if (c[0].empty()) {
      build(1.0);
      return;
    }
    Eigen::Vector3d ext;
    for (int a = 0; a < 3; ++a) {
      std::sort(c[a].begin(), c[a].end());
      ext[a] = std::max(1e-3, static_cast<double>(c[a][c[a].size() * 99 / 100] - c[a][c[a].size() / 100]));
    }
    cell_m = std::cbrt(ext.prod() / static_cast<double>(points.size()));
    // Refine assuming a surface (points per cell ~ h^2): aim at k / 3 points per occupied cell,
    // so the 3x3x3 block (about 9 occupied cells on a surface) holds about 3 k points.
    const double target = std::max(1.0, k / 3.0);
    for (int it = 0; it < 12; ++it) {
      cell_ = cell_m;
      std::unordered_map<std::int64_t, std::uint32_t> count;
      count.reserve(points.size() / 4 + 16);
      for (const auto& p : points)
        if (p.allFinite()) ++count[key(p)];
      // Occupancy seen by a query point (sum c^2 / n), not per cell: with uneven density (LiDAR
      // rings, overlapping scans) the per-cell mean is dragged down by sparse cells and makes the
      // dense ones huge.
      double sum_sq = 0;
      for (const auto& [key_, c] : count) sum_sq += static_cast<double>(c) * c;
      const double mean = sum_sq / std::max(1.0, static_cast<double>(points.size()));
      const double factor = std::clamp(std::sqrt(target / mean), 1.0 / 16, 4.0);
      if (std::abs(factor - 1.0) < 0.1) break;
      cell_m *= factor;
    }
  }
  build(cell_m);
}

void VoxelNeighbours::build(double cell_m) {
  cell_ = cell_m;
  const std::size_t n = points_.size();
  std::vector<std::int64_t> keys(n);
  // Non-finite points are left out of the grid (they have no neighbours and are no neighbours).
  order_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (!points_[i].allFinite()) continue;
    keys[i] = key(points_[i]);
    order_.push_back(static_cast<std::uint32_t>(i));
  }
  const std::size_t m = order_.size();
  std::sort(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) { return keys[a] < keys[b]; });
  cells_.reserve(n / 4 + 16);
  for (std::size_t b = 0; b < m;) {
    std::size_t e = b + 1;
    while (e < m && keys[order_[e]] == keys[order_[b]]) ++e;
    cells_[keys[order_[b]]] = {static_cast<std::uint32_t>(b), static_cast<std::uint32_t>(e)};
    b = e;
  }
}

void VoxelNeighbours::knn(std::size_t i, int k, std::vector<std::uint32_t>* out) const {
  out->clear();
  if (points_.empty() || !points_[i].allFinite()) return;
  const Eigen::Vector3f& q = points_[i];
  const std::int64_t cx = cellCoord(q.x(), cell_), cy = cellCoord(q.y(), cell_), cz = cellCoord(q.z(), cell_);
  thread_local std::vector<std::pair<float, std::uint32_t>> cand;
  cand.clear();
  for (std::int64_t dx = -1; dx <= 1; ++dx)
    for (std::int64_t dy = -1; dy <= 1; ++dy)
      for (std::int64_t dz = -1; dz <= 1; ++dz) {
        const auto it = cells_.find(key(cx + dx, cy + dy, cz + dz));
        if (it == cells_.end()) continue;
        for (std::uint32_t j = it->second.first; j < it->second.second; ++j) {
          const std::uint32_t idx = order_[j];
          if (idx == i) continue;
          cand.emplace_back((points_[idx] - q).squaredNorm(), idx);
        }
      }
  const std::size_t kk = std::min<std::size_t>(static_cast<std::size_t>(k), cand.size());
  std::partial_sort(cand.begin(), cand.begin() + kk, cand.end());
  for (std::size_t j = 0; j < kk; ++j) out->push_back(cand[j].second);
}

NormalsResult estimateNormals(const std::vector<Eigen::Vector3f>& points, int k) {
  NormalsResult res;
  const std::size_t n = points.size();
  res.normals.assign(n, Eigen::Vector3f::Zero());
  if (n < 3) {
    res.failed = n;
    return res;
  }
  const VoxelNeighbours grid(points, k);
  res.cell_m = grid.cellSize();
  std::vector<float> nearest(n, -1.f);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
    std::vector<std::uint32_t> nb;
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      grid.knn(i, k, &nb);
      if (!nb.empty()) nearest[i] = (points[nb[0]] - points[i]).norm();
      if (nb.size() < 2) continue;
      Eigen::Vector3d mean = points[i].cast<double>();
      for (auto j : nb) mean += points[j].cast<double>();
      mean /= static_cast<double>(nb.size() + 1);
      Eigen::Matrix3d C = (points[i].cast<double>() - mean) * (points[i].cast<double>() - mean).transpose();
      for (auto j : nb) {
        const Eigen::Vector3d d = points[j].cast<double>() - mean;
        C += d * d.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
      if (es.info() != Eigen::Success) continue;
      res.normals[i] = es.eigenvectors().col(0).cast<float>().normalized();
    }
  });
  std::vector<float> valid;
  valid.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (res.normals[i].squaredNorm() == 0) ++res.failed;
    if (nearest[i] >= 0) valid.push_back(nearest[i]);
  }
  if (!valid.empty()) {
    std::nth_element(valid.begin(), valid.begin() + valid.size() / 2, valid.end());
    res.median_spacing_m = valid[valid.size() / 2];
  }
  return res;
}

double medianPointSpacing(const std::vector<Eigen::Vector3f>& points, std::size_t samples) {
  if (points.size() < 2) return 0.0;
  const VoxelNeighbours grid(points, 6);
  const std::size_t stride = std::max<std::size_t>(1, points.size() / std::max<std::size_t>(1, samples));
  std::vector<float> d;
  std::vector<std::uint32_t> nb;
  for (std::size_t i = 0; i < points.size(); i += stride) {
    grid.knn(i, 1, &nb);
    if (!nb.empty()) d.push_back((points[nb[0]] - points[i]).norm());
  }
  if (d.empty()) return 0.0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

std::size_t orientNormalsTowards(const std::vector<Eigen::Vector3f>& points,
                                 const std::vector<Eigen::Vector3f>& origins,
                                 std::vector<Eigen::Vector3f>* normals) {
  if (origins.size() != points.size() || normals->size() != points.size())
    throw std::invalid_argument("orientNormalsTowards: " + std::to_string(points.size()) + " points, " +
                                std::to_string(origins.size()) + " origins, " + std::to_string(normals->size()) +
                                " normals");
  std::size_t flipped = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector3f& n = (*normals)[i];
    if (!origins[i].allFinite() || n.squaredNorm() == 0) continue;
    if (n.dot(origins[i] - points[i]) < 0) {
      n = -n;
      ++flipped;
    }
  }
  return flipped;
}

}  // namespace crackscan::fusion
