#pragma once
// Growth of matched cracks between two inspections, both in A's frame (docs/monitoring.md):
// station-wise width change (each station of A paired with B's width interpolated at the same
// place on B's crack), its combined uncertainty, and the length change at each end of A's crack
// (B's line beyond A's end, or A's line beyond all of B's). A change is significant only beyond
// `sigmas` combined standard deviations.
#include <string>
#include <vector>

#include "core/pose.h"
#include "monitor/matching.h"

namespace crackscan::monitor {

/// A measurement station along a crack, in A's frame.
struct GrowthStation {
  int id = 0;
  double s_mm = 0;                ///< [mm] arc position along its crack
  Vec3 p = Vec3::Zero();          ///< [m]
  double width_mm = 0;            ///< [mm] NaN or `measured` false: not measured
  double uncertainty_mm = 0;      ///< [mm] 1 sigma of the station's width (0: one view)
  bool measured = true;
};

/// One crack with its centre line and stations (A's frame).
struct GrowthCrack {
  int id = 0;
  std::vector<Vec3> polyline;     ///< [m]
  std::vector<GrowthStation> stations;  ///< in arc order
};

struct GrowthOptions {
  double pair_distance_mm = 8.0;     ///< [mm] a station of A pairs with B's line only this close ...
  double end_pair_mm = 3.0;          ///< [mm] ... and, beyond an end of B's line, only this close
  double interpolate_gap_mm = 25.0;  ///< [mm] B's width is interpolated between stations at most this far apart
  double width_sigma_floor_mm = 0.025;  ///< [mm] least 1-sigma of one inspection's station width (one view, a MAD of 0)
  double sigmas = 2.0;               ///< [-] a change is significant beyond this many combined sigmas
  double end_sigma_mm = 2.5;         ///< [mm] 1-sigma of one inspection's crack end position along the crack (tip detection)
  double end_max_gap_mm = 12.0;      ///< [mm] B's line continues an end of A when it passes this close to it
  /// [mm] growth walked along B stops where B comes this close to a crack of A again (a merge with
  /// another crack of the group, or a ring closing onto A's own line away from this end)
  double rejoin_mm = 3.0;
  double sample_mm = 1.0;            ///< [mm] resampling of the lines for the end growth
  /// [-] neighbouring stations share views, so their errors correlate: the median change of n
  /// pairs has the standard error of n / station_correlation independent ones.
  double station_correlation = 3.0;
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// One station of A with B's width at the same place.
struct StationChange {
  int a_crack = 0, a_station = 0;  ///< ids
  int b_crack = -1;                ///< B's crack it was paired on (-1: no pair)
  double s_mm = 0;                 ///< [mm] along A's crack
  Vec3 p = Vec3::Zero();           ///< [m] A's station
  double width_a_mm = 0, width_b_mm = 0;  ///< [mm]
  double sigma_a_mm = 0, sigma_b_mm = 0;  ///< [mm] after the floor
  double change_mm = 0;            ///< [mm] width_b - width_a
  double sigma_mm = 0;             ///< [mm] sqrt(sigma_a^2 + sigma_b^2)
  double distance_mm = 0;          ///< [mm] from A's station to B's line
  bool significant = false;        ///< |change| > sigmas * sigma
};

/// Length change at one end of A's crack.
struct EndChange {
  int a_crack = 0;
  bool at_start = true;        ///< A's first (true) or last point
  Vec3 end_a = Vec3::Zero();   ///< [m] A's end
  Vec3 end_b = Vec3::Zero();   ///< [m] B's corresponding end (beyond A's when grown)
  double change_mm = 0;        ///< [mm] > 0: B's crack reaches further (growth); < 0: B stops short
  double sigma_mm = 0;         ///< [mm] sqrt(2) * end_sigma_mm
  bool significant = false;
};

/// The growth of one match group (one or more cracks of A, one or more of B).
struct GroupGrowth {
  std::vector<StationChange> stations;  ///< A's measured stations, paired or not
  std::vector<EndChange> ends;          ///< two per crack of A
  std::size_t pairs = 0, significant_pairs = 0;
  double median_change_mm = 0;     ///< [mm] over the pairs
  double mean_change_mm = 0;       ///< [mm]
  double median_sigma_mm = 0;      ///< [mm] per-pair combined sigma, median
  double max_change_mm = 0;        ///< [mm] largest |change| of a significant pair, signed
  double length_a_mm = 0, length_b_mm = 0;  ///< [mm] sums over the group's cracks
  double median_sigma_of_median_mm = 0;  ///< [mm] standard error of the median change
  /// "widened", "narrowed" or "unchanged": |median change| beyond sigmas * its standard error
  /// (1.2533 * median sigma / sqrt(pairs / station_correlation)) and beyond sigmas * the floor.
  std::string width_trend = "unchanged";
  bool width_significant = false, length_significant = false;
};

/// Width and length change of a group: `a` its cracks of A, `b` its cracks of B (A's frame).
GroupGrowth groupGrowth(const std::vector<const GrowthCrack*>& a, const std::vector<const GrowthCrack*>& b,
                        const GrowthOptions& options);

}  // namespace crackscan::monitor
