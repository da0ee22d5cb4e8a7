#pragma once
// The interactive 3D view of report.html (docs/viewer.md). The semantic cloud is put in
// level-of-detail order (coarse voxel levels first, so any prefix covers the member evenly), cut
// to a point budget, quantised (int16 positions in the bounding box, uint8 colour and crack
// probability, 1-bit crack label) and base64-encoded into the page; the cracks are polylines
// coloured by width class, the camera path a line. three.js (Debian libjs-three) is inlined at
// build time (cmake/EmbedText.cmake), so the page stays one file that works offline.
#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace crackscan::pipeline {

struct ViewerOptions {
  std::size_t max_points = 1500000;     ///< [points] budget of the page; the rest is left out
  std::size_t initial_points = 300000;  ///< [points] drawn at load; more when zoomed or by the slider
  double first_voxel_m = 0;             ///< [m] voxel of the coarsest level (0: longest box side / 8)
  std::uint32_t seed = 1;               ///< order of the points inside a level (deterministic)
  int height_px = 620;                  ///< [px] height of the view in the page
  void check() const;
};

/// The cloud as the viewer takes it (plain data; the report stage fills it from fused.ply).
struct ViewerCloud {
  std::vector<Eigen::Vector3f> xyz;               ///< [m] world
  std::vector<std::array<std::uint8_t, 3>> rgb;   ///< true colour; empty: grey
  std::vector<float> crack_prob;                  ///< [0, 1]; empty: 0
  std::vector<std::uint8_t> crack_label;          ///< 0 / 1; empty: 0
};

struct ViewerCrack {
  int id = 0;
  std::vector<Eigen::Vector3f> polyline;  ///< [m] centre line
  std::vector<float> width_mm;            ///< [mm] per polyline point (NaN: not measured); empty: max width
  std::vector<Eigen::Vector3f> normal;    ///< per point, out of the surface (towards the cameras); may be empty
  double length_mm = 0, max_width_mm = 0, mean_width_mm = 0;
  std::size_t stations_measured = 0, stations = 0;
};

/// A keyframe camera: centre and optical axis in world.
struct ViewerCamera {
  Eigen::Vector3f p_world = Eigen::Vector3f::Zero();  ///< [m]
  Eigen::Vector3f axis = Eigen::Vector3f::UnitZ();    ///< unit, the camera's +z
};

struct ViewerData {
  ViewerCloud cloud;
  std::size_t source_points = 0;     ///< points of the file the cloud came from (0: cloud.xyz.size())
  std::string source;                ///< what the cloud is, e.g. "06-fusion/fused.ply"
  std::string frame = "world";      ///< the frame of every position, as the page states it (docs/frames.md)
  std::vector<ViewerCrack> cracks;
  std::vector<Eigen::Vector3f> path; ///< [m] device path (trajectory positions)
  std::vector<ViewerCamera> keyframes;
  Eigen::Vector3f up = Eigen::Vector3f::UnitZ();  ///< world direction drawn upwards (orbit axis)
  ViewerOptions options;
};

/// Points in level-of-detail order.
struct LodOrder {
  std::vector<std::uint32_t> index;  ///< into the cloud, coarse levels first; at most max_points
  /// Per level: (end of the level in `index`, voxel side [m]). Level k keeps one point in each
  /// voxel of side first_voxel / 2^k that no earlier point occupies; the last level holds the
  /// remaining points once the voxel is below the box side / 2^20.
  std::vector<std::pair<std::size_t, double>> levels;
};

/// Non-finite points are left out.
LodOrder lodOrder(const std::vector<Eigen::Vector3f>& xyz, const ViewerOptions& options);

/// The cloud as the page holds it. Layout of `bytes` for N points (little endian):
/// int16 x y z (6N) | uint8 r g b (3N) | uint8 crack_prob * 255 (N) | crack_label bits (ceil(N/8),
/// point i in bit i % 8 of byte i / 8). Position = centre + q * step per axis.
struct ViewerPayload {
  std::vector<std::uint8_t> bytes;
  std::size_t points = 0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< [m] of the box of the kept points
  Eigen::Vector3d step = Eigen::Vector3d::Ones();    ///< [m] quantisation step per axis
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();     ///< [m] sum of q * step over the points (the page checks it)
  std::size_t crack_points = 0;                      ///< labelled points kept
  LodOrder lod;
};

ViewerPayload encodeViewerCloud(const ViewerCloud& cloud, const ViewerOptions& options);
/// The page's decoder in C++ (tests): points in payload order.
ViewerCloud decodeViewerCloud(const ViewerPayload& payload);

/// Width classes of the crack lines and the crack maps: upper bounds [mm] 0.1, 0.2, 0.3, 0.5, 1
/// (then > 1 mm).
const std::vector<double>& widthClassEdgesMm();
/// 0..5 by widthClassEdgesMm; -1 when not finite (not measured).
int widthClass(double width_mm);
/// "#rrggbb" of a class (-1: grey).
std::string widthClassColour(int cls);
/// "< 0.1 mm", "0.1-0.2 mm", ..., "> 1 mm"; "not measured" for -1.
std::string widthClassLabel(int cls);

/// Overview direction (unit, from the member to the camera): from the member's side, perpendicular
/// to its longest horizontal extent (`up` being vertical), turned 25 deg along it and raised 30 deg;
/// on the side of the `viewpoints` (the keyframe cameras), lowered instead when they were below.
Eigen::Vector3f overviewDirection(const std::vector<Eigen::Vector3f>& xyz, const Eigen::Vector3f& up,
                                  const std::vector<Eigen::Vector3f>& viewpoints = {});

/// The viewer's parts of the page: `section` (the view, controls, legend, status line) goes where
/// the viewer is shown; `scripts` (three.js, the data, the viewer code) before </body>. The page
/// obeys URL hash parameters (docs/viewer.md), e.g. `#view=crack:3&color=grey&solo=1`.
struct ViewerHtml {
  std::string section, scripts;
};
ViewerHtml renderViewerHtml(const ViewerData& data);

/// False when the build has no three.js (configured with CRACKSCAN_REPORT_VIEWER=OFF).
bool viewerAvailable();
/// "three.js r111" (the embedded library's revision), or "" when not available.
std::string viewerLibraryVersion();

}  // namespace crackscan::pipeline
