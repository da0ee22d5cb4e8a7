#include "core/options_yaml.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace crackscan {
namespace {

enum class Shape { kRound, kSquare };
std::string toString(Shape s) { return s == Shape::kRound ? "round" : "square"; }
void parseOption(const std::string& text, Shape& s) {
  if (text == "round") s = Shape::kRound;
  else if (text == "square") s = Shape::kSquare;
  else throw std::invalid_argument("must be round or square, got '" + text + "'");
}

struct Inner {
  int count = 3;
};
template <class V>
void visitFields(Inner& o, V& v) {
  v("count", o.count, "items");
}

struct Demo {
  double radius_m = 0.25;
  std::string name;
  std::vector<double> scales = {1.0, 2.5};
  Shape shape = Shape::kRound;
  Inner inner;
};
template <class V>
void visitFields(Demo& o, V& v) {
  v("radius_m", o.radius_m, "[m] radius | size");
  v("name", o.name, "a name");
  v("scales", o.scales, "[px] scales");
  v("shape", o.shape, "round | square");
  auto p = prefixKeys(v, "inner_");
  visitFields(o.inner, p);
}

TEST(OptionsYaml, KeysInOrderWithPrefix) {
  Demo d;
  EXPECT_EQ(options_yaml::keys(d), (std::vector<std::string>{"radius_m", "name", "scales", "shape", "inner_count"}));
}

TEST(OptionsYaml, ReadsOnlyPresentKeys) {
  Demo d;
  options_yaml::readFields(YAML::Load("radius_m: 0.5\nshape: square\ninner_count: 7\n"), d, "f.yaml", "demo");
  EXPECT_DOUBLE_EQ(d.radius_m, 0.5);
  EXPECT_EQ(d.shape, Shape::kSquare);
  EXPECT_EQ(d.inner.count, 7);
  EXPECT_EQ(d.scales.size(), 2u);
}

std::string errorOf(const std::string& yaml, const std::string& scope) {
  Demo d;
  try {
    options_yaml::readFields(YAML::Load(yaml), d, "f.yaml", scope);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(OptionsYaml, ErrorsNameFileAndKey) {
  EXPECT_EQ(errorOf("radius: 1\n", "demo"), "f.yaml: unknown key 'demo.radius'");
  EXPECT_EQ(errorOf("radius: 1\n", ""), "f.yaml: unknown key 'radius'");
  EXPECT_NE(errorOf("radius_m: big\n", "demo").find("f.yaml: demo.radius_m: bad value 'big'"), std::string::npos);
  EXPECT_EQ(errorOf("shape: oval\n", ""), "f.yaml: shape: must be round or square, got 'oval'");
}

TEST(OptionsYaml, WriteReadsBack) {
  Demo d;
  d.radius_m = 0.1 + 0.2;  // needs 17 digits
  d.shape = Shape::kSquare;
  YAML::Emitter out;
  out << YAML::BeginMap;
  options_yaml::writeFields(out, d);
  out << YAML::EndMap;
  const std::string text = out.c_str();
  EXPECT_NE(text.find("name: \"\""), std::string::npos) << text;
  EXPECT_NE(text.find("scales: [1, 2.5]"), std::string::npos) << text;
  EXPECT_NE(text.find("# [m] radius | size"), std::string::npos) << text;
  Demo b;
  options_yaml::readFields(YAML::Load(text), b, "round trip", "");
  EXPECT_EQ(b.radius_m, d.radius_m);
  EXPECT_EQ(b.shape, Shape::kSquare);
}

TEST(OptionsYaml, MarkdownSplitsUnitAndEscapesPipes) {
  Demo d;
  const std::string md = options_yaml::markdownTable(d);
  EXPECT_NE(md.find("| `radius_m` | `0.25` | m | radius \\| size |"), std::string::npos) << md;
  EXPECT_NE(md.find("| `shape` | `round` |  | round \\| square |"), std::string::npos) << md;
  EXPECT_NE(md.find("| `inner_count` | `3` |  | items |"), std::string::npos) << md;
}

}  // namespace
}  // namespace crackscan
