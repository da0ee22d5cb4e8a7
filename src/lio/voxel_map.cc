#include "lio/voxel_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/voxel_key.h"

namespace crackscan::lio {
namespace {

int floorDiv(double v, double inv) { return static_cast<int>(std::floor(v * inv)); }
int floorDivInt(int a, int b) { return a >= 0 ? a / b : -((-a - 1) / b) - 1; }

}  // namespace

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

std::size_t VoxelMap::hashOf(std::uint64_t key) const {
  // splitmix-style mixing: the packed coordinates are highly regular
  key ^= key >> 31;
  key *= 0x7fb5d329728ea185ULL;
  key ^= key >> 27;
  return static_cast<std::size_t>(key) & (table_.size() - 1);
}

const VoxelMap::Slot* VoxelMap::findSlot(std::uint64_t key) const {
  if (table_.empty()) return nullptr;
  const std::size_t mask = table_.size() - 1;
  for (std::size_t h = hashOf(key);; h = (h + 1) & mask) {
    const Slot& s = table_[h];
    if (s.index == kEmptySlot) return nullptr;
    if (s.key == key) return &s;
  }
}

void VoxelMap::rehash(std::size_t capacity) {
  std::size_t cap = 64;
  while (cap < capacity) cap <<= 1;
  table_.assign(cap, Slot{});
  const std::size_t mask = cap - 1;
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    std::size_t h = hashOf(cell_keys_[i]);
    while (table_[h].index != kEmptySlot) h = (h + 1) & mask;
    table_[h] = {cell_keys_[i], cells_[i].pts.data(), static_cast<std::uint32_t>(cells_[i].pts.size()),
                 static_cast<std::uint32_t>(i)};
  }
}

std::size_t VoxelMap::slotFor(std::uint64_t key) {
  if (2 * (cells_.size() + 1) > table_.size()) rehash(4 * (cells_.size() + 1));
  const std::size_t mask = table_.size() - 1;
  std::size_t h = hashOf(key);
  for (; table_[h].index != kEmptySlot; h = (h + 1) & mask)
    if (table_[h].key == key) return h;
  table_[h] = {key, nullptr, 0, static_cast<std::uint32_t>(cells_.size())};
  cells_.emplace_back();
  cell_keys_.push_back(key);
  return h;
}

std::size_t VoxelMap::insert(const std::vector<Vec3>& points) {
  std::size_t added = 0;
  for (const Vec3& p : points) {
    if (!p.allFinite()) continue;
    const int vx = floorDiv(p.x(), inv_voxel_), vy = floorDiv(p.y(), inv_voxel_),
              vz = floorDiv(p.z(), inv_voxel_);
    const std::uint64_t vkey = packVoxelKey(vx, vy, vz);
    const std::uint64_t ckey = packVoxelKey(floorDivInt(vx, ratio_), floorDivInt(vy, ratio_), floorDivInt(vz, ratio_));
    Slot& slot = table_[slotFor(ckey)];
    Cell& c = cells_[slot.index];
    auto it = std::find(c.voxel_keys.begin(), c.voxel_keys.end(), vkey);
    if (it == c.voxel_keys.end()) {
      c.pts.push_back(p.cast<float>());
      c.voxel_keys.push_back(vkey);
      c.counts.push_back(1);
      slot.pts = c.pts.data();
      slot.n = static_cast<std::uint32_t>(c.pts.size());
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

std::size_t VoxelMap::refine(const std::vector<Vec3>& points) {
  std::size_t averaged = 0;
  for (const Vec3& p : points) {
    if (!p.allFinite()) continue;
    const int vx = floorDiv(p.x(), inv_voxel_), vy = floorDiv(p.y(), inv_voxel_),
              vz = floorDiv(p.z(), inv_voxel_);
    const std::uint64_t vkey = packVoxelKey(vx, vy, vz);
    const Slot* slot = findSlot(packVoxelKey(floorDivInt(vx, ratio_), floorDivInt(vy, ratio_), floorDivInt(vz, ratio_)));
    if (!slot) continue;
    Cell& c = cells_[slot->index];
    auto it = std::find(c.voxel_keys.begin(), c.voxel_keys.end(), vkey);
    if (it == c.voxel_keys.end()) continue;
    const std::size_t j = static_cast<std::size_t>(it - c.voxel_keys.begin());
    if (c.counts[j] >= max_average_) continue;
    const double w = 1.0 / (c.counts[j] + 1);
    c.pts[j] = (c.pts[j].cast<double>() * (1.0 - w) + p * w).cast<float>();
    ++c.counts[j];
    ++averaged;
  }
  return averaged;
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
  // The best k so far live in a small sorted array (k <= kMaxK; more use a vector): moving
  // (distance, pointer) pairs is cheaper than inserting Neighbor values into `out`.
  constexpr int kMaxK = 32;
  struct Cand {
    double d2;
    const Eigen::Vector3f* p;
  };
  Cand small[kMaxK];
  std::vector<Cand> large;
  Cand* best = small;
  if (k > kMaxK) {
    large.resize(static_cast<std::size_t>(k));
    best = large.data();
  }
  int count = 0;
  // worst: squared distance a candidate must beat (the k-th so far, or max_radius^2).
  double worst = r2max;
  bool full = false;
  auto consider = [&](const Slot& c) {
    for (std::uint32_t j = 0; j < c.n; ++j) {
      const Eigen::Vector3f& pf = c.pts[j];
      const double ddx = pf.x() - query.x(), ddy = pf.y() - query.y(), ddz = pf.z() - query.z();
      const double d2 = ddx * ddx + ddy * ddy + ddz * ddz;
      if (full ? d2 >= worst : d2 > worst) continue;
      // Insert after equal distances (stable, as upper_bound), dropping the k-th when full.
      int pos = full ? k - 1 : count++;
      while (pos > 0 && best[pos - 1].d2 > d2) {
        best[pos] = best[pos - 1];
        --pos;
      }
      best[pos] = {d2, &pf};
      full = count == k;
      if (full) worst = best[k - 1].d2;
    }
  };
  // Offsets of the query inside its cell, for lower bounds on the distance to other cells: a cell
  // whose box is farther than the current k-th neighbour (or max_radius) is skipped unlooked-up.
  const double ox = query.x() - cx * cell_, oy = query.y() - cy * cell_, oz = query.z() - cz * cell_;
  auto gap = [this](int d, double o) {
    if (d < 0) return o + (-d - 1) * cell_;
    if (d > 0) return (d - 1) * cell_ + (cell_ - o);
    return 0.0;
  };
  for (int s = 0; s <= max_shell; ++s) {
    for (int dx = -s; dx <= s; ++dx) {
      const double gx = gap(dx, ox), gx2 = gx * gx;
      if (gx2 > r2max) continue;
      for (int dy = -s; dy <= s; ++dy) {
        const double gy = gap(dy, oy), gxy2 = gx2 + gy * gy;
        if (gxy2 > r2max) continue;
        const bool edge_xy = std::abs(dx) == s || std::abs(dy) == s;
        for (int dz = -s; dz <= s; dz += (edge_xy ? 1 : std::max(1, 2 * s))) {
          const double gz = gap(dz, oz), g2 = gxy2 + gz * gz;
          if (g2 > r2max) continue;
          if (full && g2 >= worst) continue;
          if (const Slot* c = findSlot(packVoxelKey(cx + dx, cy + dy, cz + dz))) consider(*c);
        }
      }
    }
    // Every cell outside the (2s+1)^3 block is at least this far from the query.
    const double bound = std::min({ox, oy, oz, cell_ - ox, cell_ - oy, cell_ - oz}) + s * cell_;
    if (full && worst <= bound * bound) break;
    if (bound >= max_radius) break;
  }
  out.resize(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) out[static_cast<std::size_t>(i)] = {best[i].p->cast<double>(), best[i].d2};
}

std::vector<Vec3> VoxelMap::points() const {
  std::vector<Vec3> all;
  all.reserve(num_points_);
  for (const Cell& c : cells_)
    for (const auto& p : c.pts) all.push_back(p.cast<double>());
  return all;
}

void VoxelMap::pointsWithin(const Vec3& center, double radius, std::vector<Vec3>& out) const {
  out.clear();
  if (!(radius > 0) || cells_.empty() || !center.allFinite()) return;
  const double r2 = radius * radius;
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = floorDivInt(floorDiv(center(a) - radius, inv_voxel_), ratio_);
    hi[a] = floorDivInt(floorDiv(center(a) + radius, inv_voxel_), ratio_);
  }
  for (int x = lo[0]; x <= hi[0]; ++x)
    for (int y = lo[1]; y <= hi[1]; ++y)
      for (int z = lo[2]; z <= hi[2]; ++z) {
        const Slot* c = findSlot(packVoxelKey(x, y, z));
        if (!c) continue;
        for (std::uint32_t j = 0; j < c->n; ++j) {
          const Vec3 p = c->pts[j].cast<double>();
          if ((p - center).squaredNorm() <= r2) out.push_back(p);
        }
      }
}

std::size_t VoxelMap::removeFarther(const Vec3& center, double radius) {
  std::size_t removed = 0, kept = 0;
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    const Vec3 c = cells_[i].pts.empty() ? center : cells_[i].pts.front().cast<double>();
    if ((c - center).norm() > radius) {
      removed += cells_[i].pts.size();
      num_points_ -= cells_[i].pts.size();
      continue;
    }
    if (kept != i) {
      cells_[kept] = std::move(cells_[i]);
      cell_keys_[kept] = cell_keys_[i];
    }
    ++kept;
  }
  if (kept == cells_.size()) return removed;
  cells_.resize(kept);
  cell_keys_.resize(kept);
  rehash(4 * (kept + 1));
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
  // Open addressing with linear probing in a table kept per thread: a fresh std::unordered_map per
  // scan (bucket array + one node per voxel) cost more than the rest of the scan's preprocessing.
  // The table is sized from the previous call's voxel count and grown when half full.
  struct Entry {
    std::uint64_t key;
    std::uint32_t index;  // into out, kEmpty when free
  };
  constexpr std::uint32_t kEmpty = std::numeric_limits<std::uint32_t>::max();
  thread_local std::vector<Entry> table;
  thread_local std::vector<std::uint32_t> count;
  thread_local std::vector<std::uint64_t> vkeys;  // key of out[i]
  thread_local std::size_t last_voxels = 0;
  auto reset = [&](std::size_t want) {
    std::size_t cap = 1024;
    while (cap < 2 * want) cap <<= 1;
    table.assign(cap, Entry{0, kEmpty});
  };
  reset(std::min(points.size(), std::max<std::size_t>(last_voxels, 512)));
  std::size_t mask = table.size() - 1;
  count.clear();
  vkeys.clear();
  out.reserve(std::min(points.size(), last_voxels + last_voxels / 4 + 16));
  auto hashOf = [](std::uint64_t key) { return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ULL) >> 20); };
  // A sweep revisits the voxels of the previous columns (one column of 32 rings, then the next a
  // fraction of a degree on): a small direct-mapped cache of recent voxels (4 KB, stays in L1)
  // answers most points before the table, whose lines are mostly cache misses.
  constexpr std::size_t kRecent = 256;
  Entry recent[kRecent];
  for (auto& e : recent) e = {0, kEmpty};
  for (const Vec3& p : points) {
    if (!p.allFinite()) continue;
    const std::uint64_t key = packVoxelKey(floorDiv(p.x(), inv), floorDiv(p.y(), inv), floorDiv(p.z(), inv));
    const std::size_t hk = hashOf(key);
    Entry& r = recent[hk & (kRecent - 1)];
    if (r.index != kEmpty && r.key == key) {
      out[r.index] += p;
      ++count[r.index];
      continue;
    }
    std::size_t h = hk & mask;
    while (table[h].index != kEmpty && table[h].key != key) h = (h + 1) & mask;
    if (table[h].index != kEmpty) {
      const std::uint32_t idx = table[h].index;
      r = {key, idx};
      out[idx] += p;
      ++count[idx];
      continue;
    }
    const std::uint32_t idx = static_cast<std::uint32_t>(out.size());
    table[h] = {key, idx};
    r = {key, idx};
    out.push_back(p);
    count.push_back(1);
    vkeys.push_back(key);
    if (2 * out.size() > table.size()) {  // grow: re-insert the voxels found so far
      reset(2 * out.size());
      mask = table.size() - 1;
      for (std::size_t i = 0; i < out.size(); ++i) {
        std::size_t g = hashOf(vkeys[i]) & mask;
        while (table[g].index != kEmpty) g = (g + 1) & mask;
        table[g] = {vkeys[i], static_cast<std::uint32_t>(i)};
      }
    }
  }
  for (std::size_t i = 0; i < out.size(); ++i) out[i] /= count[i];
  last_voxels = out.size();
  return out;
}

}  // namespace crackscan::lio
