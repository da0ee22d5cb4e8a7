#include "lio/outputs.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <unistd.h>

#include "io/pcd.h"
#include "io/ply.h"
#include "io/tum.h"
#include "lio/options.h"
#include "lio/synthetic.h"

namespace crackscan::lio {
namespace {

namespace fs = std::filesystem;

fs::path tempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("crackscan_lio_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

TEST(Outputs, WritesTrajectoriesStatsAndDenseMap) {
  synthetic::MotionSpec ms;
  ms.duration_s = 1.6;
  synthetic::RigSpec rig;
  rig.azimuth_steps = 400;
  std::mt19937_64 rng(11);
  const synthetic::Motion motion(ms);
  const auto imu = synthetic::simulateImu(motion, rig, rng);
  const auto scans = synthetic::simulateSweeps(synthetic::roomScene(), motion, rig, rng);
  LioOptions o;
  o.scan_voxel_m = o.map_voxel_m = 0.1;
  o.map_cell_m = 0.3;
  o.plane_max_neighbor_m = 0.5;
  o.plane_threshold_m = 0.1;
  const OdometryResult res = runOdometry(scans, imu, rig.T_imu_lidar, o);
  const fs::path dir = tempDir("outputs");
  for (const std::string ext : {"pcd", "ply"}) {
    const OutputFiles f = writeOdometryOutputs(dir.string(), res, ext);
    const Trajectory ti = io::readTum(f.trajectory_imu), tl = io::readTum(f.trajectory_lidar);
    EXPECT_EQ(ti.size(), res.imu_trajectory.size());
    EXPECT_EQ(tl.size(), scans.size());
    EXPECT_GT(ti.size(), 10 * tl.size());  // IMU rate vs scan rate
    const io::PointCloud c = io::readCloud(f.dense_map);
    ASSERT_EQ(c.size(), res.dense.p_world.size());
    ASSERT_TRUE(c.has("intensity") && c.has("time") && c.has("scan"));
    EXPECT_NEAR(c.field("time").front(), res.dense.time_s.front(), 1e-6);
    EXPECT_EQ(c.field("scan").back(), static_cast<double>(scans.size() - 1));
    std::ifstream csv(f.stats_csv);
    std::string line;
    std::size_t lines = 0;
    while (std::getline(csv, line)) ++lines;
    EXPECT_EQ(lines, scans.size() + 1);
    std::ifstream js(f.stats_json);
    const nlohmann::json j = nlohmann::json::parse(js);
    EXPECT_EQ(j["scans"].size(), scans.size());
    EXPECT_EQ(j["summary"]["scans_in"], scans.size());
  }
  EXPECT_THROW(writeOdometryOutputs(dir.string(), res, "xyz"), std::invalid_argument);
  fs::remove_all(dir);
}

TEST(Options, YamlRoundTripAndUnknownKey) {
  const fs::path dir = tempDir("options");
  fs::create_directories(dir);
  {
    std::ofstream(dir / "ok.yaml") << "odometry:\n  map_voxel_m: 0.05\n  map_cell_m: 0.2\n  estimate_extrinsic: true\n";
    std::ofstream(dir / "bad.yaml") << "map_voxl_m: 0.05\n";
    std::ofstream(dir / "invalid.yaml") << "blind_m: -1\n";
  }
  const LioOptions o = loadLioOptions((dir / "ok.yaml").string());
  EXPECT_DOUBLE_EQ(o.map_voxel_m, 0.05);
  EXPECT_TRUE(o.estimate_extrinsic);
  try {
    loadLioOptions((dir / "bad.yaml").string());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("map_voxl_m"), std::string::npos);
  }
  EXPECT_THROW(loadLioOptions((dir / "invalid.yaml").string()), std::runtime_error);
  EXPECT_THROW(loadLioOptions((dir / "missing.yaml").string()), std::runtime_error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace crackscan::lio

namespace crackscan::lio {
namespace {

TEST(Outputs, StreamedDenseMapReadsBackLikeTheInMemoryOne) {
  DensePoints a, b;
  for (int i = 0; i < 100; ++i) {
    (i < 60 ? a : b).p_world.emplace_back(0.01f * i, -0.5f * i, 2.0f);
    (i < 60 ? a : b).intensity.push_back(static_cast<float>(i));
    (i < 60 ? a : b).time_s.push_back(1'700'000'000.0 + 0.001 * i);
  }
  const fs::path dir = tempDir("stream");
  fs::create_directories(dir);
  for (const std::string ext : {"pcd", "ply"}) {
    const std::string path = (dir / ("map." + ext)).string();
    DenseMapWriter w(path, ext);
    w.add(a, 3);
    w.add(b, 4);
    EXPECT_EQ(w.close(), 100u);
    EXPECT_FALSE(fs::exists(path + ".body.tmp"));
    const io::PointCloud c = io::readCloud(path);
    ASSERT_EQ(c.size(), 100u) << ext;
    EXPECT_FLOAT_EQ(c.xyz[70].y(), -35.0f);
    EXPECT_EQ(c.field("scan")[59], 3.0);
    EXPECT_EQ(c.field("scan")[60], 4.0);
    EXPECT_DOUBLE_EQ(c.field("time")[99], 1'700'000'000.0 + 0.099);
    EXPECT_FLOAT_EQ(static_cast<float>(c.field("intensity")[42]), 42.0f);
  }
  EXPECT_THROW(DenseMapWriter((dir / "x.las").string(), "las"), std::invalid_argument);
  EXPECT_THROW(DenseMapWriter((dir / "no" / "such" / "x.pcd").string(), "pcd"), std::runtime_error);
  fs::remove_all(dir);
}

// The machine-readable quality summary for the pipeline (timings.json) and the per-scan columns.
TEST(Outputs, QualityJsonAndScanColumns) {
  RunReport r;
  r.scans_good = 10;
  r.scans_suspect = 2;
  r.init.still_s = 1.9;
  QualityInterval b;
  b.t_begin_s = 100.5;
  b.t_end_s = 100.7;
  b.rel_begin_s = 3.5;
  b.rel_end_s = 3.7;
  b.first_scan = 35;
  b.last_scan = 37;
  b.scans = 3;
  b.worst = ScanQuality::kSuspect;
  b.reasons = kReasonHighResidual | kReasonLargeCorrection;
  r.bad_intervals.push_back(b);
  const nlohmann::json j = qualityJson(r);
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_EQ(j["scans"]["suspect"].get<int>(), 2);
  EXPECT_DOUBLE_EQ(j["init"]["still_s"].get<double>(), 1.9);
  ASSERT_EQ(j["bad_intervals"].size(), 1u);
  EXPECT_EQ(j["bad_intervals"][0]["worst"].get<std::string>(), "suspect");
  EXPECT_EQ(j["bad_intervals"][0]["reasons"].get<std::string>(), "high_residual|large_correction");
  EXPECT_DOUBLE_EQ(j["bad_intervals"][0]["rel_begin_s"].get<double>(), 3.5);
  EXPECT_TRUE(toJson(r).contains("quality"));
  addRunWarnings(r);
  bool listed = false;
  for (const auto& w : r.warnings) listed |= w.find("3.50-3.70 s suspect (3 scans: high_residual|large_correction)") != std::string::npos;
  EXPECT_TRUE(listed);
  ScanStats st;
  st.quality = ScanQuality::kDegenerate;
  st.quality_reasons = kReasonDegenerate;
  st.degenerate_dims = 1;
  const nlohmann::json js = toJson(st);
  EXPECT_EQ(js["quality"].get<std::string>(), "degenerate");
  EXPECT_EQ(js["degenerate_dims"].get<int>(), 1);
  char tmpl[] = "/tmp/lio_quality_XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::string csv = std::string(tmpl) + "/scans.csv";
  writeScanStatsCsv(csv, {st});
  std::ifstream in(csv);
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  EXPECT_NE(header.find(",quality,quality_reasons,degenerate_dims,"), std::string::npos);
  EXPECT_NE(row.find(",degenerate,degenerate,1,"), std::string::npos) << row;
  fs::remove_all(tmpl);
}

}  // namespace
}  // namespace crackscan::lio
