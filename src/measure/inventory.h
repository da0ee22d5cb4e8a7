#pragma once
// The crack inventory: 3D crack instances (skeleton pieces of all views linked in 3D, so a crack
// that wraps around an edge stays one crack), their centre lines, lengths, and measurement
// stations every spacing_mm of arc length with the width combined over views.
#include <string>
#include <vector>

#include "core/output_frame.h"
#include "core/pose.h"
#include "measure/stations.h"

namespace crackscan::measure {

struct InventoryOptions {
  double link_distance_mm = 3.0;   ///< [mm] samples of two pieces closer than this link them
  double gap_distance_mm = 12.0;   ///< [mm] piece ends closer than this link too (bridges small gaps, edges)
  double voxel_mm = 1.0;           ///< [mm] centre-line points are voxel centroids of the samples
  double graph_radius_mm = 3.0;    ///< [mm] voxels closer than this are neighbours on the centre line
  double smooth_mm = 3.0;          ///< [mm] moving-average half window along the centre line
  double min_length_mm = 15.0;     ///< [mm] shorter instances are dropped
  std::size_t min_views = 1;       ///< [-] instances seen in fewer views are dropped
  /// Samples that place cracks (link and centre line): at most this footprint and viewing angle.
  /// Coarser samples (grazing views of a face) would scatter the centre line.
  double locate_max_footprint_mm_per_px = 1.0;  ///< [mm/px]
  double locate_max_angle_deg = 80.0;           ///< [deg]
  void check() const;
};

/// The YAML keys of InventoryOptions (core/field_visitor.h).
template <class V>
void visitFields(InventoryOptions& o, V& v) {
  v("link_distance_mm", o.link_distance_mm, "[mm] pieces with samples this close are one crack");
  v("gap_distance_mm", o.gap_distance_mm, "[mm] piece ends this close link too");
  v("voxel_mm", o.voxel_mm, "[mm] centre-line voxel");
  v("graph_radius_mm", o.graph_radius_mm, "[mm] centre-line neighbour radius");
  v("smooth_mm", o.smooth_mm, "[mm] centre-line smoothing half window");
  v("min_length_mm", o.min_length_mm, "[mm] shorter cracks are dropped");
  v("min_views", o.min_views, "cracks seen in fewer views are dropped");
  v("locate_max_footprint_mm_per_px", o.locate_max_footprint_mm_per_px, "[mm/px] views used to locate the centre line");
  v("locate_max_angle_deg", o.locate_max_angle_deg, "[deg] views used to locate the centre line");
}

/// One view's measurement of one station.
struct StationView {
  int view = 0;                     ///< index into MeasureRun::views
  Vec2 pixel = Vec2::Zero();        ///< [px] crack centre in that image
  Vec2 edge_left_px = Vec2::Zero(), edge_right_px = Vec2::Zero();  ///< [px] edges used
  double width_mm = 0;              ///< [mm] by the selected method
  double width_mask_mm = 0, width_profile_mm = 0;  ///< [mm] both estimates
  double footprint_mm_per_px = 0;   ///< [mm/px]
  double view_angle_deg = 0;        ///< [deg]
  double range_m = 0;               ///< [m]
  double weight = 0;                ///< in the weighted median
  bool used = false;                ///< passed the quality limits
  std::string status;               ///< ViewSample::status
};

struct Station {
  int id = 0;                       ///< running index over the inventory
  int crack_id = 0;
  double s_mm = 0;                  ///< [mm] arc length from the crack's first point
  Vec3 p_world = Vec3::Zero();      ///< [m] on the crack centre line
  Vec3 n_world = Vec3::UnitZ();     ///< surface normal (from the best view's plane)
  Vec3 tangent = Vec3::UnitX();     ///< along the crack
  double width_mm = 0;              ///< [mm] weighted median over the used views (NaN when not measured)
  double uncertainty_mm = 0;        ///< [mm] weighted MAD x 1.4826 of the used views (0 for one view)
  double width_mask_mm = 0;         ///< [mm] same combination of the mask-edge widths
  double width_profile_mm = 0;      ///< [mm] same combination of the profile widths
  double best_footprint_mm_per_px = 0;  ///< [mm/px] finest used (or seen) view
  std::size_t views_used = 0, views_seen = 0;
  /// "measured"; "too-coarse" (seen, but no view fine or square enough), "not-seen" (no view
  /// sample near it), "no-cloud" (no plane could be fitted)
  std::string status = "measured";
  bool measured() const { return status == "measured"; }
  std::vector<StationView> views;
};

struct Crack {
  int id = 0;
  std::vector<Vec3> polyline;       ///< [m] smoothed centre line, about voxel_mm spacing
  double length_mm = 0;
  double max_width_mm = 0, mean_width_mm = 0;  ///< over measured stations (0 when none)
  std::size_t stations_measured = 0;
  std::vector<int> views;           ///< views that contributed skeleton pieces
  std::vector<Station> stations;
};

/// One keyframe of the run, as recorded in the inventory (for reports: image crops).
struct ViewInfo {
  int index = 0;                    ///< 0-based image index in the recording
  TimeNs stamp = 0;                 ///< camera clock
  std::string image;                ///< image file when read from a folder ("" for bags)
  std::string mask;                 ///< crack mask file
  Pose T_world_camera = Pose::Identity();
  std::size_t samples = 0, good_samples = 0;
};

struct CrackInventory {
  std::vector<Crack> cracks;
  std::vector<ViewInfo> views;
  std::string width_method = "profile";
  double spacing_mm = 10.0;
  std::size_t stations() const;
  std::size_t stationsMeasured() const;
};

/// Links the pieces of all views in 3D, builds centre lines and stations, and combines each
/// station's width over the views whose samples lie within match_radius_mm of it.
CrackInventory buildInventory(const std::vector<ViewMeasurement>& views, const StationOptions& station_options,
                              const InventoryOptions& options);

/// Combines one station's per-view measurements (weighted median, weights by footprint and angle);
/// sets width, uncertainty, status. Exposed for tests.
void combineStationViews(Station& station, const StationOptions& options);

// ---- files (inventory_io.cc)

/// cracks.json (units, per crack: id, length, widths, polyline, stations with views; views list;
/// "frame": the statement of core/output_frame.h, positions in world).
void writeInventoryJson(const CrackInventory& inventory, const std::string& path, const RunFrames& frames = RunFrames{});
/// Reads it back (round trip); throws std::runtime_error naming the file and field.
CrackInventory readInventoryJson(const std::string& path);
/// cracks.csv: one row per station (crack_id, station_id, s_mm, x y z, width_mm, uncertainty_mm,
/// mask/profile widths, views_used, views_seen, best footprint, status).
void writeInventoryCsv(const CrackInventory& inventory, const std::string& path);
/// Width class of a crack's max width [mm]: "<0.1", "0.1-0.2", "0.2-0.3", "0.3-0.5", "0.5-1.0",
/// ">1.0" (upper bounds exclusive), "unmeasured" without a measured station.
std::string widthClassLabel(double max_width_mm, std::size_t stations_measured);
/// cracks.geojson: a FeatureCollection of one LineString Z per crack (coordinates in the export
/// frame of `frames`, its units), properties id, length_mm, max/mean width, stations, width
/// class; the foreign member "frame" states frame, units and transforms (docs/formats.md#geojson).
void writeInventoryGeojson(const CrackInventory& inventory, const std::string& path,
                           const RunFrames& frames = RunFrames{});

}  // namespace crackscan::measure
