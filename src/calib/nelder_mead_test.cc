#include "calib/nelder_mead.h"

#include <gtest/gtest.h>

namespace crackscan::calib {
namespace {

TEST(NelderMead, ShiftedQuadratic6D) {
  Eigen::VectorXd opt(6);
  opt << 1.0, -2.0, 0.5, 3.0, -0.25, 0.75;
  const Eigen::VectorXd scale = (Eigen::VectorXd(6) << 1, 4, 0.5, 2, 10, 1).finished();
  auto f = [&](const Eigen::VectorXd& x) { return (scale.asDiagonal() * (x - opt)).squaredNorm() + 2.0; };
  NelderMeadOptions o;
  o.max_evaluations = 5000;
  o.x_tolerance = 1e-7;
  o.f_tolerance = 1e-12;
  const auto r = nelderMead(f, Eigen::VectorXd::Zero(6), Eigen::VectorXd::Constant(6, 1.0), o);
  EXPECT_TRUE(r.converged);
  EXPECT_LT((r.x - opt).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_NEAR(r.f, 2.0, 1e-8);
}

TEST(NelderMead, Rosenbrock6D) {
  auto f = [](const Eigen::VectorXd& x) {
    double s = 0;
    for (int i = 0; i + 1 < x.size(); ++i) s += 100 * std::pow(x(i + 1) - x(i) * x(i), 2) + std::pow(1 - x(i), 2);
    return s;
  };
  NelderMeadOptions o;
  o.max_evaluations = 40000;
  o.x_tolerance = 1e-8;
  o.f_tolerance = 1e-14;
  o.restarts = 3;
  const auto r = nelderMead(f, Eigen::VectorXd::Constant(6, -0.5), Eigen::VectorXd::Constant(6, 0.5), o);
  EXPECT_LT((r.x - Eigen::VectorXd::Ones(6)).cwiseAbs().maxCoeff(), 1e-3) << r.x.transpose();
}

TEST(NelderMead, BadInputs) {
  auto f = [](const Eigen::VectorXd& x) { return x.squaredNorm(); };
  EXPECT_THROW(nelderMead(f, Eigen::VectorXd::Zero(3), Eigen::VectorXd::Ones(2)), std::invalid_argument);
  EXPECT_THROW(nelderMead(f, Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(2)), std::invalid_argument);
  NelderMeadOptions o;
  o.max_evaluations = 0;
  EXPECT_THROW(nelderMead(f, Eigen::VectorXd::Zero(2), Eigen::VectorXd::Ones(2), o), std::invalid_argument);
}

}  // namespace
}  // namespace crackscan::calib
