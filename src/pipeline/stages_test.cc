#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"
#include "io/point_cloud.h"
#include "pipeline/pipeline.h"
#include "pipeline/stages.h"

namespace crackscan::pipeline {
namespace {
namespace fs = std::filesystem;

fs::path tempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("crackscan_pipeline_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void touch(const fs::path& p) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << "x";
}

TEST(Stages, NamesRoundTripAndUnknownIsListed) {
  for (Stage s : allStages()) EXPECT_EQ(stageFromString(toString(s)), s);
  EXPECT_EQ(stageDir(Stage::kOdometry), "01-odometry");
  EXPECT_EQ(stageDir(Stage::kReport), "08-report");
  try {
    stageFromString("fusoin");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fusoin"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("measurement"), std::string::npos);
  }
}

TEST(Stages, RequiredInputsComeFromEarlierStages) {
  for (Stage s : allStages())
    for (const auto& f : requiredInputs(s)) {
      bool earlier = false;
      for (Stage w : allStages())
        if (w < s && f.rfind(stageDir(w) + "/", 0) == 0) earlier = true;
      EXPECT_TRUE(earlier) << toString(s) << " needs " << f;
    }
  EXPECT_TRUE(requiredInputs(Stage::kOdometry).empty());
}

TEST(Stages, ResumeNamesTheMissingFileAndItsStage) {
  const fs::path d = tempDir("resume");
  EXPECT_NO_THROW(validateResume(d.string(), Stage::kOdometry));
  try {
    validateResume(d.string(), Stage::kFusion);
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("01-odometry/trajectory_imu.tum"), std::string::npos) << m;
    EXPECT_NE(m.find("'odometry'"), std::string::npos) << m;
  }
  for (const auto& f : requiredInputs(Stage::kFusion))
    if (f != StageFiles::kMasks) touch(d / f);
  try {
    validateResume(d.string(), Stage::kFusion);
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("05-refinement/masks"), std::string::npos) << m;
    EXPECT_NE(m.find("--from refinement"), std::string::npos) << m;
  }
  fs::create_directories(d / StageFiles::kMasks);
  EXPECT_NO_THROW(validateResume(d.string(), Stage::kFusion));
  fs::remove_all(d);
}

TEST(Stages, ManifestRoundTripAndClear) {
  const fs::path d = tempDir("manifest");
  Manifest m;
  m.inputs = {{"recording", "r.bag"}};
  m.set({Stage::kCleaning, "done", 2.5, {"02-cleaning/cloud_clean.ply"}, {{"points", 10}}});
  m.set({Stage::kOdometry, "handed-in", 1.0, {}, {}});
  m.set({Stage::kFusion, "done", 3.0, {}, {}});
  m.save(d.string());
  Manifest b = Manifest::load(d.string());
  ASSERT_EQ(b.records.size(), 3u);
  EXPECT_EQ(b.records[0].stage, Stage::kOdometry);  // kept in stage order
  EXPECT_EQ(b.records[0].status, "handed-in");
  ASSERT_NE(b.find(Stage::kCleaning), nullptr);
  EXPECT_DOUBLE_EQ(b.find(Stage::kCleaning)->seconds, 2.5);
  EXPECT_EQ(b.find(Stage::kCleaning)->summary["points"], 10);
  EXPECT_EQ(b.inputs["recording"], "r.bag");
  b.clearFrom(Stage::kCleaning);
  EXPECT_EQ(b.records.size(), 1u);
  EXPECT_EQ(b.find(Stage::kFusion), nullptr);
  // A broken manifest is an error naming it.
  std::ofstream(d / "manifest.json") << "{not json";
  EXPECT_THROW(Manifest::load(d.string()), std::runtime_error);
  fs::remove_all(d);
}

TEST(Pipeline, VoxelThinAveragesPointsAndFieldsButKeepsARealTime) {
  io::PointCloud c;
  c.xyz = {{0.0001f, 0.0001f, 0}, {0.0009f, 0.0009f, 0}, {0.0105f, 0, 0}};
  c.setField("intensity", {10, 20, 40});
  c.setField("time", {3.0, 117.0, 50.0}, io::ScalarType::kFloat64);  // seen at a loop's start and end
  const io::PointCloud t = voxelThin(c, 0.001);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_NEAR(t.xyz[0].x(), 0.0005, 1e-6);
  EXPECT_DOUBLE_EQ(t.field("intensity")[0], 15);
  EXPECT_DOUBLE_EQ(t.field("intensity")[1], 40);
  // The time stays a real observation (the first), not the mean of 60 s, when the sensor was elsewhere.
  EXPECT_DOUBLE_EQ(t.field("time")[0], 3.0);
  EXPECT_DOUBLE_EQ(t.field("time")[1], 50.0);
  EXPECT_EQ(voxelThin(io::PointCloud{}, 0.01).size(), 0u);
  EXPECT_THROW(voxelThin(c, 0), std::invalid_argument);
}

TEST(Pipeline, BadInputsAreNamed) {
  RunInputs in;
  in.out_dir = tempDir("bad").string();
  in.calibration = "/nonexistent/calib.yaml";
  in.recording = "/nonexistent/rec.bag";
  try {
    runPipeline(in, PipelineOptions{});
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/calib.yaml"), std::string::npos) << e.what();
  }
  fs::remove_all(in.out_dir);
}

}  // namespace
}  // namespace crackscan::pipeline
