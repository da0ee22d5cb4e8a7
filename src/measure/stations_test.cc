#include "measure/stations.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>

#include "core/srgb.h"
#include "measure/geometry.h"
#include "measure/skeleton.h"

namespace crackscan::measure {
namespace {

constexpr double kPi = 3.14159265358979323846;

double srgbEncode(double x) { return linearToSrgb(std::clamp(x, 0.0, 1.0)); }

/// A camera looking at a plane with one straight crack of known width along the plane's u axis.
struct SyntheticScene {
  CameraModel camera;
  Pose T_world_camera = Pose::Identity();
  Vec3 p0 = Vec3(0, 0, 0);        // plane point, crack centre line passes here
  Vec3 n = Vec3::UnitZ();          // plane normal
  Vec3 u = Vec3::UnitX();          // crack direction
  double width_m = 1e-3;
  double rho = 0.2;                // crack interior reflectance (linear)
  double background = 0.6;
  std::vector<Eigen::Vector3f> cloud, normals;
  cv::Mat image, mask;

  explicit SyntheticScene(double width_mm, double tilt_deg = 20.0, double range_m = 0.4, double crack_deg = 0.0) {
    width_m = width_mm * 1e-3;
    u = Vec3(std::cos(crack_deg * kPi / 180), std::sin(crack_deg * kPi / 180), 0);
    camera.width = 640;
    camera.height = 480;
    camera.fx = camera.fy = 1500;
    camera.cx = 319.5;
    camera.cy = 239.5;
    camera.dist = {-0.08, 0.02, 0.0005, -0.0003, 0};
    // Camera above the plane z = 0, looking down, tilted about the crack direction (x axis).
    const double t = tilt_deg * kPi / 180.0;
    const Mat3 R_down = (Mat3() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished();  // camera z -> world -z
    const Mat3 R = Eigen::AngleAxisd(t, Vec3::UnitX()).toRotationMatrix() * R_down;
    const Vec3 centre = -range_m * (R * Vec3::UnitZ());  // the optical axis hits the origin
    T_world_camera = makePose(R, centre);
    render();
    for (double x = -0.06; x <= 0.06; x += 0.002)
      for (double y = -0.06; y <= 0.06; y += 0.002) {
        cloud.emplace_back(static_cast<float>(x), static_cast<float>(y), 0.f);
        normals.emplace_back(0.f, 0.f, 1.f);
      }
  }

  /// Signed distance across the crack of the plane point seen at a pixel; NaN when missed.
  double across(const Vec2& px) const {
    Plane pl;
    pl.n = n;
    pl.d = -n.dot(p0);
    const auto X = pixelToPlane(camera, T_world_camera, px, pl);
    if (!X) return NAN;
    return (*X - p0).dot(n.cross(u));
  }

  void render() {
    image = cv::Mat(camera.height, camera.width, CV_8UC3);
    mask = cv::Mat::zeros(camera.height, camera.width, CV_8UC1);
    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0, 0.004);
    for (int y = 0; y < camera.height; ++y)
      for (int x = 0; x < camera.width; ++x) {
        const double a = across(Vec2(x, y));
        double cover = 0;
        if (std::isfinite(a) && std::abs(a) < width_m / 2 + 2e-3) {
          int hit = 0;
          for (int sy = 0; sy < 6; ++sy)
            for (int sx = 0; sx < 6; ++sx) {
              const double b = across(Vec2(x - 0.5 + (sx + 0.5) / 6, y - 0.5 + (sy + 0.5) / 6));
              hit += std::abs(b) < width_m / 2;
            }
          cover = hit / 36.0;
        }
        if (cover > 0) mask.at<std::uint8_t>(y, x) = 255;
        const double lin = background * (1 - (1 - rho) * cover) + noise(rng);
        const auto g = static_cast<std::uint8_t>(std::lround(255 * srgbEncode(lin)));
        image.at<cv::Vec3b>(y, x) = cv::Vec3b(g, g, g);
      }
  }

  MeasureView view() const {
    MeasureView v;
    v.T_world_camera = T_world_camera;
    v.camera = camera;
    v.image = image;
    v.mask = mask;
    v.name = "synthetic";
    return v;
  }
};

double medianOf(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

TEST(Stations, RenderedStraightCrackWidthOnATiltedPlane) {
  for (double w_mm : {0.3, 1.0, 2.0}) {
    SCOPED_TRACE("width " + std::to_string(w_mm) + " mm");
    SyntheticScene sc(w_mm);
    const PointGrid grid(sc.cloud, 0.01);
    StationOptions o;
    o.profile.crack_reflectance = sc.rho;
    const ViewMeasurement m = measureView(sc.view(), 0, sc.cloud, grid, o, &sc.normals);
    std::vector<double> prof, mask, foot, pos;
    for (const auto& s : m.samples) {
      if (!s.good()) continue;
      prof.push_back(s.width_profile_mm);
      mask.push_back(s.width_mask_mm);
      foot.push_back(s.footprint_mm_per_px);
      pos.push_back(std::abs(s.p_world.dot(sc.n.cross(sc.u))) * 1e3);  // from the true centre line [mm]
      EXPECT_NEAR(s.p_world.z(), 0.0, 1e-6);
      EXPECT_GT(s.n_world.z(), 0.99);
    }
    ASSERT_GT(prof.size(), 50u);
    const double fp = medianOf(foot);
    EXPECT_GT(fp, 0.2);
    EXPECT_LT(fp, 0.35);
    EXPECT_NEAR(medianOf(prof), w_mm, 0.05);
    // Mask edges: every touched pixel counts, so the mask is up to one pixel wider.
    EXPECT_NEAR(medianOf(mask), w_mm + 0.5 * fp, 1.0 * fp);
    EXPECT_LT(medianOf(pos), 0.1);
  }
}

TEST(Stations, FarSideOfTheMemberNeverGivesTheDepth) {
  // A sparse front face (6 mm spacing) over the dense far face of a 60 mm thick member, whose
  // outward normals point away from the camera: through the gaps of the front face, a plain
  // depth buffer sees the far face and places samples 60 mm behind the crack.
  SyntheticScene sc(1.0);
  std::vector<Eigen::Vector3f> cloud, normals;
  for (double x = -0.06; x <= 0.06; x += 0.006)
    for (double y = -0.06; y <= 0.06; y += 0.006) {
      cloud.emplace_back(static_cast<float>(x), static_cast<float>(y), 0.f);
      normals.emplace_back(0.f, 0.f, 1.f);
    }
  for (double x = -0.06; x <= 0.06; x += 0.001)
    for (double y = -0.06; y <= 0.06; y += 0.001) {
      cloud.emplace_back(static_cast<float>(x), static_cast<float>(y), -0.06f);
      normals.emplace_back(0.f, 0.f, -1.f);
    }
  const PointGrid grid(cloud, 0.01);
  auto placed = [&](bool outward, int splat, std::size_t* behind) {
    StationOptions o;
    o.normals_outward = outward;
    o.zbuffer_splat = splat;
    const ViewMeasurement m = measureView(sc.view(), 0, cloud, grid, o, &normals);
    std::size_t good = 0;
    *behind = 0;
    for (const auto& s : m.samples) {
      if (!s.good()) continue;
      ++good;
      if (s.p_world.z() < -0.03) ++*behind;
    }
    return std::make_pair(good, m.back_facing_points);
  };
  std::size_t behind = 0;
  const auto [good, culled] = placed(true, 1, &behind);
  EXPECT_GT(good, 20u);
  EXPECT_EQ(behind, 0u);
  EXPECT_GT(culled, 10000u);
  // Without the outward normals and the splat, the far face does leak through.
  std::size_t behind_plain = 0;
  placed(false, 0, &behind_plain);
  EXPECT_GT(behind_plain, 0u);
}

TEST(Stations, ObliqueViewOfADiagonalCrackMeasuresAcrossThe3DCrack) {
  // 50 deg tilt, crack at 45 deg to the tilt axis: the image normal is not the image of the 3D
  // normal; the width is taken across the 3D crack direction.
  SyntheticScene sc(1.0, 50.0, 0.35, 45.0);
  const PointGrid grid(sc.cloud, 0.01);
  StationOptions o;
  o.profile.crack_reflectance = sc.rho;
  const ViewMeasurement m = measureView(sc.view(), 0, sc.cloud, grid, o, &sc.normals);
  std::vector<double> prof;
  for (const auto& s : m.samples)
    if (s.good()) prof.push_back(s.width_profile_mm);
  ASSERT_GT(prof.size(), 30u);
  EXPECT_NEAR(medianOf(prof), 1.0, 0.06);
}

TEST(Stations, DirectionFromTheStructureTensor) {
  cv::Mat img = cv::Mat::zeros(61, 61, CV_32FC1);
  // A line at 30 deg through the centre.
  const double a = 30 * kPi / 180;
  const Vec2 d(std::cos(a), std::sin(a));
  for (int y = 0; y < 61; ++y)
    for (int x = 0; x < 61; ++x) {
      const Vec2 p(x - 30, y - 30);
      if (std::abs(p.x() * d.y() - p.y() * d.x()) < 2) img.at<float>(y, x) = 1;
    }
  double coh = 0;
  const Vec2 n = crackNormalAt(img, Vec2(30, 30), 3.0, 9, &coh);
  EXPECT_NEAR(std::abs(n.dot(d)), 0.0, 0.03);  // normal is perpendicular to the line
  EXPECT_GT(coh, 0.8);
}

TEST(Geometry, PlaneFitRecoversANoisyPlane) {
  std::mt19937 rng(1);
  std::normal_distribution<double> g(0, 0.0005);
  const Vec3 n = Vec3(0.2, -0.3, 1).normalized();
  const Vec3 p0(0.1, 0.2, 0.5);
  const Vec3 e1 = n.unitOrthogonal(), e2 = n.cross(e1);
  std::vector<Vec3> pts;
  for (int i = -10; i <= 10; ++i)
    for (int j = -10; j <= 10; ++j) pts.push_back(p0 + 0.001 * i * e1 + 0.001 * j * e2 + g(rng) * n);
  const auto pl = fitPlane(pts);
  ASSERT_TRUE(pl);
  EXPECT_GT(std::abs(pl->n.dot(n)), std::cos(1.0 * kPi / 180));
  EXPECT_NEAR(std::abs(pl->signedDistance(p0)), 0.0, 2e-4);
  EXPECT_NEAR(pl->rms_m, 0.0005, 0.0002);
  EXPECT_FALSE(fitPlane({p0, p0 + e1, p0 + 2 * e1}));  // collinear
  EXPECT_FALSE(fitPlane({p0, p0 + e1}));
}

TEST(Geometry, RayPlaneIntersection) {
  Plane pl;
  pl.n = Vec3::UnitZ();
  pl.d = -1.0;  // z = 1
  const auto x = intersectRayPlane(Vec3(0, 0, 0), Vec3(1, 0, 1), pl);
  ASSERT_TRUE(x);
  EXPECT_NEAR((*x - Vec3(1, 0, 1)).norm(), 0.0, 1e-12);
  EXPECT_FALSE(intersectRayPlane(Vec3(0, 0, 0), Vec3(1, 0, 0), pl));   // parallel
  EXPECT_FALSE(intersectRayPlane(Vec3(0, 0, 0), Vec3(0, 0, -1), pl));  // behind
  // Through the camera model with distortion: project a point, map the pixel back.
  CameraModel cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = cam.fy = 800;
  cam.cx = 320;
  cam.cy = 240;
  cam.dist = {-0.2, 0.05, 0.001, -0.001, 0};
  const Pose T = makePose(Mat3(Eigen::AngleAxisd(0.3, Vec3(1, 1, 0).normalized())), Vec3(0.1, -0.2, -0.5));
  const Vec3 X(0.15, 0.05, 1.0);
  const auto px = cam.project(T.inverse() * X);
  ASSERT_TRUE(px);
  const auto Y = pixelToPlane(cam, T, *px, pl);
  ASSERT_TRUE(Y);
  EXPECT_NEAR((*Y - X).norm(), 0.0, 1e-7);
}

TEST(Skeleton, StationsEveryTenMillimetresAlongACurvedCrack) {
  // Quarter circle of radius 0.2 m: 314.16 mm long.
  std::vector<Vec3> arc;
  for (int i = 0; i <= 2000; ++i) {
    const double a = 0.5 * kPi * i / 2000;
    arc.emplace_back(0.2 * std::cos(a), 0.2 * std::sin(a), 0.0);
  }
  const auto st = stationsAlongPolyline(arc, 0.010);
  ASSERT_EQ(st.size(), 32u);  // s = 0, 10, ..., 310 mm
  for (std::size_t k = 1; k < st.size(); ++k) {
    EXPECT_NEAR(st[k].s_m - st[k - 1].s_m, 0.010, 1e-12);
    EXPECT_NEAR((st[k].p - st[k - 1].p).norm(), 0.010, 1e-5);  // chord of a 10 mm arc
    EXPECT_NEAR(st[k].p.norm(), 0.2, 1e-6);
  }
  EXPECT_TRUE(stationsAlongPolyline({Vec3::Zero()}, 0.01).empty());
}

TEST(Skeleton, ThinsAndTracesACurvedBand) {
  cv::Mat m = cv::Mat::zeros(200, 200, CV_8UC1);
  cv::ellipse(m, cv::Point(100, 100), cv::Size(80, 80), 0, 0, 180, cv::Scalar(255), 5);
  const cv::Mat sk = skeletonize(m);
  const auto pieces = traceSkeleton(sk, 5);
  ASSERT_GE(pieces.size(), 1u);
  std::size_t longest = 0;
  for (const auto& p : pieces) longest = std::max(longest, p.pixels.size());
  // Half circle of radius 80: ~251 px of arc, about 200 8-connected pixels.
  EXPECT_GT(longest, 150u);
  for (const auto& p : pieces)
    for (const auto& q : p.pixels) EXPECT_GT(m.at<std::uint8_t>(q), 0);
  EXPECT_TRUE(skeletonize(cv::Mat()).empty());
  EXPECT_TRUE(traceSkeleton(cv::Mat::zeros(10, 10, CV_8UC1)).empty());
}

TEST(Stations, WeightedMedianAndMad) {
  EXPECT_DOUBLE_EQ(weightedMedian({3, 1, 2, 100}, {1, 1, 1, 0.1}), 2.0);
  EXPECT_DOUBLE_EQ(weightedMedian({1, 2}, {1, 1}), 1.5);
  EXPECT_DOUBLE_EQ(weightedMedian({1, 2, 10}, {1, 1, 5}), 10.0);  // heavy weight wins
  EXPECT_TRUE(std::isnan(weightedMedian({}, {})));
  EXPECT_NEAR(weightedMad({1, 2, 3}, {1, 1, 1}, 2.0), 1.4826, 1e-9);
}

TEST(Stations, DegenerateViews) {
  SyntheticScene sc(1.0);
  StationOptions o;
  // Empty mask: nothing measured.
  MeasureView v = sc.view();
  v.mask = cv::Mat(v.mask.size(), CV_8UC1, cv::Scalar(0));  // a new buffer (not the scene's)
  const PointGrid grid(sc.cloud, 0.01);
  EXPECT_TRUE(measureView(v, 0, sc.cloud, grid, o).samples.empty());
  // No cloud: every sample is flagged, none guessed.
  const std::vector<Eigen::Vector3f> none;
  const PointGrid empty_grid(none, 0.01);
  const ViewMeasurement m = measureView(sc.view(), 0, none, empty_grid, o);
  ASSERT_FALSE(m.samples.empty());
  for (const auto& s : m.samples) EXPECT_EQ(s.status, "no-cloud");
  // Cloud only beside the crack (4 cm away, beyond the plane radius): no plane near the samples.
  std::vector<Eigen::Vector3f> far;
  for (const auto& p : sc.cloud)
    if (p.y() > 0.04f) far.push_back(p);
  const PointGrid far_grid(far, 0.01);
  for (const auto& s : measureView(sc.view(), 0, far, far_grid, o).samples) EXPECT_FALSE(s.good());
  // Wrong mask size names the view.
  v = sc.view();
  v.mask = cv::Mat(10, 10, CV_8UC1, cv::Scalar(0));
  try {
    measureView(v, 0, sc.cloud, grid, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("synthetic"), std::string::npos);
  }
  o.spacing_mm = 0;
  EXPECT_THROW(o.check(), std::invalid_argument);
}

TEST(Stations, CoarseViewsAreFlagged) {
  SyntheticScene sc(1.0);
  StationOptions o;
  o.max_footprint_mm_per_px = 0.1;  // finer than this view's 0.27 mm/px
  const PointGrid grid(sc.cloud, 0.01);
  const ViewMeasurement m = measureView(sc.view(), 0, sc.cloud, grid, o, &sc.normals);
  ASSERT_FALSE(m.samples.empty());
  std::size_t coarse = 0;
  for (const auto& s : m.samples) coarse += s.status == "coarse";
  EXPECT_GT(coarse, m.samples.size() / 2);
}

}  // namespace
}  // namespace crackscan::measure
