#include "lio/voxel_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace crackscan::lio {
namespace {

constexpr int kBits = 21;  // +-1e6 cells per axis
constexpr std::int64_t kOffset = 1 << (kBits - 1);

int floorDiv(double v, double inv) { return static_cast<int>(std::floor(v * inv)); }
int floorDivInt(int a, int b) { return a >= 0 ? a / b : -((-a - 1) / b) - 1; }

}  // namespace

std::uint64_t VoxelMap::packKey(int x, int y, int z) {
  const std::uint64_t mask = (1ULL << kBits) - 1;
  return ((static_cast<std::uint64_t>(x + kOffset) & mask) << (2 * kBits)) |
         ((static_cast<std::uint64_t>(y + kOffset) & mask) << kBits) |
         (static_cast<std::uint64_t>(z + kOffset) & mask);
}

VoxelMap::VoxelMap(double voxel, double cell, int max_average)
    : voxel_(voxel), cell_(cell), max_average_(max_average) {
  if (!(voxel > 0) || !(cell > 0) || cell < voxel || max_average < 1 || max_average > 65535) {
    throw std::invalid_argument("VoxelMap: need 0 < voxel <= cell (voxel=" + std::to_string(voxel) +
                                ", cell=" + std::to_string(cell) + ") and max_average in [1, 65535]");
  }
  // Cells are whole multiples of voxels so a voxel (and its running mean) never straddles cells.
  ratio_ = std::max(1, static_cast<int>(std::lround(cell / voxel)));
  cell_ = ratio_ * voxel_;
  inv_voxel_ = 1.0 / voxel_;
  inv_cell_ = 1.0 / cell_;
}

std::size_t VoxelMap::insert(const std::vector<Vec3>& points) {
  std::size_t added = 0;
  for (const Vec3& p : points) {
    if (!p.allFinite()) continue;
    const int vx = floorDiv(p.x(), inv_voxel_), vy = floorDiv(p.y(), inv_voxel_),
              vz = floorDiv(p.z(), inv_voxel_);
    const std::uint64_t vkey = packKey(vx, vy, vz);
    const std::uint64_t ckey = packKey(floorDivInt(vx, ratio_), floorDivInt(vy, ratio_), floorDivInt(vz, ratio_));
    Cell& c = cells_[ckey];
    auto it = std::find(c.voxel_keys.begin(), c.voxel_keys.end(), vkey);
    if (it == c.voxel_keys.end()) {
      c.pts.push_back(p.cast<float>());
      c.voxel_keys.push_back(vkey);
      c.counts.push_back(1);
      ++num_points_;
      ++added;
    } else {
      const std::size_t j = static_cast<std::size_t>(it - c.voxel_keys.begin());
      if (c.counts[j] >= max_average_) continue;
      const double w = 1.0 / (c.counts[j] + 1);
      c.pts[j] = (c.pts[j].cast<double>() * (1.0 - w) + p * w).cast<float>();
      ++c.counts[j];
    }
  }
  return added;
}

void VoxelMap::knn(const Vec3& query, int k, double max_radius, std::vector<Neighbor>& out) const {
  out.clear();
  if (k <= 0 || cells_.empty()) return;
  const double r2max = max_radius * max_radius;
  const int cx = floorDivInt(floorDiv(query.x(), inv_voxel_), ratio_),
            cy = floorDivInt(floorDiv(query.y(), inv_voxel_), ratio_),
            cz = floorDivInt(floorDiv(query.z(), inv_voxel_), ratio_);
  // A point in shell s (Chebyshev distance s in cells) is at least (s - 1) * cell away, so after
  // shell s every unseen point is >= s * cell away.
  const int max_shell = static_cast<int>(std::floor(max_radius * inv_cell_)) + 1;
  out.reserve(static_cast<std::size_t>(k) + 1);
  auto consider = [&](const Cell& c) {
    for (const auto& pf : c.pts) {
      const Vec3 p = pf.cast<double>();
      const double d2 = (p - query).squaredNorm();
      if (d2 > r2max) continue;
      if (static_cast<int>(out.size()) == k && d2 >= out.back().dist2) continue;
      Neighbor n{p, d2};
      auto pos = std::upper_bound(out.begin(), out.end(), d2,
                                  [](double v, const Neighbor& a) { return v < a.dist2; });
      out.insert(pos, n);
      if (static_cast<int>(out.size()) > k) out.pop_back();
    }
  };
  for (int s = 0; s <= max_shell; ++s) {
    for (int dx = -s; dx <= s; ++dx) {
      for (int dy = -s; dy <= s; ++dy) {
        const bool edge_xy = std::abs(dx) == s || std::abs(dy) == s;
        for (int dz = -s; dz <= s; dz += (edge_xy ? 1 : std::max(1, 2 * s))) {
          auto it = cells_.find(packKey(cx + dx, cy + dy, cz + dz));
          if (it != cells_.end()) consider(it->second);
        }
      }
    }
    const double bound = s * cell_;
    if (static_cast<int>(out.size()) == k && out.back().dist2 <= bound * bound) break;
    if (bound >= max_radius) break;
  }
}

std::vector<Vec3> VoxelMap::points() const {
  std::vector<Vec3> all;
  all.reserve(num_points_);
  for (const auto& kv : cells_)
    for (const auto& p : kv.second.pts) all.push_back(p.cast<double>());
  return all;
}

std::size_t VoxelMap::removeFarther(const Vec3& center, double radius) {
  std::size_t removed = 0;
  for (auto it = cells_.begin(); it != cells_.end();) {
    const Vec3 c = it->second.pts.empty() ? center : it->second.pts.front().cast<double>();
    if ((c - center).norm() > radius) {
      removed += it->second.pts.size();
      num_points_ -= it->second.pts.size();
      it = cells_.erase(it);
    } else {
      ++it;
    }
  }
  return removed;
}

std::vector<Vec3> voxelDownsample(const std::vector<Vec3>& points, double voxel) {
  std::vector<Vec3> out;
  if (!(voxel > 0)) {
    for (const auto& p : points)
      if (p.allFinite()) out.push_back(p);
    return out;
  }
  const double inv = 1.0 / voxel;
  std::vector<int> count;
  std::unordered_map<std::uint64_t, std::size_t> slot;
  slot.reserve(points.size());
  for (const Vec3& p : points) {
    if (!p.allFinite()) continue;
    const std::uint64_t key = VoxelMap::packKey(floorDiv(p.x(), inv), floorDiv(p.y(), inv), floorDiv(p.z(), inv));
    auto [it, inserted] = slot.try_emplace(key, out.size());
    if (inserted) {
      out.push_back(p);
      count.push_back(1);
    } else {
      out[it->second] += p;
      ++count[it->second];
    }
  }
  for (std::size_t i = 0; i < out.size(); ++i) out[i] /= count[i];
  return out;
}

}  // namespace crackscan::lio
