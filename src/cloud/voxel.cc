#include "cloud/voxel.h"

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/voxel_key.h"

namespace crackscan::cloud {

io::PointCloud voxelThin(const io::PointCloud& cloud, double leaf_m) {
  if (!(leaf_m > 0)) throw std::invalid_argument("voxelThin: leaf must be > 0 [m], got " + std::to_string(leaf_m));
  struct Acc {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::uint32_t n = 0;
  };
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::unordered_map<std::uint64_t, std::uint32_t> index;
  index.reserve(cloud.size() / 4 + 16);
  std::vector<Acc> acc;
  std::vector<std::uint32_t> of(cloud.size(), kNone);
  const double inv = 1.0 / leaf_m;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.xyz[i];
    if (!p.allFinite()) continue;
    const std::uint64_t key = packVoxelKey(static_cast<std::int64_t>(std::floor(p.x() * inv)),
                                           static_cast<std::int64_t>(std::floor(p.y() * inv)),
                                           static_cast<std::int64_t>(std::floor(p.z() * inv)));
    auto [it, inserted] = index.emplace(key, static_cast<std::uint32_t>(acc.size()));
    if (inserted) acc.emplace_back();
    Acc& a = acc[it->second];
    a.sum += p.cast<double>();
    ++a.n;
    of[i] = it->second;
  }
  io::PointCloud out;
  out.types = cloud.types;
  out.xyz.resize(acc.size());
  for (std::size_t k = 0; k < acc.size(); ++k) out.xyz[k] = (acc[k].sum / acc[k].n).cast<float>();
  for (const auto& [name, values] : cloud.fields) {
    std::vector<double> sum(acc.size(), 0.0);
    if (name == "time") {
      std::vector<char> seen(acc.size(), 0);
      for (std::size_t i = 0; i < cloud.size(); ++i)
        if (of[i] != kNone && !seen[of[i]]) sum[of[i]] = values[i], seen[of[i]] = 1;
      out.setField(name, std::move(sum), cloud.typeOf(name));
      continue;
    }
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (of[i] != kNone) sum[of[i]] += values[i];
    for (std::size_t k = 0; k < acc.size(); ++k) sum[k] /= acc[k].n;
    out.setField(name, std::move(sum), cloud.typeOf(name));
  }
  return out;
}

}  // namespace crackscan::cloud
