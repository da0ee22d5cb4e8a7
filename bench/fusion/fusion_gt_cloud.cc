// Development tool for evaluating fusion on simulator output: writes a cloud sampled on the true
// surfaces of the scene's inspected objects (object.json, boxes), with normals, or the LiDAR
// points of a simulated recording placed with the ground-truth body trajectory.
//   fusion_gt_cloud surface OBJECT_JSON SPACING_M OUT.ply
//   fusion_gt_cloud lidar RECORDING GT_BODY_TUM CALIB_YAML VOXEL_M OUT.ply [CENTRE_X Y Z HALF_EXTENT_M]
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <unordered_map>

#include "core/calibration.h"
#include "core/voxel_key.h"
#include "io/ply.h"
#include "io/recording.h"
#include "io/tum.h"

using namespace crackscan;

namespace {

int surface(const std::string& object_json, double spacing, const std::string& out) {
  std::ifstream in(object_json);
  nlohmann::json j;
  in >> j;
  io::PointCloud cloud;
  std::vector<double> nx, ny, nz;
  for (const auto& o : j.at("objects")) {
    if (o.at("type") != "box") continue;
    const Vec3 c(o["center"][0], o["center"][1], o["center"][2]);
    Mat3 R;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) R(r, k) = o["rotation"][r][k];
    const Vec3 half = 0.5e-3 * Vec3(o["size_mm"][0], o["size_mm"][1], o["size_mm"][2]);
    // Each face: normal axis a (sign s), in-face axes b, d; grid at spacing (cell centres).
    for (int a = 0; a < 3; ++a)
      for (int s : {-1, 1}) {
        const int b = (a + 1) % 3, d = (a + 2) % 3;
        const int nb = std::max(1, static_cast<int>(std::round(2 * half[b] / spacing)));
        const int nd = std::max(1, static_cast<int>(std::round(2 * half[d] / spacing)));
        for (int i = 0; i < nb; ++i)
          for (int k = 0; k < nd; ++k) {
            Vec3 p_local = Vec3::Zero();
            p_local[a] = s * half[a];
            p_local[b] = -half[b] + (i + 0.5) * 2 * half[b] / nb;
            p_local[d] = -half[d] + (k + 0.5) * 2 * half[d] / nd;
            Vec3 n_local = Vec3::Zero();
            n_local[a] = s;
            const Vec3 p = R * p_local + c, n = R * n_local;
            cloud.xyz.push_back(p.cast<float>());
            nx.push_back(n.x());
            ny.push_back(n.y());
            nz.push_back(n.z());
          }
      }
  }
  cloud.setField("nx", nx);
  cloud.setField("ny", ny);
  cloud.setField("nz", nz);
  io::writePly(out, cloud);
  std::printf("%zu points at %.3f mm spacing -> %s\n", cloud.size(), spacing * 1e3, out.c_str());
  return 0;
}

int lidar(const std::string& rec, const std::string& tum, const std::string& calib_path, double voxel,
          const std::string& out, const Vec3& centre, double half_extent) {
  const Calibration calib = loadCalibration(calib_path);
  const Trajectory traj = io::readTum(tum);
  std::unordered_map<std::int64_t, std::pair<Eigen::Vector3d, int>> grid;
  std::size_t used = 0, outside = 0;
  io::RecordingHandlers h;
  h.on_scan = [&](const LidarScan& scan) {
    for (const auto& lp : scan.points) {
      const TimeNs t = scan.stamp + fromSeconds(lp.time_offset);
      const auto T = traj.tryAt(t);
      if (!T) continue;
      const Vec3 p = *T * (calib.T_imu_lidar * Vec3(lp.x, lp.y, lp.z));
      if (!p.allFinite()) continue;
      if (half_extent > 0 && ((p - centre).cwiseAbs().maxCoeff() > half_extent)) {
        ++outside;
        continue;
      }
      auto& cell = grid[static_cast<std::int64_t>(voxelKeyOf(p, voxel))];
      cell.first += p;
      ++cell.second;
      ++used;
    }
  };
  io::ReadOptions ro;
  ro.read_images = false;
  io::streamRecording(rec, h, ro);
  io::PointCloud cloud;
  for (const auto& [k, v] : grid) cloud.xyz.push_back((v.first / v.second).cast<float>());
  io::writePly(out, cloud);
  std::printf("%zu LiDAR points (%zu outside the box) -> %zu voxels of %.1f mm -> %s\n", used, outside, cloud.size(),
              voxel * 1e3, out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Evaluation clouds from simulator output: true object surfaces, or LiDAR points with the GT poses"};
  app.require_subcommand(1);
  std::string object_json, out, rec, tum, calib;
  double spacing = 0, voxel = 0;
  std::vector<double> box;
  auto* surf = app.add_subcommand("surface", "points on the true box surfaces of object.json, with outward normals");
  surf->add_option("object_json", object_json, "the scene's object.json")->required()->check(CLI::ExistingFile);
  surf->add_option("spacing_m", spacing, "[m] grid spacing on each face")->required()->check(CLI::PositiveNumber);
  surf->add_option("out", out, "output .ply")->required();
  auto* lid = app.add_subcommand("lidar", "LiDAR points of a recording placed with the GT body trajectory, voxel means");
  lid->add_option("recording", rec, "recording (bag or folder)")->required()->check(CLI::ExistingPath);
  lid->add_option("gt_body_tum", tum, "gt_body.tum")->required()->check(CLI::ExistingFile);
  lid->add_option("calib_yaml", calib, "calibration.yaml")->required()->check(CLI::ExistingFile);
  lid->add_option("voxel_m", voxel, "[m] voxel edge")->required()->check(CLI::PositiveNumber);
  lid->add_option("out", out, "output .ply")->required();
  lid->add_option("box", box, "CENTRE_X CENTRE_Y CENTRE_Z HALF_EXTENT_M [m]: keep points in this cube")->expected(4);
  CLI11_PARSE(app, argc, argv);
  try {
    if (*surf) return surface(object_json, spacing, out);
    const Vec3 c = box.empty() ? Vec3::Zero() : Vec3(box[0], box[1], box[2]);
    return lidar(rec, tum, calib, voxel, out, c, box.empty() ? 0.0 : box[3]);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
}
