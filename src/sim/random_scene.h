#pragma once
// Random inspection scenes for generalisation tests: one concrete member (slab/beam, wall panel,
// circular pier, box-girder web, tunnel lining, abutment with a wing wall) with cracks of several
// families, crack look-alikes, a per-scene concrete look, light, surroundings for the LiDAR and a
// handheld path that keeps the member in the camera's and the LiDAR's view.
//
// Everything is a pure function of the seed, drawn with SplitMix64 (motion.h; never std
// distributions, whose output differs between standard libraries), so a seed names the same
// scene on every platform. Independent streams (member, look, light, cracks, look-alikes,
// surroundings, path) keep one part fixed when another one's drawing changes.
//
// Seed split: seeds 0-999 are for training and tuning, seeds from kFirstEvaluationSeed on for
// evaluation only; never tune on an evaluation seed.
//
// Reduced mode (the default, sized for the benchmark on a 2-core machine) changes the recording,
// not the scene: a shorter path (20-40 s over a smaller stretch of the member, one ellipse loop),
// the camera at 1-2 Hz instead of 5 Hz, and images rendered at image_scale < 1, chosen so that a
// pixel on the member at the median stand-off covers at most max_mm_per_px (0.25 mm: coarser than
// the full-resolution 0.1-0.2 mm, so the finest hairlines are harder than on the real rig). The
// LiDAR and IMU are the paper rig's. Full mode: the same member, cracks and light, the paper
// rig's 5 Hz at full resolution, a path about twice as long (slower, more loops).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/seed_split.h"
#include "sim/scene_spec.h"

namespace crackscan::sim {

enum class MemberType { kSlab, kWall, kPier, kGirderWeb, kTunnel, kAbutment };
constexpr int kMemberTypeCount = 6;

/// "slab", "wall", "pier", "girder-web", "tunnel", "abutment".
std::string toString(MemberType type);
/// Inverse of toString; throws std::invalid_argument naming the value and the valid names.
MemberType parseMemberType(const std::string& name);
/// All member types in enum order.
std::vector<MemberType> allMemberTypes();

struct RandomSceneOptions {
  /// Benchmark size (see the header comment): 20-40 s path, camera at 1-2 Hz, image_scale < 1 so a
  /// pixel on the member is <= max_mm_per_px. false: the paper rig's 5 Hz, full resolution, a
  /// path about twice as long; the member, cracks, look-alikes and light are the same.
  bool reduced = true;
  std::optional<MemberType> member;       ///< force the member type (default: seed % 6)
  double max_mm_per_px = 0.25;            ///< [mm/px] reduced: pixel footprint at the median stand-off
  double reduced_min_duration_s = 20.0;   ///< [s] reduced: shortest recording
  double reduced_max_duration_s = 40.0;   ///< [s] reduced: longest recording
  double max_speed_m_s = 0.5;             ///< [m/s] camera speed limit of the path
  double max_turn_deg_s = 45.0;           ///< [deg/s] camera turn-rate limit of the path
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// Seeds 0..999: training/tuning; kFirstEvaluationSeed and above: evaluation only (core/seed_split.h).
using crackscan::kFirstEvaluationSeed;
using crackscan::isEvaluationSeed;

/// The member type seed `seed` gets without options.member: seed % 6, so any 6 consecutive seeds
/// hold every type once (20 evaluation seeds: at least 3 of each).
MemberType memberTypeForSeed(std::uint64_t seed);

/// A random scene; passes SceneSpec::check(). Name "random-<type>-<seed>"; geometry_seed is drawn
/// from the seed. Throws std::invalid_argument for bad options.
SceneSpec randomScene(std::uint64_t seed, const RandomSceneOptions& options = {});

}  // namespace crackscan::sim
