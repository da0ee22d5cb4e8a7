// `crackscan inspect`: summary of a recording or a point cloud (src/io).
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/topic_args.h"
#include "io/inspect.h"
#include "io/pcd.h"
#include "io/ply.h"

namespace crackscan::app {

namespace {

nlohmann::json reportJson(const io::ReadReport& r) {
  return {{"scans", r.scans},
          {"imu_samples", r.imu_samples},
          {"images", r.images},
          {"skipped_scans", r.skipped_scans},
          {"skipped_imu", r.skipped_imu},
          {"skipped_images", r.skipped_images},
          {"dropped_nan_points", r.dropped_nan_points},
          {"warnings", r.warnings}};
}

void inspectRecordingCmd(const std::string& path, const TopicArgs& args, bool json) {
  const io::RecordingInfo info = io::inspectRecording(path, readOptions(args));
  nlohmann::json j;
  j["path"] = info.path;
  j["kind"] = info.is_bag ? "bag" : "folder";
  // Stamps as integer ns too: a double in seconds cannot hold an epoch stamp to the ns.
  j["start_ns"] = info.start;
  j["end_ns"] = info.end;
  j["start_s"] = toSeconds(info.start);
  j["end_s"] = toSeconds(info.end);
  j["duration_s"] = toSeconds(info.end - info.start);
  j["streams"] = nlohmann::json::array();
  for (const auto& s : info.streams)
    j["streams"].push_back({{"name", s.name},
                            {"type", s.type},
                            {"messages", s.messages},
                            {"read", s.delivered},
                            {"first_ns", s.first},
                            {"last_ns", s.last},
                            {"first_s", toSeconds(s.first)},
                            {"last_s", toSeconds(s.last)},
                            {"rate_hz", s.rate_hz}});
  j["point_fields"] = info.point_fields;
  j["report"] = reportJson(info.report);
  if (json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << info.path << " (" << (info.is_bag ? "ROS1 bag" : "extractor folder") << ")\n";
  std::cout << fmt::format("time range {:.6f} .. {:.6f} s ({:.3f} s)\n", toSeconds(info.start),
                           toSeconds(info.end), toSeconds(info.end - info.start));
  std::cout << fmt::format("{:<40} {:<28} {:>9} {:>9} {:>9}\n", "topic", "type", "messages", "read", "rate Hz");
  for (const auto& s : info.streams)
    std::cout << fmt::format("{:<40} {:<28} {:>9} {:>9} {:>9.2f}\n", s.name, s.type, s.messages,
                             s.delivered, s.rate_hz);
  std::cout << "point fields:";
  for (const auto& f : info.point_fields) std::cout << " " << f;
  std::cout << "\n";
  const auto& r = info.report;
  std::cout << fmt::format("skipped: {} scans, {} IMU samples, {} images; dropped {} non-finite points\n",
                           r.skipped_scans, r.skipped_imu, r.skipped_images, r.dropped_nan_points);
  for (const auto& w : r.warnings) std::cout << "warning: " << w << "\n";
}

void inspectCloudCmd(const std::string& path, bool json) {
  if (std::filesystem::path(path).extension() == ".las") {
    const io::LasInfo info = io::inspectLas(path);
    std::cout << (json ? io::lasInfoJson(info).dump(2) + "\n" : io::lasInfoText(info));
    return;
  }
  const io::CloudSummary c = io::summarizeCloud(io::readCloud(path));
  nlohmann::json j;
  j["path"] = path;
  j["points"] = c.points;
  j["non_finite_points"] = c.non_finite_points;
  j["fields"] = nlohmann::json::array({{{"name", "x"}, {"type", "float32"}},
                                       {{"name", "y"}, {"type", "float32"}},
                                       {{"name", "z"}, {"type", "float32"}}});
  for (const auto& f : c.fields) {
    nlohmann::json jf = {{"name", f.name}, {"type", io::toString(f.type)}};
    if (f.has_range) jf["min"] = f.min, jf["max"] = f.max;
    j["fields"].push_back(jf);
  }
  const Eigen::Vector3f &lo = c.min, &hi = c.max;
  if (c.has_bounds) j["bounds"] = {{"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}};
  if (json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << path << ": " << c.points << " points (" << c.non_finite_points << " non-finite)\n";
  if (c.has_bounds)
    std::cout << fmt::format("bounds [{:.3f} {:.3f} {:.3f}] .. [{:.3f} {:.3f} {:.3f}] m\n", lo.x(), lo.y(),
                             lo.z(), hi.x(), hi.y(), hi.z());
  for (const auto& f : j["fields"]) {
    std::cout << "  " << f["name"].get<std::string>() << " : " << f["type"].get<std::string>();
    if (f.contains("min")) std::cout << fmt::format("  [{:g} .. {:g}]", f["min"].get<double>(), f["max"].get<double>());
    std::cout << "\n";
  }
}

}  // namespace

void addInspectCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "inspect",
      "Summarise a recording (ROS1 bag or extractor folder: topics, counts, time range, rates, point "
      "fields, skipped items) or a point cloud (.pcd/.ply: points, fields, bounds; .las: also header, records, "
      "classes, frame)");
  struct InspectArgs {
    std::string recording, cloud;
    bool json = false;
    TopicArgs topics;
  };
  auto a = std::make_shared<InspectArgs>();
  auto* rec = cmd->add_option("--recording", a->recording, "ROS1 .bag file or extractor folder");
  auto* cl = cmd->add_option("--cloud", a->cloud, ".pcd, .ply or .las file")->check(CLI::ExistingFile);
  rec->excludes(cl);
  cmd->add_flag("--json", a->json, "machine-readable JSON on stdout");
  addTopicOptions(cmd, &a->topics);
  cmd->footer("Examples:\n  crackscan inspect --recording run.bag\n  crackscan inspect --recording extracted/ --json\n"
              "  crackscan inspect --cloud map.ply\n  crackscan inspect --cloud run/cloud.las");
  cmd->callback([a] {
    if (!a->cloud.empty()) return inspectCloudCmd(a->cloud, a->json);
    if (a->recording.empty()) throw CLI::RequiredError("--recording or --cloud");
    inspectRecordingCmd(a->recording, a->topics, a->json);
  });
}

}  // namespace crackscan::app
