#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "core/atomic_file.h"
#include "io/point_cloud.h"
#include "pipeline/options.h"
#include "pipeline/pipeline.h"
#include "pipeline/stage_table.h"
#include "pipeline/stages.h"
#include "pipeline/stages/keyframes.h"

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

Stage named(const char* s) { return stageFromString(s); }

TEST(Stages, NamesRoundTripAndUnknownIsListed) {
  for (Stage s : allStages()) EXPECT_EQ(stageFromString(toString(s)), s);
  EXPECT_EQ(stageDir(named("odometry")), "01-odometry");
  EXPECT_EQ(stageDir(named("report")), "08-report");
  try {
    stageFromString("fusoin");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fusoin"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("measurement"), std::string::npos);
  }
}

TEST(StageTable, OrderFoldersAndFilesAreToday) {
  // The run order and the folder names of existing runs (--from on an old --out must keep working).
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"odometry", "01-odometry"}, {"cleaning", "02-cleaning"},     {"keyframes", "03-keyframes"},
      {"segmentation", "04-segmentation"}, {"refinement", "05-refinement"}, {"fusion", "06-fusion"},
      {"measurement", "07-measurement"},   {"report", "08-report"}};
  const auto& t = stageTable();
  ASSERT_EQ(t.size(), expected.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_EQ(t[i].name, expected[i].first);
    EXPECT_EQ(t[i].folder, expected[i].second);
    EXPECT_NE(t[i].run, nullptr) << t[i].name;
  }
  EXPECT_EQ(StageFiles::kTrajectory, "01-odometry/trajectory_imu.tum");
  EXPECT_EQ(StageFiles::kKeyframeImages, "03-keyframes/images");
  EXPECT_EQ(StageFiles::kMasks, "05-refinement/masks");
  EXPECT_EQ(StageFiles::kMeasurement, "07-measurement/measurement.json");
  EXPECT_EQ(stageFile("fusion/fused.ply"), "06-fusion/fused.ply");
  EXPECT_THROW(stageFile("fusion/nothing.ply"), std::invalid_argument);
  EXPECT_THROW(stageFile("fusoin/fused.ply"), std::invalid_argument);
  EXPECT_THROW(stageFile("fused.ply"), std::invalid_argument);
  // The --print-config sections, in the table's order.
  EXPECT_EQ(optionSections(), (std::vector<std::string>{"odometry", "cleaning", "keyframes", "segmentation", "refinement",
                                                        "fusion", "measurement", "inventory", "crackmap", "report"}));
}

TEST(StageTable, PrintConfigListsTheTablesSectionsInOrder) {
  const std::string yaml = toYaml(PipelineOptions{});
  std::size_t at = 0;
  for (const auto& sec : optionSections()) {
    EXPECT_NO_THROW(parsePipelineOptions(sec + ":\n", "t.yaml")) << sec;
    const std::size_t p = yaml.find("\n" + sec + ":", at);
    ASSERT_NE(p, std::string::npos) << sec << " missing or out of order in --print-config";
    at = p + 1;
  }
}

TEST(StageTable, NamesFoldersAndOutputsAreUnique) {
  std::set<std::string> names, folders, products;
  for (const auto& d : stageTable()) {
    EXPECT_TRUE(names.insert(d.name).second) << d.name;
    EXPECT_TRUE(folders.insert(d.folder).second) << d.folder;
    EXPECT_EQ(d.name.find('/'), std::string::npos) << d.name;
    std::set<std::string> own;
    for (const auto& o : d.outputs) EXPECT_TRUE(own.insert(o).second) << d.name << ": " << o;
    for (const auto& p : d.products) EXPECT_TRUE(products.insert(p).second) << d.name << ": " << p;
  }
}

TEST(Stages, RequiredInputsComeFromEarlierStages) {
  const auto& t = stageTable();
  for (std::size_t i = 0; i < t.size(); ++i)
    for (const auto& ref : t[i].inputs) {
      const std::string writer = ref.substr(0, ref.find('/'));
      EXPECT_LT(stageIndex(writer), i) << t[i].name << " reads " << ref;
      EXPECT_NO_THROW(stageFile(ref)) << t[i].name << " reads " << ref << ", which " << writer << " does not list";
    }
  for (Stage s : allStages())
    for (const auto& f : requiredInputs(s)) {
      bool earlier = false;
      for (Stage w : allStages())
        if (w < s && f.rfind(stageDir(w) + "/", 0) == 0) earlier = true;
      EXPECT_TRUE(earlier) << toString(s) << " needs " << f;
    }
  EXPECT_TRUE(requiredInputs(named("odometry")).empty());
}

TEST(Stages, TheRecordingIsNeededUpToTheKeyframes) {
  RunInputs in;
  EXPECT_TRUE(needsRecording(in));
  in.from = named("keyframes");
  EXPECT_TRUE(needsRecording(in));
  in.from = named("segmentation");
  EXPECT_FALSE(needsRecording(in));
}

TEST(Stages, ResumeNamesTheMissingFileAndItsStage) {
  const fs::path d = tempDir("resume");
  EXPECT_NO_THROW(validateResume(d.string(), named("odometry")));
  try {
    validateResume(d.string(), named("fusion"));
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_EQ(m, "cannot resume from stage 'fusion': " + (d / "01-odometry/trajectory_imu.tum").string() +
                     " is missing (written by stage 'odometry'); use --from odometry or earlier");
  }
  for (const auto& f : requiredInputs(named("fusion")))
    if (f != StageFiles::kMasks) touch(d / f);
  try {
    validateResume(d.string(), named("fusion"));
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("05-refinement/masks"), std::string::npos) << m;
    EXPECT_NE(m.find("--from refinement"), std::string::npos) << m;
  }
  fs::create_directories(d / StageFiles::kMasks);
  EXPECT_NO_THROW(validateResume(d.string(), named("fusion")));
  fs::remove_all(d);
}

// Keyframe images are uncompressed TIFF; run folders of earlier versions keep their PNGs readable.
TEST(Stages, KeyframeImagesAreTiffWithPngOfEarlierRunsFound) {
  const fs::path d = tempDir("kfimages");
  const std::string dir = d.string(), name = "1700000000.500000";
  EXPECT_EQ(keyframeImageFile(dir, name), dir + "/" + name + ".tif");  // neither: the file expected
  touch(d / (name + ".png"));
  EXPECT_EQ(keyframeImageFile(dir, name), dir + "/" + name + ".png");
  touch(d / (name + ".tif"));
  EXPECT_EQ(keyframeImageFile(dir, name), dir + "/" + name + ".tif");
  fs::remove_all(d);
}

TEST(Stages, ManifestRoundTripAndClear) {
  const fs::path d = tempDir("manifest");
  Manifest m;
  m.inputs = {{"recording", "r.bag"}};
  m.set({named("cleaning"), "done", 2.5, {"02-cleaning/cloud_clean.ply"}, {{"points", 10}}});
  m.set({named("odometry"), "handed-in", 1.0, {}, {}});
  m.set({named("fusion"), "done", 3.0, {}, {}});
  m.save(d.string());
  Manifest b = Manifest::load(d.string());
  ASSERT_EQ(b.records.size(), 3u);
  EXPECT_EQ(b.records[0].stage, named("odometry"));  // kept in stage order
  EXPECT_EQ(b.records[0].status, "handed-in");
  ASSERT_NE(b.find(named("cleaning")), nullptr);
  EXPECT_DOUBLE_EQ(b.find(named("cleaning"))->seconds, 2.5);
  EXPECT_EQ(b.find(named("cleaning"))->summary["points"], 10);
  EXPECT_EQ(b.inputs["recording"], "r.bag");
  b.clearFrom(named("cleaning"));
  EXPECT_EQ(b.records.size(), 1u);
  EXPECT_EQ(b.find(named("fusion")), nullptr);
  // A broken manifest is an error naming it.
  std::ofstream(d / "manifest.json") << "{not json";
  EXPECT_THROW(Manifest::load(d.string()), std::runtime_error);
  fs::remove_all(d);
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
