// `crackscan odometry` (lio::runRecordingOdometry with its defaults) and the pipeline's odometry
// stage (runPipeline --to odometry with PipelineOptions{}) give the same trajectory, and the
// stage's map.pcd, built scan by scan, is the command's dense map thinned as the cleaning would
// thin it (cloud::voxelThin at cleaning.pre_voxel_m).
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "cloud/voxel.h"
#include "core/calibration.h"
#include "io/pcd.h"
#include "io/ply.h"
#include "io/recording.h"
#include "io/tum.h"
#include "lio/outputs.h"
#include "lio/recording_odometry.h"
#include "lio/synthetic.h"
#include "pipeline/pipeline.h"

namespace crackscan::pipeline {
namespace {
namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Recorded {
  fs::path dir, bag, calib;
  Calibration calibration;
};

// 3 s in the synthetic room (1 s at rest), written as a bag with its calibration.
Recorded record(const std::string& name) {
  Recorded r;
  r.dir = fs::temp_directory_path() / ("crackscan_odo_stage_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(r.dir);
  fs::create_directories(r.dir);
  lio::synthetic::MotionSpec ms;
  ms.duration_s = 3.0;
  lio::synthetic::RigSpec rig;
  rig.T_imu_lidar = lio::synthetic::referenceTimuLidar();
  rig.azimuth_steps = 600;
  rig.range_noise_m = 0.003;
  const lio::synthetic::Motion motion(ms);
  std::mt19937_64 rng(5);
  io::Recording rec;
  rec.imu = lio::synthetic::simulateImu(motion, rig, rng);
  rec.scans = lio::synthetic::simulateSweeps(lio::synthetic::roomScene(), motion, rig, rng);
  r.bag = r.dir / "rec.bag";
  io::writeBag(r.bag.string(), rec);
  r.calibration.T_imu_lidar = rig.T_imu_lidar;
  r.calibration.camera.width = 640;
  r.calibration.camera.height = 480;
  r.calibration.camera.fx = r.calibration.camera.fy = 500;
  r.calibration.camera.cx = 320;
  r.calibration.camera.cy = 240;
  r.calib = r.dir / "calib.yaml";
  saveCalibration(r.calibration, r.calib.string());
  return r;
}

TEST(OdometryStage, CommandAndPipelineGiveTheSameTrajectory) {
  const Recorded r = record("same");
  // `crackscan odometry`: the calibration from its file, defaults RecordingOdometryOptions{}
  // (closeRangeOptions()).
  const Calibration calib = loadCalibration(r.calib.string());
  const lio::RecordingOdometry cmd =
      lio::runRecordingOdometry(r.bag.string(), calib.T_imu_lidar, lio::RecordingOdometryOptions{});
  ASSERT_GE(cmd.odometry.lidar_trajectory.size(), 20u);
  EXPECT_FALSE(cmd.handed_in);
  const fs::path cmd_dir = r.dir / "cmd";
  lio::writeOdometryOutputs(cmd_dir.string(), cmd.odometry, "pcd");

  RunInputs in;
  in.recording = r.bag.string();
  in.calibration = r.calib.string();
  in.out_dir = (r.dir / "run").string();
  in.to = stageFromString("odometry");
  runPipeline(in, PipelineOptions{});
  const fs::path stage = fs::path(in.out_dir) / stageDir(stageFromString("odometry"));
  for (const char* f : {"trajectory_imu.tum", "trajectory_lidar.tum"})
    EXPECT_TRUE(slurp(cmd_dir / f) == slurp(stage / f)) << f << " differs";
  // Through a file as map.pcd is (float32 intensity, uint32 scan).
  io::writePcd((cmd_dir / "thinned.pcd").string(),
               cloud::voxelThin(io::readCloud((cmd_dir / "map_dense.pcd").string()), PipelineOptions{}.cleaning.pre_voxel_m),
               io::PcdFormat::kBinary);
  const io::PointCloud thinned = io::readCloud((cmd_dir / "thinned.pcd").string());
  const io::PointCloud map = io::readCloud((stage / "map.pcd").string());
  ASSERT_GT(map.size(), 1000u);
  ASSERT_EQ(map.size(), thinned.size());
  for (std::size_t i = 0; i < map.size(); ++i) ASSERT_EQ(map.xyz[i], thinned.xyz[i]) << i;
  for (const char* f : {"intensity", "scan", "time"}) EXPECT_EQ(map.field(f), thinned.field(f)) << f;
  fs::remove_all(r.dir);
}

// The camera aid gets each image with the scan whose interval holds it, from a bag (each kind
// through its own reordering window: images come after later scans) and from a folder (each kind
// read in turn, delivered in time order); a recording without images runs without the aid.
TEST(OdometryStage, ImagesReachTheCameraAidWithTheirScans) {
  const Recorded r = record("images");
  io::ReadOptions lidar_imu;
  lidar_imu.read_images = false;
  io::Recording rec = io::readRecording(r.bag.string(), lidar_imu);
  ASSERT_FALSE(rec.scans.empty());
  for (int i = 0; i < 6; ++i) {  // 2 Hz, half-way between sweep ends, as the simulator writes them
    ImageFrame f;
    f.stamp = rec.imu.front().t + fromSeconds(0.25 + 0.5 * i);
    f.image = cv::Mat(480, 640, CV_8UC1, cv::Scalar(100 + 10 * i));
    rec.images.push_back(f);
  }
  const fs::path bag = r.dir / "with_images.bag", folder = r.dir / "with_images";
  io::writeBag(bag.string(), rec);
  io::writeFolder(folder.string(), rec);
  lio::RecordingOdometryOptions o;
  o.camera = r.calibration;
  for (const fs::path& p : {bag, folder}) {
    const lio::RecordingOdometry run = lio::runRecordingOdometry(p.string(), r.calibration.T_imu_lidar, o);
    const lio::RunReport& rep = run.odometry.report;
    EXPECT_TRUE(rep.camera_given) << p;
    EXPECT_EQ(rep.visual.images, 6u) << p;
    EXPECT_EQ(rep.visual.images_no_scan, 0u) << p;
  }
  // No image topic: read without images, and the trajectory is the LiDAR-IMU one.
  const lio::RecordingOdometry plain = lio::runRecordingOdometry(r.bag.string(), r.calibration.T_imu_lidar, o);
  EXPECT_EQ(plain.odometry.report.visual.images, 0u);
  const lio::RecordingOdometry none =
      lio::runRecordingOdometry(r.bag.string(), r.calibration.T_imu_lidar, lio::RecordingOdometryOptions{});
  ASSERT_EQ(plain.odometry.lidar_trajectory.size(), none.odometry.lidar_trajectory.size());
  for (std::size_t i = 0; i < none.odometry.lidar_trajectory.size(); ++i)
    EXPECT_TRUE(plain.odometry.lidar_trajectory.poses()[i].T.isApprox(none.odometry.lidar_trajectory.poses()[i].T, 0.0));
  fs::remove_all(r.dir);
}

TEST(OdometryStage, HandedInTrajectoryIsMappedByTheLioFunction) {
  const Recorded r = record("handin");
  const Calibration calib = loadCalibration(r.calib.string());
  const lio::RecordingOdometry odo =
      lio::runRecordingOdometry(r.bag.string(), calib.T_imu_lidar, lio::RecordingOdometryOptions{});
  const fs::path traj = r.dir / "traj.tum";
  io::writeTum(traj.string(), odo.odometry.imu_trajectory);

  lio::RecordingOdometryOptions ho;
  ho.trajectory = io::readTum(traj.string());
  const lio::RecordingOdometry mapped = lio::runRecordingOdometry(r.bag.string(), calib.T_imu_lidar, ho);
  EXPECT_TRUE(mapped.handed_in);

  RunInputs in;
  in.recording = r.bag.string();
  in.calibration = r.calib.string();
  in.out_dir = (r.dir / "run").string();
  in.trajectory = traj.string();
  in.to = stageFromString("odometry");
  runPipeline(in, PipelineOptions{});
  const fs::path stage = fs::path(in.out_dir) / stageDir(stageFromString("odometry"));
  const io::PointCloud map = io::readCloud((stage / "map.pcd").string());
  const io::PointCloud thinned =
      cloud::voxelThin(lio::denseCloud(mapped.odometry), PipelineOptions{}.cleaning.pre_voxel_m);
  ASSERT_GT(map.size(), 1000u);
  ASSERT_EQ(map.size(), thinned.size());
  for (std::size_t i = 0; i < map.size(); ++i) ASSERT_EQ(map.xyz[i], thinned.xyz[i]) << i;
  EXPECT_FALSE(map.has("scan"));
  EXPECT_TRUE(map.has("intensity"));
  EXPECT_TRUE(map.has("time"));
  fs::remove_all(r.dir);
}

}  // namespace
}  // namespace crackscan::pipeline
