#include "fusion/fusion.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "fusion/normals.h"
#include "fusion/visibility.h"

namespace crackscan::fusion {
namespace {

std::string describe(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows) + " (" + std::to_string(m.channels()) + " ch, depth " +
         std::to_string(m.depth()) + ")";
}

std::string viewName(const ViewInput& v) { return v.name.empty() ? std::string("view") : v.name; }

}  // namespace

double viewWeight(const Eigen::Vector3d& p_camera, const FusionOptions& o, double* s1_out, double* s2_out) {
  const double d = p_camera.norm();
  if (!(d > 0)) return 0.0;
  // Paper section 3.3: S1 from the angle to the optical axis (camera frame, z forward), S2 from
  // the deviation of the range from the ideal range d0.
  const double s1 = std::max(0.0, p_camera.z() / d);
  const double e = d - o.ideal_distance_m;
  const double s2 = std::exp(-e * e / (2.0 * o.distance_sigma_m * o.distance_sigma_m));
  if (s1_out) *s1_out = s1;
  if (s2_out) *s2_out = s2;
  return o.lambda1 * s1 + o.lambda2 * s2;
}

float sampleBilinear(const cv::Mat& img, double u, double v, int c) {
  const int W = img.cols, H = img.rows;
  u = std::clamp(u, 0.0, W - 1.0);
  v = std::clamp(v, 0.0, H - 1.0);
  const int x0 = std::min(static_cast<int>(u), W - 1), y0 = std::min(static_cast<int>(v), H - 1);
  const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
  const double ax = u - x0, ay = v - y0;
  const int ch = img.channels();
  auto at = [&](int x, int y) -> double {
    if (img.depth() == CV_8U) return img.ptr<std::uint8_t>(y)[x * ch + c] * (1.0 / 255.0);
    return img.ptr<std::uint16_t>(y)[x * ch + c] * (1.0 / 65535.0);
  };
  const double top = (1 - ax) * at(x0, y0) + ax * at(x1, y0);
  const double bot = (1 - ax) * at(x0, y1) + ax * at(x1, y1);
  return static_cast<float>((1 - ay) * top + ay * bot);
}

FusionAccumulator::FusionAccumulator(const io::PointCloud& cloud, const FusionOptions& options) : opt_(options) {
  opt_.check();
  xyz_ = cloud.xyz;
  const std::size_t n = xyz_.size();
  res_.points = n;
  res_.rgb.assign(n, {0, 0, 0});
  res_.crack_prob.assign(n, 0.f);
  res_.crack_label.assign(n, 0);
  res_.view_count.assign(n, 0);
  res_.label_views.assign(n, 0);
  if (cloud.has("nx") && cloud.has("ny") && cloud.has("nz")) {
    const auto &nx = cloud.field("nx"), &ny = cloud.field("ny"), &nz = cloud.field("nz");
    res_.normals.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      Eigen::Vector3f v(static_cast<float>(nx[i]), static_cast<float>(ny[i]), static_cast<float>(nz[i]));
      const float len = v.norm();
      res_.normals[i] = (std::isfinite(len) && len > 0) ? Eigen::Vector3f(v / len) : Eigen::Vector3f::Zero();
    }
  } else {
    NormalsResult nr = estimateNormals(xyz_, opt_.normal_neighbours);
    res_.normals = std::move(nr.normals);
    res_.normals_estimated = true;
    res_.median_spacing_m = nr.median_spacing_m;
    if (nr.failed > 0)
      res_.warnings.push_back("normals: " + std::to_string(nr.failed) + " of " + std::to_string(n) +
                              " points had fewer than 3 neighbours (zero normal)");
  }
  res_.back_face_culling = opt_.back_face_culling && opt_.normals_outward && !res_.normals_estimated;
  spacing_m_ = res_.normals_estimated ? res_.median_spacing_m : medianPointSpacing(xyz_);
  if (!res_.normals_estimated) res_.median_spacing_m = spacing_m_;
  top_.assign(n * opt_.top_views, Obs{0, -1, 0, 0, 0});
  ntop_.assign(n, 0);
}

ViewStats FusionAccumulator::addView(const ViewInput& view) {
  const auto t0 = std::chrono::steady_clock::now();
  ViewStats st;
  const std::string name = viewName(view);
  view.camera.check();
  if (view.image.empty()) throw std::invalid_argument(name + ": empty image");
  if ((view.image.depth() != CV_8U && view.image.depth() != CV_16U) ||
      (view.image.channels() != 1 && view.image.channels() != 3))
    throw std::invalid_argument(name + ": image must be 8-bit or 16-bit with 1 or 3 channels, got " +
                                describe(view.image));
  if (view.image.cols != view.camera.width || view.image.rows != view.camera.height)
    throw std::invalid_argument(name + ": image is " + describe(view.image) + " but the camera model is " +
                                std::to_string(view.camera.width) + "x" + std::to_string(view.camera.height));
  double crack_scale = 1.0;
  const bool has_crack = !view.crack.empty();
  if (has_crack) {
    const std::string cname = view.crack_name.empty() ? name + " (crack map)" : view.crack_name;
    if (view.crack.channels() != 1 || (view.crack.depth() != CV_8U && view.crack.depth() != CV_16U))
      throw std::invalid_argument(cname + ": crack map must be 8-bit or 16-bit single channel, got " +
                                  describe(view.crack));
    if (view.crack.cols != view.image.cols || view.crack.rows != view.image.rows)
      throw std::invalid_argument(cname + ": crack map is " + describe(view.crack) + " but image " + name + " is " +
                                  std::to_string(view.image.cols) + "x" + std::to_string(view.image.rows));
    double lo = 0, hi = 0;
    cv::minMaxLoc(view.crack, &lo, &hi);
    // A 0/1 label image is a binary mask, not a probability of 1/255.
    if (view.crack.depth() == CV_8U && hi <= 1.0) crack_scale = 255.0;
  }

  const FrustumPoints fp = frustumCull(xyz_, view.T_world_camera, view.camera, opt_);
  st.frustum_points = fp.index.size();
  // Normals in the camera frame for the z-buffer's slope tolerance.
  std::vector<Eigen::Vector3f> n_camera;
  {
    const Eigen::Matrix3f R_camera_world = view.T_world_camera.linear().transpose().cast<float>();
    n_camera.resize(fp.index.size());
    for (std::size_t k = 0; k < fp.index.size(); ++k) n_camera[k] = R_camera_world * res_.normals[fp.index[k]];
  }
  FusionOptions vopt = opt_;
  if (vopt.zbuffer_scale <= 0)
    vopt.zbuffer_scale = autoZBufferScale(fp.p_camera, view.camera, spacing_m_, opt_.zbuffer_cells_per_spacing);
  VisibilityResult vis = visibility(fp, view.camera, vopt, &n_camera);
  if (opt_.visibility == VisibilityMethod::kZBuffer) st.zbuffer_scale = vopt.zbuffer_scale;
  if (!vis.ok) {
    st.hpr_failed = true;
    st.hpr_error = vis.error;
    vis = zbufferVisibility(fp.p_camera, fp.pixel, view.camera, vopt, &n_camera);
    st.zbuffer_scale = vopt.zbuffer_scale;
  }
  res_.visibility_tests += fp.index.size();

  const Eigen::Vector3f c_world = view.T_world_camera.translation().cast<float>();
  const Eigen::Matrix3f R_world_camera = view.T_world_camera.linear().cast<float>();
  const double cos_max_inc = std::cos(opt_.max_incidence_deg * M_PI / 180.0);
  const bool incidence_test = opt_.max_incidence_deg < 90.0;
  const bool cull_back = res_.back_face_culling;
  const float back_tol = static_cast<float>(opt_.back_face_tolerance);
  std::atomic<std::uint64_t> back_facing{0};
  const std::size_t N = opt_.top_views;
  const bool grey = view.image.channels() == 1;
  std::vector<std::uint8_t> used(fp.index.size(), 0);
  // Each point appears once per view, so per-point updates do not race.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, fp.index.size(), 2048), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t k = r.begin(); k != r.end(); ++k) {
      if (!vis.visible[k]) continue;
      const std::uint32_t i = fp.index[k];
      const Eigen::Vector3d pc = fp.p_camera[k].cast<double>();
      Eigen::Vector3f& nrm = res_.normals[i];
      const Eigen::Vector3f ray_world = R_world_camera * fp.p_camera[k] / fp.p_camera[k].norm();  // camera -> point
      if (incidence_test && nrm.squaredNorm() > 0 && std::abs(nrm.dot(ray_world)) < cos_max_inc) continue;
      // Outward normal and camera-to-point ray point the same way: the camera is behind the surface.
      if (cull_back && isBackFacing(nrm, ray_world, back_tol)) {
        back_facing.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      used[k] = 1;
      double w = viewWeight(pc, opt_);
      // Optional preference for views that face the surface (beyond the paper): w *= cos(incidence)^p.
      if (opt_.incidence_weight_power > 0 && nrm.squaredNorm() > 0)
        w *= std::pow(std::abs(static_cast<double>(nrm.dot(ray_world))), opt_.incidence_weight_power);
      const double u = fp.pixel[k].x(), v = fp.pixel[k].y();
      Obs o;
      o.w = static_cast<float>(w);
      if (grey) {
        o.r = o.g = o.b = sampleBilinear(view.image, u, v, 0);
      } else {
        o.b = sampleBilinear(view.image, u, v, 0);
        o.g = sampleBilinear(view.image, u, v, 1);
        o.r = sampleBilinear(view.image, u, v, 2);
      }
      o.prob = has_crack ? static_cast<float>(std::min(1.0, sampleBilinear(view.crack, u, v, 0) * crack_scale)) : -1.f;
      if (res_.view_count[i] < std::numeric_limits<std::uint16_t>::max()) ++res_.view_count[i];
      // Insert into the per-point list sorted by weight (descending), keeping the best N.
      Obs* slots = &top_[static_cast<std::size_t>(i) * N];
      std::size_t cnt = ntop_[i];
      std::size_t pos = cnt;
      while (pos > 0 && slots[pos - 1].w < o.w) --pos;
      if (pos >= N) continue;
      const std::size_t last = std::min(cnt, N - 1);
      for (std::size_t j = last; j > pos; --j) slots[j] = slots[j - 1];
      slots[pos] = o;
      if (cnt < N) ntop_[i] = static_cast<std::uint8_t>(cnt + 1);
      // Without outward normals: orient the normal towards the best view.
      if (!cull_back && pos == 0 && nrm.squaredNorm() > 0 && nrm.dot(ray_world) > 0) nrm = -nrm;
    }
  });
  (void)c_world;
  res_.back_facing += back_facing.load();
  st.back_facing = back_facing.load();
  st.visible_points = static_cast<std::size_t>(std::count(used.begin(), used.end(), 1));
  ++res_.views;
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  res_.view_stats.push_back(st);
  return st;
}

FusionResult FusionAccumulator::finish() {
  const std::size_t n = xyz_.size(), N = opt_.top_views;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t cnt = ntop_[i];
    if (cnt == 0) continue;  // never observed: colour 0, prob 0, view_count 0 (no 0/0)
    ++res_.observed_points;
    const Obs* s = &top_[i * N];
    double sw = 0, r = 0, g = 0, b = 0, pw = 0, p = 0;
    std::uint8_t lv = 0;
    for (std::size_t j = 0; j < cnt; ++j) {
      sw += s[j].w;
      r += s[j].w * s[j].r;
      g += s[j].w * s[j].g;
      b += s[j].w * s[j].b;
      if (s[j].prob >= 0) {
        pw += s[j].w;
        p += s[j].w * s[j].prob;
        ++lv;
      }
    }
    if (!(sw > 0)) {  // all weights zero: plain mean
      sw = static_cast<double>(cnt);
      r = g = b = 0;
      for (std::size_t j = 0; j < cnt; ++j) {
        r += s[j].r;
        g += s[j].g;
        b += s[j].b;
      }
    }
    auto u8 = [](double x) { return static_cast<std::uint8_t>(std::clamp(std::lround(x * 255.0), 0L, 255L)); };
    res_.rgb[i] = {u8(r / sw), u8(g / sw), u8(b / sw)};
    res_.label_views[i] = lv;
    if (lv > 0) {
      float prob = 0;
      if (pw > 0) {
        prob = static_cast<float>(p / pw);
      } else {
        for (std::size_t j = 0; j < cnt; ++j)
          if (s[j].prob >= 0) prob += s[j].prob / lv;
      }
      res_.crack_prob[i] = prob;
      res_.crack_label[i] = prob >= opt_.label_threshold ? 1 : 0;
      res_.crack_points += res_.crack_label[i];
    }
  }
  top_.clear();
  top_.shrink_to_fit();
  return std::move(res_);
}

FusionResult fuseViews(const io::PointCloud& cloud, const std::vector<ViewInput>& views, const FusionOptions& options) {
  FusionAccumulator acc(cloud, options);
  for (const ViewInput& v : views) acc.addView(v);
  return acc.finish();
}

io::PointCloud toPointCloud(const std::vector<Eigen::Vector3f>& xyz, const FusionResult& r) {
  if (r.rgb.size() != xyz.size())
    throw std::invalid_argument("toPointCloud: result has " + std::to_string(r.rgb.size()) + " points, cloud " +
                                std::to_string(xyz.size()));
  io::PointCloud out;
  out.xyz = xyz;
  const std::size_t n = xyz.size();
  std::vector<double> red(n), green(n), blue(n), nx(n), ny(n), nz(n), prob(n), label(n), count(n);
  for (std::size_t i = 0; i < n; ++i) {
    red[i] = r.rgb[i][0];
    green[i] = r.rgb[i][1];
    blue[i] = r.rgb[i][2];
    nx[i] = r.normals[i].x();
    ny[i] = r.normals[i].y();
    nz[i] = r.normals[i].z();
    prob[i] = r.crack_prob[i];
    label[i] = r.crack_label[i];
    count[i] = r.view_count[i];
  }
  using io::ScalarType;
  out.setField("red", std::move(red), ScalarType::kUInt8);
  out.setField("green", std::move(green), ScalarType::kUInt8);
  out.setField("blue", std::move(blue), ScalarType::kUInt8);
  out.setField("nx", std::move(nx), ScalarType::kFloat32);
  out.setField("ny", std::move(ny), ScalarType::kFloat32);
  out.setField("nz", std::move(nz), ScalarType::kFloat32);
  out.setField("crack_prob", std::move(prob), ScalarType::kFloat32);
  out.setField("crack_label", std::move(label), ScalarType::kUInt8);
  out.setField("view_count", std::move(count), ScalarType::kUInt16);
  return out;
}

}  // namespace crackscan::fusion
