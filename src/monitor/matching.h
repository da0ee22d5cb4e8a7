#pragma once
// Crack matching between two inspections, with both crack sets in A's frame (docs/monitoring.md):
// two cracks share a stretch where the samples of one lie within max_distance_mm of the other
// and run in the same direction (within max_angle_deg); pairs that share enough are linked, and
// the connected groups of the bipartite graph are the matches: one to one, split (one crack of A
// is several in B), merged (several of A are one in B), or a mix; cracks of A without a partner
// have vanished (closed, repaired or not seen), cracks of B without one are new.
#include <string>
#include <vector>

#include "core/pose.h"

namespace crackscan::monitor {

/// A crack centre line, in A's frame [m].
struct CrackLine {
  int id = 0;
  std::vector<Vec3> points;
};

struct MatchOptions {
  double max_distance_mm = 10.0;      ///< [mm] a sample lies on the other crack when this close
  double max_angle_deg = 35.0;        ///< [deg] ... and their directions agree within this
  double min_shared_mm = 15.0;        ///< [mm] least shared length of a linked pair (half the shorter crack when shorter) ...
  double min_shared_fraction = 0.25;  ///< [-] ... and at least this share of the shorter crack
  double sample_mm = 2.0;             ///< [mm] resampling step of the centre lines
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// Two cracks and what they share.
struct PairOverlap {
  int a = 0, b = 0;                   ///< ids
  double shared_a_mm = 0;             ///< [mm] length of a that lies on b
  double shared_b_mm = 0;             ///< [mm] length of b that lies on a
  double mean_distance_mm = 0;        ///< [mm] mean distance of the shared samples
  bool linked = false;                ///< shares enough to be one crack
};

struct MatchGroup {
  std::vector<int> a, b;  ///< crack ids of A and of B, ascending
  /// "matched" (1:1), "split" (1:n), "merged" (n:1), "split-merged" (n:m), "vanished" (A only),
  /// "new" (B only).
  std::string kind;
};

struct MatchResult {
  std::vector<MatchGroup> groups;     ///< every crack of A and B in exactly one group
  std::vector<PairOverlap> pairs;     ///< every pair that shares anything
};

/// Matches; the ids of a (and of b) must be unique. Throws std::invalid_argument otherwise.
MatchResult matchCracks(const std::vector<CrackLine>& a, const std::vector<CrackLine>& b, const MatchOptions& options);

/// Resamples a polyline every step [m] along its arc (ends kept); helper shared with growth.
std::vector<Vec3> resample(const std::vector<Vec3>& points, double step_m);

/// Closest point of a polyline to p: distance [m], arc position [m] and unit direction there.
struct Projection {
  double distance = 1e9, s = 0;
  Vec3 point = Vec3::Zero(), tangent = Vec3::UnitX();
  std::size_t segment = 0;
};
Projection projectOnto(const std::vector<Vec3>& polyline, const Vec3& p);

}  // namespace crackscan::monitor
