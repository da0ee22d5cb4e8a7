#include "calib/nid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace crackscan::calib {
namespace {

std::vector<double> texture(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> v(n);
  for (auto& x : v) x = u(rng);
  return v;
}

TEST(Nid, SelfIsNearZeroShuffledNearOne) {
  const auto x = texture(20000, 1);
  auto y = x;
  std::shuffle(y.begin(), y.end(), std::mt19937_64(2));
  NidOptions hard;
  hard.soft_binning = false;
  EXPECT_NEAR(normalizedInformationDistance(x, x, hard), 0.0, 1e-9);
  EXPECT_GT(normalizedInformationDistance(x, y, hard), 0.9);
  // Soft binning spreads each sample over two bins per axis, so self-NID has a floor (about 0.4
  // with 32 bins for uniform values), well below the independent case.
  const double self = normalizedInformationDistance(x, x);
  const double shuffled = normalizedInformationDistance(x, y);
  EXPECT_LT(self, 0.45);
  EXPECT_GT(shuffled, 0.95);
}

TEST(Nid, InvariantToMonotoneRemapping) {
  const auto x = texture(20000, 3);
  std::vector<double> y;
  for (double v : x) y.push_back(1.0 - v);  // inverted contrast still fully informative
  NidOptions hard;
  hard.soft_binning = false;
  EXPECT_LT(normalizedInformationDistance(x, y, hard), 0.02);
}

TEST(Nid, BadInputs) {
  EXPECT_THROW(normalizedInformationDistance({0.1, 0.2}, {0.1}), std::invalid_argument);
  NidOptions o;
  o.bins = 1;
  EXPECT_THROW(JointHistogram h(o), std::invalid_argument);
  JointHistogram empty;
  EXPECT_EQ(empty.nid(), 1.0);
}

}  // namespace
}  // namespace crackscan::calib
