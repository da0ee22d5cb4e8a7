#pragma once
// Derivative-free minimisation: Nelder-Mead simplex with the dimension-adaptive coefficients of
// Gao & Han (2012), "Implementing the Nelder-Mead simplex algorithm with adaptive parameters".
#include <Eigen/Core>
#include <functional>

namespace crackscan::calib {

struct NelderMeadOptions {
  int max_evaluations = 2000;  ///< cost evaluations in all (restarts included)
  double x_tolerance = 1e-4;   ///< stop when every vertex is within this of the best (per coordinate, in x units)
  double f_tolerance = 1e-7;   ///< ... and the cost spread over the simplex is below this
  int restarts = 1;            ///< after convergence, rebuild a fresh simplex at the best point this many times
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

struct NelderMeadResult {
  Eigen::VectorXd x;      ///< best point
  double f = 0;           ///< cost at x
  int evaluations = 0;
  int iterations = 0;
  bool converged = false;  ///< tolerances met (false: evaluation budget ran out)
};

/// Minimises f from x0; the initial simplex is x0 plus step(i) along each axis i.
/// Throws std::invalid_argument when x0 and step differ in size or a step is zero.
NelderMeadResult nelderMead(const std::function<double(const Eigen::VectorXd&)>& f,
                            const Eigen::VectorXd& x0, const Eigen::VectorXd& step,
                            const NelderMeadOptions& options = {});

}  // namespace crackscan::calib
