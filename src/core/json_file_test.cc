#include "core/json_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

namespace crackscan {
namespace {
namespace fs = std::filesystem;

TEST(JsonFile, ReadsAndNamesTheFileOnError) {
  const fs::path d = fs::temp_directory_path() / ("crackscan_json_file_" + std::to_string(::getpid()));
  fs::create_directories(d);
  std::ofstream(d / "good.json") << R"({"a": [1, 2]})";
  std::ofstream(d / "bad.json") << R"({"a": )";
  EXPECT_EQ(readJsonFile((d / "good.json").string())["a"][1], 2);
  try {
    readJsonFile((d / "bad.json").string());
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json: not valid JSON ("), std::string::npos) << e.what();
  }
  EXPECT_THROW(readJsonFile((d / "absent.json").string()), std::runtime_error);
  EXPECT_TRUE(readJsonFileOr((d / "absent.json").string()).is_null());
  EXPECT_EQ(readJsonFileOr((d / "bad.json").string(), 7), 7);
  EXPECT_EQ(readJsonFileOr((d / "good.json").string())["a"][0], 1);
  fs::remove_all(d);
}

}  // namespace
}  // namespace crackscan
