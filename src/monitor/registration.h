#pragma once
// Registration of a later inspection's cloud (B) onto an earlier one's (A), restricted to the
// member (docs/monitoring.md). Coarse: FPFH features + RANSAC with pre-rejection (PCL
// SampleConsensusPrerejective) on voxel-thinned whole clouds, with principal-axes starts (four
// sign choices) and the identity as rival starts, each scored by a short ICP; fine: Generalized
// ICP (PCL) on the member region, the box around A's cracks plus a margin, grown until the
// geometry constrains all six degrees of freedom. The result carries the residual, the overlap,
// the conditioning and a quality flag.
#include <cstdint>
#include <string>
#include <vector>

#include "core/pose.h"

namespace crackscan::monitor {

/// Axis-aligned box in A's frame [m].
struct Box {
  Vec3 min = Vec3::Constant(-1e9), max = Vec3::Constant(1e9);
  bool contains(const Vec3& p) const { return (p.array() >= min.array()).all() && (p.array() <= max.array()).all(); }
  Box expanded(double m) const { return {min - Vec3::Constant(m), max + Vec3::Constant(m)}; }
  bool bounded() const { return (max - min).maxCoeff() < 1e8; }
};

struct RegistrationOptions {
  double coarse_voxel_m = 0.03;       ///< [m] voxel of the coarse clouds (FPFH, scoring)
  double normal_radius_m = 0.08;      ///< [m] normals for FPFH
  double feature_radius_m = 0.15;     ///< [m] FPFH radius
  int ransac_iterations = 20000;      ///< RANSAC iterations
  double ransac_inlier_m = 0.06;      ///< [m] inlier distance of RANSAC (2 coarse voxels)
  double ransac_inlier_fraction = 0.2;  ///< [-] least inlier share of an accepted pose
  std::uint32_t seed = 1;             ///< RANSAC sampling (PCL draws with rand(); seeded here)
  double fine_voxel_m = 0.004;        ///< [m] voxel of the fine clouds
  std::size_t fine_max_points = 60000;  ///< fine clouds are thinned further (every k-th voxel) to about this many
  double fine_max_distance_m = 0.02;  ///< [m] GICP correspondence distance (after the coarse ICP)
  int fine_iterations = 80;           ///< GICP iterations
  double member_margin_m = 0.30;      ///< [m] member region: A's crack box grown by this
  int region_growth_steps = 3;        ///< times the margin is doubled when the region is degenerate
  double min_condition = 0.02;        ///< [-] smallest / largest eigenvalue of the 6x6 point-to-plane normal matrix (rotations in m at the region's radius)
  double residual_inlier_m = 0.01;    ///< [m] correspondences within this count in the residual and overlap
  double good_rms_m = 0.0025;         ///< [m] quality good: residual RMS at most this ...
  double good_overlap = 0.6;          ///< [-] ... and at least this share of B's region points has an A partner
  /// [-] coarse starts whose score is within this of the best are told apart by the crack marks
  /// (a symmetric member fits as well turned by 180 deg)
  double symmetry_tolerance = 0.05;
  double mark_distance_m = 0.02;      ///< [m] a mark of B lands on A's marks this close
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

struct RegistrationResult {
  Pose T_a_b = Pose::Identity();         ///< maps B's points into A's frame
  Pose T_a_b_coarse = Pose::Identity();  ///< the coarse start
  std::string coarse_method;             ///< "fpfh-ransac", "principal-axes", "identity"
  double coarse_score = 0;               ///< [-] share of coarse B points with an A neighbour after the short ICP
  double coarse_marks = -1;              ///< [-] share of B's crack marks on A's at the chosen start (-1: no marks)
  bool ransac_found = false;
  Box region;                            ///< member region used (A's frame)
  std::size_t region_points_a = 0, region_points_b = 0;
  double rms_m = 0;                      ///< [m] RMS point-to-plane distance of B's region points to A (inliers)
  double median_m = 0;                   ///< [m] median absolute point-to-plane distance (inliers)
  double overlap = 0;                    ///< [-] share of B's region points within residual_inlier_m of A
  double condition = 0;                  ///< [-] see RegistrationOptions::min_condition
  bool converged = false;
  std::string quality = "poor";          ///< "good", "fair" (2x the good limits) or "poor"
  std::vector<std::string> notes;        ///< why the quality is not good, or what was done
};

/// Registers B onto A. `member` bounds A's member (unbounded: the whole cloud); `normals_a` must be
/// empty or one per point of `a` (the stages re-estimate normals on their thinned clouds). Expected failure (too few points, no
/// overlap) gives quality "poor" with a note, not an exception. `marks_a` / `marks_b`: crack
/// centre-line points of each (optional), which choose between starts that fit equally well.
RegistrationResult registerClouds(const std::vector<Vec3>& a, const std::vector<Vec3>& normals_a,
                                  const std::vector<Vec3>& b, const Box& member, const RegistrationOptions& options,
                                  const std::vector<Vec3>& marks_a = {}, const std::vector<Vec3>& marks_b = {});

/// Voxel-centroid thinning (helper, exposed for tests).
std::vector<Vec3> voxelThin(const std::vector<Vec3>& points, double voxel_m);

}  // namespace crackscan::monitor
