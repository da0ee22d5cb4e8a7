// Writes small valid inputs for the fuzz corpora with crackscan's own writers:
//   fuzz_make_seeds OUT_DIR   ->  OUT_DIR/<target>/<file>
// (the committed hand-made seeds in fuzz/seeds/ and the repo's configs/ are added by scripts/fuzz.sh).
#include <filesystem>
#include <fstream>
#include <iostream>

#include "core/calibration.h"
#include "io/las.h"
#include "io/pcd.h"
#include "io/ply.h"
#include "io/recording.h"
#include "io/tum.h"

namespace fs = std::filesystem;
using namespace crackscan;

namespace {

io::PointCloud smallCloud() {
  io::PointCloud c;
  c.xyz = {{0.f, 0.f, 0.f}, {1.f, -2.f, 3.5f}, {0.25f, 0.5f, -1.f}};
  c.setField("intensity", {1, 200, 37}, io::ScalarType::kUInt8);
  c.setField("ring", {0, 5, 31}, io::ScalarType::kUInt16);
  c.setField("timestamp", {1.7e9, 1.7e9 + 0.05, 1.7e9 + 0.1}, io::ScalarType::kFloat64);
  c.setField("red", {255, 0, 10}, io::ScalarType::kUInt8);
  c.setField("green", {0, 255, 20}, io::ScalarType::kUInt8);
  c.setField("blue", {0, 0, 30}, io::ScalarType::kUInt8);
  c.setField("crack_prob", {0.1, 0.9, -1}, io::ScalarType::kFloat32);
  return c;
}

io::Recording smallRecording() {
  io::Recording r;
  for (int s = 0; s < 2; ++s) {
    LidarScan scan;
    scan.stamp = 1'700'000'000'000'000'000LL + s * 100'000'000LL;
    for (int i = 0; i < 4; ++i) {
      LidarPoint p;
      p.x = 1.f + i, p.y = 0.5f * i, p.z = -0.1f * i;
      p.intensity = 10.f * i, p.time_offset = 0.01f * i, p.ring = static_cast<std::uint16_t>(i);
      scan.points.push_back(p);
    }
    r.scans.push_back(scan);
  }
  for (int i = 0; i < 3; ++i) {
    ImuSample s;
    s.t = 1'700'000'000'000'000'000LL + i * 5'000'000LL;
    s.gyro = Vec3(0.01 * i, -0.02, 0.03);
    s.acc = Vec3(0.1, 0.2, 9.81);
    r.imu.push_back(s);
  }
  ImageFrame f;
  f.stamp = 1'700'000'000'050'000'000LL;
  f.image = cv::Mat(4, 6, CV_8UC3, cv::Scalar(10, 20, 30));
  r.images.push_back(f);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_make_seeds OUT_DIR\n";
    return 2;
  }
  const std::string out = argv[1];
  for (const char* d : {"pcd_fuzz", "ply_fuzz", "tum_fuzz", "imu_csv_fuzz", "bag_fuzz", "las_fuzz",
                        "calibration_fuzz", "kalibr_fuzz"})
    fs::create_directories(out + "/" + d);
  const auto cloud = smallCloud();
  io::writePcd(out + "/pcd_fuzz/written-ascii.pcd", cloud, io::PcdFormat::kAscii);
  io::writePcd(out + "/pcd_fuzz/written-binary.pcd", cloud, io::PcdFormat::kBinary);
  io::writePly(out + "/ply_fuzz/written-ascii.ply", cloud, io::PlyFormat::kAscii);
  io::writePly(out + "/ply_fuzz/written-binary.ply", cloud, io::PlyFormat::kBinaryLittleEndian);

  std::vector<StampedPose> poses;
  for (int i = 0; i < 3; ++i)
    poses.push_back({1'700'000'000'000'000'000LL + i * 100'000'000LL,
                     makePose(Quat(Eigen::AngleAxisd(0.1 * i, Vec3::UnitZ())), Vec3(i, 0.5, -0.25))});
  const Trajectory traj(poses);
  io::writeTum(out + "/tum_fuzz/written-xyzw.txt", traj, io::TumOrder::kXyzw);
  io::writeTum(out + "/tum_fuzz/written-wxyz.txt", traj, io::TumOrder::kWxyz);

  const io::Recording rec = smallRecording();
  const std::string folder = out + "/.folder";
  io::writeFolder(folder, rec);
  fs::copy_file(folder + "/imu.csv", out + "/imu_csv_fuzz/written-imu.csv", fs::copy_options::overwrite_existing);
  for (const auto& e : fs::directory_iterator(folder + "/lidar"))
    fs::copy_file(e.path(), out + "/pcd_fuzz/scan-" + e.path().filename().string(),
                  fs::copy_options::overwrite_existing);
  fs::remove_all(folder);
  io::writeBag(out + "/bag_fuzz/written-raw.bag", rec);
  io::WriteOptions compressed;
  compressed.compress_images = true;
  compressed.lidar_layout = io::WriteOptions::LidarLayout::kOuster;
  io::writeBag(out + "/bag_fuzz/written-compressed-ouster.bag", rec, compressed);

  saveCalibration(referenceRigCalibration(), out + "/calibration_fuzz/written-reference.yaml");

  io::LasWriteOptions las;
  las.wkt = "LOCAL_CS[\"crackscan fuzz seed\",LOCAL_DATUM[\"none\",0],UNIT[\"metre\",1]]";
  las.extra_fields = {"crack_prob"};
  io::writeLas(out + "/las_fuzz/written.las", cloud, las);
  std::cout << "seeds written to " << out << "\n";
  return 0;
}
