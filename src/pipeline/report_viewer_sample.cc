// report_viewer_sample OUT.html: a report of a synthetic member with the 3D view, for the browser
// test (ctest -L browser, scripts/check-report.sh). A 1.2 x 0.4 x 0.2 m slab sampled every 3 mm,
// two cracks on its top face whose width grows along them through every width class, a camera
// path above it with keyframes looking down.
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <exception>
#include <random>

#include "core/atomic_file.h"
#include "pipeline/report.h"

namespace {
using crackscan::pipeline::ReportCrack;
using crackscan::pipeline::ReportData;
using crackscan::pipeline::ReportStation;
using crackscan::pipeline::ViewerCrack;

constexpr float kLx = 1.2f, kLy = 0.4f, kLz = 0.2f, kStep = 0.003f;

/// Crack k on the top face: y(x) wavy, x in [x0, x0 + 0.5]; width from 0.05 to 1.3 mm along it.
Eigen::Vector3f crackPoint(int k, float t) {
  const float x = 0.15f + 0.5f * k + 0.45f * t;
  return {x, 0.2f + 0.06f * std::sin(9.0f * t + k) + 0.08f * (t - 0.5f), kLz};
}
float crackWidth(float t) { return 0.05f + 1.25f * t; }

ReportData sample() {
  ReportData d;
  d.title = "crackscan report: synthetic slab (viewer sample)";
  d.created = "report_viewer_sample";
  d.summary = {{"cracks", "2"}};
  crackscan::pipeline::ViewerData v;
  v.source = "synthetic slab";
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 8.0f);
  auto add = [&](const Eigen::Vector3f& p) {
    // Distance to the cracks on the top face (crack points: within half a width + 1 mm).
    bool crack = false;
    float prob = 0.02f;
    if (p.z() > kLz - 1e-4f)
      for (int k = 0; k < 2; ++k)
        for (int i = 0; i <= 200; ++i) {
          const float t = i / 200.0f;
          const float dist = (crackPoint(k, t) - p).norm();
          if (dist < 0.5e-3f * crackWidth(t) + 1.5e-3f) crack = true;
          prob = std::max(prob, std::exp(-dist * dist / (2 * 4e-3f * 4e-3f)));
        }
    const std::uint8_t g = static_cast<std::uint8_t>(std::clamp(165.0f + noise(rng) + 20 * p.x(), 0.0f, 255.0f));
    v.cloud.xyz.push_back(p);
    v.cloud.rgb.push_back(crack ? std::array<std::uint8_t, 3>{60, 55, 50} : std::array<std::uint8_t, 3>{g, g, static_cast<std::uint8_t>(g - 8)});
    v.cloud.crack_prob.push_back(crack ? 0.9f : prob);
    v.cloud.crack_label.push_back(crack);
  };
  const int nx = static_cast<int>(kLx / kStep), ny = static_cast<int>(kLy / kStep), nz = static_cast<int>(kLz / kStep);
  for (int i = 0; i <= nx; ++i)
    for (int j = 0; j <= ny; ++j) {
      add({i * kStep, j * kStep, kLz});
      add({i * kStep, j * kStep, 0});
    }
  for (int i = 0; i <= nx; ++i)
    for (int k = 1; k < nz; ++k) {
      add({i * kStep, 0, k * kStep});
      add({i * kStep, kLy, k * kStep});
    }
  for (int j = 1; j < ny; ++j)
    for (int k = 1; k < nz; ++k) {
      add({0, j * kStep, k * kStep});
      add({kLx, j * kStep, k * kStep});
    }
  v.source_points = v.cloud.xyz.size();
  v.options.max_points = 150000;  // fewer than the cloud: the page says what was left out
  v.options.initial_points = 60000;

  cv::Mat crop(120, 120, CV_8UC3, cv::Scalar(160, 165, 170));
  cv::line(crop, {10, 20}, {110, 100}, {40, 40, 40}, 3, cv::LINE_AA);
  for (int k = 0; k < 2; ++k) {
    ViewerCrack vc;
    vc.id = k + 1;
    ReportCrack rc;
    rc.id = vc.id;
    double len = 0;
    for (int i = 0; i <= 100; ++i) {
      const float t = i / 100.0f;
      vc.polyline.push_back(crackPoint(k, t));
      vc.width_mm.push_back(i % 25 == 12 ? NAN : crackWidth(t));  // a few unmeasured stretches
      vc.normal.push_back(Eigen::Vector3f::UnitZ());
      if (i) len += 1e3 * (crackPoint(k, t) - crackPoint(k, (i - 1) / 100.0f)).norm();
      if (i % 10 == 0) {
        ReportStation s;
        s.id = i / 10;
        s.s_mm = len;
        s.width_mm = crackWidth(t);
        s.uncertainty_mm = 0.03;
        s.status = "measured";
        rc.stations.push_back(s);
      }
    }
    vc.length_mm = rc.length_mm = len;
    vc.max_width_mm = rc.max_width_mm = crackWidth(1);
    vc.mean_width_mm = rc.mean_width_mm = crackWidth(0.5f);
    vc.stations_measured = vc.stations = rc.stations_measured = rc.stations.size();
    rc.crops = {{"station 2", crop, "crop (synthetic)"}, {"station 5", crop, "best crop (synthetic)"}};
    rc.best_crop = 1;
    v.cracks.push_back(vc);
    d.cracks.push_back(rc);
  }
  for (int i = 0; i <= 200; ++i) {
    const float t = i / 200.0f;
    v.path.push_back({-0.1f + 1.4f * t, 0.2f + 0.1f * std::sin(6.28f * t), 0.75f});
    if (i % 25 == 0) v.keyframes.push_back({v.path.back(), -Eigen::Vector3f::UnitZ()});
  }
  d.viewer = v;
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: report_viewer_sample OUT.html\n");
    return 2;
  }
  try {
    crackscan::writeFileAtomically(argv[1], crackscan::pipeline::renderReportHtml(sample()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "report_viewer_sample: %s\n", e.what());
    return 1;
  }
  return 0;
}
