#include "calib/observability.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

namespace crackscan::calib {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr const char* kAxisNames[6] = {"rx", "ry", "rz", "tx", "ty", "tz"};

/// SplitMix64 in [0, 1): the same numbers on every standard library.
struct UnitRandom {
  std::uint64_t state;
  double operator()() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-53;
  }
};

using Vec6 = Eigen::Matrix<double, 6, 1>;

/// Features of the full quadratic in 6 variables: 1, u_i, u_i u_j (i <= j): 28.
Eigen::Matrix<double, 28, 1> quadraticFeatures(const Vec6& u) {
  Eigen::Matrix<double, 28, 1> f;
  f(0) = 1;
  f.segment<6>(1) = u;
  int k = 7;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) f(k++) = u(i) * u(j);
  return f;
}

}  // namespace

void ObservabilityOptions::check() const {
  auto bad = [](const std::string& f, const std::string& why) {
    throw std::invalid_argument("ObservabilityOptions." + f + ": " + why);
  };
  if (samples < 40) bad("samples", "must be >= 40 (28 coefficients are fitted)");
  if (scales < 1) bad("scales", "must be >= 1");
  if (!(box_rotation_deg > 0) || !(box_translation_m > 0)) bad("box_rotation_deg/box_translation_m", "must be > 0");
  if (!(noise_factor > 0)) bad("noise_factor", "must be > 0");
  if (!(tolerance_rotation_deg > 0) || !(tolerance_translation_m > 0))
    bad("tolerance_rotation_deg/tolerance_translation_m", "must be > 0");
  if (min_agreeing_starts < 1) bad("min_agreeing_starts", "must be >= 1");
  if (!(start_agreement_factor > 0)) bad("start_agreement_factor", "must be > 0");
  if (!(agreement_sigmas >= 0) || !(min_agreement_band >= 0)) bad("agreement_sigmas/min_agreement_band", "must be >= 0");
}

bool Observability::allObserved() const {
  return std::all_of(axes.begin(), axes.end(), [](const AxisObservability& a) { return a.observed; });
}

std::string Observability::unobservedAxes() const {
  std::string s;
  for (const auto& a : axes)
    if (!a.observed) s += (s.empty() ? "" : " ") + a.name;
  return s;
}

Vec6 axisCoordinates(const Pose& T_base, const Pose& T) {
  const Pose d = T_base.inverse() * T;
  Vec6 x;
  x.head<3>() = logSO3(d.rotation()) / kDeg;
  x.tail<3>() = d.translation();
  return x;
}

Pose poseFromAxisCoordinates(const Pose& T_base, const Vec6& x) {
  return T_base * makePose(expSO3(x.head<3>() * kDeg), Vec3(x.tail<3>()));
}

namespace {

struct QuadraticFit {
  double residual = 0;
  std::array<double, 6> resolution{};  ///< [deg] / [m]; +inf where the fit does not curve up
  double centre_cost = 0;
  int evaluations = 0;
};

/// Fits the quadratic in a box of half-widths `box` around T_optimum.
QuadraticFit fitQuadratic(const std::function<double(const Pose&)>& cost, const Pose& T_optimum, const Vec6& box,
                          const ObservabilityOptions& o) {
  // Design: the centre, +-1 and +-0.5 box along each axis, then uniform samples in the box.
  std::vector<Vec6> us{Vec6::Zero()};
  for (int a = 0; a < 6; ++a)
    for (double s : {-1.0, -0.5, 0.5, 1.0}) {
      Vec6 u = Vec6::Zero();
      u(a) = s;
      us.push_back(u);
    }
  UnitRandom rng{o.seed};
  for (int k = 0; k < o.samples; ++k) {
    Vec6 u;
    for (int a = 0; a < 6; ++a) u(a) = 2 * rng() - 1;
    us.push_back(u);
  }
  Eigen::MatrixXd A(us.size(), 28);
  Eigen::VectorXd b(us.size());
  for (std::size_t k = 0; k < us.size(); ++k) {
    A.row(static_cast<Eigen::Index>(k)) = quadraticFeatures(us[k]).transpose();
    b(static_cast<Eigen::Index>(k)) = cost(poseFromAxisCoordinates(T_optimum, us[k].cwiseProduct(box)));
  }
  const Eigen::VectorXd q = A.colPivHouseholderQr().solve(b);
  QuadraticFit fit;
  fit.evaluations = static_cast<int>(us.size());
  fit.centre_cost = b(0);
  fit.residual = std::sqrt((A * q - b).squaredNorm() / std::max<double>(1.0, us.size() - 28.0));
  Eigen::Matrix<double, 6, 6> H;
  int k = 7;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) {
      const double c = q(k++);
      if (i == j) H(i, i) = 2 * c;
      else H(i, j) = H(j, i) = c;
    }
  // Covariance-like H^-1 from the eigen-decomposition; a direction that does not curve up
  // (eigenvalue <= 0 or negligible) makes every axis it touches unresolved.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(H);
  const double lmax = std::max(1e-300, es.eigenvalues().cwiseAbs().maxCoeff());
  Eigen::Matrix<double, 6, 6> C = Eigen::Matrix<double, 6, 6>::Zero();
  std::array<bool, 6> flat{};
  for (int e = 0; e < 6; ++e) {
    const double l = es.eigenvalues()(e);
    const Vec6 v = es.eigenvectors().col(e);
    if (l <= 1e-9 * lmax) {
      for (int a = 0; a < 6; ++a)
        if (std::abs(v(a)) > 0.1) flat[a] = true;
      continue;
    }
    C += v * v.transpose() / l;
  }
  const double sigma = std::max(fit.residual, 1e-12);
  for (int a = 0; a < 6; ++a)
    fit.resolution[a] = flat[a] ? std::numeric_limits<double>::infinity()
                                : std::sqrt(2 * o.noise_factor * sigma * std::max(0.0, C(a, a))) * box(a);
  return fit;
}

}  // namespace

Observability assessObservability(const std::function<double(const Pose&)>& cost, const Pose& T_optimum,
                                  const std::vector<std::pair<Pose, double>>& starts, const ObservabilityOptions& o,
                                  const std::vector<Pose>& subsets) {
  o.check();
  Vec6 box;
  box << Eigen::Vector3d::Constant(o.box_rotation_deg), Eigen::Vector3d::Constant(o.box_translation_m);
  Observability out;
  for (int a = 0; a < 6; ++a) {
    out.axes[a].name = kAxisNames[a];
    out.axes[a].resolution = std::numeric_limits<double>::infinity();
  }
  // A sharp basin is not quadratic over the whole box (a misfit that can even look like negative
  // curvature): the box is halved until every axis is resolved inside it, at most `scales` times.
  // An axis counts as resolved at a scale when its resolution lies inside that scale's box.
  double centre_cost = 0;
  for (int level = 0; level < o.scales; ++level) {
    const Vec6 b = box * std::pow(0.5, level);
    const QuadraticFit fit = fitQuadratic(cost, T_optimum, b, o);
    out.evaluations += fit.evaluations;
    if (level == 0) out.fit_residual = fit.residual, centre_cost = fit.centre_cost;
    bool all = true;
    for (int a = 0; a < 6; ++a) {
      const double r = fit.resolution[a];
      if (r <= b(a) && r < out.axes[a].resolution) out.axes[a].resolution = r;
      all = all && out.axes[a].resolution <= 0.5 * b(a);
    }
    if (all) break;  // every axis resolved well inside this box: a smaller one adds nothing
  }
  const double sigma = std::max(out.fit_residual, 1e-12);
  // Multi-start agreement, relative to the optimum.
  double best = centre_cost;
  for (const auto& s : starts) best = std::min(best, s.second);
  const double band = std::max(o.agreement_sigmas * sigma, o.min_agreement_band);
  Vec6 lo = Vec6::Zero(), hi = Vec6::Zero();
  for (const auto& [T, c] : starts) {
    if (c > best + band) continue;
    const Vec6 x = axisCoordinates(T_optimum, T);
    lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
    ++out.agreeing_starts;
  }
  Vec6 slo = Vec6::Zero(), shi = Vec6::Zero();
  for (const Pose& T : subsets) {
    const Vec6 x = axisCoordinates(T_optimum, T);
    slo = slo.cwiseMin(x), shi = shi.cwiseMax(x);
  }
  for (int a = 0; a < 6; ++a) {
    AxisObservability& ax = out.axes[a];
    ax.start_spread = hi(a) - lo(a);
    ax.subset_spread = shi(a) - slo(a);
    const double tol = a < 3 ? o.tolerance_rotation_deg : o.tolerance_translation_m;
    ax.passed = ax.start_spread <= o.start_agreement_factor * tol && ax.subset_spread <= tol &&
                out.agreeing_starts >= o.min_agreeing_starts && (!o.require_curvature || std::isfinite(ax.resolution));
  }
  const bool all = std::all_of(out.axes.begin(), out.axes.end(), [](const AxisObservability& a) { return a.passed; });
  for (auto& ax : out.axes) ax.observed = ax.passed && (o.per_axis || all);
  return out;
}

}  // namespace crackscan::calib
