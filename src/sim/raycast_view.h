#pragma once
// Ray casts into the simulated scene that evaluations need: the true albedo under a cloud's points
// and whether a point is the first surface seen from a camera centre.
#include <Eigen/Core>

#include <string>
#include <vector>

#include "io/point_cloud.h"
#include "sim/scene.h"
#include "sim/scene_spec.h"

namespace crackscan::sim {

/// A scene YAML file when `file_or_preset` names an existing file, else a preset (presetScene).
SceneSpec sceneSpecFromArg(const std::string& file_or_preset);

/// sRGB encoding of a linear value (clamped to [0, 1]), as 0-255.
double srgb255(double linear);

/// True albedo (sRGB 0-255) at each point of `cloud`: a ray along -normal from 1 cm above the
/// point (the cloud's nx ny nz fields). NaN where the cloud has no normals, a normal is shorter
/// than 0.5, or nothing is hit within 2 cm.
std::vector<Eigen::Vector3f> albedoAtPoints(const Scene& scene, const io::PointCloud& cloud);

/// True when the first surface on the ray from `origin` towards `p_world` lies within 2 mm
/// before p_world (the point is seen from there, not hidden behind another surface).
bool firstSurfaceIsPoint(const Scene& scene, const Vec3& origin, const Vec3& p_world);

}  // namespace crackscan::sim
