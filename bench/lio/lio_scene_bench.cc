// Diagnostics of the odometry on the hard simulated scenes of lio/sim_scenes.h (not a test:
// prints figures). Usage (--help lists the flags):
//   lio_scene_bench SCENE [DURATION_S] [close|default] [--dump] [--static S] [--loops L]
//                   [--offset-ms MS] [--drop K,K,...] [--plane-sweep K] [--config odo.yaml]
//                   [--camera-rate HZ] [--image-scale S]
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "lio/sim_scenes.h"

using namespace crackscan;
using namespace crackscan::lio;

int main(int argc, char** argv) {
  CLI::App app{"Odometry on a hard simulated scene (lio/sim_scenes.h): summary, or one line per scan with --dump"};
  std::string scene, preset = "close", config;
  double duration = 40.0, static_s = 2.0, loops = -1.0, offset_ms = 0;
  bool dump = false;
  simcases::SimCase extra;
  app.add_option("scene", scene, "pier, column, wall, tunnel, yard (or walkway)")->required();
  app.add_option("duration", duration, "[s] simulated time")->capture_default_str();
  app.add_option("options", preset, "close (lio::closeRangeOptions) or default (LioOptions{})")
      ->check(CLI::IsMember({"close", "default"}))
      ->capture_default_str();
  app.add_flag("--dump", dump, "one line per scan (quality, error)");
  app.add_option("--static", static_s, "[s] at rest at the start")->capture_default_str();
  app.add_option("--loops", loops, "loops of the path (negative: the scene's own)")->capture_default_str();
  app.add_option("--offset-ms", offset_ms, "[ms] LiDAR clock offset")->capture_default_str();
  app.add_option("--drop", extra.drop_sweeps, "sweeps to drop, K,K,...")->delimiter(',');
  app.add_option("--plane-sweep", extra.dominant_plane_sweep, "sweep in which only a fraction of the ground points is kept (-1: none)")
      ->capture_default_str();
  app.add_option("--camera-rate", extra.camera_rate_hz, "[Hz] render images for the camera aid (0: none)")
      ->capture_default_str();
  app.add_option("--image-scale", extra.image_scale, "of the rig's camera")->capture_default_str();
  app.add_option("--config", config, "odometry options YAML over the preset")->check(CLI::ExistingFile);
  CLI11_PARSE(app, argc, argv);
  extra.lidar_clock_offset_s = 1e-3 * offset_ms;
  LioOptions o = preset == "default" ? LioOptions{} : closeRangeOptions();
  if (!config.empty()) o = loadLioOptions(config, o);
  simcases::SimCase c = simcases::makeCase(scene, duration, static_s, loops);
  c.lidar_clock_offset_s = extra.lidar_clock_offset_s;
  c.drop_sweeps = extra.drop_sweeps;
  c.dominant_plane_sweep = extra.dominant_plane_sweep;
  c.camera_rate_hz = extra.camera_rate_hz;
  c.image_scale = extra.image_scale;
  const simcases::SimCaseResult r = simcases::runCase(c, o);
  if (dump) {
    std::printf("scan t_s status quality reasons upd matched it rms_mm eig0 ddim mahal still ins err_mm err_deg sigma_mm vis\n");
    std::size_t j = 0;
    for (const auto& s : r.res.scans) {
      double e = -1, er = -1, t = -1;
      if (j < r.t_s.size() && s.status != ScanStatus::kSkippedBeforeImu) {
        t = r.t_s[j];
        e = 1e3 * r.err_m[j];
        er = r.rot_err_deg[j];
        ++j;
      }
      const std::string why = qualityReasonsString(s.quality_reasons);
      std::printf("%zu %.2f %s %s %s %zu %zu %d %.2f %.5f %d %.2f %d %d %.2f %.3f %.2f %d%s\n", s.index, t, toString(s.status),
                  toString(s.quality), why.empty() ? "-" : why.c_str(), s.update_points,
                  s.matched_points, s.iterations, 1e3 * s.residual_rms_m, s.info_eigenvalues[0], s.degenerate_dims,
                  s.correction_mahalanobis, int(s.stationary), int(s.map_inserted), e, er, 1e3 * s.position_sigma_m, s.visual_inliers, s.visual_used ? "*" : "");
    }
  }
  for (const auto& w : r.res.report.warnings) std::printf("warning: %s\n", w.c_str());
  if (c.camera_rate_hz > 0) {
    const auto& v = r.res.report.visual;
    std::printf("camera aid: %zu images, %zu matched (mean %.0f inliers), %zu anchored, %zu updates used them\n", v.images,
                v.matched_images, v.mean_inliers, v.anchored_images, v.updates);
  }
  std::printf("[%s %.0f s, %s options] %s\n", scene.c_str(), duration, preset.c_str(), simcases::summary(r).c_str());
  return 0;
}
