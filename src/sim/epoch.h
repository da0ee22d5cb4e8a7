#pragma once
// Epochs: the same member inspected again later (docs/scene-format.md, "Epochs"). Epoch 0 is the
// scene as written; epoch K applies the changes of epochs 1..K in order (cracks widen and grow at
// their ends, new cracks and look-alikes appear, some go), and is recorded with another path,
// other light, other sensor noise and so another start pose. Epochs the scene does not list are
// drawn (defaultEpoch) from the scene's geometry_seed and K, so the change is a property of the
// scene; the recording's variation comes from the sensor seed and K.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <vector>

#include "sim/scene.h"
#include "sim/scene_spec.h"

namespace crackscan::sim {

/// What a drawn epoch changes, and how much the recording of an epoch varies.
struct EpochOptions {
  double width_add_min_mm = 0.05;     ///< [mm] widening of a grown crack, drawn uniformly
  double width_add_max_mm = 0.30;     ///< [mm]
  double extend_min_mm = 10.0;        ///< [mm] growth of each free end, drawn uniformly
  double extend_max_mm = 50.0;        ///< [mm]
  int unchanged_min_cracks = 3;       ///< with at least this many cracks, one (drawn) stays unchanged
  double node_distance_mm = 6.0;      ///< [mm] an end this close to another crack is a node: not grown
  int new_cracks = 2;                 ///< new cracks per drawn epoch
  double new_width_min_mm = 0.25;     ///< [mm] peak width of a new crack, drawn uniformly
  double new_width_max_mm = 0.50;     ///< [mm]
  double new_length_min_mm = 80.0;    ///< [mm] length of a new crack
  double new_length_max_mm = 160.0;   ///< [mm]
  int new_pen_lines = 1;              ///< new pen lines per drawn epoch (the previous epoch's go)
  double clearance_mm = 25.0;         ///< [mm] new lines keep this far from every crack and line
  double offset_min_mm = 40.0;        ///< [mm] new lines are placed beside an existing crack, this far
  double offset_max_mm = 90.0;        ///< [mm]
  /// [deg] every point of a new line is seen from some point of the path within this of its
  /// normal (and max_view_range_m): not hidden under the member or at grazing incidence
  double max_view_angle_deg = 70.0;
  double max_view_range_m = 1.5;      ///< [m]
  // The recording of epoch K >= 1 (epoch 0 keeps the scene's).
  double path_offset_m = 0.04;        ///< [m] path centre / waypoints moved by up to this per axis
  double look_at_offset_m = 0.02;     ///< [m] look-at points moved by up to this per axis
  double path_radius_rel = 0.06;      ///< [-] ellipse radii scaled by 1 +- this
  double light_azimuth_deg = 25.0;    ///< [deg] sun turned about the vertical by up to this
  double light_intensity_rel = 0.15;  ///< [-] sun and ambient scaled by 1 +- this
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// The default change from `previous` (the scene at epoch K-1) to epoch K: every crack but one
/// (drawn, when there are >= unchanged_min_cracks) widened and grown at its free ends, new cracks
/// and pen lines placed beside existing cracks (so the path sees them), the pen lines of earlier
/// drawn epochs removed. Drawn from previous.geometry_seed and K only.
EpochSpec defaultEpoch(const SceneSpec& previous, int epoch, const EpochOptions& options = {});

/// Applies one epoch's change to a scene (no recording variation); the result has no `epochs`.
/// Throws std::invalid_argument naming the epoch field for an unknown crack or look-alike.
SceneSpec applyEpoch(const SceneSpec& scene, const EpochSpec& epoch);

/// Varies the recording for epoch K >= 1: path, look-at points and light, from seed and K.
void varyRecording(SceneSpec& scene, int epoch, std::uint64_t seed, const EpochOptions& options = {});

/// The sensor-noise seed of epoch K (epoch 0: seed itself, so epoch 0 is the plain simulation).
std::uint64_t epochSensorSeed(std::uint64_t seed, int epoch);

/// The scene at epoch K >= 0 as recorded: epochs 1..K applied (the scene's own, else drawn), the
/// recording varied with `seed` (K >= 1). `applied` receives the epochs used. Epoch 0 returns the
/// scene unchanged (its `epochs` cleared).
SceneSpec sceneAtEpoch(const SceneSpec& scene, int epoch, std::uint64_t seed, const EpochOptions& options = {},
                       std::vector<EpochSpec>* applied = nullptr);

/// change.json: the truth of the change from epoch 0 (`base`, as written) to `current` (epoch K).
/// Per crack: status (unchanged, grown, new, removed), width scale and addition since epoch 0
/// (w_K = w_0 * width_scale + width_add_mm), growth of each end along the surface as drawn
/// [mm], lengths and end points; per look-alike: status (unchanged, new, removed).
nlohmann::json changeTruthJson(const SceneSpec& base, const SceneSpec& current, int epoch, std::uint64_t seed,
                               const std::vector<EpochSpec>& applied);

/// The epoch as JSON (same keys as the YAML).
nlohmann::json toJson(const EpochSpec& epoch, const SceneSpec& scene);

}  // namespace crackscan::sim
