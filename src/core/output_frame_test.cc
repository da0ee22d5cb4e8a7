#include "core/output_frame.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/pose_json.h"

namespace crackscan {
namespace {

std::string errorOf(const std::string& yaml) {
  try {
    parseOutputFrame(yaml, "frame.yaml");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "no throw";
}

TEST(OutputFrame, MatrixFormMapsWorldPoints) {
  // A frame rotated 90 deg about z and shifted: p_user = Rz(90) p_world + (10, 20, 0.5).
  const OutputFrame f = parseOutputFrame(
      "name: pier_P3\nunits: mm\nT_user_world:\n"
      "  - [0, -1, 0, 10]\n  - [1, 0, 0, 20]\n  - [0, 0, 1, 0.5]\n  - [0, 0, 0, 1]\n",
      "frame.yaml");
  EXPECT_EQ(f.name, "pier_P3");
  EXPECT_EQ(f.source, "frame.yaml");
  EXPECT_DOUBLE_EQ(f.unitsPerMetre(), 1000.0);
  EXPECT_FALSE(f.isWorld());
  const Vec3 p = f.fromWorld(Vec3(1, 2, 3));  // R p = (-2, 1, 3); + t = (8, 21, 3.5) m
  EXPECT_NEAR(p.x(), 8000.0, 1e-9);
  EXPECT_NEAR(p.y(), 21000.0, 1e-9);
  EXPECT_NEAR(p.z(), 3500.0, 1e-9);
}

TEST(OutputFrame, TranslationAndQuaternionFormEqualsTheMatrixForm) {
  const double s = std::sqrt(0.5);
  const OutputFrame q = parseOutputFrame("name: a\ntranslation: [10, 20, 0.5]\nquaternion_xyzw: [0, 0, " +
                                             std::to_string(s) + ", " + std::to_string(s) + "]\n",
                                         "q.yaml");
  const OutputFrame m =
      parseOutputFrame("name: a\nT_user_world: [0, -1, 0, 10, 1, 0, 0, 20, 0, 0, 1, 0.5, 0, 0, 0, 1]\n", "m.yaml");
  EXPECT_EQ(q.units, "m");
  EXPECT_LT((q.T_out_world.matrix() - m.T_out_world.matrix()).norm(), 1e-6);
}

TEST(OutputFrame, RoundedMatrixIsProjectedOntoARotation) {
  // cos/sin of 30 deg typed with 6 decimals.
  const OutputFrame f = parseOutputFrame(
      "name: a\nT_user_world: [0.866025, -0.5, 0, 0, 0.5, 0.866025, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n", "f.yaml");
  const Mat3 R = f.T_out_world.linear();
  EXPECT_LT((R * R.transpose() - Mat3::Identity()).norm(), 1e-12);
  EXPECT_NEAR(R(0, 0), std::cos(M_PI / 6), 1e-6);
}

TEST(OutputFrame, BadFilesGiveErrorsNamingTheField) {
  EXPECT_EQ(errorOf("name: a\nT_user_world: [2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n"),
            "frame.yaml: field 'T_user_world': the rotation is not orthonormal (|R R^T - I| = 3.000000)");
  EXPECT_EQ(errorOf("name: a\nT_user_world: [-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n"),
            "frame.yaml: field 'T_user_world': the rotation is a reflection (det = -1), not a rotation");
  EXPECT_EQ(errorOf("name: a\nT_user_world: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]\n"),
            "frame.yaml: field 'T_user_world' needs 16 numbers (4x4 row-major), got 12");
  EXPECT_EQ(errorOf("name: a\nT_user_world: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 0, 0, 1]\n"),
            "frame.yaml: field 'T_user_world': the last row must be 0 0 0 1");
  EXPECT_EQ(errorOf("name: a\ntranslation: [0, 0, 0]\nquaternion_xyzw: [0, 0, 0.5, 0.5]\n"),
            "frame.yaml: field 'quaternion_xyzw' has norm 0.707107, expected 1");
  EXPECT_EQ(errorOf("name: a\ntranslation: [0, 0, 0]\n"), "frame.yaml: 'translation' and 'quaternion_xyzw' go together");
  EXPECT_EQ(errorOf("T_user_world: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n"),
            "frame.yaml: missing field 'name'");
  EXPECT_EQ(errorOf("name: a\nunits: cm\ntranslation: [0, 0, 0]\nquaternion_xyzw: [0, 0, 0, 1]\n"),
            "frame.yaml: output frame 'a': 'units' is 'cm', expected m or mm");
  EXPECT_EQ(errorOf("name: a\ntranslaton: [0, 0, 0]\n"),
            "frame.yaml: unknown field 'translaton' (expected name, units, T_user_world, translation, quaternion_xyzw)");
  EXPECT_EQ(errorOf("name: world\ntranslation: [1, 0, 0]\nquaternion_xyzw: [0, 0, 0, 1]\n"),
            "frame.yaml: output frame: 'world' is the run's own frame; give the user frame another name");
  EXPECT_EQ(errorOf("name: a\nT_user_world: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n"
                    "translation: [0, 0, 0]\nquaternion_xyzw: [0, 0, 0, 1]\n"),
            "frame.yaml: give either 'T_user_world' (4x4) or 'translation' + 'quaternion_xyzw'");
  EXPECT_THROW(loadOutputFrame("/nonexistent/frame.yaml"), std::runtime_error);
}

TEST(OutputFrame, StatementGivesTheTransformsToTheFirstCamera) {
  RunFrames run;
  run.exports = parseOutputFrame("name: site\ntranslation: [100, 200, 0]\nquaternion_xyzw: [0, 0, 0, 1]\n", "s.yaml");
  const Pose T_world_cam = makePose(Quat(Eigen::AngleAxisd(0.3, Vec3::UnitY())), Vec3(1, 2, 0.5));
  run.T_firstcamera_world = T_world_cam.inverse();
  const nlohmann::json e = frameStatementJson(run, true);
  EXPECT_EQ(e["name"], "site");
  EXPECT_EQ(e["units"], "m");
  EXPECT_EQ(e["T_frame_world"]["t"], nlohmann::json({100.0, 200.0, 0.0}));
  EXPECT_EQ(e["T_frame_world"]["matrix"][0][3], 100.0);
  // A point in the export frame goes to the camera with T_firstcamera_frame: the camera centre
  // (world (1, 2, 0.5), exported (101, 202, 0.5)) lands at the camera origin.
  const Pose T_fc_frame = poseFromJson(e["T_firstcamera_frame"], "test");
  EXPECT_LT((T_fc_frame * Vec3(101, 202, 0.5)).norm(), 1e-9);
  EXPECT_FALSE(e.contains("exports"));
  // Files in world say so and name the export frame.
  const nlohmann::json w = frameStatementJson(run, false);
  EXPECT_EQ(w["name"], "world");
  EXPECT_EQ(w["definition"], kWorldFrameDefinition);
  EXPECT_LT((poseFromJson(w["T_firstcamera_frame"], "test") * Vec3(1, 2, 0.5)).norm(), 1e-9);
  EXPECT_EQ(w["exports"]["name"], "site");
  EXPECT_EQ(w["exports"]["source"], "s.yaml");
  // Without keyframes the first camera is null.
  EXPECT_TRUE(frameStatementJson(RunFrames{}, true)["T_firstcamera_world"].is_null());
}

TEST(OutputFrame, FirstCameraFromKeyframesJson) {
  const auto dir = std::filesystem::temp_directory_path() / ("crackscan_frame_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const Pose T_world_cam = makePose(Quat(Eigen::AngleAxisd(-0.4, Vec3::UnitX())), Vec3(0.5, -1, 2));
  const nlohmann::json kf = {{"keyframes",
                              {{{"index", 3}, {"T_world_camera", poseToJson(T_world_cam)}},
                               {{"index", 9}, {"T_world_camera", poseToJson(Pose::Identity())}}}}};
  std::ofstream((dir / "k.json").string()) << kf.dump();
  std::ofstream((dir / "empty.json").string()) << R"({"keyframes": []})";
  std::ofstream((dir / "bad.json").string()) << R"({"keyframes": [{"index": 0}]})";
  const auto T = firstCameraFromKeyframesJson((dir / "k.json").string());
  ASSERT_TRUE(T);
  EXPECT_LT(((*T * T_world_cam).matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-12);
  EXPECT_FALSE(firstCameraFromKeyframesJson((dir / "empty.json").string()));
  EXPECT_THROW(firstCameraFromKeyframesJson((dir / "bad.json").string()), std::runtime_error);
  std::filesystem::remove_all(dir);
}

TEST(OutputFrame, LocalCsWktNamesFrameAndUnit) {
  OutputFrame f;
  f.name = "pier_P3";
  f.units = "mm";
  EXPECT_EQ(localCsWkt(f), "LOCAL_CS[\"crackscan pier_P3\",LOCAL_DATUM[\"crackscan pier_P3\",10000],"
                           "UNIT[\"millimetre\",0.001,AUTHORITY[\"EPSG\",\"1025\"]],AXIS[\"X\",OTHER],"
                           "AXIS[\"Y\",OTHER],AXIS[\"Z\",OTHER]]");
}

}  // namespace
}  // namespace crackscan
