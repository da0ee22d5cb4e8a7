#pragma once
// Test helper shared by scene_test and epoch_test: a scene YAML must fail with an error that names
// the file and the field.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "sim/scene_spec.h"

namespace crackscan::sim::testing {

inline void expectSpecErrorNames(const std::string& yaml, const std::string& field) {
  try {
    parseSceneSpec(yaml, "bad.yaml");
    FAIL() << "no error for " << field;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.yaml"), std::string::npos) << e.what();
  }
}

}  // namespace crackscan::sim::testing
