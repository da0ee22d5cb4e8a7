#include "pipeline/options.h"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "core/options_yaml.h"
#include "pipeline/stage_table.h"

namespace crackscan::pipeline {
namespace {

void require(bool ok, const std::string& field, const std::string& why) {
  if (!ok) throw std::invalid_argument(field + ": " + why);
}

// Every section is described once, by the visitFields beside its struct; reading, writing, key
// checking and the Markdown reference use it (core/options_yaml.h).

struct Section {
  const char* name;
  const char* comment;
};
constexpr Section kSections[] = {
    {"odometry", "LiDAR-inertial odometry (lio::LioOptions, docs/odometry.md)"},
    {"cleaning", "map cleaning (docs/pipeline.md; SOR/MLS by PCL, cloud::CleanOptions)"},
    {"keyframes", "keyframe selection by motion and frustum overlap (fusion::KeyframeOptions)"},
    {"segmentation", "base crack segmentation of the keyframes (docs/segmentation.md)"},
    {"refinement", "prompt-based mask refinement (src/refine)"},
    {"fusion", "colour and crack-label fusion onto the cloud (fusion::FusionOptions, docs/fusion.md)"},
    {"measurement", "3D width measurement per view and station (measure::StationOptions, docs/measurement.md)"},
    {"inventory", "3D crack instances and stations (measure::InventoryOptions)"},
    {"crackmap", "crack maps per face: SVG, DXF, JSON index (measure::CrackMapOptions, docs/crack-maps.md)"},
    {"report", "report.html"},
};

/// Calls f(options struct of the section `name`); false for an unknown name.
template <class F>
bool withSection(const std::string& name, PipelineOptions& o, F&& f) {
  if (name == "odometry") f(o.odometry);
  else if (name == "cleaning") f(o.cleaning);
  else if (name == "keyframes") f(o.keyframes);
  else if (name == "segmentation") f(o.segmentation);
  else if (name == "refinement") f(o.refinement);
  else if (name == "fusion") f(o.fusion);
  else if (name == "measurement") f(o.measurement);  // stations + cloud crop
  else if (name == "inventory") f(o.measurement.inventory);
  else if (name == "crackmap") f(o.measurement.crackmap);
  else if (name == "report") f(o.report);
  else return false;
  return true;
}

/// The sections in the order of the stage table (stage_table.h), each with its comment.
std::vector<Section> orderedSections() {
  std::vector<Section> v;
  for (const auto& name : optionSections())
    for (const auto& sec : kSections)
      if (name == sec.name) v.push_back(sec);
  return v;
}

std::string sectionNames() {
  std::string s;
  for (const auto& sec : orderedSections()) s += (s.empty() ? "" : ", ") + std::string(sec.name);
  return s;
}

}  // namespace

void SegmentationOptions::check() const {
  require(downscale == 0 || downscale >= 1, "downscale", "must be 0 (automatic) or >= 1");
  require(auto_width_px >= 64, "auto_width_px", "must be >= 64 [px]");
  require(tile >= 64, "tile", "must be >= 64 [px]");
  require(overlap >= 0 && overlap < tile, "overlap", "must be in [0, tile) [px]");
  require(tile_batch >= 1, "tile_batch", "must be >= 1");
  require(cascade == 0 || cascade >= 2, "cascade", "must be 0 (off) or >= 2");
  require(cascade_threshold >= 0 && cascade_threshold < 1, "cascade_threshold", "must be in [0, 1)");
  require(cascade_tile >= 64 && cascade_tile % 16 == 0, "cascade_tile", "must be a multiple of 16, >= 64 [px]");
  require(threshold < 1, "threshold", "must be < 1 (< 0: the model's)");
  require(threads >= 1, "threads", "must be >= 1");
  require(device == "cpu" || device.rfind("cuda", 0) == 0, "device", "must be cpu, cuda or cuda:N, got '" + device + "'");
}

void RefinementOptions::check() const {
  require(method == "none" || method == "classic" || method == "sam", "method",
          "must be none, classic or sam, got '" + method + "'");
  require(sam_model == "vit_b" || sam_model == "vit_l" || sam_model == "vit_h" || sam_model == "vit_t", "sam_model",
          "must be vit_b, vit_l, vit_h or vit_t, got '" + sam_model + "'");
  require(method != "sam" || !sam_checkpoint.empty(), "sam_checkpoint", "method sam needs a checkpoint file");
  require(merge == "union" || merge == "replace", "merge", "must be union or replace, got '" + merge + "'");
  refine.check();
  classic.check();
  ridge.check();
}

void MeasurementOptions::check() const {
  stations.check();
  inventory.check();
  require(cloud_crop_m >= 0, "cloud_crop_m", "must be >= 0 [m] (0 = all points)");
}

void ReportOptions::check() const {
  require(overview_px >= 100 && overview_px <= 8000, "overview_px", "must be in [100, 8000] [px]");
  require(crops_per_crack >= 0, "crops_per_crack", "must be >= 0");
  require(crop_px >= 32, "crop_px", "must be >= 32 [px]");
  require(gt_match_radius_mm > 0, "gt_match_radius_mm", "must be > 0 [mm]");
  require(gt_align == "se3" || gt_align == "first", "gt_align", "must be se3 or first, got '" + gt_align + "'");
  require(gt_width_threshold_mm >= 0, "gt_width_threshold_mm", "must be >= 0 [mm]");
  require(viewer_max_points >= 1000, "viewer_max_points", "must be >= 1000 [points]");
  require(viewer_initial_points >= 1000 && viewer_initial_points <= viewer_max_points, "viewer_initial_points",
          "must be in [1000, viewer_max_points] [points]");
}

lio::LioOptions PipelineOptions::defaultOdometryOptions() { return lio::closeRangeOptions(); }

void PipelineOptions::check() const {
  auto run = [](const char* section, auto&& f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(section) + "." + e.what());
    }
  };
  run("odometry", [&] { odometry.check(); });
  run("cleaning", [&] { cleaning.check(); });
  run("keyframes", [&] { keyframes.check(); });
  run("segmentation", [&] { segmentation.check(); });
  run("refinement", [&] { refinement.check(); });
  run("fusion", [&] { fusion.check(); });
  run("measurement", [&] { measurement.check(); });
  run("crackmap", [&] { measurement.crackmap.check(); });  // its own section (checked by its name)
  run("report", [&] { report.check(); });
}

PipelineOptions parsePipelineOptions(const std::string& yaml, const std::string& what, const PipelineOptions& base) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(what + ": not valid YAML: " + e.what());
  }
  PipelineOptions o = base;
  if (!root || root.IsNull()) return o;
  if (!root.IsMap()) throw std::runtime_error(what + ": expected a map of sections (" + sectionNames() + ")");
  for (const auto& kv : root) {
    const std::string section = options_yaml::mapKey(kv.first, what, "");
    if (!withSection(section, o, [](auto&) {}))
      throw std::runtime_error(what + ": unknown section '" + section + "' (sections: " + sectionNames() + ")");
    const YAML::Node& node = kv.second;
    if (node.IsNull()) continue;
    if (!node.IsMap()) throw std::runtime_error(what + ": section '" + section + "' must be a map of options");
    withSection(section, o, [&](auto& fields) { options_yaml::readFields(node, fields, what, section); });
  }
  try {
    o.check();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(what + ": " + e.what());
  }
  return o;
}

PipelineOptions loadPipelineOptions(const std::string& path, const PipelineOptions& base) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the pipeline config");
  std::stringstream ss;
  ss << in.rdbuf();
  return parsePipelineOptions(ss.str(), path, base);
}

std::string toYaml(const PipelineOptions& options) {
  PipelineOptions o = options;  // visitors take non-const references
  YAML::Emitter out;
  out << YAML::Comment("crackscan run options (docs/pipeline.md). Every key is optional; units in brackets.");
  out << YAML::BeginMap;
  for (const auto& sec : orderedSections()) {
    out << YAML::Key << sec.name << YAML::Comment(sec.comment) << YAML::Value << YAML::BeginMap;
    withSection(sec.name, o, [&](auto& fields) { options_yaml::writeFields(out, fields); });
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::string toMarkdown(const PipelineOptions& options) {
  PipelineOptions o = options;
  std::string md =
      "# Options of `crackscan run`\n\n"
      "Generated by `crackscan run --print-config --markdown > docs/options.md` from the field lists\n"
      "beside each options struct; a test fails when this file is stale. Every key is optional in a\n"
      "`--config` YAML (sections as below, see configs/examples/pipeline.yaml); `crackscan odometry\n"
      "--config` reads the `odometry` section. The values are the defaults of `crackscan run`.\n";
  for (const auto& sec : orderedSections()) {
    md += "\n## " + std::string(sec.name) + "\n\n" + sec.comment + "\n\n";
    withSection(sec.name, o, [&](auto& fields) { md += options_yaml::markdownTable(fields); });
  }
  return md;
}

}  // namespace crackscan::pipeline
