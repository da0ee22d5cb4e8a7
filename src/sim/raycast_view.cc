#include "sim/raycast_view.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/srgb.h"

namespace crackscan::sim {

SceneSpec sceneSpecFromArg(const std::string& file_or_preset) {
  std::error_code ec;
  return std::filesystem::is_regular_file(file_or_preset, ec) ? loadSceneSpec(file_or_preset)
                                                              : presetScene(file_or_preset);
}

double srgb255(double x) {
  return 255.0 * linearToSrgb(std::clamp(x, 0.0, 1.0));
}

std::vector<Eigen::Vector3f> albedoAtPoints(const Scene& scene, const io::PointCloud& cloud) {
  std::vector<Eigen::Vector3f> out(cloud.size(), Eigen::Vector3f::Constant(NAN));
  if (!cloud.has("nx")) return out;
  const auto &nx = cloud.field("nx"), &ny = cloud.field("ny"), &nz = cloud.field("nz");
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Vec3 n(nx[i], ny[i], nz[i]);
    if (!(n.norm() > 0.5)) continue;
    const Vec3 p = cloud.xyz[i].cast<double>();
    const Ray ray{p + 0.01 * n.normalized(), -n.normalized()};
    const auto hit = scene.raycast(ray, 0.0, 0.02);
    if (!hit) continue;
    const Vec3 a = scene.appearance(*hit).albedo_rgb;
    out[i] = Eigen::Vector3f(srgb255(a.x()), srgb255(a.y()), srgb255(a.z()));
  }
  return out;
}

bool firstSurfaceIsPoint(const Scene& scene, const Vec3& origin, const Vec3& p_world) {
  const Vec3 d = p_world - origin;
  const double dist = d.norm();
  const auto hit = scene.raycast({origin, d / dist}, 1e-6, dist + 0.01);
  return hit && hit->t > dist - 0.002;
}

}  // namespace crackscan::sim
