#pragma once
// Stateless hashing and value noise: every random quantity in the simulator is a pure function of
// (seed, indices), so results do not depend on the thread schedule.
#include <cmath>
#include <cstdint>

#include "core/pose.h"

namespace crackscan::sim {

/// SplitMix64 finaliser: a bijective, well-mixing 64-bit hash.
inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}
inline std::uint64_t hashCombine(std::uint64_t a, std::uint64_t b) { return mix64(a ^ mix64(b + 0x632BE59BD9B4E019ULL)); }
/// [0, 1) from the top 53 bits.
inline double unitFromHash(std::uint64_t h) { return static_cast<double>(mix64(h) >> 11) * 0x1.0p-53; }
inline double hashUnit(std::uint64_t seed, std::uint64_t i) { return unitFromHash(hashCombine(seed, i)); }
/// Lattice hash: one multiply-xor mix of the three coordinates, then one finaliser (cheap: the
/// texture evaluates dozens per sample).
inline std::uint64_t hash3i(std::int64_t x, std::int64_t y, std::int64_t z, std::uint64_t seed) {
  return mix64(seed ^ (static_cast<std::uint64_t>(x) * 0x9E3779B185EBCA87ULL) ^
               (static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4FULL) ^
               (static_cast<std::uint64_t>(z) * 0x165667B19E3779F9ULL));
}

inline double smoothstep(double e0, double e1, double x) {
  const double t = std::fmin(1.0, std::fmax(0.0, (x - e0) / (e1 - e0)));
  return t * t * (3 - 2 * t);
}

/// Trilinear value noise in [0, 1], lattice spacing 1.
inline double valueNoise3(const Vec3& p, std::uint64_t seed) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy), iz = static_cast<std::int64_t>(fz);
  auto s = [](double t) { return t * t * (3 - 2 * t); };
  const double tx = s(p.x() - fx), ty = s(p.y() - fy), tz = s(p.z() - fz);
  double c[8];
  for (int k = 0; k < 8; ++k)
    c[k] = static_cast<double>(hash3i(ix + (k & 1), iy + ((k >> 1) & 1), iz + (k >> 2), seed) >> 11) * 0x1.0p-53;
  const double x00 = c[0] + tx * (c[1] - c[0]), x10 = c[2] + tx * (c[3] - c[2]);
  const double x01 = c[4] + tx * (c[5] - c[4]), x11 = c[6] + tx * (c[7] - c[6]);
  const double y0 = x00 + ty * (x10 - x00), y1 = x01 + ty * (x11 - x01);
  return y0 + tz * (y1 - y0);
}

}  // namespace crackscan::sim
