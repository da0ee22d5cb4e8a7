#include "calib/lidar_camera.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "core/grey.h"
#include "core/voxel_key.h"

namespace crackscan::calib {
namespace {

constexpr double kDeg = M_PI / 180.0;

double percentile(std::vector<float> v, double pct) {
  if (v.empty()) return 0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(pct / 100.0 * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

/// Grey image as CV_32F in [0, 1] (8U / 255, 16U / 65535).
cv::Mat toGrey32(const cv::Mat& img) {
  const cv::Mat g = greyOf(img);
  cv::Mat f;
  const double scale = g.depth() == CV_16U ? 1.0 / 65535.0 : g.depth() == CV_8U ? 1.0 / 255.0 : 1.0;
  g.convertTo(f, CV_32F, scale);
  return f;
}

std::string sizeString(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

inline float bilinear(const cv::Mat& img, float u, float v) {
  const int x = static_cast<int>(u), y = static_cast<int>(v);
  const float fx = u - x, fy = v - y;
  const float* r0 = img.ptr<float>(y) + x;
  const float* r1 = img.ptr<float>(std::min(y + 1, img.rows - 1)) + x;
  const int dx = x + 1 < img.cols ? 1 : 0;
  return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[dx]) + fy * ((1 - fx) * r1[0] + fx * r1[dx]);
}

}  // namespace

void LidarCameraOptions::check() const {
  nid.check();
  nelder_mead.check();
  auto bad = [](const std::string& f, const std::string& why) { throw std::invalid_argument("LidarCameraOptions." + f + ": " + why); };
  if (blur_sigmas_px.empty()) bad("blur_sigmas_px", "needs at least one level");
  for (double s : blur_sigmas_px)
    if (!(s >= 0)) bad("blur_sigmas_px", "must be >= 0");
  if (min_points < 10) bad("min_points", "must be >= 10");
  if (!(min_depth_m > 0) || !(max_depth_m > min_depth_m)) bad("min_depth_m/max_depth_m", "need 0 < min < max");
  if (!(border_px >= 0)) bad("border_px", "must be >= 0");
  if (zbuffer_cell_px < 1) bad("zbuffer_cell_px", "must be >= 1");
  if (zbuffer_splat_cells < 0) bad("zbuffer_splat_cells", "must be >= 0");
  if (!(occlusion_margin >= 0)) bad("occlusion_margin", "must be >= 0");
  if (!(intensity_percentiles[0] >= 0 && intensity_percentiles[0] < intensity_percentiles[1] &&
        intensity_percentiles[1] <= 100))
    bad("intensity_percentiles", "need 0 <= low < high <= 100");
  if (!(smooth_intensity_from_px >= 0)) bad("smooth_intensity_from_px", "must be >= 0");
  if (!(fov_margin >= 0)) bad("fov_margin", "must be >= 0");
  if (max_points_per_frame < static_cast<std::size_t>(min_points)) bad("max_points_per_frame", "must be >= min_points");
  if (starts < 1) bad("starts", "must be >= 1");
  if (carry < 1) bad("carry", "must be >= 1");
  if (!(min_overlap >= 0 && min_overlap <= 1)) bad("min_overlap", "must be in [0, 1]");
  observability.check();
  if (!(start_rotation_deg >= 0) || !(start_translation_m >= 0)) bad("start_rotation_deg/start_translation_m", "must be >= 0");
  if (!(max_rotation_deg > 0) || !(max_translation_m > 0)) bad("max_rotation_deg/max_translation_m", "must be > 0");
  if (!(simplex_rotation_deg > 0) || !(simplex_translation_m > 0)) bad("simplex_rotation_deg/simplex_translation_m", "must be > 0");
}

Pose perturbPose(const Pose& T, const Vec3& rotation_rad, const Vec3& translation_m) {
  return T * makePose(expSO3(rotation_rad), translation_m);
}

Pose randomPerturbation(const Pose& T, double rot_deg, double trans_m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  auto dir = [&] {
    Vec3 d(n01(rng), n01(rng), n01(rng));
    return Vec3(d.normalized());
  };
  const Vec3 w = dir() * rot_deg * kDeg;
  const Vec3 t = dir() * trans_m;
  return perturbPose(T, w, t);
}

double rotationDifferenceDeg(const Pose& a, const Pose& b) {
  return logSO3(a.rotation().transpose() * b.rotation()).norm() / kDeg;
}

double translationDifferenceM(const Pose& a, const Pose& b) { return (a.translation() - b.translation()).norm(); }

NidCalibrator::NidCalibrator(std::vector<CalibFrame> frames, CameraModel camera, const Pose& T_reference,
                             LidarCameraOptions options)
    : frames_(std::move(frames)), camera_(camera), options_(std::move(options)) {
  options_.check();
  camera_.check();
  if (frames_.empty()) throw std::invalid_argument("lidar-camera calibration: no frames given");
  const Pose T_camera_lidar = T_reference.inverse();
  const double mw = options_.fov_margin * camera_.width, mh = options_.fov_margin * camera_.height;
  for (const CalibFrame& f : frames_) {
    const std::string what = "frame '" + f.name + "'";
    if (f.image.empty()) throw std::invalid_argument(what + ": image is empty");
    if (f.image.cols != camera_.width || f.image.rows != camera_.height)
      throw std::invalid_argument(what + ": image is " + sizeString(f.image.cols, f.image.rows) +
                                  " but the calibration's camera is " + sizeString(camera_.width, camera_.height));
    if (!f.mask.empty() && (f.mask.size() != f.image.size() || f.mask.type() != CV_8UC1))
      throw std::invalid_argument(what + ": mask must be 8UC1 of the image size, got " +
                                  sizeString(f.mask.cols, f.mask.rows));
    if (f.points_lidar.empty()) throw std::invalid_argument(what + ": the LiDAR scan has no points");
    if (f.intensity.size() != f.points_lidar.size())
      throw std::invalid_argument(what + ": " + std::to_string(f.points_lidar.size()) + " points but " +
                                  std::to_string(f.intensity.size()) + " intensities");
    Prepared p;
    p.mask = f.mask;
    cv::Mat g = toGrey32(f.image);
    // Stretch the grey values between their 1st and 99th percentiles (histogram range use).
    std::vector<float> sample;
    for (int y = 0; y < g.rows; y += 4)
      for (int x = 0; x < g.cols; x += 4) sample.push_back(g.at<float>(y, x));
    const double lo = percentile(sample, 1.0), hi = percentile(sample, 99.0);
    g = (g - lo) / std::max(1e-6, hi - lo);
    cv::min(cv::max(g, 0.0), 1.0, g);
    for (double s : options_.blur_sigmas_px) {
      cv::Mat b;
      if (s > 0)
        cv::GaussianBlur(g, b, cv::Size(), s, s, cv::BORDER_REFLECT);
      else
        b = g.clone();
      p.grey.push_back(b);
    }
    // Points near the field of view at the reference pose; intensity normalised by percentiles.
    std::vector<float> kept_i;
    for (std::size_t i = 0; i < f.points_lidar.size(); ++i) {
      const Vec3 pc = T_camera_lidar * f.points_lidar[i].cast<double>();
      if (!std::isfinite(pc.z()) || pc.z() < 0.5 * options_.min_depth_m) continue;
      const auto px = camera_.project(pc);
      if (!px || (*px)(0) < -mw || (*px)(0) > camera_.width + mw || (*px)(1) < -mh || (*px)(1) > camera_.height + mh)
        continue;
      p.points.push_back(f.points_lidar[i]);
      kept_i.push_back(f.intensity[i]);
    }
    if (options_.occlusion == LidarCameraOptions::Occlusion::kReferenceAndEveryPose) {
      std::vector<Eigen::Vector3f> uvz;
      std::vector<int> index;
      visible(p, T_camera_lidar, true, uvz, index);
      std::vector<Eigen::Vector3f> pts;
      std::vector<float> ins;
      for (int i : index) pts.push_back(p.points[i]), ins.push_back(kept_i[i]);
      p.points.swap(pts);
      kept_i.swap(ins);
    }
    // Per level, the intensity smoothed to the level's blur (smooth_intensity_from_px), over all
    // kept points before the subset is drawn.
    std::vector<std::vector<float>> level_i(levels());
    {
      std::vector<float> z;
      z.reserve(p.points.size());
      for (const auto& q : p.points) z.push_back(static_cast<float>((T_camera_lidar * q.cast<double>()).z()));
      const double z_med = std::max(options_.min_depth_m, percentile(z, 50.0));
      for (int l = 0; l < levels(); ++l) {
        const double sigma = options_.blur_sigmas_px[static_cast<std::size_t>(l)];
        if (options_.smooth_intensity_from_px <= 0 || sigma < options_.smooth_intensity_from_px || p.points.empty()) {
          level_i[l] = kept_i;
          continue;
        }
        const double cube = 3.0 * sigma * z_med / camera_.fx;
        std::unordered_map<std::uint64_t, std::pair<double, int>> cells;
        std::vector<std::uint64_t> key(p.points.size());
        for (std::size_t i = 0; i < p.points.size(); ++i) {
          key[i] = voxelKeyOf(p.points[i].cast<double>(), cube);
          auto& c = cells[key[i]];
          c.first += kept_i[i], ++c.second;
        }
        level_i[l].resize(p.points.size());
        for (std::size_t i = 0; i < p.points.size(); ++i) {
          const auto& c = cells[key[i]];
          level_i[l][i] = static_cast<float>(c.first / c.second);
        }
      }
    }
    if (p.points.size() > options_.max_points_per_frame) {
      // Deterministic random subset (Fisher-Yates prefix).
      std::mt19937_64 rng(options_.seed + prepared_.size());
      for (std::size_t i = 0; i < options_.max_points_per_frame; ++i) {
        std::uniform_int_distribution<std::size_t> u(i, p.points.size() - 1);
        const std::size_t j = u(rng);
        std::swap(p.points[i], p.points[j]);
        for (auto& v : level_i) std::swap(v[i], v[j]);
      }
      p.points.resize(options_.max_points_per_frame);
      for (auto& v : level_i) v.resize(options_.max_points_per_frame);
    }
    for (const auto& raw : level_i) {
      const double ilo = percentile(raw, options_.intensity_percentiles[0]);
      const double ihi = percentile(raw, options_.intensity_percentiles[1]);
      std::vector<float> v(raw.size());
      for (std::size_t i = 0; i < raw.size(); ++i)
        v[i] = static_cast<float>(std::clamp((raw[i] - ilo) / std::max(1e-9, ihi - ilo), 0.0, 1.0));
      p.value.push_back(std::move(v));
    }
    prepared_.push_back(std::move(p));
  }
}

void NidCalibrator::visible(const Prepared& p, const Pose& T_camera_lidar, bool occlusion, std::vector<Eigen::Vector3f>& uvz,
                            std::vector<int>& index) const {
  uvz.clear();
  index.clear();
  const Eigen::Matrix3f R = T_camera_lidar.rotation().cast<float>();
  const Eigen::Vector3f t = T_camera_lidar.translation().cast<float>();
  const float zmin = static_cast<float>(options_.min_depth_m), zmax = static_cast<float>(options_.max_depth_m);
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const Eigen::Vector3f pc = R * p.points[i] + t;
    if (!(pc.z() >= zmin && pc.z() <= zmax)) continue;
    const auto px = camera_.project(pc.cast<double>(), options_.min_depth_m);
    if (!px || !camera_.inImage(*px, options_.border_px)) continue;
    if (!p.mask.empty() && p.mask.at<std::uint8_t>(static_cast<int>((*px)(1)), static_cast<int>((*px)(0))) == 0)
      continue;
    uvz.emplace_back(static_cast<float>((*px)(0)), static_cast<float>((*px)(1)), pc.z());
    index.push_back(static_cast<int>(i));
  }
  if (!occlusion || uvz.empty()) return;
  // z-buffer on a coarse grid; each point covers (2 splat + 1)^2 cells (its apparent size).
  const int c = options_.zbuffer_cell_px, s = options_.zbuffer_splat_cells;
  const int gw = (camera_.width + c - 1) / c, gh = (camera_.height + c - 1) / c;
  std::vector<float> zb(static_cast<std::size_t>(gw) * gh, std::numeric_limits<float>::infinity());
  for (const auto& q : uvz) {
    const int cx = static_cast<int>(q.x()) / c, cy = static_cast<int>(q.y()) / c;
    for (int y = std::max(0, cy - s); y <= std::min(gh - 1, cy + s); ++y)
      for (int x = std::max(0, cx - s); x <= std::min(gw - 1, cx + s); ++x) {
        float& z = zb[static_cast<std::size_t>(y) * gw + x];
        z = std::min(z, q.z());
      }
  }
  const float k = 1.0f + static_cast<float>(options_.occlusion_margin);
  std::size_t n = 0;
  for (std::size_t i = 0; i < uvz.size(); ++i) {
    const auto& q = uvz[i];
    const int cx = static_cast<int>(q.x()) / c, cy = static_cast<int>(q.y()) / c;
    if (q.z() > k * zb[static_cast<std::size_t>(cy) * gw + cx]) continue;
    uvz[n] = q;
    index[n] = index[i];
    ++n;
  }
  uvz.resize(n);
  index.resize(n);
}

NidEvaluation NidCalibrator::evaluate(const Pose& T_lidar_camera, int level, int half) const {
  if (level < 0 || level >= levels()) level = levels() - 1;
  const Pose T_camera_lidar = T_lidar_camera.inverse();
  JointHistogram h(options_.nid);
  NidEvaluation e;
  std::vector<Eigen::Vector3f> uvz;
  std::vector<int> index;
  const bool by_frame = prepared_.size() >= 2;
  for (std::size_t f = 0; f < prepared_.size(); ++f) {
    const Prepared& p = prepared_[f];
    if (half >= 0 && by_frame && static_cast<int>(f % 2) != half) continue;
    visible(p, T_camera_lidar, options_.occlusion != LidarCameraOptions::Occlusion::kNone, uvz, index);
    if (half >= 0 && !by_frame) {
      std::size_t n = 0;
      for (std::size_t i = 0; i < uvz.size(); ++i)
        if (index[i] % 2 == half) uvz[n] = uvz[i], index[n] = index[i], ++n;
      uvz.resize(n), index.resize(n);
    }
    e.points_per_frame.push_back(uvz.size());
    if (static_cast<int>(uvz.size()) < options_.min_points) continue;
    const cv::Mat& g = p.grey[level];
    const std::vector<float>& value = p.value[static_cast<std::size_t>(level)];
    for (std::size_t i = 0; i < uvz.size(); ++i) h.add(value[index[i]], bilinear(g, uvz[i].x(), uvz[i].y()));
    e.points += uvz.size();
    ++e.frames_used;
  }
  e.nid = e.frames_used > 0 ? h.nid() : 1.0;
  return e;
}

LidarCameraResult NidCalibrator::refine(const Pose& T_initial, const RefineProgressCallback& progress,
                                        const std::optional<Pose>& T_hold) const {
  const auto t_begin = std::chrono::steady_clock::now();
  LidarCameraResult r;
  r.T_initial = T_initial;
  const NidEvaluation e0 = evaluate(T_initial);
  if (e0.frames_used == 0) {
    std::size_t best = 0, bi = 0;
    for (std::size_t i = 0; i < e0.points_per_frame.size(); ++i)
      if (e0.points_per_frame[i] >= best) best = e0.points_per_frame[i], bi = i;
    throw std::runtime_error("lidar-camera calibration: no overlap at the initial T_lidar_camera: no frame has >= " +
                             std::to_string(options_.min_points) + " LiDAR points in the image (best: frame '" +
                             frames_[bi].name + "' with " + std::to_string(best) +
                             "); check the extrinsic's direction (T_lidar_camera = camera pose in the LiDAR frame)");
  }
  r.nid_initial = e0.nid;
  // Points the guess sees per level: the overlap guard's reference.
  std::vector<double> reference_points;
  for (int level = 0; level < levels(); ++level)
    reference_points.push_back(static_cast<double>(evaluate(T_initial, level).points));

  const int carried = std::min(options_.starts, options_.carry);
  const int runs_total = options_.starts + carried * (levels() - 1) + (options_.assess_observability ? 3 : 0);
  int runs_done = 0;
  auto report = [&](const std::string& step) {
    if (!progress) return;
    RefineProgress p;
    p.step = step;
    p.done = runs_done, p.total = runs_total, p.evaluations = r.evaluations;
    p.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
    // Finer levels cost about as much per run as the coarse ones (same points, smaller simplex).
    p.remaining_s = runs_done > 0 ? p.elapsed_s / runs_done * (runs_total - runs_done) : 0.0;
    progress(p);
  };
  // Points the guess sees in each half at the finest level (split-half check).
  std::array<double, 2> half_reference{};
  if (options_.assess_observability)
    for (int h = 0; h < 2; ++h) half_reference[h] = static_cast<double>(evaluate(T_initial, levels() - 1, h).points);
  // Cost of a pose on a level (on half of the data with half >= 0): NID, the overlap shortfall,
  // and the trust region.
  auto cost = [&](const Pose& T, int level, int half = -1) {
    const double excess = std::max(rotationDifferenceDeg(T_initial, T) / options_.max_rotation_deg,
                                   translationDifferenceM(T_initial, T) / options_.max_translation_m) - 1.0;
    if (excess > 0) return 1.0 + excess;
    const NidEvaluation e = evaluate(T, level, half);
    const double ref = half >= 0 ? half_reference[static_cast<std::size_t>(half)]
                                 : reference_points[static_cast<std::size_t>(level)];
    const double shortfall = ref > 0 ? std::max(0.0, options_.min_overlap - e.points / ref) : 0.0;
    return e.nid + shortfall;
  };
  // x = [rotation (deg), translation (cm)] of a camera-frame perturbation of `base`.
  auto poseAt = [](const Pose& base, const Eigen::VectorXd& x) {
    return perturbPose(base, x.head<3>() * kDeg, x.tail<3>() * 0.01);
  };
  auto runLevel = [&](const Pose& base, int level, double step_scale, NelderMeadResult& out, int half = -1) {
    Eigen::VectorXd step(6);
    step << Vec3::Constant(options_.simplex_rotation_deg * step_scale),
        Vec3::Constant(options_.simplex_translation_m * 100.0 * step_scale);
    out = nelderMead([&](const Eigen::VectorXd& x) { return cost(poseAt(base, x), level, half); },
                     Eigen::VectorXd::Zero(6), step, options_.nelder_mead);
    r.evaluations += out.evaluations;
    r.converged = out.converged;
    ++runs_done;
    return poseAt(base, out.x);
  };

  // Coarsest level: every start.
  std::vector<std::pair<double, Pose>> coarse;
  for (int s = 0; s < options_.starts; ++s) {
    report("level 1/" + std::to_string(levels()) + ", start " + std::to_string(s + 1) + "/" +
           std::to_string(options_.starts));
    StartResult sr;
    sr.T_start = s == 0 ? T_initial
                        : randomPerturbation(T_initial, options_.start_rotation_deg, options_.start_translation_m,
                                             options_.seed * 1000003ULL + s);
    NelderMeadResult nm;
    sr.T_final = runLevel(sr.T_start, 0, 1.0, nm);
    sr.nid = nm.f;
    sr.evaluations = nm.evaluations;
    coarse.emplace_back(nm.f, sr.T_final);
    r.starts.push_back(sr);
  }
  // Finer levels, with a smaller simplex each, from the best `carry` coarse results.
  std::stable_sort(coarse.begin(), coarse.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  double scale = 1.0;
  Pose best = T_initial;
  double best_cost = 0;
  for (int c = 0; c < carried; ++c) {
    Pose T = coarse[static_cast<std::size_t>(c)].second;
    scale = 1.0;
    for (int level = 1; level < levels(); ++level) {
      report("level " + std::to_string(level + 1) + "/" + std::to_string(levels()) + ", carried start " +
             std::to_string(c + 1) + "/" + std::to_string(carried));
      scale *= 0.5;
      NelderMeadResult nm;
      T = runLevel(T, level, scale, nm);
    }
    const double f = cost(T, levels() - 1);
    r.finals.emplace_back(T, f);
    if (c == 0 || f < best_cost) best = T, best_cost = f;
  }
  if (best_cost > cost(T_initial, levels() - 1)) {
    // The coarse levels led away from a better fine-level basin: refine the guess itself too.
    NelderMeadResult nm;
    const Pose alt = runLevel(T_initial, levels() - 1, scale, nm);
    const double fa = cost(alt, levels() - 1);
    r.finals.emplace_back(alt, fa);
    if (fa < best_cost) best = alt, best_cost = fa;
  }
  for (std::size_t i = 0; i < r.finals.size(); ++i)
    for (std::size_t j = i + 1; j < r.finals.size(); ++j) {
      r.starts_max_rotation_deg =
          std::max(r.starts_max_rotation_deg, rotationDifferenceDeg(r.finals[i].first, r.finals[j].first));
      r.starts_max_translation_m =
          std::max(r.starts_max_translation_m, translationDifferenceM(r.finals[i].first, r.finals[j].first));
    }
  const ObservabilityOptions& oo = options_.observability;
  if (r.starts_max_rotation_deg > oo.tolerance_rotation_deg || r.starts_max_translation_m > oo.tolerance_translation_m) {
    char buf[200];
    std::snprintf(buf, sizeof(buf),
                  "the %zu refined starts disagree by up to %.3f deg / %.1f mm (tolerance %.2g deg / %.2g mm)",
                  r.finals.size(), r.starts_max_rotation_deg, 1000 * r.starts_max_translation_m,
                  oo.tolerance_rotation_deg, 1000 * oo.tolerance_translation_m);
    r.warnings.push_back(buf);
  }
  r.T_optimum = best;
  r.T_lidar_camera = best;
  if (options_.assess_observability) {
    // Split-half check: each half of the data alone, from the optimum, on the finest level. A
    // minimum that the whole scene's look pulls off the truth moves when half the views go.
    for (int h = 0; h < 2; ++h) {
      report("split-half check " + std::to_string(h + 1) + "/2");
      NelderMeadResult nm;
      r.halves.push_back(runLevel(best, levels() - 1, scale, nm, h));
    }
    report("observability");
    r.observability = assessObservability([&](const Pose& T) { return cost(T, levels() - 1); }, best, r.finals, oo,
                                          r.halves);
    r.evaluations += r.observability.evaluations;
    r.observability_assessed = true;
    ++runs_done;
    if (!r.observability.allObserved()) {
      std::string what = "not observed: " + r.observability.unobservedAxes();
      if (options_.hold_unobserved) {
        const Pose base = T_hold.value_or(T_initial);
        Eigen::Matrix<double, 6, 1> x = axisCoordinates(base, best);
        for (int a = 0; a < 6; ++a)
          if (!r.observability.axes[static_cast<std::size_t>(a)].observed) x(a) = 0;
        r.T_lidar_camera = poseFromAxisCoordinates(base, x);
        what += " (kept at the guess)";
      }
      r.warnings.push_back(what);
    }
  }
  report("done");
  r.final_evaluation = evaluate(r.T_lidar_camera);
  r.nid_final = r.final_evaluation.nid;
  r.rotation_change_deg = rotationDifferenceDeg(T_initial, r.T_lidar_camera);
  r.translation_change_m = translationDifferenceM(T_initial, r.T_lidar_camera);
  return r;
}

std::vector<LandscapeAxis> NidCalibrator::landscape(const Pose& T_centre, double rot_deg, double trans_m,
                                                    int samples) const {
  samples = std::max(3, samples);
  std::vector<LandscapeAxis> axes;
  const char* names[6] = {"rx", "ry", "rz", "tx", "ty", "tz"};
  for (int a = 0; a < 6; ++a) {
    LandscapeAxis ax;
    ax.name = names[a];
    const double range = a < 3 ? rot_deg : trans_m;
    for (int k = 0; k < samples; ++k) {
      const double o = -range + 2.0 * range * k / (samples - 1);
      Vec3 w = Vec3::Zero(), t = Vec3::Zero();
      if (a < 3)
        w(a) = o * kDeg;
      else
        t(a - 3) = o;
      ax.offsets.push_back(o);
      ax.nid.push_back(evaluate(perturbPose(T_centre, w, t)).nid);
    }
    axes.push_back(std::move(ax));
  }
  return axes;
}

cv::Mat NidCalibrator::overlay(int frame, const Pose& T_lidar_camera, int point_radius_px) const {
  if (frame < 0 || frame >= static_cast<int>(frames_.size()))
    throw std::out_of_range("overlay: frame " + std::to_string(frame) + " of " + std::to_string(frames_.size()));
  cv::Mat grey8;
  toGrey32(frames_[frame].image).convertTo(grey8, CV_8U, 255.0);
  cv::Mat out;
  cv::cvtColor(grey8, out, cv::COLOR_GRAY2BGR);
  std::vector<Eigen::Vector3f> uvz;
  std::vector<int> index;
  visible(prepared_[frame], T_lidar_camera.inverse(), options_.occlusion != LidarCameraOptions::Occlusion::kNone,
          uvz, index);
  if (uvz.empty()) return out;
  std::vector<float> z;
  for (const auto& q : uvz) z.push_back(q.z());
  const double zlo = percentile(z, 2.0), zhi = std::max(zlo + 1e-3, percentile(z, 98.0));
  cv::Mat lut(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) lut.at<std::uint8_t>(i) = static_cast<std::uint8_t>(i);
  cv::Mat colours;
  cv::applyColorMap(lut, colours, cv::COLORMAP_JET);
  for (const auto& q : uvz) {
    const double a = std::clamp((q.z() - zlo) / (zhi - zlo), 0.0, 1.0);
    const cv::Vec3b c = colours.at<cv::Vec3b>(0, static_cast<int>(255 * (1.0 - a)));  // near = red
    cv::circle(out, cv::Point(cvRound(q.x()), cvRound(q.y())), point_radius_px, cv::Scalar(c[0], c[1], c[2]),
               cv::FILLED);
  }
  return out;
}

TrialsResult runPerturbationTrials(const NidCalibrator& calibrator, const Pose& T_centre, int trials, double rot_deg,
                                   double trans_m, std::uint64_t seed) {
  if (trials < 1) throw std::invalid_argument("runPerturbationTrials: trials must be >= 1");
  TrialsResult tr;
  for (int k = 0; k < trials; ++k)
    tr.trials.push_back(calibrator.refine(randomPerturbation(T_centre, rot_deg, trans_m, seed * 7919ULL + k), {}, T_centre));
  const int n = trials;
  std::vector<double> score(n, 0.0);
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const double dr = rotationDifferenceDeg(tr.trials[i].T_lidar_camera, tr.trials[j].T_lidar_camera);
      const double dt = translationDifferenceM(tr.trials[i].T_lidar_camera, tr.trials[j].T_lidar_camera);
      tr.max_pairwise_rotation_deg = std::max(tr.max_pairwise_rotation_deg, dr);
      tr.max_pairwise_translation_m = std::max(tr.max_pairwise_translation_m, dt);
      score[i] += dr / 0.1 + dt / 0.01, score[j] += dr / 0.1 + dt / 0.01;  // 0.1 deg ~ 1 cm
    }
  const int m = static_cast<int>(std::min_element(score.begin(), score.end()) - score.begin());
  tr.T_median = tr.trials[m].T_lidar_camera;
  std::vector<double> dr, dt;
  for (const auto& t : tr.trials) {
    dr.push_back(rotationDifferenceDeg(t.T_lidar_camera, tr.T_median));
    dt.push_back(translationDifferenceM(t.T_lidar_camera, tr.T_median));
  }
  std::sort(dr.begin(), dr.end());
  std::sort(dt.begin(), dt.end());
  tr.median_rotation_to_medoid_deg = dr[dr.size() / 2];
  tr.median_translation_to_medoid_m = dt[dt.size() / 2];
  return tr;
}

cv::Mat drawLandscape(const std::vector<LandscapeAxis>& axes) {
  const int pw = 260, ph = 180, cols = 3;
  const int rows = (static_cast<int>(axes.size()) + cols - 1) / cols;
  cv::Mat img(std::max(1, rows) * ph, cols * pw, CV_8UC3, cv::Scalar(255, 255, 255));
  double lo = 1e9, hi = -1e9;
  for (const auto& a : axes)
    for (double v : a.nid) lo = std::min(lo, v), hi = std::max(hi, v);
  if (!(hi > lo)) hi = lo + 1e-3;
  for (std::size_t k = 0; k < axes.size(); ++k) {
    const auto& a = axes[k];
    const int ox = static_cast<int>(k % cols) * pw, oy = static_cast<int>(k / cols) * ph;
    const int l = ox + 40, r = ox + pw - 10, t = oy + 22, b = oy + ph - 28;
    cv::rectangle(img, {l, t}, {r, b}, cv::Scalar(180, 180, 180));
    cv::line(img, {(l + r) / 2, t}, {(l + r) / 2, b}, cv::Scalar(200, 200, 200));
    if (a.offsets.size() < 2) continue;
    const double x0 = a.offsets.front(), x1 = a.offsets.back();
    std::vector<cv::Point> pts;
    for (std::size_t i = 0; i < a.offsets.size(); ++i)
      pts.emplace_back(l + static_cast<int>((a.offsets[i] - x0) / (x1 - x0) * (r - l)),
                       b - static_cast<int>((a.nid[i] - lo) / (hi - lo) * (b - t)));
    cv::polylines(img, pts, false, cv::Scalar(180, 60, 0), 2, cv::LINE_AA);
    const bool rot = a.name[0] == 'r';
    char buf[96];
    std::snprintf(buf, sizeof(buf), "%s  [%s]", a.name.c_str(), rot ? "deg" : "cm");
    cv::putText(img, buf, {l, oy + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    std::snprintf(buf, sizeof(buf), "%.3g", rot ? x0 : x0 * 100);
    cv::putText(img, buf, {l - 10, b + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    std::snprintf(buf, sizeof(buf), "%.3g", rot ? x1 : x1 * 100);
    cv::putText(img, buf, {r - 25, b + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    std::snprintf(buf, sizeof(buf), "%.3f", hi);
    cv::putText(img, buf, {ox + 2, t + 10}, cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    std::snprintf(buf, sizeof(buf), "%.3f", lo);
    cv::putText(img, buf, {ox + 2, b}, cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  return img;
}

}  // namespace crackscan::calib
