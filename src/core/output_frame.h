#pragma once
// The frame and units of a run's exports (cloud.las, cracks.geojson) and the statement every
// output carries about its coordinates (docs/frames.md#output-frame). The run's own files stay in
// `world` (the odometry frame); `crackscan run --frame FILE` moves the exports into a user frame.
#include <nlohmann/json.hpp>

#include <optional>
#include <string>

#include "core/pose.h"

namespace crackscan {

/// What `world` is, as stated in the outputs.
extern const char* const kWorldFrameDefinition;

struct OutputFrame {
  std::string name = "world";           ///< frame of the exported coordinates
  std::string units = "m";              ///< "m" or "mm": unit of the exported coordinates
  Pose T_out_world = Pose::Identity();  ///< p_out = T_out_world * p_world (translation [m])
  std::string source;                   ///< file it was read from ("" = the run's world)

  /// Throws std::invalid_argument naming the field: empty or odd name, units not m/mm,
  /// rotation not orthonormal, a non-identity frame named "world".
  void check() const;
  /// 1 for "m", 1000 for "mm".
  double unitsPerMetre() const;
  /// Exported coordinates of a world point: unitsPerMetre() * (T_out_world * p_world).
  Vec3 fromWorld(const Vec3& p_world) const;
  /// The run's own frame (name "world", identity, metres).
  bool isWorld() const;
};

/// Reads a --frame YAML:
///   name: pier_P3                 # required
///   units: m                      # optional: m (default) | mm
///   T_user_world: 4x4 row-major (4 lists of 4 or 16 numbers), or
///   translation: [x, y, z]        # [m]     \ the pose of world in the user frame,
///   quaternion_xyzw: [x, y, z, w] #         / i.e. p_user = R p_world + t
/// Throws std::runtime_error naming the file and the field.
OutputFrame loadOutputFrame(const std::string& path);
/// Same from text; `source` names it in errors and in OutputFrame::source.
OutputFrame parseOutputFrame(const std::string& yaml_text, const std::string& source);

/// The frames of a run, for the statements.
struct RunFrames {
  OutputFrame exports;                      ///< the frame of cloud.las, cracks.geojson
  std::optional<Pose> T_firstcamera_world;  ///< the first keyframe's camera (03-keyframes/keyframes.json)
};

/// The first keyframe's T_firstcamera_world from a keyframes.json (`keyframes[0].T_world_camera`
/// inverted); nullopt when the list is empty. Throws std::runtime_error naming the file.
std::optional<Pose> firstCameraFromKeyframesJson(const std::string& path);

/// The "frame" statement of a file: {name, units, definition, T_frame_world, T_firstcamera_frame,
/// T_firstcamera_world, world, convention}; poses as {t, q_xyzw, matrix}. `in_exports`: the file's
/// coordinates are in run.exports (LAS, GeoJSON), else in world (cloud.ply, cracks.json), which
/// then also name the export frame under "exports".
nlohmann::json frameStatementJson(const RunFrames& run, bool in_exports);

/// OGC WKT (version 1) LOCAL_CS of the frame, for the LAS projection record.
std::string localCsWkt(const OutputFrame& frame);

}  // namespace crackscan
