#include "core/pose_json.h"

#include <gtest/gtest.h>

namespace crackscan {
namespace {

TEST(PoseJson, LayoutIsTranslationAndXyzwQuaternion) {
  const Pose T = makePose(Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ())), Vec3(1, -2, 3));
  const nlohmann::json j = poseToJson(T);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j["t"], nlohmann::json({1.0, -2.0, 3.0}));
  ASSERT_EQ(j["q_xyzw"].size(), 4u);
  EXPECT_NEAR(j["q_xyzw"][2].get<double>(), std::sqrt(0.5), 1e-15);  // z
  EXPECT_NEAR(j["q_xyzw"][3].get<double>(), std::sqrt(0.5), 1e-15);  // w last
}

TEST(PoseJson, RoundTripsThroughText) {
  const Pose T = makePose(Quat(Eigen::AngleAxisd(0.7, Vec3(1, 2, -0.5).normalized())), Vec3(0.125, 4.5, -7.25));
  const Pose R = poseFromJson(nlohmann::json::parse(poseToJson(T).dump()), "test");
  EXPECT_TRUE(R.translation().isApprox(T.translation(), 1e-15));
  EXPECT_TRUE(R.linear().isApprox(T.linear(), 1e-14));
}

TEST(PoseJson, NormalisesTheQuaternion) {
  const nlohmann::json j = {{"t", {0, 0, 0}}, {"q_xyzw", {0, 0, 0, 2}}};
  EXPECT_TRUE(poseFromJson(j, "test").linear().isApprox(Mat3::Identity(), 1e-15));
}

TEST(PoseJson, ErrorsNameTheCaller) {
  auto message = [](const nlohmann::json& j) {
    try {
      poseFromJson(j, "views[2].T_world_camera");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no throw");
  };
  EXPECT_EQ(message({{"t", {0, 0, 0}}}), "views[2].T_world_camera: pose has no 'q_xyzw'");
  EXPECT_EQ(message({{"t", {0, 0}}, {"q_xyzw", {0, 0, 0, 1}}}),
            "views[2].T_world_camera: 't' must be an array of 3 numbers");
  EXPECT_EQ(message({{"t", {0, 0, "a"}}, {"q_xyzw", {0, 0, 0, 1}}}), "views[2].T_world_camera: 't'[2] is not a number");
  EXPECT_EQ(message({{"t", {0, 0, 0}}, {"q_xyzw", {0, 0, 0, 0}}}), "views[2].T_world_camera: 'q_xyzw' is a zero quaternion");
  EXPECT_EQ(message(nlohmann::json::array()), "views[2].T_world_camera: pose must be an object with 't' and 'q_xyzw'");
}

}  // namespace
}  // namespace crackscan
