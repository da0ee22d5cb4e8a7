// End to end: `crackscan demo --seed 1` simulates the demo scene (configs/scenes/demo.yaml) and runs
// the whole pipeline on it with its ground truth (`crackscan run --gt`). The test runs the built
// binary once and checks the figures against the simulator's truth, so a stage that breaks (no
// trajectory, empty masks, no fusion, no widths) fails it.
//
// Measured with seed 1 (before the thresholds were set): width MAE 0.029 mm over 35 matched
// stations, 34 of 111 in-view reference stations measured (30.6 %), 3 of 38 measured stations off
// every true crack (7.9 %), reference cracks C1 and C2 found and measured (hairline H1 not),
// ATE (SE(3)-aligned RMSE, LiDAR trajectory vs gt_body.tum) 0.79 mm.
// The thresholds keep a margin of about 2x on errors and 2/3 on coverage: the run is deterministic
// on one machine, but other compilers, BLAS/LibTorch builds and thread counts change the
// segmentation probabilities and the odometry in the last digits, which can move a mask edge by a
// pixel and add or drop a station. A broken stage is far outside these bounds (the mask-edge
// width estimate alone has an MAE of 0.92 mm; no masks measure no station).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "io/tum.h"
#include "lio/trajectory_eval.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Thresholds (see above for the measured figures and the margin).
constexpr double kMaxWidthMaeMm = 0.06;        // measured 0.029
constexpr std::size_t kMinMatched = 20;        // reference stations with a width, measured 35
constexpr double kMinShareInView = 0.20;       // measured 0.306 (34 / 111)
constexpr double kMaxOffCrackShare = 0.20;     // measured 0.079 (3 / 38)
constexpr std::size_t kMinCracksFound = 2;     // measured 2 of 3 (C1, C2; the 0.15 mm hairline H1 is not)
constexpr std::size_t kMinInventoryCracks = 2; // measured 4 (C1 and C2 in two pieces each)
constexpr std::size_t kMinStationsMeasured = 25;  // measured 38 of 39
constexpr double kMaxAteMm = 2.0;              // measured 0.79

// The binary and the output folder; CMake gives the defaults, the command line may override them
// (e2e_demo_test --crackscan PATH --out DIR), e.g. to check another build of crackscan.
std::string g_binary = CRACKSCAN_E2E_BINARY;
std::string g_out_dir = CRACKSCAN_E2E_OUT_DIR;

struct DemoRun {
  int exit_code = -1;
  double seconds = 0;
  std::string error;     // why the outputs could not be read
  std::string log_tail;  // last lines of the demo's output
  json manifest, eval, cracks;
  double ate_mm = kNaN;
};

json readJson(const fs::path& p) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error("missing " + p.string());
  json j;
  in >> j;
  return j;
}

double num(const json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : kNaN;
}

std::string tail(const fs::path& p, std::size_t lines) {
  std::ifstream in(p);
  std::vector<std::string> all;
  for (std::string l; std::getline(in, l);) all.push_back(l);
  std::string out;
  for (std::size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i) out += all[i] + "\n";
  return out;
}

// The manifest's record of `stage` (folder and outputs), so the test follows the stage table.
const json& stageRecord(const json& manifest, const std::string& stage) {
  for (const auto& s : manifest.at("stages"))
    if (s.at("stage") == stage) return s;
  throw std::runtime_error("manifest.json has no stage '" + stage + "'");
}

DemoRun runDemo() {
  DemoRun r;
  const fs::path out = g_out_dir;
  const fs::path log = out.string() + ".log";
  fs::remove_all(out);
  const std::string cmd = "\"" + g_binary + "\" demo --seed 1 --out \"" + out.string() +
                          "\" > \"" + log.string() + "\" 2>&1";
  const auto t0 = std::chrono::steady_clock::now();
  const int status = std::system(cmd.c_str());
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.exit_code = status == -1 ? -1 : WEXITSTATUS(status);
  r.log_tail = tail(log, 30);
  try {
    const fs::path run = out / "run", sim = out / "sim";
    r.manifest = readJson(run / "manifest.json");
    r.cracks = readJson(run / "cracks.json");
    r.eval = readJson(run / stageRecord(r.manifest, "report").at("folder").get<std::string>() / "eval.json");
    std::string est;
    for (const auto& o : stageRecord(r.manifest, "odometry").at("outputs"))
      if (o.get<std::string>().find("trajectory_lidar.tum") != std::string::npos) est = o.get<std::string>();
    if (est.empty()) throw std::runtime_error("the odometry stage lists no trajectory_lidar.tum");
    const auto te = crackscan::lio::evaluateTrajectory(crackscan::io::readTum((run / est).string()),
                                                       crackscan::io::readTum((sim / "gt_body.tum").string()));
    r.ate_mm = 1e3 * te.ate_aligned.rmse_m;
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  return r;
}

class DemoEndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    run_ = new DemoRun(runDemo());
    const json s = run_->eval.is_object() && run_->eval.contains("summary") ? run_->eval["summary"] : json::object();
    std::printf(
        "e2e demo: exit %d in %.0f s; width MAE %.3f mm over %g stations; %g of %g in-view stations measured; "
        "%g of %g measured stations off-crack; %g of %g reference cracks found; ATE %.2f mm\n",
        run_->exit_code, run_->seconds, num(s, "mean_abs_error_mm"), num(s, "measured"), num(s, "measured_in_view"),
        num(s, "reference_in_view"), num(s, "stations_off_crack"), num(s, "stations_measured_total"),
        num(s, "cracks_found"), num(s, "cracks_reference"), run_->ate_mm);
    if (run_->exit_code != 0 || !run_->error.empty())
      std::printf("demo output (tail):\n%s", run_->log_tail.c_str());
  }
  static void TearDownTestSuite() {
    delete run_;
    run_ = nullptr;
  }
  void SetUp() override {
    ASSERT_EQ(run_->exit_code, 0) << "crackscan demo failed:\n" << run_->log_tail;
    ASSERT_TRUE(run_->error.empty()) << "cannot read the demo's outputs: " << run_->error;
  }
  static const json& summary() { return run_->eval.at("summary"); }
  static DemoRun* run_;
};
DemoRun* DemoEndToEnd::run_ = nullptr;

TEST_F(DemoEndToEnd, EveryStageDone) {
  const auto& stages = run_->manifest.at("stages");
  EXPECT_GE(stages.size(), 8u);
  for (const auto& s : stages) EXPECT_EQ(s.value("status", ""), "done") << "stage " << s.value("stage", "?");
}

TEST_F(DemoEndToEnd, OdometryAte) {
  EXPECT_LE(run_->ate_mm, kMaxAteMm) << "ATE (SE(3)-aligned RMSE) [mm]";
}

TEST_F(DemoEndToEnd, WidthError) {
  EXPECT_GE(num(summary(), "measured"), kMinMatched) << "matched reference stations with a width";
  EXPECT_LE(num(summary(), "mean_abs_error_mm"), kMaxWidthMaeMm) << "width MAE against the truth [mm]";
}

TEST_F(DemoEndToEnd, ShareOfInViewStationsMeasured) {
  EXPECT_GE(num(summary(), "reference_in_view"), 80) << "reference stations in view of the keyframes";
  EXPECT_GE(num(summary(), "share_measured_in_view"), kMinShareInView)
      << num(summary(), "measured_in_view") << " of " << num(summary(), "reference_in_view");
}

TEST_F(DemoEndToEnd, CracksFound) {
  EXPECT_GE(num(summary(), "cracks_found"), kMinCracksFound) << "reference cracks with an inventory station on them";
  std::size_t measured = 0;
  for (const auto& c : run_->eval.at("cracks")) measured += c.value("found", false) && c.value("measured", 0) > 0;
  EXPECT_GE(measured, kMinCracksFound) << "reference cracks found and measured";
  const json& inv = run_->cracks.at("summary");
  EXPECT_GE(inv.value("cracks", 0u), kMinInventoryCracks) << "inventory cracks";
  EXPECT_GE(inv.value("stations_measured", 0u), kMinStationsMeasured) << "inventory stations measured";
}

TEST_F(DemoEndToEnd, OffCrackShare) {
  const double total = num(summary(), "stations_measured_total");
  ASSERT_GT(total, 0) << "no measured station";
  EXPECT_LE(num(summary(), "stations_off_crack") / total, kMaxOffCrackShare)
      << num(summary(), "stations_off_crack") << " of " << total << " measured stations on no true crack";
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);  // takes the --gtest_* flags out of argv
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--crackscan" || a == "--out") && i + 1 < argc) {
      (a == "--crackscan" ? g_binary : g_out_dir) = argv[++i];
    } else {
      std::fprintf(stderr, "usage: %s [gtest flags] [--crackscan PATH] [--out DIR]\n", argv[0]);
      return 2;
    }
  }
  return RUN_ALL_TESTS();
}
