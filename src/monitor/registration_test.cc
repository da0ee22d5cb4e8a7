// Registration: a synthetic member (slab on a ground plane, a step, a block) registered against
// itself moved by a known transform (with sensor noise, different sampling) recovers the
// transform; too few points give quality "poor" without an exception; options are checked.
#include <gtest/gtest.h>

#include "monitor/registration.h"
#include "monitor/test_member.h"

namespace crackscan::monitor {
namespace {

RegistrationOptions fastOptions() {
  RegistrationOptions o;
  o.ransac_iterations = 3000;
  o.fine_voxel_m = 0.01;
  return o;
}

TEST(Registration, RecoversAKnownTransformOfTheSameMember) {
  const std::vector<Vec3> a = memberCloud(0.01, 0.0005, 1, 0.0);
  Pose T_b_a = Pose::Identity();  // B = the member seen from another start pose
  T_b_a.linear() = (Eigen::AngleAxisd(0.5, Vec3::UnitZ()) * Eigen::AngleAxisd(0.06, Vec3::UnitX())).toRotationMatrix();
  T_b_a.translation() = Vec3(0.35, -0.2, 0.05);
  std::vector<Vec3> b;
  for (const Vec3& p : memberCloud(0.01, 0.0005, 2, 0.5)) b.push_back(T_b_a * p);
  Box member{Vec3(-0.4, -0.2, 0.0), Vec3(0.6, 0.2, 0.2)};
  const RegistrationResult r = registerClouds(a, {}, b, member, fastOptions());
  ASSERT_TRUE(r.converged);
  const Pose D = r.T_a_b * T_b_a;  // identity when exact
  double worst = 0;
  for (const Vec3& p : a)
    if (member.contains(p)) worst = std::max(worst, (D * p - p).norm());
  EXPECT_LT(worst, 1e-3) << "coarse " << r.coarse_method;
  EXPECT_LT(r.rms_m, 1.5e-3);
  EXPECT_GT(r.overlap, 0.8);
  EXPECT_EQ(r.quality, "good");
}

TEST(Registration, CrackMarksResolveASymmetricMember) {
  // A slab on two supports: the same geometry turned by 180 deg about the vertical; only the
  // cracks (an asymmetric pattern on the top) tell the poses apart.
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 0.0005);
  auto cloud = [&](double off) {
    std::vector<Vec3> p;
    auto face = [&](const Vec3& o, const Vec3& u, const Vec3& v, double lu, double lv) {
      for (double x = off; x <= lu; x += 0.012)
        for (double y = off; y <= lv; y += 0.012) p.push_back(o + x * u + y * v + Vec3(n(rng), n(rng), n(rng)));
    };
    face(Vec3(-0.8, -0.6, 0), Vec3::UnitX(), Vec3::UnitY(), 1.6, 1.2);            // ground
    face(Vec3(-0.6, -0.15, 0.5), Vec3::UnitX(), Vec3::UnitY(), 1.2, 0.3);         // slab top
    face(Vec3(-0.6, -0.15, 0.42), Vec3::UnitX(), Vec3::UnitZ(), 1.2, 0.08);       // -y side
    face(Vec3(-0.6, 0.15, 0.42), Vec3::UnitX(), Vec3::UnitZ(), 1.2, 0.08);        // +y side
    for (const double x : {-0.5, 0.45}) {                                         // supports
      face(Vec3(x, -0.15, 0), Vec3::UnitY(), Vec3::UnitZ(), 0.3, 0.42);
      face(Vec3(x + 0.05, -0.15, 0), Vec3::UnitY(), Vec3::UnitZ(), 0.3, 0.42);
    }
    face(Vec3(-0.6, -0.15, 0.42), Vec3::UnitY(), Vec3::UnitZ(), 0.3, 0.08);       // ends
    face(Vec3(0.6, -0.15, 0.42), Vec3::UnitY(), Vec3::UnitZ(), 0.3, 0.08);
    return p;
  };
  std::vector<Vec3> marks;
  for (double t = 0; t <= 0.25; t += 0.002) marks.push_back(Vec3(-0.4 + t, -0.1 + 0.3 * t, 0.5));
  for (double t = 0; t <= 0.1; t += 0.002) marks.push_back(Vec3(0.3, -0.1 + t, 0.5));
  const std::vector<Vec3> a = cloud(0.0);
  Pose T_b_a = Pose::Identity();
  T_b_a.linear() = Eigen::AngleAxisd(M_PI - 0.1, Vec3::UnitZ()).toRotationMatrix();
  T_b_a.translation() = Vec3(0.2, 0.1, 0.0);
  std::vector<Vec3> b, marks_b;
  for (const Vec3& p : cloud(0.006)) b.push_back(T_b_a * p);
  for (const Vec3& m : marks) marks_b.push_back(T_b_a * m);
  RegistrationOptions o = fastOptions();
  o.fine_voxel_m = 0.012;
  const RegistrationResult r = registerClouds(a, {}, b, Box{Vec3(-0.4, -0.1, 0.5), Vec3(0.3, 0.0, 0.5)}, o, marks, marks_b);
  const Pose D = r.T_a_b * T_b_a;
  EXPECT_LT(Eigen::AngleAxisd(D.linear()).angle(), 0.01) << r.coarse_method;
  EXPECT_LT(D.translation().norm(), 0.005);
  EXPECT_GT(r.coarse_marks, 0.8);
}

TEST(Registration, IdentityStaysIdentity) {
  const std::vector<Vec3> a = memberCloud(0.015, 0.0, 3, 0.0);
  const RegistrationResult r = registerClouds(a, {}, a, Box{}, fastOptions());
  EXPECT_LT((r.T_a_b.translation()).norm(), 1e-4);
  EXPECT_LT(Eigen::AngleAxisd(r.T_a_b.linear()).angle(), 1e-4);
}

TEST(Registration, TooFewPointsIsPoorNotAnError) {
  const std::vector<Vec3> a{Vec3(0, 0, 0), Vec3(1, 0, 0)};
  const RegistrationResult r = registerClouds(a, {}, a, Box{}, fastOptions());
  EXPECT_EQ(r.quality, "poor");
  ASSERT_FALSE(r.notes.empty());
  EXPECT_NE(r.notes[0].find("too few points"), std::string::npos);
}

TEST(Registration, BadOptionsNameTheField) {
  RegistrationOptions o;
  o.fine_voxel_m = 0;
  try {
    o.check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fine_voxel_m"), std::string::npos);
  }
  const std::vector<Vec3> a(100, Vec3::Zero());
  EXPECT_THROW(registerClouds(a, std::vector<Vec3>(3), a, Box{}, RegistrationOptions{}), std::invalid_argument);
}

TEST(Registration, VoxelThinKeepsOneCentroidPerCell) {
  const std::vector<Vec3> p{Vec3(0.001, 0, 0), Vec3(0.003, 0, 0), Vec3(0.05, 0, 0)};
  const auto t = voxelThin(p, 0.01);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_NEAR(t[0].x(), 0.002, 1e-12);
}

}  // namespace
}  // namespace crackscan::monitor
