#include "calib/lidar_map.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "core/voxel_key.h"

namespace crackscan::calib {

void MapFrameOptions::check() const {
  if (frames < 1) throw std::invalid_argument("MapFrameOptions.frames: must be >= 1");
  if (candidates < 0) throw std::invalid_argument("MapFrameOptions.candidates: must be >= 0");
  if (!(window_s > 0)) throw std::invalid_argument("MapFrameOptions.window_s: must be > 0");
  if (!(voxel_m >= 0)) throw std::invalid_argument("MapFrameOptions.voxel_m: must be >= 0");
  if (!(min_range_m >= 0)) throw std::invalid_argument("MapFrameOptions.min_range_m: must be >= 0");
}

std::vector<CalibFrame> buildMapFrames(const io::Recording& rec, const Trajectory& traj, const Calibration& calib,
                                       const MapFrameOptions& o, MapFramesReport* report) {
  o.check();
  if (rec.images.empty()) throw std::runtime_error("lidar-camera map mode: the recording has no images");
  if (rec.scans.empty()) throw std::runtime_error("lidar-camera map mode: the recording has no LiDAR scans");
  if (traj.empty()) throw std::runtime_error("lidar-camera map mode: the trajectory is empty");
  const Pose T_body_lidar = o.trajectory_frame == MapFrameOptions::TrajectoryFrame::kImu ? calib.T_imu_lidar : Pose::Identity();
  auto lidarPose = [&](TimeNs t) -> std::optional<Pose> {
    const auto T = traj.tryAt(t);
    if (!T) return std::nullopt;
    return Pose(*T * T_body_lidar);
  };
  const TimeNs window = fromSeconds(o.window_s);
  const TimeNs offset = fromSeconds(calib.camera_time_offset);
  const TimeNs scan_lo = rec.scans.front().stamp, scan_hi = rec.scans.back().stamp;

  std::vector<std::size_t> usable;
  for (std::size_t i = 0; i < rec.images.size(); ++i) {
    const TimeNs t = rec.images[i].stamp + offset;
    if (traj.contains(t) && t >= scan_lo && t <= scan_hi) usable.push_back(i);
  }
  if (report) report->images_total = rec.images.size(), report->images_usable = usable.size();
  if (usable.empty())
    throw std::runtime_error("lidar-camera map mode: no image time lies inside the trajectory [" +
                             std::to_string(toSeconds(traj.startTime())) + ", " + std::to_string(toSeconds(traj.endTime())) +
                             "] s and the scans [" + std::to_string(toSeconds(scan_lo)) + ", " +
                             std::to_string(toSeconds(scan_hi)) + "] s (camera_time_offset " +
                             std::to_string(calib.camera_time_offset) + " s)");
  const int n = std::min<int>(o.frames, static_cast<int>(usable.size()));
  // Map points around image ii, in the LiDAR frame at the image time; every `stride`-th point.
  auto forEachMapPoint = [&](std::size_t ii, std::size_t stride, const auto& visit) {
    const TimeNs t_img = rec.images[ii].stamp + offset;
    const Pose T_lidarimg_world = lidarPose(t_img)->inverse();
    for (const LidarScan& s : rec.scans) {
      if (s.stamp + fromSeconds(0.2) < t_img - window || s.stamp > t_img + window) continue;
      const auto T_scan = lidarPose(s.stamp);
      for (std::size_t pi = 0; pi < s.points.size(); pi += stride) {
        const LidarPoint& lp = s.points[pi];
        const Vec3 p(lp.x, lp.y, lp.z);
        if (!p.allFinite() || p.norm() < o.min_range_m) continue;
        const TimeNs tp = s.has_point_times ? s.stamp + fromSeconds(lp.time_offset) : s.stamp;
        if (tp < t_img - window || tp > t_img + window) continue;
        const auto T_wl = s.has_point_times ? lidarPose(tp) : T_scan;
        if (!T_wl) continue;
        visit(Vec3(T_lidarimg_world * (*T_wl * p)), lp.intensity);
      }
    }
  };
  // Image coverage (16 x 12 cells) and depth spread of the map at the guess T_lidar_camera.
  const Pose T_camera_lidar = calib.T_lidar_camera.inverse();
  auto score = [&](std::size_t ii, std::size_t stride, double* coverage, double* spread) {
    constexpr int kCols = 16, kRows = 12;
    std::vector<char> cell(kCols * kRows, 0);
    std::vector<double> depth;
    forEachMapPoint(ii, stride, [&](const Vec3& q, float) {
      const Vec3 pc = T_camera_lidar * q;
      if (!(pc.z() > 0.1)) return;
      const auto px = calib.camera.project(pc);
      if (!px || !calib.camera.inImage(*px, 0.0)) return;
      cell[static_cast<int>((*px)(1) * kRows / calib.camera.height) * kCols +
           static_cast<int>((*px)(0) * kCols / calib.camera.width)] = 1;
      depth.push_back(pc.z());
    });
    *coverage = std::count(cell.begin(), cell.end(), 1) / static_cast<double>(cell.size());
    *spread = 0;
    if (depth.size() >= 10) {
      const auto at = [&](double f) {
        auto it = depth.begin() + static_cast<std::ptrdiff_t>(f * (depth.size() - 1));
        std::nth_element(depth.begin(), it, depth.end());
        return *it;
      };
      const double lo = at(0.1), hi = at(0.9);
      *spread = lo > 0 ? std::log(hi / lo) : 0.0;
    }
  };
  std::vector<std::size_t> chosen;
  if (o.candidates > n) {
    struct Candidate {
      std::size_t image;
      double score, coverage, spread;
    };
    std::vector<Candidate> cand;
    const int m = std::min<int>(o.candidates, static_cast<int>(usable.size()));
    for (int k = 0; k < m; ++k) {
      const std::size_t ii = usable[static_cast<std::size_t>((k + 0.5) * usable.size() / m)];
      Candidate c{ii, 0, 0, 0};
      score(ii, 16, &c.coverage, &c.spread);
      c.score = c.coverage;
      cand.push_back(c);
    }
    std::stable_sort(cand.begin(), cand.end(), [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
    const TimeNs span = rec.images[usable.back()].stamp - rec.images[usable.front()].stamp;
    const TimeNs gap = span / (2 * std::max(1, n));
    for (const Candidate& c : cand) {
      if (static_cast<int>(chosen.size()) == n) break;
      const bool apart = std::all_of(chosen.begin(), chosen.end(), [&](std::size_t j) {
        return std::llabs(rec.images[j].stamp - rec.images[c.image].stamp) >= gap;
      });
      if (apart) chosen.push_back(c.image);
    }
    for (const Candidate& c : cand)  // fewer far-apart candidates than frames: the next best
      if (static_cast<int>(chosen.size()) < n && std::find(chosen.begin(), chosen.end(), c.image) == chosen.end())
        chosen.push_back(c.image);
    std::sort(chosen.begin(), chosen.end());
  } else {
    // Evenly spread, away from the ends (the start is often static).
    for (int k = 0; k < n; ++k) chosen.push_back(usable[static_cast<std::size_t>((k + 0.5) * usable.size() / n)]);
  }
  std::vector<CalibFrame> frames;
  for (const std::size_t ii : chosen) {
    const ImageFrame& img = rec.images[ii];
    struct Acc {
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      double i = 0;
      int n = 0;
    };
    std::unordered_map<std::int64_t, Acc> voxels;
    CalibFrame f;
    f.name = "image@" + std::to_string(toSeconds(img.stamp)) + "s";
    f.image = img.image;
    forEachMapPoint(ii, 1, [&](const Vec3& q, float intensity) {
      if (o.voxel_m > 0) {
        Acc& a = voxels[voxelKeyOf(q, o.voxel_m)];
        a.p += q, a.i += intensity, ++a.n;
      } else {
        f.points_lidar.push_back(q.cast<float>());
        f.intensity.push_back(intensity);
      }
    });
    for (const auto& [k2, a] : voxels) {
      f.points_lidar.push_back((a.p / a.n).cast<float>());
      f.intensity.push_back(static_cast<float>(a.i / a.n));
    }
    if (report) {
      double coverage = 0, spread = 0;
      score(ii, 16, &coverage, &spread);
      report->points_per_frame.push_back(f.points_lidar.size());
      report->coverage.push_back(coverage);
      report->depth_spread.push_back(spread);
    }
    frames.push_back(std::move(f));
  }
  return frames;
}

}  // namespace crackscan::calib
