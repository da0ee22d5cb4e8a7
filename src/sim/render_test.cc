// Renderer and simulator: mask pixels lie on cracks, stations project onto cracks, determinism,
// adaptive supersampling equals full supersampling, and an end-to-end run writes its outputs.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/tum.h"
#include "sim/ground_truth.h"
#include "sim/render.h"
#include "sim/simulator.h"

namespace crackscan::sim {
namespace {

/// Camera 0.3 m above the demo slab's top face, looking straight down at crack C1.
Pose topDownCamera(const Vec3& target = Vec3(-0.11, 0.0, 0.60), double height = 0.3) {
  Mat3 R;  // columns: camera x, y, z in world
  R.col(0) = Vec3(1, 0, 0);
  R.col(1) = Vec3(0, -1, 0);
  R.col(2) = Vec3(0, 0, -1);
  return makePose(R, target + Vec3(0, 0, height));
}

struct Fixture {
  std::shared_ptr<const SceneSpec> spec;
  std::unique_ptr<Scene> scene;
  CameraModel cam;
  explicit Fixture(double scale = 0.1) {
    auto s = std::make_shared<SceneSpec>(presetScene("demo"));
    spec = s;
    scene = std::make_unique<Scene>(spec);
    cam = spec->rig.calibration.camera.scaled(scale);
  }
};

TEST(Render, CoverageIsTheCrackFractionOfThePixel) {
  Fixture f;
  const Renderer r(*f.scene, f.cam, f.spec->rig, f.spec->light);
  const Pose T = topDownCamera();
  const RenderedImage img = r.render({T}, 5);
  ASSERT_EQ(img.crack_coverage.size(), img.crack_mask.size());
  // Coverage is non-zero exactly on the mask, and below 255 on most mask pixels (the cracks here
  // are narrower than a pixel).
  cv::Mat cov_nz = img.crack_coverage > 0;
  EXPECT_EQ(cv::countNonZero(cov_nz != img.crack_mask), 0);
  const int n = cv::countNonZero(img.crack_mask);
  ASSERT_GT(n, 50);
  EXPECT_LT(cv::countNonZero(img.crack_coverage == 255), n / 2);
  // Independent check: the fraction of a 16x16 grid of rays over the pixel that hit a crack, by the
  // brute-force distance to the draped polylines, matches the coverage within the sampling error
  // of the renderer's supersamples.
  const int S = std::max(1, f.spec->rig.supersampling);
  double sum_err = 0;
  int checked = 0;
  for (int y = 0; y < img.crack_mask.rows; y += 1)
    for (int x = 0; x < img.crack_mask.cols; ++x) {
      if (!img.crack_mask.at<std::uint8_t>(y, x) || checked >= 200) continue;
      int on = 0;
      for (int b = 0; b < 16; ++b)
        for (int a = 0; a < 16; ++a) {
          const Vec3 d = T.linear() * r.rayCamera(x - 0.5 + (a + 0.5) / 16, y - 0.5 + (b + 0.5) / 16);
          const auto hit = f.scene->raycast({T.translation(), d});
          if (!hit) continue;
          for (std::size_t k = 0; k < f.scene->cracks().size(); ++k)
            if (f.scene->signedDistanceToCrack(hit->p_world, static_cast<int>(k)) <= 0) {
              ++on;
              break;
            }
        }
      const double truth = on / 256.0, cov = img.crack_coverage.at<std::uint8_t>(y, x) / 255.0;
      sum_err += std::abs(truth - cov);
      EXPECT_LT(std::abs(truth - cov), 2.5 / S + 0.05) << "pixel " << x << "," << y;
      ++checked;
    }
  ASSERT_GT(checked, 50);
  EXPECT_LT(sum_err / checked, 1.0 / S);  // mean error of a stratified estimate with S^2 samples
}

TEST(Render, MaskPixelsLieOnCracks) {
  Fixture f;
  const Renderer r(*f.scene, f.cam, f.spec->rig, f.spec->light);
  const Pose T = topDownCamera();
  const RenderedImage img = r.render({T}, 5);
  ASSERT_EQ(img.bgr.cols, f.cam.width);
  const int n = cv::countNonZero(img.crack_mask);
  EXPECT_GT(n, 50);
  EXPECT_EQ(static_cast<std::uint64_t>(n), img.stats.crack_pixels);
  // Independent check: cast a 16x16 grid over each mask pixel's footprint; at least one hit must lie
  // inside a crack (within 1/16 px) by the brute-force distance to the draped polylines.
  const double tol = 0.3 / f.cam.fx / 16;  // [m] 1/16 px at 0.3 m
  int checked = 0;
  for (int y = 0; y < img.crack_mask.rows; ++y)
    for (int x = 0; x < img.crack_mask.cols; ++x) {
      if (!img.crack_mask.at<std::uint8_t>(y, x)) continue;
      bool on = false;
      for (int b = 0; b < 16 && !on; ++b)
        for (int a = 0; a < 16 && !on; ++a) {
          const Vec3 d = T.linear() * r.rayCamera(x - 0.5 + (a + 0.5) / 16, y - 0.5 + (b + 0.5) / 16);
          const auto hit = f.scene->raycast({T.translation(), d});
          if (!hit) continue;
          for (std::size_t k = 0; k < f.scene->cracks().size() && !on; ++k)
            on = f.scene->signedDistanceToCrack(hit->p_world, static_cast<int>(k)) <= tol;
        }
      EXPECT_TRUE(on) << "mask pixel " << x << "," << y << " is not on a crack";
      ++checked;
    }
  EXPECT_EQ(checked, n);
  // The crack is darker than the concrete around it, on average (mask pixels are only partly
  // covered: 0.2-0.4 mm cracks at 0.6 mm/px here).
  cv::Mat grey;
  cv::cvtColor(img.bgr, grey, cv::COLOR_BGR2GRAY);
  const double on_mean = cv::mean(grey, img.crack_mask)[0];
  cv::Mat off;
  cv::bitwise_not(img.crack_mask, off);
  EXPECT_LT(on_mean, 0.95 * cv::mean(grey, off)[0]);
}

TEST(Render, StationsProjectOntoTheCrack) {
  Fixture f;
  const Renderer r(*f.scene, f.cam, f.spec->rig, f.spec->light);
  const Pose T = topDownCamera();
  const RenderedImage img = r.render({T}, 5);
  cv::Mat grey;
  cv::cvtColor(img.bgr, grey, cv::COLOR_BGR2GRAY);
  const auto stations = referenceStations(*f.scene, 10.0);
  int seen = 0;
  for (const auto& st : stations) {
    const Vec3 p_cam = T.inverse() * st.p_world;
    const auto px = f.cam.project(p_cam);
    if (!px || !f.cam.inImage(*px, 8)) continue;
    // Visible: the ray to the station hits the surface at the station.
    const Vec3 d = (st.p_world - T.translation()).normalized();
    const auto hit = f.scene->raycast({T.translation(), d});
    if (!hit || (hit->p_world - st.p_world).norm() > 1e-4) continue;
    ++seen;
    const int x = static_cast<int>(std::lround(px->x())), y = static_cast<int>(std::lround(px->y()));
    // On a mask pixel (or its direct neighbour: the projection may fall on a pixel border).
    bool mask = false;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) mask |= img.crack_mask.at<std::uint8_t>(y + dy, x + dx) != 0;
    EXPECT_TRUE(mask) << st.crack << " s=" << st.s_mm;
    // Near the darkest part: the 3x3 minimum there is clearly darker than the 15x15 median around it
    // (for cracks >= 0.2 mm; hairlines cover < 1/4 of a 0.6 mm pixel here).
    if (st.width_mm < 0.2) continue;
    double mn = 255;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) mn = std::min<double>(mn, grey.at<std::uint8_t>(y + dy, x + dx));
    cv::Mat win = grey(cv::Rect(x - 7, y - 7, 15, 15)).clone().reshape(1, 1);
    std::vector<std::uint8_t> v(win.begin<std::uint8_t>(), win.end<std::uint8_t>());
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    EXPECT_LT(mn, 0.93 * v[v.size() / 2]) << st.crack << " s=" << st.s_mm;
  }
  EXPECT_GE(seen, 5);
}

TEST(Render, DeterministicForASeedAndThreadCount) {
  Fixture f(0.05);
  const Renderer r(*f.scene, f.cam, f.spec->rig, f.spec->light);
  const Pose T = topDownCamera(Vec3(0, 0, 0.6), 0.5);
  const RenderedImage a = r.render({T}, 42);
  RenderedImage b;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    b = r.render({T}, 42);
  }
  EXPECT_EQ(cv::norm(a.bgr, b.bgr, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.crack_mask, b.crack_mask, cv::NORM_INF), 0.0);
  const RenderedImage c = r.render({T}, 43);
  EXPECT_GT(cv::norm(a.bgr, c.bgr, cv::NORM_L1), 0.0);  // noise follows the seed
}

TEST(Render, AdaptiveSupersamplingMatchesFull) {
  Fixture f(0.05);
  RigSpec full = f.spec->rig;
  full.adaptive_supersampling = false;
  full.noise_free = true;
  RigSpec adaptive = full;
  adaptive.adaptive_supersampling = true;
  const Pose T = topDownCamera(Vec3(0, 0, 0.6), 0.5);
  const RenderedImage a = Renderer(*f.scene, f.cam, adaptive, f.spec->light).render({T}, 1);
  const RenderedImage b = Renderer(*f.scene, f.cam, full, f.spec->light).render({T}, 1);
  EXPECT_LT(a.stats.rays, b.stats.rays / 2);
  EXPECT_EQ(cv::norm(a.crack_mask, b.crack_mask, cv::NORM_L1), 0.0);
  cv::Mat diff;
  cv::absdiff(a.bgr, b.bgr, diff);
  // Only sub-pixel pores (0.8 mm at 1.2 mm/px here) are averaged differently.
  EXPECT_LT(cv::mean(diff)[0], 2.5);
}

TEST(Simulator, ShortRunWritesRecordingAndGroundTruth) {
  const auto dir = std::filesystem::temp_directory_path() / "crackscan_sim_test_run";
  std::filesystem::remove_all(dir);
  SceneSpec spec = presetScene("demo");
  spec.rig.supersampling = 2;
  SimulateOptions o;
  o.out_dir = dir.string();
  o.duration_s = 1.6;
  o.image_scale = 0.04;
  o.seed = 3;
  const SimulationSummary s = simulate(spec, o);
  EXPECT_EQ(s.images, 3u);  // 2 Hz, at 0.25, 0.75, 1.25 s
  EXPECT_EQ(s.scans, 16u);
  EXPECT_GE(s.imu_samples, 320u);
  EXPECT_EQ(s.cracks, spec.cracks.size());
  EXPECT_GT(s.stations, 100u);
  for (const char* name : {"recording.bag", "calibration.yaml", "gt_body.tum", "gt_camera.tum", "cracks.json",
                           "stations.csv", "stations.json", "object.json", "masks"})
    EXPECT_TRUE(std::filesystem::exists(dir / name)) << name;
  EXPECT_EQ(io::readTum((dir / "gt_camera.tum").string()).size(), 3u);
  const Calibration c = loadCalibration((dir / "calibration.yaml").string());
  EXPECT_EQ(c.camera.width, s.image_width);
  EXPECT_EQ(s.image_width, 164);
  EXPECT_GT(s.recording_bytes, 0u);
  std::filesystem::remove_all(dir);
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST(Simulator, SameSeedSameOutput) {
  const auto base = std::filesystem::temp_directory_path() / "crackscan_sim_test_det";
  std::filesystem::remove_all(base);
  SceneSpec spec = presetScene("demo");
  spec.rig.supersampling = 2;
  auto run = [&](const std::string& sub, std::uint64_t seed) {
    SimulateOptions o;
    o.out_dir = (base / sub).string();
    o.duration_s = 1.1;
    o.image_scale = 0.03;
    o.seed = seed;
    o.format = SimulateOptions::Format::kFolder;
    return simulate(spec, o);
  };
  run("a", 9);
  run("b", 9);
  run("c", 10);
  for (const char* f : {"gt_body.tum", "gt_camera.tum", "stations.csv", "cracks.json", "recording/imu.csv"})
    EXPECT_EQ(slurp(base / "a" / f), slurp(base / "b" / f)) << f;
  EXPECT_NE(slurp(base / "a" / "recording/imu.csv"), slurp(base / "c" / "recording/imu.csv"));
  for (const auto& e : std::filesystem::directory_iterator(base / "a" / "masks"))
    EXPECT_EQ(slurp(e.path()), slurp(base / "b" / "masks" / e.path().filename())) << e.path();
  for (const auto& e : std::filesystem::directory_iterator(base / "a" / "recording" / "images"))
    EXPECT_EQ(slurp(e.path()), slurp(base / "b" / "recording" / "images" / e.path().filename())) << e.path();
  std::filesystem::remove_all(base);
}

}  // namespace
}  // namespace crackscan::sim
