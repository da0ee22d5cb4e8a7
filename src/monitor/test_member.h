#pragma once
// A synthetic member for the monitor tests: a slab on a ground plane with a step on it and a
// block beside it (every degree of freedom constrained), sampled every `step` with noise.
#include <random>
#include <vector>

#include "core/pose.h"

namespace crackscan::monitor {

/// Points every `step` [m] on the visible faces of axis-aligned boxes, plus ground, with noise.
inline std::vector<Vec3> memberCloud(double step, double noise, unsigned seed, double offset) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise);
  std::vector<Vec3> pts;
  auto face = [&](const Vec3& o, const Vec3& u, const Vec3& v, double lu, double lv) {
    for (double a = offset * step; a <= lu; a += step)
      for (double b = offset * step; b <= lv; b += step) pts.push_back(o + a * u + b * v + Vec3(n(rng), n(rng), n(rng)));
  };
  auto box = [&](const Vec3& lo, const Vec3& hi) {
    const Vec3 d = hi - lo;
    face(Vec3(lo.x(), lo.y(), hi.z()), Vec3::UnitX(), Vec3::UnitY(), d.x(), d.y());  // top
    face(lo, Vec3::UnitX(), Vec3::UnitZ(), d.x(), d.z());                            // -y side
    face(Vec3(lo.x(), hi.y(), lo.z()), Vec3::UnitX(), Vec3::UnitZ(), d.x(), d.z());  // +y side
    face(lo, Vec3::UnitY(), Vec3::UnitZ(), d.y(), d.z());                            // -x side
    face(Vec3(hi.x(), lo.y(), lo.z()), Vec3::UnitY(), Vec3::UnitZ(), d.y(), d.z());  // +x side
  };
  face(Vec3(-0.6, -0.5, 0), Vec3::UnitX(), Vec3::UnitY(), 1.6, 1.0);  // ground
  box(Vec3(-0.4, -0.2, 0.0), Vec3(0.6, 0.2, 0.12));                   // slab
  box(Vec3(-0.4, -0.2, 0.12), Vec3(-0.1, 0.05, 0.2));                 // step on it
  box(Vec3(0.75, 0.1, 0.0), Vec3(0.9, 0.3, 0.25));                    // block beside it
  return pts;
}

}  // namespace crackscan::monitor
