// Fusion benchmark: point-view visibility tests per second for HPR and the z-buffer (median of
// several runs), on a synthetic plane + box cloud of about N points seen from one camera, plus
// the frustum culling and a whole addView.
//   fusion_bench [POINTS=1000000] [RUNS=5] [IMAGE_WIDTH=4096]   (--help)
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "fusion/fusion.h"
#include "fusion/test_scene.h"
#include "fusion/visibility.h"

using namespace crackscan;
using namespace crackscan::fusion;

namespace {

template <class F>
double medianSeconds(int runs, F&& f) {
  std::vector<double> t;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Point-view visibility tests per second (HPR, z-buffer), frustum culling and addView on a plane + box"};
  double n_target = 1e6;
  int runs = 5, width = 4096;
  app.add_option("points", n_target, "about this many cloud points")->capture_default_str();
  app.add_option("runs", runs, "runs per figure (median)")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("image_width", width, "[px] camera width (the reference camera scaled)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  testing::TestSceneOptions so;
  so.plane_half = 0.6;
  const testing::TestScene scene(so);
  // Spacing so that the plane holds about n_target points.
  const double spacing = 2 * so.plane_half / std::sqrt(n_target);
  const auto pts = scene.samplePoints(spacing);
  // Reference rig's camera, scaled to the requested width, looking down from 0.9 m so that the
  // whole cloud is in view.
  CameraModel cam = testing::smallCamera(4096, 3000, 4818.2);
  cam.dist = {0.0030435, 0.0663474, -0.0002177, -0.0006655, 0};
  cam = cam.scaled(width / 4096.0);
  cam.width = width;
  cam.height = static_cast<int>(std::lround(3000.0 * width / 4096.0));
  const Pose T = testing::lookAt({0.05, -0.1, 2.9}, {0.0, 0.0, 0.0});
  FusionOptions o;
  FrustumPoints fp;
  const double t_frustum = medianSeconds(runs, [&] { fp = frustumCull(pts, T, cam, o); });
  std::printf("cloud %zu points (spacing %.2f mm), camera %dx%d, %zu in the frustum\n", pts.size(), spacing * 1e3,
              cam.width, cam.height, fp.index.size());
  std::printf("frustum culling : %8.3f s median of %d -> %.3g point tests/s\n", t_frustum, runs,
              pts.size() / t_frustum);
  std::size_t vis_h = 0, vis_z = 0;
  const double t_hpr = medianSeconds(runs, [&] { vis_h = hiddenPointRemoval(fp.p_camera, o.hpr_gamma).num_visible; });
  std::printf("HPR (gamma %.1f) : %8.3f s median of %d -> %.3g point-view tests/s (%zu visible)\n", o.hpr_gamma, t_hpr,
              runs, fp.index.size() / t_hpr, vis_h);
  for (double scale : {0.25, 0.5}) {
    FusionOptions oz = o;
    oz.zbuffer_scale = scale;
    const double t_z = medianSeconds(runs, [&] { vis_z = zbufferVisibility(fp.p_camera, fp.pixel, cam, oz).num_visible; });
    std::printf("z-buffer (x%.2f): %8.3f s median of %d -> %.3g point-view tests/s (%zu visible)\n", scale, t_z, runs,
                fp.index.size() / t_z, vis_z);
  }
  // Whole view (frustum + visibility + sampling + top-N) on a blank image.
  ViewInput v;
  v.T_world_camera = T;
  v.camera = cam;
  v.image = cv::Mat(cam.height, cam.width, CV_8UC3, cv::Scalar(90, 100, 110));
  v.crack = cv::Mat(cam.height, cam.width, CV_8UC1, cv::Scalar(0));
  io::PointCloud cloud;
  cloud.xyz = pts;
  std::vector<double> nz(pts.size(), 1.0), zero(pts.size(), 0.0);
  cloud.setField("nx", zero);
  cloud.setField("ny", zero);
  cloud.setField("nz", nz);
  for (auto method : {VisibilityMethod::kHpr, VisibilityMethod::kZBuffer}) {
    FusionOptions of = o;
    of.visibility = method;
    FusionAccumulator acc(cloud, of);
    const double t_view = medianSeconds(runs, [&] { acc.addView(v); });
    std::printf("addView (%s)  : %8.3f s median of %d -> %.3g points/s\n", toString(method).c_str(), t_view, runs,
                pts.size() / t_view);
  }
  return 0;
}
