#include "calib/nid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace crackscan::calib {

void NidOptions::check() const {
  if (bins < 2 || bins > 1024) throw std::invalid_argument("NidOptions.bins: must be in [2, 1024], got " + std::to_string(bins));
}

JointHistogram::JointHistogram(const NidOptions& options) : opt_(options) {
  opt_.check();
  joint_.assign(static_cast<std::size_t>(opt_.bins) * opt_.bins, 0.0);
}

void JointHistogram::clear() {
  std::fill(joint_.begin(), joint_.end(), 0.0);
  total_ = 0;
}

void JointHistogram::add(double x, double y, double w) {
  if (!(w > 0)) return;
  const int B = opt_.bins;
  x = std::clamp(x, 0.0, 1.0);
  y = std::clamp(y, 0.0, 1.0);
  total_ += w;
  if (!opt_.soft_binning) {
    const int ix = std::min(B - 1, static_cast<int>(x * B));
    const int iy = std::min(B - 1, static_cast<int>(y * B));
    joint_[ix * B + iy] += w;
    return;
  }
  // Bin centres at 0, 1, ..., B-1 on the scaled axis; linear weights on the two neighbours.
  const double sx = x * (B - 1), sy = y * (B - 1);
  const int ix = std::min(B - 2, static_cast<int>(sx));
  const int iy = std::min(B - 2, static_cast<int>(sy));
  const double fx = sx - ix, fy = sy - iy;
  double* row0 = &joint_[ix * B + iy];
  double* row1 = row0 + B;
  row0[0] += w * (1 - fx) * (1 - fy);
  row0[1] += w * (1 - fx) * fy;
  row1[0] += w * fx * (1 - fy);
  row1[1] += w * fx * fy;
}

void JointHistogram::entropies(double& hx, double& hy, double& hxy) const {
  const int B = opt_.bins;
  hx = hy = hxy = 0;
  if (!(total_ > 0)) return;
  std::vector<double> px(B, 0.0), py(B, 0.0);
  const double inv = 1.0 / total_;
  for (int i = 0; i < B; ++i)
    for (int j = 0; j < B; ++j) {
      const double p = joint_[i * B + j] * inv;
      if (p <= 0) continue;
      px[i] += p;
      py[j] += p;
      hxy -= p * std::log(p);
    }
  for (int i = 0; i < B; ++i) {
    if (px[i] > 0) hx -= px[i] * std::log(px[i]);
    if (py[i] > 0) hy -= py[i] * std::log(py[i]);
  }
}

double JointHistogram::nid() const {
  double hx, hy, hxy;
  entropies(hx, hy, hxy);
  if (hxy <= 1e-12) return 1.0;
  const double mi = hx + hy - hxy;
  return (hxy - mi) / hxy;
}

double JointHistogram::mutualInformation() const {
  double hx, hy, hxy;
  entropies(hx, hy, hxy);
  return hx + hy - hxy;
}

double normalizedInformationDistance(const std::vector<double>& x, const std::vector<double>& y,
                                     const NidOptions& options) {
  if (x.size() != y.size())
    throw std::invalid_argument("normalizedInformationDistance: " + std::to_string(x.size()) + " x values but " +
                                std::to_string(y.size()) + " y values");
  JointHistogram h(options);
  for (std::size_t i = 0; i < x.size(); ++i) h.add(x[i], y[i]);
  return h.nid();
}

}  // namespace crackscan::calib
