#include "lio/options.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/options_yaml.h"

namespace crackscan::lio {
namespace {

namespace fs = std::filesystem;

std::string errorOf(const std::string& yaml) {
  const fs::path path = fs::temp_directory_path() / "crackscan_lio_options_test.yaml";
  std::ofstream(path) << yaml;
  try {
    loadLioOptions(path.string());
  } catch (const std::runtime_error& e) {
    fs::remove(path);
    return e.what();
  }
  fs::remove(path);
  return "";
}

TEST(LioOptions, EveryFieldHasOneKey) {
  LioOptions o;
  const auto keys = options_yaml::keys(o);
  EXPECT_EQ(keys.size(), 91u);
  EXPECT_EQ(keys.front(), "blind_m");
  EXPECT_EQ(keys.back(), "dense_stride");
}

TEST(LioOptions, ReadsThePipelineExampleOdometrySection) {
  const LioOptions o =
      loadLioOptions(std::string(CRACKSCAN_TEST_SOURCE_DIR) + "/configs/examples/pipeline.yaml", LioOptions{});
  EXPECT_DOUBLE_EQ(o.map_voxel_m, 0.05);  // the example's close-range value over the 2 cm default
  EXPECT_DOUBLE_EQ(o.blind_m, 0.5);
}

TEST(LioOptions, ErrorsNameTheKey) {
  EXPECT_NE(errorOf("knn: 6\nmap_voxl_m: 0.05\n").find("unknown key 'map_voxl_m'"), std::string::npos);
  EXPECT_NE(errorOf("odometry:\n  map_voxl_m: 0.05\n").find("unknown key 'odometry.map_voxl_m'"), std::string::npos);
  EXPECT_NE(errorOf("knn: many\n").find("knn: bad value 'many'"), std::string::npos);
  EXPECT_NE(errorOf("knn: 2\n").find("LioOptions.knn"), std::string::npos);
  EXPECT_EQ(errorOf("odometry:\n"), "");
}

}  // namespace
}  // namespace crackscan::lio
