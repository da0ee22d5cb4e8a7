#include "core/srgb.h"

#include <gtest/gtest.h>

namespace crackscan {
namespace {

TEST(Srgb, KnownPointsOfTheCurve) {
  EXPECT_DOUBLE_EQ(linearToSrgb(0.0), 0.0);
  EXPECT_NEAR(linearToSrgb(1.0), 1.0, 1e-12);
  EXPECT_NEAR(linearToSrgb(0.18), 0.4614, 1e-3);  // mid grey
  EXPECT_NEAR(srgbToLinear(0.5), 0.2140, 1e-3);
}

TEST(Srgb, InverseOfEachOtherOnBothBranches) {
  for (double x : {0.0, 0.001, 0.0031308, 0.01, 0.2, 0.5, 0.9, 1.0}) EXPECT_NEAR(srgbToLinear(linearToSrgb(x)), x, 1e-9);
}

}  // namespace
}  // namespace crackscan
