#include "cloud/mls.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "core/voxel_key.h"

namespace crackscan::cloud {
namespace {

// Points sorted by cell of side `cell`, with each cell's range: the neighbours within one cell
// side lie in the 3 x 3 x 3 cells around a point's own.
class CellGrid {
 public:
  CellGrid(const std::vector<Eigen::Vector3f>& pts, double cell) : inv_(1.0 / cell) {
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3i c = cellOf(pts[i]);
      keyed[i] = {packVoxelKey(c.x(), c.y(), c.z()), static_cast<std::uint32_t>(i)};
    }
    std::sort(keyed.begin(), keyed.end());
    order_.resize(keyed.size());
    ranges_.reserve(keyed.size() / 4 + 1);
    for (std::size_t i = 0; i < keyed.size(); ++i) {
      order_[i] = keyed[i].second;
      if (i == 0 || keyed[i].first != keyed[i - 1].first) ranges_[keyed[i].first] = {static_cast<std::uint32_t>(i), 0};
      ranges_[keyed[i].first].second = static_cast<std::uint32_t>(i + 1);
    }
  }

  Eigen::Vector3i cellOf(const Eigen::Vector3f& p) const {
    return (p.cast<double>() * inv_).array().floor().cast<int>();
  }

  /// Calls f(index) for every point in the 27 cells around `p`'s cell (cells in a fixed order,
  /// points in input order within a cell).
  template <class F>
  void forNear(const Eigen::Vector3f& p, F&& f) const {
    const Eigen::Vector3i c = cellOf(p);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = ranges_.find(packVoxelKey(c.x() + dx, c.y() + dy, c.z() + dz));
          if (it == ranges_.end()) continue;
          for (std::uint32_t k = it->second.first; k < it->second.second; ++k) f(order_[k]);
        }
  }

 private:
  double inv_;
  std::vector<std::uint32_t> order_;
  std::unordered_map<std::uint64_t, std::pair<std::uint32_t, std::uint32_t>> ranges_;
};

struct Projected {
  bool kept = false;
  Eigen::Vector3f point, normal;
};

// One point: plane by PCA of its neighbours, weighted least-squares height field
// h(u, v) = sum c_ij u^i v^j (i + j <= order) over the plane, then the surface point nearest
// to the query (Gauss-Newton on (u, v)) and the surface normal there.
Projected projectPoint(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& nb, const MlsOptions& o) {
  Projected out;
  const std::size_t n = nb.size();
  if (n < 3) return out;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& q : nb) mean += q;
  mean /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& q : nb) {
    const Eigen::Vector3d d = q - mean;
    cov.noalias() += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  const Eigen::Vector3d N = eig.eigenvectors().col(0).normalized();
  const Eigen::Vector3d origin = p - (p - mean).dot(N) * N;
  const Eigen::Vector3d U = N.unitOrthogonal(), V = N.cross(U);
  const int order = o.order;
  const int nc = (order + 1) * (order + 2) / 2;
  out.kept = true;
  if (order < 2 || static_cast<int>(n) < nc) {
    out.point = origin.cast<float>();
    out.normal = N.cast<float>();
    return out;
  }
  // Sizes bounded by order 4 (15 coefficients): no allocation per point.
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 15, 15>;
  using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 15, 1>;
  Vec phi(nc);
  auto fillBasis = [&](double u, double v) {
    int k = 0;
    double ui = 1;
    for (int i = 0; i <= order; ++i, ui *= u) {
      double vj = 1;
      for (int j = 0; j <= order - i; ++j, vj *= v) phi[k++] = ui * vj;
    }
  };
  Mat A = Mat::Zero(nc, nc);
  Vec b = Vec::Zero(nc);
  const double inv_h2 = 1.0 / (o.radius_m * o.radius_m);
  for (const auto& q : nb) {
    const Eigen::Vector3d d = q - origin;
    const double w = std::exp(-d.squaredNorm() * inv_h2);
    fillBasis(d.dot(U), d.dot(V));
    A.selfadjointView<Eigen::Lower>().rankUpdate(phi, w);
    b.noalias() += (w * d.dot(N)) * phi;
  }
  const Eigen::LDLT<Mat, Eigen::Lower> ldlt(A);
  const Vec c = ldlt.solve(b);
  if (ldlt.info() != Eigen::Success || !c.allFinite()) {
    out.point = origin.cast<float>();
    out.normal = N.cast<float>();
    return out;
  }
  // h and its first and second derivatives at (u, v); coefficient k of u^i v^j in the order of fillBasis.
  struct Deriv {
    double h = 0, hu = 0, hv = 0, huu = 0, huv = 0, hvv = 0;
  };
  auto eval = [&](double u, double v) {
    double up[6] = {1, 0, 0, 0, 0, 0}, vp[6] = {1, 0, 0, 0, 0, 0};  // powers; order <= 4
    for (int i = 1; i <= order; ++i) up[i] = up[i - 1] * u, vp[i] = vp[i - 1] * v;
    Deriv d;
    int k = 0;
    for (int i = 0; i <= order; ++i)
      for (int j = 0; j <= order - i; ++j, ++k) {
        const double ck = c[k];
        d.h += ck * up[i] * vp[j];
        if (i > 0) d.hu += ck * i * up[i - 1] * vp[j];
        if (j > 0) d.hv += ck * j * up[i] * vp[j - 1];
        if (i > 1) d.huu += ck * i * (i - 1) * up[i - 2] * vp[j];
        if (i > 0 && j > 0) d.huv += ck * i * j * up[i - 1] * vp[j - 1];
        if (j > 1) d.hvv += ck * j * (j - 1) * up[i] * vp[j - 2];
      }
    return d;
  };
  // The query is (0, 0, w0) in the local frame: Newton's method on the gradient of
  // D(u, v) = (u^2 + v^2 + (h(u, v) - w0)^2) / 2, from (0, 0).
  const double w0 = (p - origin).dot(N);
  double u = 0, v = 0;
  Deriv d = eval(u, v);
  const Deriv at_origin = d;
  bool converged = false;
  for (int it = 0; it < 10 && !converged; ++it) {
    const double e = d.h - w0;
    const Eigen::Vector2d F(u + e * d.hu, v + e * d.hv);
    Eigen::Matrix2d J;
    J << 1 + d.hu * d.hu + e * d.huu, d.hu * d.hv + e * d.huv, d.hu * d.hv + e * d.huv, 1 + d.hv * d.hv + e * d.hvv;
    const Eigen::Vector2d step = -J.inverse() * F;
    if (!step.allFinite()) break;
    u += step.x();
    v += step.y();
    d = eval(u, v);
    converged = step.norm() < 1e-9;
  }
  if (!converged || !std::isfinite(d.h)) {  // no orthogonal foot point: along the plane's normal
    u = v = 0;
    d = at_origin;
  }
  const double h = d.h, hu = d.hu, hv = d.hv;
  out.point = (origin + u * U + v * V + h * N).cast<float>();
  out.normal = (N - hu * U - hv * V).normalized().cast<float>();
  return out;
}

}  // namespace

void MlsOptions::check() const {
  if (!(radius_m > 0) || !std::isfinite(radius_m))
    throw std::invalid_argument("MlsOptions.radius_m must be > 0 [m], got " + std::to_string(radius_m));
  if (order < 0 || order > 4) throw std::invalid_argument("MlsOptions.order must be in [0, 4], got " + std::to_string(order));
}

MlsResult movingLeastSquares(const std::vector<Eigen::Vector3f>& points, const MlsOptions& o) {
  o.check();
  const CellGrid grid(points, o.radius_m);
  const double r2 = o.radius_m * o.radius_m;
  std::vector<Projected> proj(points.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 512), [&](const tbb::blocked_range<std::size_t>& rg) {
    std::vector<Eigen::Vector3d> nb;
    for (std::size_t i = rg.begin(); i < rg.end(); ++i) {
      if (!points[i].allFinite()) continue;
      const Eigen::Vector3d p = points[i].cast<double>();
      nb.clear();
      grid.forNear(points[i], [&](std::uint32_t k) {
        const Eigen::Vector3d q = points[k].cast<double>();
        if ((q - p).squaredNorm() <= r2) nb.push_back(q);
      });
      proj[i] = projectPoint(p, nb, o);
    }
  });
  MlsResult r;
  for (std::size_t i = 0; i < proj.size(); ++i) {
    if (!proj[i].kept) continue;
    r.kept.push_back(static_cast<std::uint32_t>(i));
    r.points.push_back(proj[i].point);
    r.normals.push_back(proj[i].normal);
  }
  return r;
}

}  // namespace crackscan::cloud
