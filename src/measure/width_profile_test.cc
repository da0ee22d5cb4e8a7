#include "measure/width_profile.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

namespace crackscan::measure {
namespace {

/// Renders a crack of width w [px] at centre c, interior reflectance rho, Gaussian blur sigma,
/// integrated over each pixel (box sampling with 64 sub-samples).
std::vector<double> renderProfile(double w, double c, double rho, double sigma, double bg,
                                  int n = 31, double noise = 0, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, noise);
  std::vector<double> y(n);
  for (int i = 0; i < n; ++i) {
    double acc = 0;
    for (int s = 0; s < 64; ++s) {
      const double x = i - 0.5 + (s + 0.5) / 64.0;
      // Box convolved with a Gaussian = difference of two error functions.
      const double a = (x - (c - w / 2)) / (std::sqrt(2.0) * sigma);
      const double b = (x - (c + w / 2)) / (std::sqrt(2.0) * sigma);
      const double inside = 0.5 * (std::erf(a) - std::erf(b));
      acc += bg * (1 - (1 - rho) * inside);
    }
    y[i] = acc / 64 + (noise > 0 ? g(rng) : 0);
  }
  return y;
}

TEST(WidthProfile, RecoversSubPixelAndWideCracksOfTheModel) {
  WidthProfileOptions o;
  o.crack_reflectance = 0.1;
  for (double w : {0.3, 0.7, 1.5, 3.0, 6.0}) {
    for (double sigma : {0.5, 1.2}) {
      const auto r = estimateWidthFromProfile(renderProfile(w, 15.3, 0.1, sigma, 150), o);
      ASSERT_TRUE(r.valid);
      EXPECT_NEAR(r.width_px, w, 0.08 * w + 0.05) << "w=" << w << " sigma=" << sigma;
    }
  }
}

TEST(WidthProfile, NotQuantisedToWholePixels) {
  const auto a = estimateWidthFromProfile(renderProfile(1.2, 15, 0.1, 0.8, 140));
  const auto b = estimateWidthFromProfile(renderProfile(1.4, 15, 0.1, 0.8, 140));
  EXPECT_NEAR(b.width_px - a.width_px, 0.2, 0.03);
}

TEST(WidthProfile, NoisyProfileStaysClose) {
  double err = 0;
  for (unsigned s = 0; s < 50; ++s)
    err += std::abs(estimateWidthFromProfile(renderProfile(1.0, 15, 0.1, 0.8, 150, 31, 2.0, s)).width_px - 1.0);
  EXPECT_LT(err / 50, 0.15);
}

TEST(WidthProfile, DegenerateInputs) {
  EXPECT_FALSE(estimateWidthFromProfile({1, 2, 3}).valid);
  const auto flat = estimateWidthFromProfile(std::vector<double>(31, 100.0));
  EXPECT_TRUE(flat.valid);
  EXPECT_FALSE(flat.detected);
  EXPECT_EQ(flat.width_px, 0.0);
  std::vector<double> bright(31, 100.0);
  bright[15] = 200;
  EXPECT_FALSE(estimateWidthFromProfile(bright).detected);
  EXPECT_FALSE(estimateWidthFromProfile(std::vector<double>(31, 0.0)).valid);
  std::vector<double> nan(31, 100.0);
  nan[3] = std::nan("");
  EXPECT_FALSE(estimateWidthFromProfile(nan).valid);
  WidthProfileOptions bad;
  bad.crack_reflectance = 1.0;
  EXPECT_THROW(estimateWidthFromProfile(std::vector<double>(31, 1.0), bad), std::invalid_argument);
}

TEST(WidthProfile, CsvErrorsNameFileAndColumn) {
  const auto path = (std::filesystem::temp_directory_path() / "crackscan_bad_profile.csv").string();
  std::ofstream(path) << "a, b\n1, 2\nintensities\n1,2,3\n";
  try {
    readGaugeProfileCsv(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("width_m"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
  EXPECT_THROW(readGaugeProfileCsv("/nonexistent.csv"), std::runtime_error);
}

// Real data regression: the gauge-card profiles in ../shared/data/width-profiles.
TEST(WidthProfile, RealGaugeProfilesRegression) {
  const char* shared = std::getenv("CRACKSCAN_SHARED_DIR");
  const std::filesystem::path dir = std::filesystem::path(shared ? shared : CRACKSCAN_TEST_SHARED_DIR) / "data/width-profiles";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << "no " << dir;
  double abs_px = 0, abs_mm = 0;
  int n = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (e.path().extension() != ".csv") continue;
    const auto g = readGaugeProfileCsv(e.path().string());
    const auto r = estimateWidthFromProfile(g.intensities);
    ASSERT_TRUE(r.valid) << e.path() << ": " << r.reason;
    abs_px += std::abs(r.width_px - g.gauge_width_px);
    abs_mm += std::abs(r.width_px * g.mm_per_px - g.gauge_width_mm);
    ++n;
  }
  ASSERT_GT(n, 800);
  // Authors' rectangle transform on the same profiles: 0.278 px / 0.087 mm.
  EXPECT_LT(abs_px / n, 0.278);
  EXPECT_LT(abs_mm / n, 0.087);
}

TEST(WidthProfile, ErrorStats) {
  const WidthErrorStats s = widthErrorStats({0.1, 0.3, 0.2, 0.4}, {0.01, 0.04, 0.08, 0.2});
  EXPECT_EQ(s.profiles, 4u);
  EXPECT_DOUBLE_EQ(s.mae_px, 0.25);
  EXPECT_DOUBLE_EQ(s.mae_mm, 0.0825);
  EXPECT_DOUBLE_EQ(s.within_0_025mm, 0.25);
  EXPECT_DOUBLE_EQ(s.within_0_05mm, 0.5);
  EXPECT_DOUBLE_EQ(s.within_0_1mm, 0.75);
  EXPECT_THROW(widthErrorStats({}, {}), std::invalid_argument);
  EXPECT_THROW(widthErrorStats({0.1}, {0.1, 0.2}), std::invalid_argument);
}

}  // namespace
}  // namespace crackscan::measure
