#pragma once
// 3D crack measurement of a whole recording: keyframes streamed from a bag, an extractor folder or
// an image folder; camera poses from a trajectory (fusion/poses.h); final crack masks (and
// optional probability maps) from folders; local planes from the semantic cloud (fusion output).
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/progress.h"
#include "fusion/options.h"
#include "fusion/poses.h"
#include "io/point_cloud.h"
#include "io/recording.h"
#include "measure/inventory.h"

namespace crackscan::measure {

struct MeasureOptions {
  /// A .bag, an extractor folder (images/ lidar/ imu.csv), or a folder of <stamp s>.<ext> images.
  std::string images;
  /// Final crack masks, looked up like fusion's (<stamp s, 6 decimals>.png, else <index %06d>.png).
  std::string masks_dir;
  /// Optional crack probability maps, same naming ("" = none).
  std::string probs_dir;
  fusion::TrajectoryFrame trajectory_frame = fusion::TrajectoryFrame::kImu;
  /// Keyframes as in fusion (same defaults, so the same images are used); enabled=false: all images.
  fusion::KeyframeOptions keyframes;
  StationOptions stations;
  InventoryOptions inventory;
  /// Only cloud points within this of a crack-labelled point are used for planes when the cloud has
  /// crack_label (0 = all points) [m]. Keeps the grid small on big clouds.
  double cloud_crop_m = 0.05;
  io::ReadOptions read;
  ProgressCallback progress;  ///< (images seen, total or 0)
  void check() const;
};

struct MeasureRun {
  CrackInventory inventory;
  std::vector<ViewMeasurement> view_measurements;  ///< per keyframe (same order as inventory.views)
  std::size_t images = 0, keyframes = 0, without_mask = 0, out_of_range = 0;
  std::size_t cloud_points = 0, cloud_points_used = 0;
  double seconds_views = 0, seconds_inventory = 0;
  std::vector<std::string> warnings;
};

/// Throws std::runtime_error for unreadable inputs, std::invalid_argument for bad options / sizes.
MeasureRun measureRecording(const io::PointCloud& semantic_cloud, const Trajectory& trajectory,
                            const Calibration& calib, const MeasureOptions& options);

/// summary.json-style object of a run (counts, timing, inventory totals) as a JSON string.
std::string measureSummaryJson(const MeasureRun& run);

}  // namespace crackscan::measure
