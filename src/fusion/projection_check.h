#pragma once
// Projection consistency (issue 7): each reference station (a true 3D point on a crack's centre
// line, the simulator's stations.csv) is projected with the estimated camera pose into every
// keyframe that sees it; the figure is its pixel distance to the true crack centre line, i.e. the
// crack's polyline projected with the true camera pose. It checks the whole chain: trajectory,
// extrinsics, time offset, distortion model and the pose interpolation fusion uses.
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "fusion/semantic_eval.h"

namespace crackscan::fusion {

/// One reference station (stations.csv: id,crack_id,crack,s_mm,x,y,z,nx,ny,nz,width_mm,depth_mm).
struct Station {
  int id = 0, crack_id = 0;
  std::string crack;
  Vec3 p_world = Vec3::Zero();
  Vec3 n_world = Vec3::UnitZ();
  double width_mm = 0;
};
/// Throws std::runtime_error naming the file and line.
std::vector<Station> readStations(const std::string& path);

/// One keyframe: the pose fusion used and the true pose at the same image.
struct CheckView {
  std::string name;
  Pose T_world_camera_est = Pose::Identity();   ///< in the ground-truth world frame
  Pose T_world_camera_true = Pose::Identity();
};

struct ProjectionCheckOptions {
  double line_half_length_m = 0.02;  ///< [m] part of the centre line around the station compared against
  double border_px = 1.0;            ///< station must project inside the image by this margin
  double max_incidence_deg = 85.0;   ///< the station's surface must face the camera at least this much
  double min_depth_m = 0.05, max_depth_m = 10.0;
  void check() const;
};

struct StationObservation {
  int station = 0;            ///< Station::id
  std::size_t view = 0;       ///< index into the views
  double line_px = 0;         ///< [px] estimated projection to the true projected centre line
  double point_px = 0;        ///< [px] estimated to true projection of the station itself
  double depth_m = 0;         ///< camera z of the station (true pose)
};

/// Visible: a user test (occlusion by the scene, e.g. a ray cast); true = visible. Empty = only
/// frustum and back-face tests.
using StationVisibility = std::function<bool(const Station&, const Pose& T_world_camera_true)>;

std::vector<StationObservation> checkProjections(const std::vector<Station>& stations, const std::vector<GtCrack>& cracks,
                                                 const std::vector<CheckView>& views, const CameraModel& camera,
                                                 const ProjectionCheckOptions& options,
                                                 const StationVisibility& visible = {});

/// Distance [px] from u to a 2D polyline (segments between consecutive vertices).
double distanceToPolyline(const Vec2& u, const std::vector<Vec2>& line);

/// The keyframes of `crackscan fuse`'s images.json (entries with "status": "fused" and
/// "T_world_camera": {"t", "q_xyzw"}; "stamp" "<s>.<6 decimals>"), the estimated pose moved by
/// T_gt_est into the ground-truth frame, paired with the true pose at the same stamp.
struct FusedKeyframes {
  std::vector<CheckView> views;
  std::size_t without_truth = 0;  ///< fused keyframes outside the true trajectory (left out)
};
/// Throws std::runtime_error naming the file when it is not JSON.
FusedKeyframes readFusedKeyframes(const std::string& images_json, const Trajectory& truth, const Pose& T_gt_est);

struct DistanceSummary {
  std::size_t n = 0;
  double median = 0, p95 = 0, max = 0;  ///< [px] (0 when n = 0)
};
DistanceSummary summarizeDistances(std::vector<double> v);
/// {"n", "median", "p95", "max"}; only {"n"} when empty.
nlohmann::json toJson(const DistanceSummary& d);

struct ProjectionSummary {
  std::size_t stations_seen = 0;  ///< distinct stations with at least one observation
  DistanceSummary line_px, point_px;
  double within_1px_fraction = 0;  ///< observations with line_px <= 1
};
ProjectionSummary summarizeProjections(const std::vector<StationObservation>& observations);

}  // namespace crackscan::fusion
