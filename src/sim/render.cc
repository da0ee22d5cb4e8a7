#include "sim/render.h"

#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>

#include "core/srgb.h"
#include "sim/noise.h"

namespace crackscan::sim {
namespace {

const Vec3 kSky(0.80, 0.84, 0.92);
constexpr int kRowBlock = 16;  // rows per task; the centre rays of one extra row each side are recast

/// Linear [0,1] -> sRGB 8-bit through a 4096-entry table (IEC 61966-2-1 curve).
struct SrgbTable {
  std::array<float, 4097> v;
  SrgbTable() {
    for (int i = 0; i <= 4096; ++i) {
      const double x = i / 4096.0;
      v[i] = static_cast<float>(linearToSrgb(x));
    }
  }
  double operator()(double x) const {
    x = std::clamp(x, 0.0, 1.0) * 4096.0;
    const int i = std::min(4095, static_cast<int>(x));
    return v[i] + (x - i) * (v[i + 1] - v[i]);
  }
};
const SrgbTable& srgb() {
  static const SrgbTable t;
  return t;
}

/// Standard normal from two hashed uniforms (Box-Muller).
double gaussFromHash(std::uint64_t h) {
  const double u1 = 1.0 - unitFromHash(h);  // (0, 1]
  const double u2 = unitFromHash(h ^ 0xA5A5A5A5A5A5A5A5ULL);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

struct CentreSample {
  bool hit = false;
  int prim = -1, face = -1;
  SurfaceHit h;
  Vec3 d;
};

}  // namespace

Renderer::Renderer(const Scene& scene, const CameraModel& camera, const RigSpec& rig, const LightSpec& light)
    : scene_(scene), camera_(camera), rig_(rig), light_(light) {
  camera_.check();
  light_.direction.normalize();
  // Undistortion table: nodes at pixel (i*step - 0.5, j*step - 0.5) cover the image; the inverse
  // distortion is smooth, so bilinear interpolation between nodes 4 px apart errs < 1e-3 px.
  lut_w_ = camera_.width / lut_step_ + 2;
  lut_h_ = camera_.height / lut_step_ + 2;
  lut_.resize(static_cast<std::size_t>(lut_w_) * lut_h_);
  tbb::parallel_for(tbb::blocked_range<int>(0, lut_h_), [&](const tbb::blocked_range<int>& r) {
    for (int j = r.begin(); j < r.end(); ++j)
      for (int i = 0; i < lut_w_; ++i) {
        const Vec2 px(i * lut_step_ - 0.5, j * lut_step_ - 0.5);
        const auto ray = camera_.unproject(px);
        lut_[static_cast<std::size_t>(j) * lut_w_ + i] =
            ray ? Vec2(ray->x() / ray->z(), ray->y() / ray->z())
                : Vec2((px.x() - camera_.cx) / camera_.fx, (px.y() - camera_.cy) / camera_.fy);
      }
  });
}

Vec3 Renderer::rayCamera(double u, double v) const {
  const double gx = std::clamp((u + 0.5) / lut_step_, 0.0, lut_w_ - 1.000001);
  const double gy = std::clamp((v + 0.5) / lut_step_, 0.0, lut_h_ - 1.000001);
  const int i = static_cast<int>(gx), j = static_cast<int>(gy);
  const double a = gx - i, b = gy - j;
  const Vec2* row0 = &lut_[static_cast<std::size_t>(j) * lut_w_ + i];
  const Vec2* row1 = row0 + lut_w_;
  const Vec2 xn = (1 - b) * ((1 - a) * row0[0] + a * row0[1]) + b * ((1 - a) * row1[0] + a * row1[1]);
  return Vec3(xn.x(), xn.y(), 1.0).normalized();
}

namespace {

/// Lambertian radiance of a hit seen along d.
Vec3 radiance(const Scene& scene, const LightSpec& light, const SurfaceHit& hit, const Vec3& d, bool* is_crack) {
  Vec3 n = hit.n_world;
  if (n.dot(d) > 0) n = -n;  // two-sided planes
  const Appearance a = scene.appearance(hit);
  if (is_crack) *is_crack = a.is_crack;
  // Head light at the camera: irradiance headlight / r^2 (r in m, clamped at 0.1 m).
  const double irr = light.ambient + light.intensity * std::max(0.0, -n.dot(light.direction)) +
                     light.headlight * std::max(0.0, -n.dot(d)) / std::max(hit.t * hit.t, 0.01);
  return a.albedo_rgb * irr;
}

}  // namespace

Vec3 Renderer::shade(const Ray& ray, bool* is_crack) const {
  if (is_crack) *is_crack = false;
  const auto hit = scene_.raycast(ray);
  if (!hit) return kSky;
  return radiance(scene_, light_, *hit, ray.direction, is_crack);
}

RenderedImage Renderer::render(const std::vector<Pose>& poses, std::uint64_t seed) const {
  const auto t_start = std::chrono::steady_clock::now();
  if (poses.empty()) throw std::invalid_argument("Renderer::render: no camera pose");
  const int W = camera_.width, H = camera_.height;
  const int S = std::max(1, rig_.supersampling);
  const bool adaptive = rig_.adaptive_supersampling && S > 1;
  RenderedImage out;
  out.bgr.create(H, W, CV_8UC3);
  out.crack_mask = cv::Mat::zeros(H, W, CV_8UC1);
  out.crack_coverage = cv::Mat::zeros(H, W, CV_8UC1);
  const Pose& T_mid = poses[poses.size() / 2];
  const Mat3 R_mid = T_mid.linear();
  const Vec3 o_mid = T_mid.translation();
  // Motion during the exposure widens the footprint that the feature test must cover.
  const double blur_m = (poses.front().translation() - poses.back().translation()).norm();
  const double blur_rad = Eigen::AngleAxisd(poses.front().linear().transpose() * poses.back().linear()).angle();
  const double px_angle = 1.0 / std::min(camera_.fx, camera_.fy);
  const double sigma = rig_.noise_free ? 0.0 : rig_.exposure_noise_sigma;
  const double gain = light_.exposure;
  const SrgbTable& to_srgb = srgb();
  std::atomic<std::uint64_t> rays{0}, ss_pixels{0}, crack_pixels{0};

  tbb::parallel_for(tbb::blocked_range<int>(0, (H + kRowBlock - 1) / kRowBlock), [&](const tbb::blocked_range<int>& br) {
    std::vector<CentreSample> centres;
    std::uint64_t local_rays = 0, local_ss = 0, local_crack = 0;
    for (int blk = br.begin(); blk < br.end(); ++blk) {
      const int r0 = blk * kRowBlock, r1 = std::min(H, r0 + kRowBlock);
      // Centre rays of rows r0-1 .. r1 (one extra row each side for the silhouette test).
      const int c0 = std::max(0, r0 - 1), c1 = std::min(H - 1, r1);
      const int rows = c1 - c0 + 1;
      centres.assign(static_cast<std::size_t>(rows) * W, CentreSample{});
      for (int y = c0; y <= c1; ++y)
        for (int x = 0; x < W; ++x) {
          CentreSample& c = centres[static_cast<std::size_t>(y - c0) * W + x];
          c.d = R_mid * rayCamera(x, y);
          const auto h = scene_.raycast({o_mid, c.d});
          ++local_rays;
          if (h) {
            c.hit = true;
            c.prim = h->primitive;
            c.face = h->face;
            c.h = *h;
          }
        }
      auto at = [&](int x, int y) -> const CentreSample& { return centres[static_cast<std::size_t>(y - c0) * W + x]; };
      for (int y = r0; y < r1; ++y) {
        auto* row = out.bgr.ptr<cv::Vec3b>(y);
        auto* mrow = out.crack_mask.ptr<std::uint8_t>(y);
        auto* crow = out.crack_coverage.ptr<std::uint8_t>(y);
        for (int x = 0; x < W; ++x) {
          const CentreSample& c = at(x, y);
          bool ss = S > 1;
          if (adaptive) {
            ss = false;
            const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
            for (int k = 0; k < 4 && !ss; ++k) {
              if (nx[k] < 0 || nx[k] >= W || ny[k] < c0 || ny[k] > c1) continue;
              const CentreSample& o = at(nx[k], ny[k]);
              if (o.hit != c.hit || o.prim != c.prim || o.face != c.face) ss = true;
            }
            if (!ss && c.hit) {
              // Footprint radius on the surface: about one pixel, stretched at grazing incidence.
              const double cosi = std::max(0.1, std::abs(c.h.n_world.dot(c.d)));
              const double rho = (c.h.t * px_angle * 1.0 + blur_m + c.h.t * blur_rad) / cosi;
              ss = scene_.featureNear(c.h, rho);
            }
          }
          Vec3 L = Vec3::Zero();
          bool crack = false;
          int crack_hits = 0;
          if (!ss) {
            L = c.hit ? radiance(scene_, light_, c.h, c.d, nullptr) : kSky;
          } else {
            const std::uint64_t hp = hashCombine(seed, (static_cast<std::uint64_t>(y) << 32) | static_cast<std::uint64_t>(x));
            for (int b = 0; b < S; ++b)
              for (int a = 0; a < S; ++a) {
                const int k = b * S + a;
                // Stratified sub-pixel position with a hashed jitter inside each stratum.
                const std::uint64_t hk = hashCombine(hp, static_cast<std::uint64_t>(k));
                const double ju = unitFromHash(hk), jv = unitFromHash(hk + 0x51ULL);
                const double u = x - 0.5 + (a + ju) / S, v = y - 0.5 + (b + jv) / S;
                const Pose& T = poses.size() == 1 ? T_mid : poses[k % poses.size()];
                const Ray ray{T.translation(), T.linear() * rayCamera(u, v)};
                bool cr = false;
                L += shade(ray, &cr);
                crack |= cr;
                crack_hits += cr ? 1 : 0;
              }
            L /= static_cast<double>(S * S);
            local_rays += static_cast<std::uint64_t>(S * S);
            ++local_ss;
          }
          if (crack) {
            mrow[x] = 255;
            crow[x] = static_cast<std::uint8_t>(std::lround(255.0 * crack_hits / (S * S)));
            ++local_crack;
          }
          const std::uint64_t hn = hashCombine(seed ^ 0x6E6F697365ULL, (static_cast<std::uint64_t>(y) << 32) | static_cast<std::uint64_t>(x));
          cv::Vec3b px;
          for (int ch = 0; ch < 3; ++ch) {
            double g = to_srgb(L[ch] * gain);
            if (sigma > 0) g += sigma * gaussFromHash(hashCombine(hn, static_cast<std::uint64_t>(ch)));
            px[2 - ch] = static_cast<std::uint8_t>(std::clamp(std::lround(g * 255.0), 0L, 255L));  // RGB -> BGR
          }
          row[x] = px;
        }
      }
    }
    rays += local_rays;
    ss_pixels += local_ss;
    crack_pixels += local_crack;
  });

  if (rig_.defocus_sigma_px > 0)
    cv::GaussianBlur(out.bgr, out.bgr, cv::Size(0, 0), rig_.defocus_sigma_px, rig_.defocus_sigma_px, cv::BORDER_REFLECT);
  out.stats.rays = rays;
  out.stats.pixels = static_cast<std::uint64_t>(W) * H;
  out.stats.supersampled_pixels = ss_pixels;
  out.stats.crack_pixels = crack_pixels;
  out.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return out;
}

}  // namespace crackscan::sim
