// Growth on synthetic stations with a known change: a crack widened by 0.1 mm and grown 15 mm at
// its start and 30 mm at its end; an unchanged one (noise only); a B crack that stops short; a
// split B crack that keeps the widths.
#include <gtest/gtest.h>

#include <cmath>

#include "monitor/growth.h"

namespace crackscan::monitor {
namespace {

/// Straight crack along x from x0 to x1 [m] at y, stations every 10 mm with width w(x) + jitter.
GrowthCrack crack(int id, double x0, double x1, double y, double add_mm, double jitter_mm, double u_mm = 0.02) {
  GrowthCrack c;
  c.id = id;
  c.polyline = {Vec3(x0, y, 0), Vec3(x1, y, 0)};
  int k = 0;
  for (double x = x0 + 0.005; x <= x1 - 0.005 + 1e-9; x += 0.01, ++k) {
    GrowthStation s;
    s.id = 100 * id + k;
    s.s_mm = 1e3 * (x - x0);
    s.p = Vec3(x, y, 0);
    s.width_mm = 0.3 + 0.5 * x + add_mm + jitter_mm * ((k % 3) - 1);  // widths vary along the crack
    s.uncertainty_mm = u_mm;
    c.stations.push_back(s);
  }
  return c;
}

TEST(Growth, WidenedAndGrownAtBothEnds) {
  const GrowthCrack a = crack(1, 0.0, 0.2, 0.0, 0.0, 0.01);
  const GrowthCrack b = crack(2, -0.015, 0.23, 0.0008, 0.10, 0.01);
  const GroupGrowth g = groupGrowth({&a}, {&b}, GrowthOptions{});
  EXPECT_EQ(g.pairs, a.stations.size());
  EXPECT_NEAR(g.median_change_mm, 0.10, 0.015);
  EXPECT_EQ(g.width_trend, "widened");
  EXPECT_TRUE(g.width_significant);
  ASSERT_EQ(g.ends.size(), 2u);
  EXPECT_TRUE(g.ends[0].at_start);
  EXPECT_NEAR(g.ends[0].change_mm, 15.0, 1.5);
  EXPECT_NEAR(g.ends[1].change_mm, 30.0, 1.5);
  EXPECT_TRUE(g.ends[0].significant && g.ends[1].significant);
  EXPECT_TRUE(g.length_significant);
  EXPECT_NEAR(g.ends[1].end_b.x(), 0.23, 1.5e-3);
  // Station-wise: 0.1 mm against sigma = sqrt(2) * sqrt(0.02^2 + 0.025^2) = 0.045 mm: > 2 sigma.
  std::size_t sig = 0;
  for (const auto& s : g.stations) sig += s.significant;
  EXPECT_GT(sig, g.pairs / 2);
  EXPECT_NEAR(g.stations[3].sigma_mm, std::sqrt(2 * (0.02 * 0.02 + 0.025 * 0.025)), 1e-9);
}

TEST(Growth, NoiseOnlyIsNotSignificant) {
  const GrowthCrack a = crack(1, 0.0, 0.2, 0.0, 0.0, 0.01);
  GrowthCrack b = crack(2, 0.0015, 0.1985, -0.001, 0.01, -0.01);  // ends 1.5 mm inside, +0.01 mm
  const GroupGrowth g = groupGrowth({&a}, {&b}, GrowthOptions{});
  EXPECT_EQ(g.width_trend, "unchanged");
  EXPECT_FALSE(g.width_significant);
  EXPECT_FALSE(g.length_significant);
  for (const auto& e : g.ends) EXPECT_NEAR(e.change_mm, -1.5, 1.0);
  for (const auto& s : g.stations) EXPECT_FALSE(s.significant);
}

TEST(Growth, ShortAndSplitB) {
  const GrowthCrack a = crack(1, 0.0, 0.3, 0.0, 0.0, 0.0);
  // B: two pieces (a gap from 0.14 to 0.16), the first stops 20 mm short of A's start.
  const GrowthCrack b1 = crack(2, 0.02, 0.14, 0.0, 0.0, 0.0), b2 = crack(3, 0.16, 0.3, 0.0, 0.0, 0.0);
  const GroupGrowth g = groupGrowth({&a}, {&b1, &b2}, GrowthOptions{});
  ASSERT_EQ(g.ends.size(), 2u);
  EXPECT_NEAR(g.ends[0].change_mm, -20.0, 1.5);
  EXPECT_TRUE(g.ends[0].significant);
  EXPECT_NEAR(g.ends[1].change_mm, 0.0, 1.5);
  EXPECT_EQ(g.width_trend, "unchanged");
  // Stations of A in the gap or before B's start have no pair.
  std::size_t unpaired = 0;
  for (const auto& s : g.stations) unpaired += s.b_crack < 0;
  EXPECT_GE(unpaired, 2u);
  EXPECT_LE(unpaired, 5u);
}

TEST(Growth, OptionsNameTheField) {
  GrowthOptions o;
  o.sigmas = 0;
  EXPECT_THROW(o.check(), std::invalid_argument);
  try {
    o.check();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sigmas"), std::string::npos);
  }
}

}  // namespace
}  // namespace crackscan::monitor
