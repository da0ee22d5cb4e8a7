#include "pipeline/options.h"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "pipeline/options_fields.h"

namespace crackscan::pipeline {
namespace {

void require(bool ok, const std::string& field, const std::string& why) {
  if (!ok) throw std::invalid_argument(field + ": " + why);
}

// ---------------------------------------------------------------- visitors
// Every section is described once (options_fields.h) by a function that calls
// v(key, field, comment) for each field; reading, writing and key checking use it.

/// Collects the key names of a section.
struct KeyCollector {
  std::set<std::string> keys;
  template <class T>
  void operator()(const char* key, T&, const char*) {
    keys.insert(key);
  }
};

/// Reads the keys present in a YAML map.
struct Reader {
  const YAML::Node& node;
  std::string where;  // "file: section"
  template <class T>
  void operator()(const char* key, T& field, const char*) {
    const YAML::Node v = node[key];
    if (!v) return;
    try {
      read(v, field);
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(where + "." + key + ": bad value '" + YAML::Dump(v) + "' (" + e.msg + ")");
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(where + "." + key + ": " + e.what());
    }
  }
  template <class T>
  static void read(const YAML::Node& v, T& field) {
    field = v.as<T>();
  }
  static void read(const YAML::Node& v, fusion::VisibilityMethod& field) {
    field = fusion::visibilityMethodFromString(v.as<std::string>());
  }
  static void read(const YAML::Node& v, measure::WidthMethod& field) {
    field = measure::widthMethodFromString(v.as<std::string>());
  }
};

/// Emits key: value  # comment.
struct Writer {
  YAML::Emitter& out;
  template <class T>
  void operator()(const char* key, T& field, const char* comment) {
    out << YAML::Key << key << YAML::Value;
    write(field);
    if (comment && *comment) out << YAML::Comment(comment);
  }
  template <class T>
  void write(const T& v) {
    out << v;
  }
  void write(const double& v) {
    // Shortest decimal that reads back to the same double.
    std::string text;
    for (int p = 6; p <= 17; ++p) {
      std::ostringstream s;
      s.precision(p);
      s << v;
      text = s.str();
      if (std::stod(text) == v) break;
    }
    out << text;
  }
  void write(const std::string& v) {
    if (v.empty()) out << YAML::DoubleQuoted << v;
    else out << v;
  }
  void write(const std::vector<double>& v) {
    out << YAML::Flow << YAML::BeginSeq;
    for (double x : v) write(x);
    out << YAML::EndSeq;
  }
  void write(const fusion::VisibilityMethod& v) { out << fusion::toString(v); }
  void write(const measure::WidthMethod& v) { out << measure::toString(v); }
};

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
    {"report", "report.html"},
};

/// Calls f(visit-function) for the section `name` of `o`.
template <class V>
bool visitSection(const std::string& name, PipelineOptions& o, V& v) {
  if (name == "odometry") visitFields(o.odometry, v);
  else if (name == "cleaning") visitFields(o.cleaning, v);
  else if (name == "keyframes") visitFields(o.keyframes, v);
  else if (name == "segmentation") visitFields(o.segmentation, v);
  else if (name == "refinement") visitFields(o.refinement, v);
  else if (name == "fusion") visitFields(o.fusion, v);
  else if (name == "measurement") visitFields(MeasurementSection{o.measurement}, v);
  else if (name == "inventory") visitFields(o.measurement.inventory, v);
  else if (name == "report") visitFields(o.report, v);
  else return false;
  return true;
}

std::string sectionNames() {
  std::string s;
  for (const auto& sec : kSections) s += (s.empty() ? "" : ", ") + std::string(sec.name);
  return s;
}

}  // namespace

void CleaningOptions::check() const {
  require(crop == "none" || crop == "view" || crop == "path" || crop == "box", "crop",
          "must be view, path, box or none, got '" + crop + "'");
  require(view_max_depth_m > 0.1, "view_max_depth_m", "must be > 0.1 [m]");
  require(crop_path_radius_m > 0, "crop_path_radius_m", "must be > 0 [m]");
  if (crop == "box") {
    require(crop_box.size() == 6, "crop_box", "needs 6 numbers xmin ymin zmin xmax ymax zmax [m]");
    for (int i = 0; i < 3; ++i) require(crop_box[i] <= crop_box[i + 3], "crop_box", "min must not exceed max");
  }
  require(pre_voxel_m >= 0, "pre_voxel_m", "must be >= 0 [m] (0 = off)");
  require(sor_k >= 0, "sor_k", "must be >= 0 (0 = off)");
  require(sor_std_ratio > 0, "sor_std_ratio", "must be > 0");
  require(!mls || mls_radius_m > 0, "mls_radius_m", "must be > 0 [m]");
  require(!mls || (mls_order >= 0 && mls_order <= 4), "mls_order", "must be in 0..4");
  require(voxel_m >= 0, "voxel_m", "must be >= 0 [m]");
  require(normal_k >= 3, "normal_k", "must be >= 3");
}

void SegmentationOptions::check() const {
  require(downscale == 0 || downscale >= 1, "downscale", "must be 0 (automatic) or >= 1");
  require(auto_width_px >= 64, "auto_width_px", "must be >= 64 [px]");
  require(tile >= 64, "tile", "must be >= 64 [px]");
  require(overlap >= 0 && overlap < tile, "overlap", "must be in [0, tile) [px]");
  require(tile_batch >= 1, "tile_batch", "must be >= 1");
  require(threshold < 1, "threshold", "must be < 1 (< 0: the model's)");
  require(threads >= 1, "threads", "must be >= 1");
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
    const std::string section = kv.first.as<std::string>();
    KeyCollector keys;
    if (!visitSection(section, o, keys))
      throw std::runtime_error(what + ": unknown section '" + section + "' (sections: " + sectionNames() + ")");
    const YAML::Node& node = kv.second;
    if (node.IsNull()) continue;
    if (!node.IsMap()) throw std::runtime_error(what + ": section '" + section + "' must be a map of options");
    for (const auto& f : node) {
      const std::string key = f.first.as<std::string>();
      if (!keys.keys.count(key))
        throw std::runtime_error(what + ": unknown key '" + section + "." + key + "'");
    }
    Reader reader{node, what + ": " + section};
    visitSection(section, o, reader);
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
  for (const auto& sec : kSections) {
    out << YAML::Key << sec.name << YAML::Comment(sec.comment) << YAML::Value << YAML::BeginMap;
    Writer w{out};
    visitSection(sec.name, o, w);
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace crackscan::pipeline
