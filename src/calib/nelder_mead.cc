#include "calib/nelder_mead.h"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

namespace crackscan::calib {

void NelderMeadOptions::check() const {
  if (max_evaluations < 1) throw std::invalid_argument("NelderMeadOptions.max_evaluations: must be >= 1");
  if (!(x_tolerance > 0)) throw std::invalid_argument("NelderMeadOptions.x_tolerance: must be > 0");
  if (!(f_tolerance >= 0)) throw std::invalid_argument("NelderMeadOptions.f_tolerance: must be >= 0");
  if (restarts < 0) throw std::invalid_argument("NelderMeadOptions.restarts: must be >= 0");
}

NelderMeadResult nelderMead(const std::function<double(const Eigen::VectorXd&)>& f,
                            const Eigen::VectorXd& x0, const Eigen::VectorXd& step,
                            const NelderMeadOptions& opt) {
  opt.check();
  const int n = static_cast<int>(x0.size());
  if (n < 1) throw std::invalid_argument("nelderMead: x0 is empty");
  if (step.size() != n)
    throw std::invalid_argument("nelderMead: step has " + std::to_string(step.size()) + " entries, x0 has " +
                                std::to_string(n));
  for (int i = 0; i < n; ++i)
    if (step(i) == 0) throw std::invalid_argument("nelderMead: step(" + std::to_string(i) + ") is zero");

  // Adaptive coefficients (Gao & Han, eq. 4.1): reflection, expansion, contraction, shrink.
  const double alpha = 1.0, beta = 1.0 + 2.0 / n, gamma = 0.75 - 0.5 / n, delta = 1.0 - 1.0 / n;

  NelderMeadResult res;
  auto eval = [&](const Eigen::VectorXd& x) {
    ++res.evaluations;
    return f(x);
  };
  std::vector<Eigen::VectorXd> v(n + 1);
  std::vector<double> fv(n + 1);
  std::vector<int> order(n + 1);
  Eigen::VectorXd best = x0;
  double fbest = 0;
  bool have_best = false;

  for (int round = 0; round <= opt.restarts; ++round) {
    const Eigen::VectorXd start = have_best ? best : x0;
    v[0] = start;
    fv[0] = have_best ? fbest : eval(start);
    for (int i = 0; i < n; ++i) {
      v[i + 1] = start;
      v[i + 1](i) += step(i);
      fv[i + 1] = eval(v[i + 1]);
    }
    bool converged = false;
    while (res.evaluations < opt.max_evaluations) {
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](int a, int b) { return fv[a] < fv[b]; });
      const int ib = order[0], iw = order[n], isw = order[n - 1];
      double xspread = 0;
      for (int i = 0; i <= n; ++i) xspread = std::max(xspread, (v[i] - v[ib]).cwiseAbs().maxCoeff());
      if (xspread <= opt.x_tolerance && fv[iw] - fv[ib] <= opt.f_tolerance) {
        converged = true;
        break;
      }
      ++res.iterations;
      Eigen::VectorXd c = Eigen::VectorXd::Zero(n);  // centroid of all but the worst
      for (int i = 0; i <= n; ++i)
        if (i != iw) c += v[i];
      c /= n;
      const Eigen::VectorXd xr = c + alpha * (c - v[iw]);
      const double fr = eval(xr);
      if (fr < fv[ib]) {
        const Eigen::VectorXd xe = c + beta * (xr - c);
        const double fe = eval(xe);
        if (fe < fr) {
          v[iw] = xe, fv[iw] = fe;
        } else {
          v[iw] = xr, fv[iw] = fr;
        }
        continue;
      }
      if (fr < fv[isw]) {
        v[iw] = xr, fv[iw] = fr;
        continue;
      }
      // Contraction: outside when the reflection improved on the worst, inside otherwise.
      const bool outside = fr < fv[iw];
      const Eigen::VectorXd xc = outside ? Eigen::VectorXd(c + gamma * (xr - c)) : Eigen::VectorXd(c - gamma * (c - v[iw]));
      const double fc = eval(xc);
      if (fc < (outside ? fr : fv[iw])) {
        v[iw] = xc, fv[iw] = fc;
        continue;
      }
      for (int i = 0; i <= n; ++i) {  // shrink towards the best
        if (i == ib) continue;
        v[i] = v[ib] + delta * (v[i] - v[ib]);
        fv[i] = eval(v[i]);
      }
    }
    const int ib = static_cast<int>(std::min_element(fv.begin(), fv.end()) - fv.begin());
    if (!have_best || fv[ib] <= fbest) best = v[ib], fbest = fv[ib];
    have_best = true;
    res.converged = converged;
    if (!converged) break;
  }
  res.x = best;
  res.f = fbest;
  return res;
}

}  // namespace crackscan::calib
