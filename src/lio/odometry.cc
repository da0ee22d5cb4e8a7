#include "lio/odometry.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "lio/plane.h"

namespace crackscan::lio {
namespace {

// exp([theta]x) v by Rodrigues without forming the matrix; for the small angles of one IMU step
// the coefficients come from their Taylor series (exact to ~1e-13 below 0.05 rad, no trig calls).
inline Vec3 rotateByExp(const Vec3& theta, const Vec3& v) {
  const double t2 = theta.squaredNorm();
  double a, b;  // sin(t) / t, (1 - cos(t)) / t^2
  if (t2 < 0.0025) {
    a = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0);
    b = 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0);
  } else {
    const double t = std::sqrt(t2);
    a = std::sin(t) / t;
    b = (1.0 - std::cos(t)) / t2;
  }
  const Vec3 c = theta.cross(v);
  return v + a * c + b * theta.cross(c);
}

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// Recent scans kept out of the map whose points still give the camera aid depth.
constexpr std::size_t kCameraDepthUnmappedScans = 10;

double cpuMs() { return 1e3 * static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

double elapsedMs(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

const char* toString(ScanStatus s) {
  switch (s) {
    case ScanStatus::kUpdated: return "updated";
    case ScanStatus::kMapInit: return "map_init";
    case ScanStatus::kNoUpdate: return "no_update";
    case ScanStatus::kSkippedBeforeImu: return "skipped_before_imu";
    case ScanStatus::kSkippedAfterImu: return "skipped_after_imu";
    case ScanStatus::kSkippedOutOfOrder: return "skipped_out_of_order";
    case ScanStatus::kSkippedEmpty: return "skipped_empty";
    case ScanStatus::kFromTrajectory: return "from_trajectory";
    case ScanStatus::kSkippedOutsideTrajectory: return "skipped_outside_trajectory";
  }
  return "unknown";
}

const char* toString(ScanQuality q) {
  switch (q) {
    case ScanQuality::kGood: return "good";
    case ScanQuality::kDegenerate: return "degenerate";
    case ScanQuality::kSuspect: return "suspect";
    case ScanQuality::kLost: return "lost";
  }
  return "unknown";
}

std::string qualityReasonsString(unsigned mask) {
  static const char* const kNames[] = {"degenerate", "few_matches", "high_residual", "large_correction",
                                       "no_update",  "not_converged", "imu_gap",     "map_init",
                                       "uncertain"};
  std::string s;
  for (unsigned b = 0; b < 9; ++b) {
    if (!(mask & (1u << b))) continue;
    if (!s.empty()) s += '|';
    s += kNames[b];
  }
  return s;
}

LidarInertialOdometry::LidarInertialOdometry(const LioOptions& options, const Pose& T_imu_lidar)
    : o_(options), T_imu_lidar_init_(T_imu_lidar), map_(options.map_voxel_m, options.map_cell_m, options.map_voxel_average) {
  o_.check();
  dim_ = o_.estimate_extrinsic ? kFullDim : kBaseDim;
  x_.R_il = T_imu_lidar.linear();
  x_.t_il = T_imu_lidar.translation();
}

void LidarInertialOdometry::setCamera(const CameraModel& camera, const Pose& T_imu_camera, double camera_time_offset_s) {
  report_.camera_given = true;
  if (!o_.visual_aid) return;
  visual_ = std::make_unique<VisualTracker>(o_, camera, T_imu_camera, camera_time_offset_s);
}

void LidarInertialOdometry::addImage(const ImageFrame& frame) {
  if (visual_) visual_->addImage(frame);
}

void LidarInertialOdometry::addImu(const ImuSample& s) {
  if (!imu_.empty() && s.t <= imu_.back().t) {
    ++report_.imu_out_of_order;
    return;
  }
  if (!s.gyro.allFinite() || !s.acc.allFinite()) {
    ++report_.imu_out_of_order;
    return;
  }
  imu_.push_back(s);
}

bool LidarInertialOdometry::initialize() {
  if (imu_.empty()) return false;
  if (imu_.back().t < imu_.front().t + fromSeconds(o_.init_duration_s)) return false;
  ImuInitResult init = initializeImu(imu_, o_);
  report_.init = init;
  if (!init.ok) throw std::runtime_error("LIO initialisation failed: " + init.error);
  if (init.acc_was_in_g)
    report_.warnings.push_back("accelerometer reports in g (static |acc| = " +
                               std::to_string(init.mean_acc_norm) + "); scaled to m/s^2");
  if (init.moving)
    report_.warnings.push_back("IMU start does not look static (still for " + std::to_string(init.still_s) +
                               " s, gyro std " + std::to_string(init.gyro_std) +
                               " rad/s): initialised from the first " + std::to_string(init.used_s) +
                               " s with priors widened x" + std::to_string(o_.init_moving_prior_scale));
  t_origin_ = imu_.front().t;
  t_state_ = 0;
  imu_cursor_ = 0;
  acc_scale_ = init.acc_scale;
  x_.R.setIdentity();
  x_.p.setZero();
  x_.v.setZero();
  x_.bg = init.gyro_bias;
  x_.ba = init.acc_bias;
  x_.g = init.gravity;
  P_ = Eigen::MatrixXd::Zero(dim_, dim_);
  // The first IMU frame is the world frame: pose known up to round-off; gravity carries roll/pitch.
  // A moving start (no still interval) leaves velocity, biases and gravity poorly known.
  const double k = init.moving ? o_.init_moving_prior_scale : 1.0;
  const double sv = k * o_.init_velocity_sigma, sbg = k * o_.init_gyro_bias_sigma, sba = k * o_.init_acc_bias_sigma,
               sg = k * o_.init_gravity_sigma;
  for (int i = 0; i < 3; ++i) {
    P_(kRot + i, kRot + i) = 1e-8;
    P_(kPos + i, kPos + i) = 1e-8;
    P_(kVel + i, kVel + i) = sv * sv;
    P_(kBg + i, kBg + i) = sbg * sbg;
    P_(kBa + i, kBa + i) = sba * sba;
    P_(kGrav + i, kGrav + i) = sg * sg;
    if (dim_ == kFullDim) {
      const double sr = o_.extrinsic_rot_sigma_deg * kDegToRad, st = o_.extrinsic_trans_sigma_m;
      P_(kExtRot + i, kExtRot + i) = sr * sr;
      P_(kExtPos + i, kExtPos + i) = st * st;
    }
  }
  initialized_ = true;
  return true;
}

bool LidarInertialOdometry::stillBetween(double t0, double t1) const {
  // IMU samples in [t0, t1] (relative seconds): still by the initialisation's test, and the
  // bias-corrected rate and the specific force's norm consistent with rest.
  std::size_t a = imu_cursor_;
  while (a > 0 && rel(imu_[a].t) > t0) --a;
  while (a < imu_.size() && rel(imu_[a].t) < t0) ++a;
  std::size_t b = a;
  while (b < imu_.size() && rel(imu_[b].t) <= t1) ++b;
  if (b - a < 5) return false;
  if (!imuStill(&imu_[a], b - a, acc_scale_, o_)) return false;
  Vec3 gm = Vec3::Zero(), am = Vec3::Zero();
  for (std::size_t i = a; i < b; ++i) {
    gm += imu_[i].gyro;
    am += imu_[i].acc;
  }
  gm /= static_cast<double>(b - a);
  am = am * (acc_scale_ / static_cast<double>(b - a)) - x_.ba;
  // The mean specific force must be gravity itself, not only as long: a horizontal acceleration
  // changes the norm only to second order (|g + a| - |g| ~ a^2 / 2g), so the slow first second
  // of a walk passed as rest and the ZUPT took its velocity away (decimetres of drift per second
  // where the LiDAR cannot see that motion: a tunnel).
  const Vec3 a_world = x_.R * am + x_.g;
  return (gm - x_.bg).norm() < o_.init_still_gyro_std_rad_s && a_world.norm() < o_.init_still_acc_std_m_s2;
}

void LidarInertialOdometry::propagateTo(double t_target, ScanStats& stats, std::vector<Segment>* segs,
                                        std::vector<std::pair<double, Pose>>* poses) {
  const std::size_t n = imu_.size();
  while (t_state_ < t_target - 1e-12) {
    while (imu_cursor_ + 1 < n && rel(imu_[imu_cursor_ + 1].t) <= t_state_ + 1e-12) ++imu_cursor_;
    const std::size_t k = imu_cursor_;
    const bool has_next = k + 1 < n;
    const double t_sample_next = has_next ? rel(imu_[k + 1].t) : std::numeric_limits<double>::infinity();
    const double t_next = std::min(t_target, t_sample_next);
    // Mid-point input over the sample interval (FAST-LIO averages consecutive samples).
    Vec3 gyro = imu_[k].gyro, acc = imu_[k].acc;
    if (has_next) {
      gyro = 0.5 * (gyro + imu_[k + 1].gyro);
      acc = 0.5 * (acc + imu_[k + 1].acc);
      const double interval = t_sample_next - rel(imu_[k].t);
      stats.max_imu_step_s = std::max(stats.max_imu_step_s, interval);
      if (interval > o_.imu_gap_s && k != last_gap_counted_) {
        last_gap_counted_ = k;
        stats.imu_gap = true;
        ++report_.imu_gaps;
        report_.max_imu_gap_s = std::max(report_.max_imu_gap_s, interval);
      }
    }
    acc *= acc_scale_;
    const double step = t_next - t_state_;
    // Bounded sub-steps: a long gap is bridged with the held input instead of one huge step.
    const int nsub = std::max(1, static_cast<int>(std::ceil(step / o_.max_step_s - 1e-9)));
    const double h = step / nsub;
    for (int s = 0; s < nsub; ++s) {
      if (segs)
        segs->push_back({t_state_, x_.R, x_.p, x_.v, x_.R * expSO3(0.5 * h * (gyro - x_.bg)) * (acc - x_.ba) + x_.g,
                         gyro - x_.bg});
      if (o_.smooth) {
        Eigen::Matrix<double, kBaseDim, kBaseDim> F;
        propagate(x_, P_, gyro, acc, h, o_, &F);
        phi_ = F * phi_;
      } else {
        propagate(x_, P_, gyro, acc, h, o_);
      }
      t_state_ += h;
    }
    t_state_ = t_next;
    if (t_next == t_sample_next) {
      ++stats.imu_samples;
      if (poses) poses->emplace_back(t_state_, x_.T_world_imu());
    }
  }
}

ScanOutput startScanOutput(const LidarScan& scan, std::size_t index) {
  ScanOutput out;
  ScanStats& st = out.stats;
  st.index = index;
  st.stamp = scan.stamp;
  st.raw_points = scan.points.size();
  st.has_point_times = scan.has_point_times;
  return out;
}

ScanOutput LidarInertialOdometry::processScan(const LidarScan& scan, std::size_t index) {
  const auto wall0 = std::chrono::steady_clock::now();
  const double cpu0 = cpuMs();
  ScanOutput out = startScanOutput(scan, index);
  ScanStats& st = out.stats;
  ++report_.scans_in;
  auto skip = [&](ScanStatus s, std::size_t& counter) {
    st.status = s;
    st.quality = ScanQuality::kLost;  // no pose; not counted in the quality figures
    st.quality_reasons = kReasonNoUpdate;
    ++counter;
    st.time_ms = elapsedMs(wall0);
    st.cpu_ms = cpuMs() - cpu0;
    return out;
  };
  if (!initialized_ && !initialize()) return skip(ScanStatus::kSkippedBeforeImu, report_.skipped_before_imu);
  if (!scan.has_point_times) ++report_.scans_without_point_times;

  // --- range filter (blind / max range), stride
  // Per-scan buffers are members so their pages stay mapped from one scan to the next (fresh
  // vectors of 64k points were page-faulted in every scan).
  std::vector<Vec3>& pts = buf_pts_;
  std::vector<double>& times = buf_times_;
  std::vector<float>& intens = buf_intens_;
  pts.clear();
  times.clear();
  intens.clear();
  pts.reserve(scan.points.size() / static_cast<std::size_t>(o_.point_stride) + 1);
  times.reserve(pts.capacity());
  intens.reserve(pts.capacity());
  // LiDAR times in the IMU clock (a known offset between the clocks).
  const double scan_rel = rel(scan.stamp) - o_.lidar_time_offset_s;
  double t_min = std::numeric_limits<double>::infinity(), t_max = -t_min;
  const double blind2 = o_.blind_m * o_.blind_m, max_range2 = o_.max_range_m * o_.max_range_m;
  for (std::size_t i = 0; i < scan.points.size(); i += static_cast<std::size_t>(o_.point_stride)) {
    const LidarPoint& lp = scan.points[i];
    const Vec3 p(lp.x, lp.y, lp.z);
    if (!p.allFinite()) continue;
    const double r2 = p.squaredNorm();
    if (r2 < blind2 || r2 > max_range2) continue;
    const double t = scan_rel + (scan.has_point_times ? static_cast<double>(lp.time_offset) : 0.0);
    pts.push_back(p);
    times.push_back(t);
    intens.push_back(lp.intensity);
    t_min = std::min(t_min, t);
    t_max = std::max(t_max, t);
  }
  st.range_points = pts.size();
  if (pts.empty()) return skip(ScanStatus::kSkippedEmpty, report_.skipped_empty);
  st.end_time = t_origin_ + fromSeconds(t_max);
  if (t_min < 0) return skip(ScanStatus::kSkippedBeforeImu, report_.skipped_before_imu);
  if (t_max > rel(imu_.back().t)) return skip(ScanStatus::kSkippedAfterImu, report_.skipped_after_imu);
  if (t_max <= t_state_) return skip(ScanStatus::kSkippedOutOfOrder, report_.skipped_out_of_order);

  // --- forward propagation to the scan end, keeping the pieces for the backward pass
  const double t_start = t_state_;
  const Pose T_start = x_.T_world_imu();
  std::vector<Segment> segs;
  std::vector<std::pair<double, Pose>> poses;
  if (!have_prev_scan_) poses.emplace_back(t_state_, x_.T_world_imu());
  phi_.setIdentity();
  propagateTo(t_max, st, &segs, &poses);
  if (poses.empty() || poses.back().first < t_max) poses.emplace_back(t_max, x_.T_world_imu());
  FilterStep step;  // for the backward pass (LioOptions::smooth)
  if (o_.smooth) {
    step.scan = st.index;
    step.t = st.end_time;
    step.prior = x_;
    step.P_prior = P_;
    step.Phi = Eigen::MatrixXd::Identity(dim_, dim_);
    if (have_prev_scan_) step.Phi.topLeftCorner(kBaseDim, kBaseDim) = phi_;
  }

  // --- backward propagation: every point to the LiDAR frame at the scan end (FAST-LIO sec. IV-C)
  const Mat3 Re_T = x_.R.transpose();
  const Vec3 pe = x_.p;
  const Mat3 R_il = x_.R_il, R_li = x_.R_il.transpose();
  const Vec3 t_il = x_.t_il;
  if (scan.has_point_times && !segs.empty()) {
    // Segment of each point: the last with t0 <= t (the first for earlier points). Sweeps are
    // nearly time-ordered, so the previous point's segment is checked before a binary search.
    std::size_t seg = 0, prepared = segs.size();
    // Per segment the chain R_li Re^T (R_j exp([w tau]x) q + p_j(tau) - p_e) - R_li t_il is folded
    // into A q' + b0 + tau bv + tau^2 ba, so a point costs two matrix products instead of four.
    Mat3 A = Mat3::Identity();
    Vec3 b0 = Vec3::Zero(), bv = Vec3::Zero(), ba = Vec3::Zero();
    auto holds = [&](std::size_t k, double t) {
      return (k == 0 || segs[k].t0 <= t) && (k + 1 == segs.size() || t < segs[k + 1].t0);
    };
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (!holds(seg, times[i])) {
        if (seg + 1 < segs.size() && holds(seg + 1, times[i])) {
          ++seg;
        } else {
          auto it = std::upper_bound(segs.begin(), segs.end(), times[i],
                                     [](double t, const Segment& s) { return t < s.t0; });
          seg = it == segs.begin() ? 0 : static_cast<std::size_t>(it - segs.begin()) - 1;
        }
      }
      const Segment& sg = segs[seg];
      if (prepared != seg) {
        const Mat3 C = R_li * Re_T;
        A = C * sg.R;
        b0 = C * (sg.p - pe) - R_li * t_il;
        bv = C * sg.v;
        ba = 0.5 * (C * sg.a_world);
        prepared = seg;
      }
      const double tau = times[i] - sg.t0;
      pts[i] = A * rotateByExp(sg.w * tau, R_il * pts[i] + t_il) + b0 + tau * bv + (tau * tau) * ba;
    }
  }

  // --- downsample for the update
  st.prep_ms = elapsedMs(wall0);
  auto lap = std::chrono::steady_clock::now();
  std::vector<Vec3> upd = voxelDownsample(pts, o_.scan_voxel_m);
  if (o_.max_update_points > 0 && upd.size() > static_cast<std::size_t>(o_.max_update_points)) {
    std::vector<Vec3> sub;
    const double stride = static_cast<double>(upd.size()) / o_.max_update_points;
    for (int i = 0; i < o_.max_update_points; ++i) sub.push_back(upd[static_cast<std::size_t>(i * stride)]);
    upd.swap(sub);
  }
  st.update_points = upd.size();
  st.downsample_ms = elapsedMs(lap);
  lap = std::chrono::steady_clock::now();

  const Pose T_prior = x_.T_world_imu();
  st.stationary = o_.zupt_sigma_m_s > 0 && stillBetween(t_start, t_max);

  // --- camera aid: the image of this scan's interval, its camera pose relative to the scan end
  // from the IMU propagation, and its matches with the anchored previous image.
  std::optional<VisualFrame> vframe;
  VisualTerm vterm;
  if (visual_) {
    vframe = visual_->takeFrame(t_origin_ + fromSeconds(t_start), st.end_time);
    if (vframe) {
      const double t_img = rel(vframe->t_imu);
      Pose T_img = T_start;  // the propagated pose at the image time (prior)
      double t_prev = t_start;
      for (const auto& [t, T] : poses) {
        if (t >= t_img) {
          const double a = t > t_prev ? (t_img - t_prev) / (t - t_prev) : 1.0;
          T_img = interpolatePose(T_img, T, std::clamp(a, 0.0, 1.0));
          break;
        }
        T_img = T;
        t_prev = t;
      }
      vterm.T_imu_end_camera = T_prior.inverse() * T_img * visual_->T_imu_camera();
      if (!map_.empty()) vterm.obs = visual_->match(*vframe, T_prior * vterm.T_imu_end_camera);
      st.visual_inliers = static_cast<int>(vterm.obs.size());
    }
  }
  if (map_.empty()) {
    st.status = ScanStatus::kMapInit;
    st.quality_reasons |= kReasonMapInit;
  } else {
    st.status = ScanStatus::kUpdated;
    update(upd, st, st.stationary, vterm.obs.empty() ? nullptr : &vterm);
    if (st.visual_used) ++report_.visual.updates;
    if (st.status == ScanStatus::kUpdated) ++report_.scans_updated;
    if (st.status == ScanStatus::kNoUpdate) ++report_.scans_no_update;
    if (st.degenerate) ++report_.scans_degenerate;
  }
  if (o_.smooth) {
    step.posterior = x_;
    step.P_posterior = P_;
    steps_.push_back(std::move(step));
  }
  assessQuality(st);
  if (vframe) {
    // The image's corners get depth from this scan's points, placed with the posterior (or, for a
    // surface inside the LiDAR's minimum range, from the map near the camera).
    const Pose T_camera_lidar = vterm.T_imu_end_camera.inverse() * x_.T_imu_lidar();
    std::vector<Vec3> pc(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) pc[i] = T_camera_lidar * pts[i];
    const Pose T_world_camera = x_.T_world_imu() * vterm.T_imu_end_camera;
    auto map_near_camera = [&] {
      std::vector<Vec3> pm;
      map_.pointsWithin(T_world_camera.translation(), o_.visual_map_range_m, pm);
      // The recent scans kept out of the map (still, onset gate, hygiene) see the surface too.
      const double r2 = o_.visual_map_range_m * o_.visual_map_range_m;
      for (const auto& [t, pw] : unmapped_)
        for (const Vec3& p : pw)
          if ((p - T_world_camera.translation()).squaredNorm() <= r2) pm.push_back(p);
      const Pose T_camera_world = T_world_camera.inverse();
      for (auto& p : pm) p = T_camera_world * p;
      return pm;
    };
    visual_->anchor(std::move(*vframe), T_world_camera, pc, map_near_camera);
  }

  // --- map insertion with the posterior. Map hygiene: a suspect or lost pose would lay down a
  // displaced copy of the surfaces that later scans then match (a ghost that captures the
  // estimate); such scans are kept out, up to map_max_skipped_scans in a row.
  st.update_ms = elapsedMs(lap);
  lap = std::chrono::steady_clock::now();
  const Mat3 R_wl = x_.R * x_.R_il;
  const Vec3 t_wl = x_.R * x_.t_il + x_.p;
  // A scan that is suspect only because the position is uncertain (a long degenerate stretch) is
  // consistent with the map: keeping it out would only let the IMU drift further.
  const unsigned inconsistent = kReasonFewMatches | kReasonHighResidual | kReasonLargeCorrection | kReasonNoUpdate;
  const bool trusted = st.quality == ScanQuality::kGood || st.quality == ScanQuality::kDegenerate ||
                       (st.quality == ScanQuality::kSuspect && !(st.quality_reasons & inconsistent));
  // The first centimetres of a walk after a still spell: the rig has barely moved from where it
  // stood, and new voxels would add only noise across voxel borders and the onset's drift along
  // weak directions (a ghost copy the later scans then match: 0.8 m ATE on a training wall). Until
  // the LiDAR has moved map_onset_motion_m (or turned map_onset_rotation_deg) from its still
  // pose, these scans refine like still ones.
  if (st.stationary) {
    onset_gate_ = o_.map_onset_motion_m > 0;
    still_t_wl_ = t_wl;
    still_R_wl_ = R_wl;
  } else if (onset_gate_ && ((t_wl - still_t_wl_).norm() >= o_.map_onset_motion_m ||
                             logSO3(R_wl * still_R_wl_.transpose()).norm() >= o_.map_onset_rotation_deg * kDegToRad)) {
    onset_gate_ = false;
  }
  const bool still_skip = (st.stationary || onset_gate_) && !o_.map_insert_stationary && st.status != ScanStatus::kMapInit;
  st.map_inserted = !still_skip && (trusted || o_.map_max_skipped_scans == 0 || skipped_inserts_ >= o_.map_max_skipped_scans);
  if (still_skip) {
    // A still rig refines the existing map points only (LioOptions::map_insert_stationary), and
    // only from a well-conditioned update: a degenerate one leaves directions to the IMU, and
    // averaging would bake their drift into the map.
    if (st.quality == ScanQuality::kGood) {
      std::vector<Vec3>& upd_world = buf_upd_world_;
      upd_world.resize(upd.size());
      for (std::size_t i = 0; i < upd.size(); ++i) upd_world[i] = R_wl * upd[i] + t_wl;
      map_.refine(upd_world);
    }
  } else if (st.map_inserted) {
    skipped_inserts_ = 0;
    std::vector<Vec3>& upd_world = buf_upd_world_;
    upd_world.resize(upd.size());
    for (std::size_t i = 0; i < upd.size(); ++i) upd_world[i] = R_wl * upd[i] + t_wl;
    map_.insert(upd_world);
  } else {
    ++skipped_inserts_;
    ++report_.scans_not_inserted;
  }
  if (visual_ && o_.visual_map_depth) {
    // Depth for the camera where the map has none yet (a moving start in a tunnel: the first
    // scans are kept out of the map until it has moved, and the camera would have no depth).
    while (!unmapped_.empty() && t_max - unmapped_.front().first > o_.visual_max_anchor_age_s) unmapped_.pop_front();
    if (!st.map_inserted && st.status != ScanStatus::kMapInit) {
      std::vector<Vec3> pw(upd.size());
      for (std::size_t i = 0; i < upd.size(); ++i) pw[i] = R_wl * upd[i] + t_wl;
      unmapped_.emplace_back(t_max, std::move(pw));
      if (unmapped_.size() > kCameraDepthUnmappedScans) unmapped_.pop_front();
    }
  }
  // Local-map window: drop cells far from the LiDAR once it moved local_map_update_m (bounded memory).
  if (o_.local_map_radius_m > 0 && (!have_window_ || (t_wl - window_center_).norm() >= o_.local_map_update_m)) {
    report_.local_map_evictions += map_.removeFarther(t_wl, o_.local_map_radius_m);
    window_center_ = t_wl;
    have_window_ = true;
  }
  st.map_points = map_.size();
  st.insert_ms = elapsedMs(lap);
  lap = std::chrono::steady_clock::now();

  if (o_.keep_dense_points) {
    const std::size_t stride = static_cast<std::size_t>(o_.dense_stride);
    const std::size_t m = (pts.size() + stride - 1) / stride;
    out.dense.p_world.resize(m);
    out.dense.intensity.resize(m);
    out.dense.time_s.resize(m);
    const double t0 = toSeconds(t_origin_);
    for (std::size_t k = 0, i = 0; k < m; ++k, i += stride) {
      out.dense.p_world[k] = (R_wl * pts[i] + t_wl).cast<float>();
      out.dense.intensity[k] = intens[i];
      out.dense.time_s[k] = t0 + times[i];
    }
  }

  // --- IMU-rate poses: spread the update's correction linearly over the interval so the dense
  // trajectory is continuous at both ends.
  const Pose T_post = x_.T_world_imu();
  const Pose dT = T_post * T_prior.inverse();
  const double span = std::max(1e-12, t_max - t_start);
  for (const auto& [t, T] : poses) {
    const double alpha = std::clamp((t - t_start) / span, 0.0, 1.0);
    out.imu_poses.push_back({t_origin_ + fromSeconds(t), interpolatePose(Pose::Identity(), dT, alpha) * T});
  }
  if (o_.smooth) {
    const TimeNs t_after_prev = t_origin_ + fromSeconds(t_start) + 1;
    if (!poses.empty() && t_origin_ + fromSeconds(poses.front().first) > t_after_prev)
      out.placement_poses.push_back({t_after_prev, dT * T_start});
    for (const auto& [t, T] : poses) out.placement_poses.push_back({t_origin_ + fromSeconds(t), dT * T});
  }
  out.has_pose = true;
  out.T_world_imu = {st.end_time, T_post};
  st.dense_ms = elapsedMs(lap);
  have_prev_scan_ = true;
  st.time_ms = elapsedMs(wall0);
  st.cpu_ms = cpuMs() - cpu0;
  report_.total_time_s += st.time_ms * 1e-3;
  report_.total_cpu_s += st.cpu_ms * 1e-3;
  recordQuality(st);
  if (visual_) {  // the tracker's counts, and the updates counted here
    const std::size_t updates = report_.visual.updates;
    report_.visual = visual_->stats();
    report_.visual.updates = updates;
  }
  last_quality_bad_ = st.quality != ScanQuality::kGood;
  return out;
}

void LidarInertialOdometry::assessQuality(ScanStats& st) const {
  unsigned r = st.quality_reasons;
  ScanQuality q = ScanQuality::kGood;
  auto worse = [&q](ScanQuality w) { q = std::max(q, w); };
  if (st.imu_gap) r |= kReasonImuGap;  // informational: the pose crossed a gap
  if (st.status == ScanStatus::kMapInit) {
    st.quality = q;
    st.quality_reasons = r;
    return;
  }
  st.matched_fraction =
      st.update_points ? static_cast<double>(st.matched_points) / static_cast<double>(st.update_points) : 0.0;
  if (st.status == ScanStatus::kNoUpdate) {
    r |= kReasonNoUpdate;
    worse(ScanQuality::kLost);
  }
  if (st.degenerate_dims > 0 || st.degenerate) {
    r |= kReasonDegenerate;
    worse(ScanQuality::kDegenerate);
  }
  if (st.matched_fraction < o_.quality_lost_matched_fraction) {
    r |= kReasonFewMatches;
    worse(ScanQuality::kLost);
  } else if (st.matched_fraction < o_.quality_min_matched_fraction) {
    r |= kReasonFewMatches;
    worse(ScanQuality::kSuspect);
  }
  if (st.status == ScanStatus::kUpdated) {
    if (st.residual_rms_m > o_.quality_max_residual_rms_m) {
      r |= kReasonHighResidual;
      worse(ScanQuality::kSuspect);
    }
    if (st.correction_mahalanobis > o_.quality_lost_correction_mahal) {
      r |= kReasonLargeCorrection;
      worse(ScanQuality::kLost);
    } else if (st.correction_mahalanobis > o_.quality_max_correction_mahal) {
      r |= kReasonLargeCorrection;
      worse(ScanQuality::kSuspect);
    }
    if (!st.converged && q >= ScanQuality::kSuspect) r |= kReasonNotConverged;
  }
  // Degenerate updates leave the weak directions to the IMU, whose position error grows with the
  // cube of the time; the filter's own covariance says when that has gone on for too long (a
  // tunnel or a long wall walked along its length), so a degenerate stretch cannot pass as good.
  st.position_sigma_m = std::sqrt(std::max(
      0.0, Eigen::SelfAdjointEigenSolver<Mat3>(P_.block<3, 3>(kPos, kPos), Eigen::EigenvaluesOnly).eigenvalues()(2)));
  if (o_.quality_max_position_sigma_m > 0 && st.position_sigma_m > o_.quality_max_position_sigma_m) {
    r |= kReasonUncertain;
    worse(ScanQuality::kSuspect);
  }
  st.quality = q;
  st.quality_reasons = r;
}

void LidarInertialOdometry::recordQuality(const ScanStats& st) {
  switch (st.quality) {
    case ScanQuality::kGood: ++report_.scans_good; return;
    case ScanQuality::kDegenerate: ++report_.scans_quality_degenerate; break;
    case ScanQuality::kSuspect: ++report_.scans_suspect; break;
    case ScanQuality::kLost: ++report_.scans_lost; break;
  }
  // Consecutive non-good scans (no good pose between them) form one stretch.
  const double t_abs = toSeconds(st.end_time), t_rel = toSeconds(st.end_time - t_origin_);
  auto& iv = report_.bad_intervals;
  if (!iv.empty() && last_quality_bad_) {
    QualityInterval& b = iv.back();
    b.t_end_s = t_abs;
    b.rel_end_s = t_rel;
    b.last_scan = st.index;
    ++b.scans;
    b.worst = std::max(b.worst, st.quality);
    b.reasons |= st.quality_reasons;
  } else {
    QualityInterval b;
    b.t_begin_s = b.t_end_s = t_abs;
    b.rel_begin_s = b.rel_end_s = t_rel;
    b.first_scan = b.last_scan = st.index;
    b.scans = 1;
    b.worst = st.quality;
    b.reasons = st.quality_reasons;
    iv.push_back(b);
  }
}

void LidarInertialOdometry::visualNormalEquations(const VisualTerm& v, const NavState& x,
                                                  Eigen::Matrix<double, 6, 6>& HtH,
                                                  Eigen::Matrix<double, 6, 1>& Htz) const {
  // r = f (pi(X_c) - x_obs), X_c = R_a^T (R^T (X_w - p) - t_a) with (R_a, t_a) = T_imu_end_camera;
  // right perturbation R Exp(dtheta): dX_i/dtheta = [X_i]x, dX_i/dp = -R^T. Weighted by
  // 1/sigma^2 and a Huber weight, in the feature image's pixels.
  HtH.setZero();
  Htz.setZero();
  const double f = visual_->featureFocal();
  const double w0 = 1.0 / (o_.visual_sigma_px * o_.visual_sigma_px);
  const Mat3 RaT = v.T_imu_end_camera.rotation().transpose();
  const Vec3 ta = v.T_imu_end_camera.translation();
  const Mat3 RT = x.R.transpose();
  for (const VisualObservation& ob : v.obs) {
    const Vec3 Xi = RT * (ob.p_world - x.p);
    const Vec3 Xc = RaT * (Xi - ta);
    if (Xc.z() < 0.05) continue;
    const double iz = 1.0 / Xc.z();
    const Vec2 r = f * (Vec2(Xc.x() * iz, Xc.y() * iz) - ob.xn);
    Eigen::Matrix<double, 2, 3> Jp;
    Jp << f * iz, 0, -f * Xc.x() * iz * iz, 0, f * iz, -f * Xc.y() * iz * iz;
    Eigen::Matrix<double, 2, 6> H;
    H.leftCols<3>() = Jp * RaT * skew(Xi);
    H.rightCols<3>() = -Jp * RaT * RT;
    const double e = r.norm();
    const double w = w0 * (e <= o_.visual_huber_px ? 1.0 : o_.visual_huber_px / e);
    HtH.noalias() += w * H.transpose() * H;
    Htz.noalias() += w * H.transpose() * r;
  }
}

void LidarInertialOdometry::update(const std::vector<Vec3>& pts, ScanStats& st, bool zupt, const VisualTerm* visual) {
  const int N = dim_;
  const std::size_t n = pts.size();
  const NavState x_prior = x_;
  const Eigen::MatrixXd P_inv = P_.ldlt().solve(Eigen::MatrixXd::Identity(N, N));
  NavState xk = x_prior;

  std::vector<Plane>& planes = buf_planes_;
  std::vector<char>& has_plane = buf_has_plane_;
  planes.resize(n);
  has_plane.assign(n, 0);
  bool searched = false;
  Vec3 last_search_t = Vec3::Zero();
  Mat3 last_search_R = Mat3::Identity();
  const double sigma2 = o_.point_sigma_m * o_.point_sigma_m;
  Eigen::MatrixXd A(N, N);
  Eigen::Matrix<double, 6, 6> M6 = Eigen::Matrix<double, 6, 6>::Zero();
  Mat3 Mn = Mat3::Zero();
  std::size_t matched = 0;
  const int hcols = o_.estimate_extrinsic ? 12 : 6;
  int degenerate_dims = 0;

  for (int it = 0; it < o_.max_iterations; ++it) {
    const Mat3 R_wl = xk.R * xk.R_il;
    const Vec3 t_wl = xk.R * xk.t_il + xk.p;
    const double moved = (t_wl - last_search_t).norm() +
                         logSO3(last_search_R.transpose() * R_wl).norm() * o_.max_range_m * 0.1;
    if (!searched || moved > o_.research_trans_m) {
      // kNN + plane fit per point (FAST-LIO eq. 12-13), in parallel; results per point keep it deterministic.
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 512), [&](const tbb::blocked_range<std::size_t>& r) {
        std::vector<Neighbor> nb;
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const Vec3 pw = R_wl * pts[i] + t_wl;
          map_.knn(pw, o_.knn, o_.plane_max_neighbor_m, nb);
          has_plane[i] = 0;
          if (static_cast<int>(nb.size()) < o_.knn) continue;
          auto pl = fitPlane(nb, o_.plane_threshold_m, o_.plane_min_spread_m, o_.plane_max_curvature,
                             o_.plane_anchor_neighbors);
          if (!pl) continue;
          planes[i] = *pl;
          has_plane[i] = 1;
        }
      });
      searched = true;
      last_search_t = t_wl;
      last_search_R = R_wl;
    }

    // Residuals and Jacobians (FAST-LIO eq. 14): z = n^T (R (R_il p + t_il) + t) + d.
    Eigen::Matrix<double, 12, 12> HtH = Eigen::Matrix<double, 12, 12>::Zero();
    Eigen::Matrix<double, 12, 1> Htz = Eigen::Matrix<double, 12, 1>::Zero();
    M6.setZero();
    Mn.setZero();
    matched = 0;
    double sum_q = 0;
    // Rows are accumulated only over the columns in use (6, or 12 with the extrinsic): the outer
    // products dominate this loop.
    for (std::size_t i = 0; i < n; ++i) {
      if (!has_plane[i]) continue;
      const Vec3 q = xk.R_il * pts[i] + xk.t_il;
      const Vec3 pw = xk.R * q + xk.p;
      const double z = planes[i].signedDistance(pw);
      const double range = pts[i].norm();
      if (std::abs(z) > std::min(o_.max_residual_m, o_.residual_gate_factor * std::sqrt(range))) continue;
      const Vec3& nw = planes[i].normal;
      const Vec3 u = xk.R.transpose() * nw;
      Eigen::Matrix<double, 6, 1> h6;
      h6.head<3>() = q.cross(u);  // d z / d dtheta = -n^T R [q]x
      h6.tail<3>() = nw;
      if (hcols == 12) {
        Eigen::Matrix<double, 12, 1> h;
        h.head<6>() = h6;
        const Vec3 u2 = xk.R_il.transpose() * u;
        h.segment<3>(6) = pts[i].cross(u2);
        h.segment<3>(9) = u;
        HtH.noalias() += h * h.transpose();
        Htz.noalias() += h * z;
      } else {
        HtH.topLeftCorner<6, 6>().noalias() += h6 * h6.transpose();
        Htz.head<6>().noalias() += h6 * z;
      }
      sum_q += q.norm();
      Mn.noalias() += nw * nw.transpose();
      ++matched;
    }
    st.matched_points = matched;
    if (static_cast<int>(matched) < o_.min_points_update) {
      st.status = ScanStatus::kNoUpdate;
      st.iterations = it;
      x_ = xk;  // keep the prior (xk is still the prior when it == 0)
      return;
    }
    // Degeneracy: J^T J with the rotation columns scaled by the mean lever arm (unitless):
    // M6 = S (sum h6 h6^T) S with S = diag(1 / qbar I3, I3).
    const double qbar = std::max(1e-3, sum_q / static_cast<double>(matched));
    Eigen::Matrix<double, 6, 1> scale;
    scale << 1 / qbar, 1 / qbar, 1 / qbar, 1, 1, 1;
    M6 = scale.asDiagonal() * HtH.topLeftCorner<6, 6>() * scale.asDiagonal();
    M6 /= static_cast<double>(matched);
    Mn /= static_cast<double>(matched);

    // Degeneracy-aware update (Zhang, Kaess & Singh 2016, "On degeneracy of optimization-based
    // state estimation problems", solution remapping; in information form as the projected
    // factors of Hinduja et al. 2019): eigen-directions of the normalised pose information with
    // eigenvalue < degeneracy_min_eig get no LiDAR information; the IMU prior carries them. With
    // delta = S delta_s and Q_s = V_ok V_ok^T (scaled space), the LiDAR term becomes
    // Q^T HtH Q and Q^T Htz with Q = S Q_s S^-1, i.e. S^-1 V_ok L_ok V_ok^T S^-1 and S^-1 Q_s S Htz.
    degenerate_dims = 0;
    if (o_.degeneracy_projection) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(M6);
      Eigen::Matrix<double, 6, 6> Qs = Eigen::Matrix<double, 6, 6>::Zero();
      for (int k = 0; k < 6; ++k) {
        if (es.eigenvalues()(k) < o_.degeneracy_min_eig) {
          ++degenerate_dims;
          continue;
        }
        Qs.noalias() += es.eigenvectors().col(k) * es.eigenvectors().col(k).transpose();
      }
      if (degenerate_dims > 0) {
        const Eigen::Matrix<double, 6, 6> Q6 =
            scale.cwiseInverse().asDiagonal() * Qs * scale.asDiagonal();  // S^-1 Qs S = Q^T
        Eigen::Matrix<double, 12, 12> Qt = Eigen::Matrix<double, 12, 12>::Identity();
        Qt.topLeftCorner<6, 6>() = Q6;
        HtH = Qt * HtH * Qt.transpose();
        Htz = Qt * Htz;
        // Where the LiDAR cannot see a translation (along a wall, a tunnel, a soffit: the
        // accelerometer's double integral drifts there by decimetres within seconds), the
        // camera's residuals join the update, on the whole pose (a camera-LiDAR-inertial update).
        // A degeneracy that is mostly a rotation (about the axis of a column or pier, coupled
        // with the tangential translation) is left to the gyro, which holds it: the camera's
        // few tracks on a curved member only disturbed it there (lio_scene_bench pier, column).
        bool translational = false;
        for (int k = 0; k < 6; ++k)
          if (es.eigenvalues()(k) < o_.degeneracy_min_eig &&
              es.eigenvectors().col(k).head<3>().squaredNorm() < o_.visual_max_rotation_share)
            translational = true;
        if (visual && translational) {
          Eigen::Matrix<double, 6, 6> VtV;
          Eigen::Matrix<double, 6, 1> Vtz;
          visualNormalEquations(*visual, xk, VtV, Vtz);
          HtH.topLeftCorner<6, 6>() += sigma2 * VtV;
          Htz.head<6>() += sigma2 * Vtz;
          st.visual_used = true;
        }
      }
    }

    // Iterated update (FAST-LIO eq. 18), written as the Gauss-Newton step of the MAP cost:
    // (H^T H / s^2 + J^T P^-1 J) dx = -(H^T z / s^2 + J^T P^-1 (x_k [-] x_prior)).
    const Eigen::VectorXd dx0 = xk.boxminus(x_prior, N);
    Eigen::MatrixXd J = Eigen::MatrixXd::Identity(N, N);
    J.block<3, 3>(kRot, kRot) = rightJacobianInvSO3(dx0.segment<3>(kRot));
    if (N == kFullDim) J.block<3, 3>(kExtRot, kExtRot) = rightJacobianInvSO3(dx0.segment<3>(kExtRot));
    const Eigen::MatrixXd JtPinv = J.transpose() * P_inv;
    A = JtPinv * J;
    Eigen::VectorXd b = JtPinv * dx0;
    // Measurement columns: rot/pos (0..5) and, if estimated, the extrinsic (18..23).
    auto col = [&](int c) { return c < 6 ? c : kExtRot + (c - 6); };
    for (int r = 0; r < hcols; ++r) {
      b(col(r)) += Htz(r) / sigma2;
      for (int c = 0; c < hcols; ++c) A(col(r), col(c)) += HtH(r, c) / sigma2;
    }
    // Zero-velocity pseudo-measurement while the IMU is still (z = v, H = I on the velocity).
    if (zupt) {
      const double w = 1.0 / (o_.zupt_sigma_m_s * o_.zupt_sigma_m_s);
      for (int i = 0; i < 3; ++i) {
        A(kVel + i, kVel + i) += w;
        b(kVel + i) += w * xk.v(i);
      }
    }
    const Eigen::VectorXd dx = -A.ldlt().solve(b);
    xk = xk.boxplus(dx);
    xk.g = xk.g.normalized() * o_.gravity_m_s2;
    st.iterations = it + 1;
    if (dx.segment<3>(kRot).norm() < o_.converge_rot_deg * kDegToRad &&
        dx.segment<3>(kPos).norm() < o_.converge_trans_m) {
      st.converged = true;
      break;
    }
  }

  // Correction against the IMU prediction, in the prior's pose metric (6 dof).
  {
    const Eigen::VectorXd d = xk.boxminus(x_prior, N);
    Eigen::Matrix<double, 6, 1> d6;
    d6 << d.segment<3>(kRot), d.segment<3>(kPos);
    const Eigen::Matrix<double, 6, 6> P6 = P_.topLeftCorner<6, 6>();
    const double m2 = d6.dot(P6.ldlt().solve(d6));
    st.correction_mahalanobis = std::sqrt(std::max(0.0, m2));
  }

  // Posterior: P = (I - K H) P = A^-1.
  x_ = xk;
  Eigen::MatrixXd Pn = A.ldlt().solve(Eigen::MatrixXd::Identity(N, N));
  P_ = 0.5 * (Pn + Pn.transpose());

  // Residual RMS after the update, over the points matched in the last iteration.
  double sum2 = 0;
  std::size_t cnt = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!has_plane[i]) continue;
    const Vec3 pw = x_.R * (x_.R_il * pts[i] + x_.t_il) + x_.p;
    const double z = planes[i].signedDistance(pw);
    if (std::abs(z) > std::min(o_.max_residual_m, o_.residual_gate_factor * std::sqrt(pts[i].norm()))) continue;
    sum2 += z * z;
    ++cnt;
  }
  st.residual_rms_m = cnt ? std::sqrt(sum2 / static_cast<double>(cnt)) : 0.0;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es6(M6);
  Eigen::SelfAdjointEigenSolver<Mat3> es3(Mn);
  for (int i = 0; i < 6; ++i) st.info_eigenvalues[static_cast<std::size_t>(i)] = es6.eigenvalues()(i);
  for (int i = 0; i < 3; ++i) st.normal_eigenvalues[static_cast<std::size_t>(i)] = es3.eigenvalues()(i);
  st.degenerate = es6.eigenvalues()(0) < o_.degeneracy_min_eig;
  st.degenerate_dims = degenerate_dims;
}

void addRunWarnings(RunReport& r) {
  if (r.skipped_before_imu)
    r.warnings.push_back(std::to_string(r.skipped_before_imu) +
                                  " scan(s) before the IMU data (or its initialisation window) skipped");
  if (r.skipped_after_imu)
    r.warnings.push_back(std::to_string(r.skipped_after_imu) + " scan(s) after the IMU data skipped");
  if (r.imu_gaps)
    r.warnings.push_back(std::to_string(r.imu_gaps) + " IMU gap(s), longest " +
                                  std::to_string(r.max_imu_gap_s) + " s, bridged with bounded steps");
  if (r.scans_degenerate)
    r.warnings.push_back(std::to_string(r.scans_degenerate) +
                         " ill-conditioned update(s) (weak directions carried by the IMU)");
  if (r.scans_suspect || r.scans_lost) {
    // The stretches that were suspect or lost, with their times (s since the first IMU sample).
    std::string list;
    std::size_t shown = 0, bad = 0;
    for (const auto& b : r.bad_intervals) {
      if (b.worst < ScanQuality::kSuspect) continue;
      ++bad;
      if (shown == 8) continue;
      char buf[200];
      std::snprintf(buf, sizeof buf, "%s%.2f-%.2f s %s (%zu scans: %s)", shown ? "; " : "", b.rel_begin_s,
                    b.rel_end_s, toString(b.worst), b.scans, qualityReasonsString(b.reasons).c_str());
      list += buf;
      ++shown;
    }
    if (bad > shown) list += "; and " + std::to_string(bad - shown) + " more";
    r.warnings.push_back("odometry quality: " + std::to_string(r.scans_suspect) + " suspect and " +
                         std::to_string(r.scans_lost) + " lost scan(s) in " + std::to_string(bad) +
                         " stretch(es): " + list);
  }
  if (r.scans_not_inserted)
    r.warnings.push_back(std::to_string(r.scans_not_inserted) + " scan(s) kept out of the map (suspect or lost pose)");
  if (r.scans_no_update)
    r.warnings.push_back(std::to_string(r.scans_no_update) + " scan(s) with too few matches (IMU only)");
}

OdometryRun::OdometryRun(const LioOptions& options, const Pose& T_imu_lidar, DenseSink sink)
    : lio_(options, T_imu_lidar), sink_(std::move(sink)) {
  if (options.smooth && options.keep_dense_points && sink_)
    throw std::invalid_argument(
        "OdometryRun: a dense sink would get the points before the smoothing (options smooth and keep_dense_points); "
        "map them afterwards with OdometryResult::map_trajectory (runRecordingOdometry does)");
}

void OdometryRun::setCamera(const CameraModel& camera, const Pose& T_imu_camera, double camera_time_offset_s) {
  lio_.setCamera(camera, T_imu_camera, camera_time_offset_s);
  defer_ = lio_.usesCamera();
  camera_time_offset_s_ = camera_time_offset_s;
}

namespace {
// [ns, IMU clock] the scan's last point time.
TimeNs scanEnd(const LidarScan& scan, double lidar_time_offset_s) {
  float last = 0;
  if (scan.has_point_times)
    for (const auto& p : scan.points) last = std::max(last, p.time_offset);
  return scan.stamp + fromSeconds(static_cast<double>(last) - lidar_time_offset_s);
}
}  // namespace

void OdometryRun::addImage(const ImageFrame& frame) {
  lio_.addImage(frame);
  // The scans whose interval ends before this image are complete: their images have come.
  const TimeNs t = frame.stamp + fromSeconds(camera_time_offset_s_);
  while (!pending_.empty() && pending_.front().second < t) {
    process(pending_.front().first);
    pending_.pop_front();
  }
}

void OdometryRun::addScan(const LidarScan& scan) {
  if (!defer_) {
    process(scan);
    return;
  }
  // The reader delivers each kind through its own reordering window, so the images of a scan's
  // interval may come after later scans: scans wait for an image after their end, for at most
  // kMaxDefer (then the interval has no image).
  constexpr TimeNs kMaxDefer = 5 * kNsPerSecond;
  const TimeNs end = scanEnd(scan, lio_.options().lidar_time_offset_s);
  pending_.emplace_back(scan, end);
  while (!pending_.empty() && end - pending_.front().second > kMaxDefer) {
    process(pending_.front().first);
    pending_.pop_front();
  }
}

void OdometryRun::process(const LidarScan& scan) {
  const std::size_t i = index_++;
  ScanOutput out = lio_.processScan(scan, i);
  res_.scans.push_back(out.stats);
  if (!out.has_pose) return;
  for (const auto& p : out.imu_poses)
    if (imu_poses_.empty() || p.t > imu_poses_.back().t) imu_poses_.push_back(p);
  for (const auto& p : out.placement_poses)
    if (placement_.empty() || p.t > placement_.back().second.t) placement_.emplace_back(static_cast<std::uint32_t>(i), p);
  if (lidar_poses_.empty() || out.T_world_imu.t > lidar_poses_.back().t) lidar_poses_.push_back(out.T_world_imu);
  if (sink_) {
    sink_(out.dense, static_cast<std::uint32_t>(i));
  } else {
    res_.dense.append(out.dense);
    res_.dense_scan.insert(res_.dense_scan.end(), out.dense.p_world.size(), static_cast<std::uint32_t>(i));
  }
}

void applySmoothing(const std::vector<FilterStep>& steps, TimeNs t_origin, OdometryResult& res,
                    const std::vector<std::pair<std::uint32_t, StampedPose>>& placement) {
  const SmoothingResult s = smoothSteps(steps);
  std::vector<StampedPose> filtered, smoothed;
  filtered.reserve(steps.size());
  smoothed.reserve(steps.size());
  std::vector<std::optional<Pose>> delta;  // per scan index: T_s T_f^-1 at its end
  for (std::size_t k = 0; k < steps.size(); ++k) {
    filtered.push_back({steps[k].t, steps[k].posterior.T_world_imu()});
    smoothed.push_back({steps[k].t, s.states[k].T_world_imu()});
    if (delta.size() <= steps[k].scan) delta.resize(steps[k].scan + 1);
    delta[steps[k].scan] = smoothed.back().T * filtered.back().T.inverse();
  }
  if (!res.imu_trajectory.empty()) res.imu_trajectory = applyCorrections(res.imu_trajectory, filtered, smoothed);
  res.lidar_trajectory = Trajectory(std::move(smoothed));
  // Held dense points: each scan's were placed with its scan-end posterior (deskewed to the end).
  for (std::size_t i = 0; i < res.dense.p_world.size(); ++i) {
    const std::uint32_t k = res.dense_scan[i];
    if (k >= delta.size() || !delta[k]) continue;
    res.dense.p_world[i] = (*delta[k] * res.dense.p_world[i].cast<double>()).cast<float>();
  }
  // The placement poses, each scan moved with its own correction (rigidly, as its points).
  if (!placement.empty()) {
    std::vector<StampedPose> placed;
    placed.reserve(placement.size());
    for (const auto& [k, p] : placement) placed.push_back({p.t, k < delta.size() && delta[k] ? *delta[k] * p.T : p.T});
    res.map_trajectory = Trajectory(std::move(placed));
  }
  res.report.smoothed = true;
  res.report.max_smoothing_correction_m = s.max_correction_m;
  res.report.max_smoothing_correction_rel_s = steps.empty() ? 0.0 : toSeconds(s.max_correction_t - t_origin);
}

OdometryResult OdometryRun::finish() {
  for (const auto& [scan, end] : pending_) process(scan);
  pending_.clear();
  res_.imu_trajectory = Trajectory(std::move(imu_poses_));
  res_.lidar_trajectory = Trajectory(std::move(lidar_poses_));
  res_.report = lio_.report();
  if (lio_.options().smooth && !lio_.steps().empty()) applySmoothing(lio_.steps(), lio_.timeOrigin(), res_, placement_);
  placement_.clear();
  if (!res_.lidar_trajectory.empty())
    res_.report.data_duration_s = toSeconds(res_.lidar_trajectory.endTime() - res_.lidar_trajectory.startTime());
  addRunWarnings(res_.report);
  return std::move(res_);
}

OdometryResult runOdometry(const std::vector<LidarScan>& scans, const std::vector<ImuSample>& imu,
                           const Pose& T_imu_lidar, const LioOptions& options,
                           const ProgressCallback& progress) {
  OdometryRun run(options, T_imu_lidar);
  for (const auto& s : imu) run.addImu(s);
  for (std::size_t i = 0; i < scans.size(); ++i) {
    run.addScan(scans[i]);
    if (progress) progress(i + 1, scans.size());
  }
  return run.finish();
}

}  // namespace crackscan::lio
