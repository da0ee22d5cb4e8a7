#pragma once
// Ground truth written beside a simulated recording: crack polylines, reference stations (the
// paper's microscope points, every 10 mm of arc length), and the object's true dimensions.
#include <string>
#include <vector>

#include "sim/scene_spec.h"

namespace crackscan::sim {

/// One reference station on a crack's centre line.
struct ReferenceStation {
  int id = 0;           ///< running index over all stations
  int crack_id = 0;     ///< index into Scene::cracks()
  std::string crack;    ///< crack name
  double s_mm = 0;      ///< [mm] arc length from the crack's first point
  Vec3 p_world;         ///< [m] on the surface
  Vec3 n_world;         ///< outward surface normal
  double width_mm = 0;  ///< true width at the station
  double depth_mm = 0;
};

/// Stations at s = 0, spacing, 2 spacing, ... <= length along every crack.
std::vector<ReferenceStation> referenceStations(const Scene& scene, double spacing_mm = 10.0);

void writeCracksJson(const Scene& scene, const std::string& path);
void writeStationsCsv(const std::vector<ReferenceStation>& stations, const std::string& path);
void writeStationsJson(const std::vector<ReferenceStation>& stations, const std::string& path);
/// True dimensions of the primitives marked `object: true` (box: length/width/thickness in mm),
/// plus every primitive's type, centre and extents.
void writeObjectJson(const SceneSpec& spec, const std::string& path);

}  // namespace crackscan::sim
