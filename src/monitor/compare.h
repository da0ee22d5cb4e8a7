#pragma once
// `crackscan compare`: two runs of `crackscan run` on the same member (A earlier, B later), B
// registered onto A (registration.h), cracks matched in A's frame (matching.h), growth of the
// matched ones (growth.h); changes.json, changes.csv and compare.html (docs/monitoring.md).
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "measure/inventory.h"
#include "monitor/growth.h"
#include "monitor/matching.h"
#include "monitor/registration.h"

namespace crackscan::monitor {

struct CompareOptions {
  RegistrationOptions registration;
  MatchOptions matching;
  GrowthOptions growth;
  /// [mm] a crack of B (A) without partner is listed new (vanished) from this length ...
  double new_min_length_mm = 25.0;
  std::size_t new_min_stations = 2;  ///< ... with at least this many measured stations (else "...-unconfirmed")
  std::size_t max_cloud_points = 400000;  ///< clouds are thinned (every k-th point) to about this many
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// What compare reads from a run folder: cloud.ply (x y z, nx ny nz) and cracks.json; the
/// crack maps 07-measurement/crackmap_*.svg when present; the GT folder named in manifest.json.
struct RunData {
  std::string dir;
  std::vector<Vec3> cloud, normals;   ///< [m] the run's world
  measure::CrackInventory inventory;
  std::vector<std::string> crackmap_svgs;  ///< paths
  std::string gt_dir;                 ///< manifest inputs.gt ("" when run without --gt)
};

/// Reads a run folder; throws std::runtime_error naming the missing file.
RunData readRun(const std::string& run_dir);

/// One match group with its growth and the verdict.
struct CrackChange {
  int group = 0;
  MatchGroup match;
  GroupGrowth growth;
  /// "grown" (significant widening or extension), "narrowed" or "shortened" (significant, as
  /// measured), "unchanged", "new", "new-unconfirmed" (a B-only crack too short or unmeasured),
  /// "vanished", "vanished-unconfirmed" (likewise for A).
  std::string status;
  double max_width_a_mm = 0, max_width_b_mm = 0;  ///< [mm] over the group's cracks
  double length_a_mm = 0, length_b_mm = 0;        ///< [mm]
  std::size_t stations_b_measured = 0;
  Vec3 centre = Vec3::Zero();                     ///< [m] A's frame
};

struct CompareResult {
  RegistrationResult registration;
  MatchResult match;
  std::vector<CrackChange> changes;       ///< one per match group
  std::vector<GrowthCrack> cracks_a, cracks_b;  ///< both in A's frame
  std::size_t grown = 0, new_cracks = 0, vanished = 0, unchanged = 0;
};

/// Registers, matches and measures growth (no files).
CompareResult compareRuns(const RunData& a, const RunData& b, const CompareOptions& options);

/// A run's cracks as GrowthCracks, their points mapped by T (A's frame for B).
std::vector<GrowthCrack> growthCracks(const measure::CrackInventory& inventory, const Pose& T);

/// changes.json (format crackscan-changes/1).
nlohmann::json changesJson(const CompareResult& result, const RunData& a, const RunData& b, const CompareOptions& options);

/// Writes changes.json, changes.csv (one row per station of A's matched cracks) and compare.html
/// into out_dir (created).
void writeCompareOutputs(const CompareResult& result, const RunData& a, const RunData& b,
                         const CompareOptions& options, const std::string& out_dir);

/// compare.html: change map, table of cracks by change, width along each matched crack A vs B.
std::string compareHtml(const CompareResult& result, const RunData& a, const RunData& b);

}  // namespace crackscan::monitor
