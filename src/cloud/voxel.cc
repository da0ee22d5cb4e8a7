#include "cloud/voxel.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/voxel_key.h"

namespace crackscan::cloud {

VoxelAccumulator::VoxelAccumulator(double leaf_m, std::vector<std::string> fields, std::vector<io::ScalarType> types)
    : inv_(1.0 / leaf_m), names_(std::move(fields)), types_(std::move(types)) {
  if (!(leaf_m > 0)) throw std::invalid_argument("voxel leaf must be > 0 [m], got " + std::to_string(leaf_m));
  if (names_.size() != types_.size()) throw std::invalid_argument("VoxelAccumulator: one type per field");
  for (std::size_t f = 0; f < names_.size(); ++f)
    if (names_[f] == "time") time_field_ = static_cast<int>(f);
}

std::uint32_t& VoxelAccumulator::slot(std::uint64_t key) {
  const std::size_t mask = slots_.size() - 1;
  std::size_t i = static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_);
  while (slots_[i] != 0 && keys_[i] != key) i = (i + 1) & mask;
  keys_[i] = key;
  return slots_[i];
}

void VoxelAccumulator::grow() {
  std::vector<std::uint64_t> keys = std::move(keys_);
  std::vector<std::uint32_t> slots = std::move(slots_);
  const std::size_t cap = slots.empty() ? 1024 : 2 * slots.size();
  keys_.assign(cap, 0);
  slots_.assign(cap, 0);
  shift_ = 64;
  for (std::size_t c = cap; c > 1; c >>= 1) --shift_;
  for (std::size_t i = 0; i < slots.size(); ++i)
    if (slots[i]) slot(keys[i]) = slots[i];
}

void VoxelAccumulator::add(const Eigen::Vector3f& p, const double* values) {
  if (released_) throw std::logic_error("VoxelAccumulator::add after releaseIndex()");
  if (!p.allFinite()) return;
  const std::uint64_t key = packVoxelKey(static_cast<std::int64_t>(std::floor(p.x() * inv_)),
                                         static_cast<std::int64_t>(std::floor(p.y() * inv_)),
                                         static_cast<std::int64_t>(std::floor(p.z() * inv_)));
  const std::size_t nf = names_.size();
  if (2 * (n_.size() + 1) > slots_.size()) grow();  // load factor <= 1/2
  std::uint32_t& s = slot(key);
  const bool inserted = s == 0;
  if (inserted) s = static_cast<std::uint32_t>(n_.size() + 1);
  const std::size_t v = s - 1;
  if (inserted) {
    sum_.emplace_back(Eigen::Vector3d::Zero());
    n_.push_back(0);
    values_.resize(values_.size() + nf, 0.0);
  }
  sum_[v] += p.cast<double>();
  double* acc = values_.data() + v * nf;
  for (std::size_t f = 0; f < nf; ++f) {
    if (static_cast<int>(f) == time_field_) {
      if (n_[v] == 0) acc[f] = values[f];
    } else {
      acc[f] += values[f];
    }
  }
  ++n_[v];
  ++added_;
}

void VoxelAccumulator::cloudRange(std::size_t first, std::size_t n, io::PointCloud& out) const {
  const std::size_t nf = names_.size();
  if (first + n > n_.size()) throw std::out_of_range("VoxelAccumulator::cloudRange beyond the last voxel");
  out = layout();
  out.xyz.resize(n);
  for (std::size_t k = 0; k < n; ++k) out.xyz[k] = (sum_[first + k] / n_[first + k]).cast<float>();
  for (std::size_t f = 0; f < nf; ++f) {
    std::vector<double> col(n);
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t v = first + k;
      col[k] = static_cast<int>(f) == time_field_ ? values_[v * nf + f] : values_[v * nf + f] / n_[v];
    }
    out.setField(names_[f], std::move(col), types_[f]);
  }
}

io::PointCloud VoxelAccumulator::layout() const {
  io::PointCloud out;
  for (std::size_t f = 0; f < names_.size(); ++f) out.setField(names_[f], {}, types_[f]);
  return out;
}

io::PointCloud VoxelAccumulator::cloud() const {
  io::PointCloud out;
  cloudRange(0, n_.size(), out);
  return out;
}

void VoxelAccumulator::releaseIndex() {
  keys_ = {};
  slots_ = {};
  released_ = true;
}

io::PointCloud voxelThin(const io::PointCloud& cloud, double leaf_m) {
  if (!(leaf_m > 0)) throw std::invalid_argument("voxelThin: leaf must be > 0 [m], got " + std::to_string(leaf_m));
  std::vector<std::string> names;
  std::vector<io::ScalarType> types;
  std::vector<const std::vector<double>*> columns;
  for (const auto& [name, values] : cloud.fields) {
    names.push_back(name);
    types.push_back(cloud.typeOf(name));
    columns.push_back(&values);
  }
  VoxelAccumulator acc(leaf_m, names, types);
  std::vector<double> row(columns.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    for (std::size_t f = 0; f < columns.size(); ++f) row[f] = (*columns[f])[i];
    acc.add(cloud.xyz[i], row.data());
  }
  io::PointCloud out = acc.cloud();
  out.types = cloud.types;
  return out;
}

}  // namespace crackscan::cloud
