// Diagnostics of the odometry on the hard simulated scenes of lio/sim_scenes.h (not a test:
// prints figures). Usage:
//   lio_scene_bench SCENE [duration_s] [close|default] [--dump] [--static S] [--loops L]
//                   [--offset-ms MS] [--drop K,K,...] [--plane-sweep K] [--config odo.yaml]
// SCENE: pier, column, wall, tunnel, yard. --dump prints one line per scan (quality, error).
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

#include "lio/sim_scenes.h"

using namespace crackscan;
using namespace crackscan::lio;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: lio_scene_bench SCENE [duration_s] [close|default] [--dump] [--static S] "
                         "[--loops L] [--offset-ms MS] [--drop K,K] [--plane-sweep K] [--config FILE]\n");
    return 2;
  }
  const std::string scene = argv[1];
  double duration = 40.0, static_s = 2.0, loops = -1.0;
  bool dump = false;
  std::string preset = "close", config;
  simcases::SimCase extra;
  int pos = 0;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--dump") dump = true;
    else if (a == "--static") static_s = std::atof(next().c_str());
    else if (a == "--loops") loops = std::atof(next().c_str());
    else if (a == "--offset-ms") extra.lidar_clock_offset_s = 1e-3 * std::atof(next().c_str());
    else if (a == "--plane-sweep") extra.dominant_plane_sweep = std::atoi(next().c_str());
    else if (a == "--config") config = next();
    else if (a == "--drop") {
      std::stringstream ss(next());
      std::string k;
      while (std::getline(ss, k, ',')) extra.drop_sweeps.push_back(std::atoi(k.c_str()));
    } else if (pos == 0) {
      duration = std::atof(a.c_str());
      ++pos;
    } else {
      preset = a;
    }
  }
  LioOptions o = preset == "default" ? LioOptions{} : closeRangeOptions();
  if (!config.empty()) o = loadLioOptions(config, o);
  simcases::SimCase c = simcases::makeCase(scene, duration, static_s, loops);
  c.lidar_clock_offset_s = extra.lidar_clock_offset_s;
  c.drop_sweeps = extra.drop_sweeps;
  c.dominant_plane_sweep = extra.dominant_plane_sweep;
  const simcases::SimCaseResult r = simcases::runCase(c, o);
  if (dump) {
    std::printf("scan t_s status quality reasons upd matched it rms_mm eig0 ddim mahal still ins err_mm err_deg sigma_mm\n");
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
      std::printf("%zu %.2f %s %s %s %zu %zu %d %.2f %.5f %d %.2f %d %d %.2f %.3f %.2f\n", s.index, t, toString(s.status),
                  toString(s.quality), why.empty() ? "-" : why.c_str(), s.update_points,
                  s.matched_points, s.iterations, 1e3 * s.residual_rms_m, s.info_eigenvalues[0], s.degenerate_dims,
                  s.correction_mahalanobis, int(s.stationary), int(s.map_inserted), e, er, 1e3 * s.position_sigma_m);
    }
  }
  for (const auto& w : r.res.report.warnings) std::printf("warning: %s\n", w.c_str());
  std::printf("[%s %.0f s, %s options] %s\n", scene.c_str(), duration, preset.c_str(), simcases::summary(r).c_str());
  return 0;
}
