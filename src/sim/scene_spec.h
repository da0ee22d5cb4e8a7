#pragma once
// Scene description read from YAML (docs/scene-format.md). Plain data: geometry, materials,
// cracks, distractors, light, and the rig/trajectory overrides. World frame: z up, metres;
// crack widths and depths in millimetres as in the file.
#include <cstdint>
#include <string>
#include <vector>

#include "sim/scene.h"

namespace crackscan::sim {

enum class MaterialType { kConcrete, kImage, kPlain };

struct MaterialSpec {
  std::string name;
  MaterialType type = MaterialType::kConcrete;
  Vec3 albedo_rgb{0.56, 0.55, 0.52};  ///< [0,1] linear base colour
  double grain = 0.06;                ///< relative albedo variation of the fine grain (concrete)
  double grain_mm = 1.2;              ///< [mm] grain feature size
  double stains = 0.12;               ///< relative darkening of low-frequency stains (concrete)
  double stain_mm = 180.0;            ///< [mm] stain feature size
  double pores = 0.02;                ///< fraction of the surface covered by dark air pores
  double pore_mm = 0.8;               ///< [mm] pore size
  std::string image_path;             ///< image texture (type image), absolute after loading
  double image_mm_per_px = 0.5;       ///< [mm/px] image texture scale
  double lidar_reflectivity = 0.3;    ///< [0,1]
  /// [0,1] how far the LiDAR reflectivity follows the albedo's brightness (texture, stains, pen,
  /// cracks; not painted shadows): 0 = the default modulation (40 % of the concrete shade),
  /// 1 = proportional to the albedo's luminance relative to the base colour.
  double lidar_albedo = 0.0;
  bool is_concrete = true;            ///< false for clutter (ground, trolley, supports, ...)
};

enum class PrimitiveType { kBox, kPlane, kCylinder };

/// Box faces: 0 +x, 1 -x, 2 +y, 3 -y, 4 +z, 5 -z (local axes). Plane: face 0 is the +z side.
/// Cylinder (axis = local z): 0 side, 1 top cap (+z), 2 bottom cap (-z).
struct PrimitiveSpec {
  std::string name;
  PrimitiveType type = PrimitiveType::kBox;
  Pose T_world_local = Pose::Identity();  ///< centre and orientation
  Vec3 size = Vec3::Ones();  ///< [m] box: full extents; plane: x, y extents (0 = unbounded)
  double radius = 0.1;       ///< [m] cylinder
  double height = 1.0;       ///< [m] cylinder, centred on the local origin
  int material = 0;          ///< index into SceneSpec::materials
  bool is_object = false;    ///< the inspected member (true dimensions are written for it)
  /// Cylinder only: a lining seen from inside (tunnel segment). The side's normal faces the axis
  /// and the caps are open (neither hit nor snapped to), so the rig can walk through the tube.
  bool inside = false;
};

/// A crack: polyline draped onto its host primitive's surface (it may wrap over edges onto the
/// neighbouring faces). Width and depth are given per vertex and interpolated along arc length.
struct CrackSpec {
  std::string name;
  int host = 0;                     ///< index into SceneSpec::primitives
  std::vector<Vec3> points;         ///< [m] world, near the host surface
  std::vector<double> width_mm;     ///< per vertex (size == points.size())
  std::vector<double> depth_mm;     ///< per vertex
  double meander_mm = 0.0;          ///< [mm] amplitude of the procedural meander (0 = straight)
  double meander_wavelength_mm = 60.0;  ///< [mm]
  /// [mm] growth beyond the first / last point: the draped line is continued along the surface
  /// (across edges) with the end's width and depth; the rest of the line is unchanged (epochs).
  double extend_start_mm = 0.0;
  double extend_end_mm = 0.0;
};

enum class DistractorType { kJoint, kPen, kShadow, kMarker };

/// Crack look-alikes that are NOT cracks: joints (straight grooves), pen lines, shadows (soft
/// dark bands) and reflective markers (discs).
struct DistractorSpec {
  std::string name;
  DistractorType type = DistractorType::kPen;
  int host = 0;
  std::vector<Vec3> points;           ///< [m] polyline (marker: one point, the centre)
  double width_mm = 1.0;              ///< [mm] line width; marker: diameter
  double depth_mm = 0.0;              ///< [mm] joints only
  Vec3 color_rgb{0.1, 0.1, 0.25};     ///< pen ink / marker colour
  double darkening = 0.5;             ///< shadow: albedo factor at the centre
  double lidar_reflectivity = 0.9;    ///< markers are retro-reflective
};

struct LightSpec {
  Vec3 direction{0.35, 0.25, -1.0};  ///< direction the light travels (world), normalised on load
  double intensity = 0.75;           ///< directional light
  double ambient = 0.30;             ///< uniform ambient term
  double headlight = 0.05;           ///< point light at the camera: irradiance at 1 m, falls as 1/r^2
  double exposure = 0.75;            ///< linear gain before the sRGB curve
};

/// One crack's change in an epoch, relative to the epoch before (docs/scene-format.md, `epochs`).
struct CrackChangeSpec {
  std::string crack;             ///< name of a crack of the scene or of an earlier epoch's new crack
  double width_scale = 1.0;      ///< [-] multiplies the width (and the depth) along the crack
  double width_add_mm = 0.0;     ///< [mm] then added to the width (depth kept in proportion)
  double extend_start_mm = 0.0;  ///< [mm] growth beyond the first point, along the surface
  double extend_end_mm = 0.0;    ///< [mm] growth beyond the last point
};

/// What changes on the member from epoch K-1 to epoch K (a later inspection of the same member).
/// Epochs not listed in SceneSpec::epochs are drawn with the defaults of sim/epoch.h.
struct EpochSpec {
  int epoch = 1;                                 ///< K >= 1 (epoch 0 is the scene as written)
  std::vector<CrackChangeSpec> cracks;           ///< cracks not listed are unchanged
  std::vector<CrackSpec> new_cracks;             ///< cracks that appear in this epoch
  std::vector<std::string> removed_cracks;       ///< cracks repaired before this epoch (not seen any more)
  std::vector<DistractorSpec> new_distractors;   ///< look-alikes that appear (pen lines, chalk, ...)
  std::vector<std::string> removed_distractors;  ///< look-alikes gone (by name)
};

struct SceneSpec {
  std::string name;
  std::string source_path;  ///< YAML file it was read from ("" when built in code)
  std::uint64_t geometry_seed = 0;  ///< crack meanders and procedural textures (not sensor noise)
  RigSpec rig;
  TrajectorySpec trajectory;
  LightSpec light;
  std::vector<MaterialSpec> materials;
  std::vector<PrimitiveSpec> primitives;
  std::vector<CrackSpec> cracks;
  std::vector<DistractorSpec> distractors;
  std::vector<EpochSpec> epochs;  ///< later inspections (sim/epoch.h); empty: defaults are drawn

  /// Throws std::invalid_argument naming the bad field (e.g. "cracks[2].width_mm").
  void check() const;
  int primitiveIndex(const std::string& name) const;  ///< -1 when absent
};

/// Reads a scene YAML; throws std::runtime_error "<path>: field '<field>': <why>".
SceneSpec loadSceneSpec(const std::string& yaml_path);
/// Parses YAML text (`origin` names the source in errors and resolves relative paths).
SceneSpec parseSceneSpec(const std::string& yaml_text, const std::string& origin,
                         const std::string& base_dir = ".");
/// Reads <config dir>/scenes/<name>.yaml; throws naming the available presets when unknown.
SceneSpec presetScene(const std::string& name);
/// Names of the presets found under <config dir>/scenes.
std::vector<std::string> presetNames();
/// Rig settings from a rig YAML (configs/rigs/*.yaml) over the defaults.
RigSpec loadRigSpec(const std::string& yaml_path);

/// Directory holding scenes/ and rigs/: $CRACKSCAN_CONFIG_DIR, else <exe>/../share/crackscan/configs
/// (installed), else the source tree's configs/, else the configured install prefix's copy.
/// Throws naming the places tried when none exists.
std::string configDir();

}  // namespace crackscan::sim
